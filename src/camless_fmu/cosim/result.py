"""What a co-simulation run gives back: its result, its checkpoint, and its errors; the files of
a result folder.

A result folder holds the signals three ways, each with the names and the units:

* ``signals.csv``: the names on the first line (quoted, ``time`` first, the fmi-cross-check
  convention), their units on the second (quoted, ``""`` for none), then one row per sample;
* ``signals.mat`` (MATLAB 5, ``scipy.io.savemat``): ``time``, and each signal under a MATLAB
  name (``hydraulic.x_v`` -> ``hydraulic_x_v``), and the cell arrays ``names`` (as the
  simulation names them), ``variables`` (their MATLAB names) and ``units``, one entry per
  signal in the same order, ``time`` first;
* ``signals.npz`` (numpy), with ``metadata.json`` (the units, the run's settings, parameters
  and figures).
"""

from __future__ import annotations

import json
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SCHEMES", "Result", "write_result", "read_result", "new_result_folder", "Checkpoint", "CoSimulationError",
           "AlgebraicLoopError", "MasterError", "STATUS", "write_csv", "write_mat", "mat_name"]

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


def _columns(res: Result) -> tuple[list, list, np.ndarray]:
    names = list(res.signals)
    cols = [res.time] + [res.signals[n] for n in names]
    data = np.column_stack(cols) if len(res.time) else np.zeros((0, len(cols)))
    return ["time"] + names, ["s"] + [res.units.get(n, "") for n in names], data


def write_csv(path, res: Result) -> Path:
    """``res`` as a CSV: the quoted names (``time`` first), the quoted units, then the samples
    (17 significant digits, so the values read back to the bit)."""
    names, units, data = _columns(res)
    header = ",".join(f'"{n}"' for n in names) + "\n" + ",".join(f'"{u}"' for u in units)
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")
    return Path(path)


def mat_name(name: str) -> str:
    """The MATLAB variable name of a signal: every character not a letter, digit or ``_``
    becomes ``_`` (``hydraulic.x_v`` -> ``hydraulic_x_v``), 63 characters at most."""
    out = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    if not out[:1].isalpha():
        out = "s_" + out
    return out[:63]


def write_mat(path, res: Result) -> Path:
    """``res`` as a MATLAB 5 file (``scipy.io.savemat``): ``time``, each signal under its
    :func:`mat_name`, and the cell arrays ``names``, ``variables`` and ``units`` (``time``
    first, then the signals in the same order)."""
    from scipy.io import savemat

    names, units, _ = _columns(res)
    variables = ["time"] + [mat_name(n) for n in names[1:]]
    if len(set(variables)) != len(variables):
        raise ValueError(f"signals whose MATLAB names coincide: {sorted({v for v in variables if variables.count(v) > 1})}")
    cell = lambda xs: np.array(xs, dtype=object).reshape(-1, 1)  # noqa: E731 - a column cell array
    data = {"time": np.asarray(res.time, dtype=float).reshape(-1, 1)}
    data.update({v: np.asarray(res.signals[n], dtype=float).reshape(-1, 1) for v, n in zip(variables[1:], names[1:])})
    savemat(path, dict(data, names=cell(names), variables=cell(variables), units=cell(units)),
            format="5", long_field_names=True, do_compression=True, oned_as="column")
    return Path(path)


def write_result(folder, res: Result, meta: dict) -> Path:
    """``signals.csv``, ``signals.mat``, ``signals.npz`` and ``metadata.json`` (the plots are
    drawn from them by :func:`camless_fmu.analysis.plots.plot_result`)."""
    folder = Path(folder)
    names = list(res.signals)
    write_csv(folder / "signals.csv", res)
    write_mat(folder / "signals.mat", res)
    np.savez_compressed(folder / "signals.npz", time=res.time, **{n: res.signals[n] for n in names})
    (folder / "metadata.json").write_text(json.dumps(meta, indent=2, default=str))
    incomplete = folder / "INCOMPLETE"
    if res.status != "complete":
        incomplete.write_text(f"{res.status}: {res.message}\n")
    elif incomplete.exists():
        incomplete.unlink()
    return folder


def read_result(folder) -> tuple[Result, dict]:
    """The result and the metadata of a result folder of :func:`write_result`."""
    folder = Path(folder)
    for name in ("metadata.json", "signals.npz"):
        if not (folder / name).is_file():
            raise FileNotFoundError(f"{folder} is not a result folder (no {name})")
    meta = json.loads((folder / "metadata.json").read_text())
    z = np.load(folder / "signals.npz")
    sig = {k: z[k] for k in z.files if k != "time"}
    res = Result(z["time"], sig, meta.get("units", {}), status=meta.get("status", "?"),
                 message=meta.get("message", ""), scheme=meta.get("scheme", ""), step=meta.get("step", 0.0))
    return res, meta
