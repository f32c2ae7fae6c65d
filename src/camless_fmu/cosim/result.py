"""What a co-simulation run gives back: its result, its checkpoint, and its errors."""

from __future__ import annotations

import json
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SCHEMES", "Result", "write_result", "read_result", "new_result_folder", "Checkpoint", "CoSimulationError", "AlgebraicLoopError", "MasterError", "STATUS"]

#: the communication schemes of the master
SCHEMES = ("jacobi", "gauss-seidel")

#: FMI 2.0 status names by value (and 'pending')
STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


class MasterError(ValueError):
    """A system the master refuses before simulating (ports, units, order, steps)."""


class AlgebraicLoopError(MasterError):
    """A cycle of direct feedthrough between FMUs."""


class CoSimulationError(RuntimeError):
    """An FMU returned discard, error or fatal; ``result`` holds what was computed before."""

    def __init__(self, message, component=None, time=None, status=None, messages=(), result=None):
        super().__init__(message)
        self.component, self.time, self.status = component, time, status
        self.messages, self.result = list(messages), result


@dataclass
class Checkpoint:
    """The whole co-simulation after step ``k``: every FMU's serialised state and the exchanged
    values. ``Master.run(..., resume=checkpoint)`` continues from it in a new set of instances."""

    k: int
    time: float
    states: dict
    buffers: dict


@dataclass
class Result:
    """Recorded signals of a run. ``status``: 'complete', 'failed' or 'interrupted'."""

    time: np.ndarray
    signals: dict
    units: dict
    status: str = "complete"
    message: str = ""
    scheme: str = ""
    step: float = 0.0
    wall_time: float = 0.0
    steps_done: int = 0
    order: list = field(default_factory=list)
    checkpoint: Checkpoint | None = None
    loop_time: float = 0.0          # wall time of the stepping loop alone [s]

    def __getitem__(self, name):
        return self.time if name == "time" else self.signals[name]


# -- result folders ------------------------------------------------------------------------------
def new_result_folder(out_dir, name):
    base = Path(out_dir)
    base.mkdir(parents=True, exist_ok=True)
    stamp = _time.strftime("%Y%m%d-%H%M%S")
    folder = base / f"{name}_{stamp}"
    i = 1
    while folder.exists():
        folder = base / f"{name}_{stamp}_{i}"
        i += 1
    folder.mkdir()
    return folder


def write_result(folder, res: Result, meta: dict) -> Path:
    """signals.csv (quoted header, time first), signals.npz and metadata.json (the plots are
    drawn from them by :func:`camless_fmu.analysis.plots.plot_result`)."""
    folder = Path(folder)
    names = list(res.signals)
    cols = [res.time] + [res.signals[n] for n in names]
    data = np.column_stack(cols) if len(res.time) else np.zeros((0, len(cols)))
    header = ",".join(f'"{n}"' for n in ["time"] + names)
    np.savetxt(folder / "signals.csv", data, delimiter=",", header=header, comments="", fmt="%.17g")
    np.savez_compressed(folder / "signals.npz", time=res.time, **{n: res.signals[n] for n in names})
    (folder / "metadata.json").write_text(json.dumps(meta, indent=2, default=str))
    incomplete = folder / "INCOMPLETE"
    if res.status != "complete":
        incomplete.write_text(f"{res.status}: {res.message}\n")
    elif incomplete.exists():
        incomplete.unlink()
    return folder


def read_result(folder) -> tuple[Result, dict]:
    folder = Path(folder)
    meta = json.loads((folder / "metadata.json").read_text())
    z = np.load(folder / "signals.npz")
    sig = {k: z[k] for k in z.files if k != "time"}
    res = Result(z["time"], sig, meta.get("units", {}), status=meta.get("status", "?"),
                 message=meta.get("message", ""), scheme=meta.get("scheme", ""), step=meta.get("step", 0.0))
    return res, meta
