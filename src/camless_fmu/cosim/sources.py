"""A signal source for the master: a table of samples (a cross-check ``_in.csv``) as a slave.

Outputs the table's columns, linearly interpolated, at the communication points: after
``do_step(t, h)`` the values at ``t + h``, after initialization those at the start. Stepped after
the FMUs it feeds (the default order of :func:`replay`), it hands each FMU the input of the start
of its step, as fmpy's ``simulate_fmu`` does.
"""

from __future__ import annotations

import collections
import pickle

import numpy as np

from camless_fmu.cosim.slaves import SlaveBase

__all__ = ["TableSource"]


class TableSource(SlaveBase):
    def __init__(self, name: str, time, columns: dict, units: dict | None = None):
        self.name = name
        self.time = np.asarray(time, dtype=float)
        self.columns = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
        self.inputs = {}
        self.outputs = {k: (units or {}).get(k, "") for k in self.columns}
        self.out_deps = {k: [] for k in self.outputs}
        self.init_deps = dict(self.out_deps)
        self._messages = collections.deque(maxlen=10)
        self.t = float(self.time[0]) if len(self.time) else 0.0

    def _values(self, t):
        return [float(np.interp(t, self.time, v)) for v in self.columns.values()]

    # life cycle (no inputs, no parameters)
    def instantiate(self, start_time, stop_time, callbacks=None):
        self.t = start_time

    def set_parameters(self, values):
        if values:
            raise ValueError(f"{self.name}: a table source has no parameters ({sorted(values)})")

    def enter_init(self):
        pass

    def exit_init(self):
        pass

    def terminate(self):
        pass

    def free(self):
        pass

    def bind(self, inputs, outputs):
        self._index = [list(self.columns).index(o) for o in outputs]

    def set_inputs(self, values):
        pass

    def get_outputs(self):
        y = self._values(self.t)
        return [y[i] for i in self._index]

    def get_output_values(self, names):
        y = dict(zip(self.columns, self._values(self.t)))
        return [y[n] for n in names]

    def do_step(self, t, h):
        self.t = t + h
        return 0

    def get_state(self):
        return self.t

    def set_state(self, s):
        self.t = float(s)

    def serialize_state(self) -> bytes:
        return pickle.dumps(self.t)

    def restore_state(self, blob: bytes):
        self.t = pickle.loads(blob)
