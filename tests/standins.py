"""Python stand-ins of the master's slave interface, for testing the master without FMUs."""

import collections

from camless_fmu.cosim.slaves import SlaveBase

__all__ = ["PythonSlave"]


class PythonSlave(SlaveBase):
    """A small component written in Python, for testing the master and for prototypes.

    Subclasses set ``inputs``/``outputs`` (name -> unit), optionally ``out_deps``/``init_deps``
    and ``start`` (initial values), and implement ``step(t, h, u) -> dict of outputs`` and
    optionally ``outputs_now(u) -> dict`` for outputs that depend directly on inputs.
    """

    inputs: dict = {}
    outputs: dict = {}
    out_deps: dict = {}
    init_deps: dict = {}
    start: dict = {}
    parameter_types: dict = {}

    def __init__(self, name):
        self.name = name
        self._messages = collections.deque(maxlen=50)
        self.u = {k: 0.0 for k in self.inputs}
        self.y = {k: float(self.start.get(k, 0.0)) for k in self.outputs}
        self.params = {}

    # life cycle
    def instantiate(self, start_time, stop_time, callbacks=None):
        self.t = start_time

    def set_parameters(self, values):
        self.params.update(values)

    def enter_init(self):
        pass

    def exit_init(self):
        self.y.update(self.outputs_now(self.u))

    def terminate(self):
        pass

    def free(self):
        pass

    # data
    def bind(self, inputs, outputs):
        self._bin, self._bout = list(inputs), list(outputs)

    def set_inputs(self, values):
        for k, v in zip(self._bin, values):
            self.u[k] = v
        self.y.update(self.outputs_now(self.u))

    def get_outputs(self):
        return [self.y[k] for k in self._bout]

    def get_output_values(self, names):
        return [self.y[k] for k in names]

    def do_step(self, t, h):
        try:
            self.y.update(self.step(t, h, dict(self.u)))
        except Exception as e:  # noqa: BLE001 - stand-in reports like an FMU
            self._messages.append(("error", str(e)))
            return 3
        self.t = t + h
        return 0

    def outputs_now(self, u):
        return {}

    def step(self, t, h, u):
        return {}

    def get_state(self):
        return (dict(self.u), dict(self.y), self.__dict__.get("state_extra"))

    def set_state(self, s):
        self.u, self.y = dict(s[0]), dict(s[1])

    def serialize_state(self) -> bytes:
        import pickle

        return pickle.dumps(self.get_state())

    def restore_state(self, blob: bytes):
        import pickle

        self.set_state(pickle.loads(blob))


def spec_slave(name: str, spec):
    """A stand-in that runs an FMU's core through its spec (``camless_fmu.fmi.registry.SPECS``):
    the FMU's ports, parameters, initialization and step, without pythonfmu. The master runs a
    system of these in any scheme, fast and without building FMUs."""

    class SpecSlave(PythonSlave):
        inputs = {p.name: p.unit for p in spec.inputs}
        outputs = {p.name: p.unit for p in spec.outputs}
        out_deps = {p.name: [] for p in spec.outputs}
        init_deps = {p.name: list(p.init_depends) for p in spec.outputs}

        def _init_core(self):
            recs = {}
            for prefix, rec in spec.params:
                kw = {k[len(prefix):]: v for k, v in self.params.items()
                      if k.startswith(prefix) and (prefix or "." not in k)}
                recs[prefix] = rec(**kw)
            self.core = spec.create(recs)
            spec.initialize(self.core, [self.u[p.name] for p in spec.inputs], 0.0)
            self.y.update(dict(zip(self.outputs, spec.read(self.core))))

        def enter_init(self):
            self._phase_init = True

        def exit_init(self):
            self._init_core()
            self._phase_init = False

        def set_inputs(self, values):
            for k, v in zip(self._bin, values):
                self.u[k] = v

        def get_outputs(self):
            if self._phase_init:
                self._init_core()
            return [self.y[k] for k in self._bout]

        def get_output_values(self, names):
            if self._phase_init:
                self._init_core()
            return [self.y[k] for k in names]

        def step(self, t, h, u):
            return dict(zip(self.outputs, spec.step(self.core, [u[p.name] for p in spec.inputs], t, h)))

    s = SpecSlave(name)
    s._phase_init = True
    return s
