"""What a co-simulation run gives back: its result, its checkpoint, and its errors."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SCHEMES", "Result", "Checkpoint", "CoSimulationError", "AlgebraicLoopError", "MasterError", "STATUS"]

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
