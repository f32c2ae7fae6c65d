"""What the master steps: FMI 2.0 FMUs loaded by fmpy, behind one small interface.

:class:`SlaveBase` is what the master needs of a component (ports, dependencies, life cycle,
values, state); :class:`FmuSlave` implements it on fmpy's ``FMU2Slave`` with raw ctypes calls on
preallocated value-reference and value arrays. The tests step the master with small Python
stand-ins of the same interface.

An :class:`FmuSlave` made with ``reuse=True`` keeps its instance between runs: ``free`` leaves it
alive, and the next ``instantiate`` calls ``fmi2Reset`` and ``fmi2SetupExperiment`` on it instead
of loading the FMU again; an instance that failed fatally or refuses the reset is freed and a new
one made (:class:`camless_fmu.cosim.pool.SlavePool` keeps such slaves; ``close`` frees them).
"""

from __future__ import annotations

import collections
import logging
from pathlib import Path

from camless_fmu.cosim import callbacks as _callbacks
from camless_fmu.cosim.extract import extracted, process_temp_dir, remove_extracted
from camless_fmu.cosim.result import STATUS, CoSimulationError, MasterError
from camless_fmu.cosim.units import variable_unit as unit

__all__ = ["SlaveBase", "FmuSlave", "FmuSlave3", "extracted", "process_temp_dir", "remove_extracted"]


def _fmi_version(path) -> str | None:
    """The fmiVersion of an FMU's model description (None when it cannot be read: the
    constructor then reports what is wrong)."""
    import re
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            head = z.read("modelDescription.xml")[:2000].decode(errors="replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    m = re.search(r'fmiVersion\s*=\s*"([^"]+)"', head)
    return m.group(1) if m else None


log = logging.getLogger("camless_fmu.cosim.slaves")


class SlaveBase:
    """What the master needs of a component (FMU or Python stand-in)."""

    name: str
    inputs: dict        # name -> unit
    outputs: dict       # name -> unit
    out_deps: dict      # output -> list of inputs it depends on while stepping (None: all)
    init_deps: dict     # output -> list of inputs it depends on at initialization (None: all)

    def messages(self):
        return list(self._messages)


class FmuSlave(SlaveBase):
    """An FMI 2.0 co-simulation FMU loaded and validated by fmpy (an FMI 3.0 one gives an
    :class:`FmuSlave3`)."""

    def __new__(cls, name: str, fmu_path, unzip_dir=None, reuse: bool = False):
        if cls is FmuSlave and _fmi_version(fmu_path) == "3.0":
            return super().__new__(FmuSlave3)
        return super().__new__(cls)

    def __init__(self, name: str, fmu_path, unzip_dir=None, reuse: bool = False):
        """``reuse``: keep the instance between runs (reset, not reloaded; see the module)."""
        from fmpy import extract, read_model_description

        self.name = name
        self.reuse = bool(reuse)
        self.path = Path(fmu_path)
        if not self.path.exists():
            raise MasterError(f"{name}: FMU {self.path} does not exist")
        try:
            self.md = read_model_description(str(self.path), validate=True)
        except Exception as e:  # noqa: BLE001 - fmpy raises zipfile, lxml and plain errors
            raise MasterError(f"{name}: {self.path} is not a valid FMI 2.0 FMU: {type(e).__name__}: {e}") from None
        if self.md.coSimulation is None:
            raise MasterError(f"{name}: {self.path.name} does not support co-simulation")
        self.unzip_dir = extract(str(self.path), unzipdir=unzip_dir) if unzip_dir else extracted(self.path)
        self._check_pythonfmu_resources()
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.inputs = {v.name: unit(v) for v in self.md.modelVariables if v.causality == "input"}
        self.outputs = {v.name: unit(v) for v in self.md.modelVariables if v.causality == "output"}
        self.types = {v.name: v.type for v in self.md.modelVariables}

        def deps(unknowns):
            d = {}
            for u in unknowns:
                d[u.variable.name] = None if u.dependencies is None else [
                    x.name for x in u.dependencies if x.causality == "input"]
            return d

        self.out_deps = {k: None for k in self.outputs}
        self.out_deps.update(deps(self.md.outputs))
        self.init_deps = dict(self.out_deps)
        self.init_deps.update({k: v for k, v in deps(self.md.initialUnknowns).items() if k in self.outputs})
        self._messages = collections.deque(maxlen=50)
        self.fmu = None
        self.instantiated = False
        self.dead = False
        self._route = None         # the key of this instance's messages (callbacks.release)

    def _check_pythonfmu_resources(self):
        """pythonfmu's binary crashes the process when its resources are missing: check first."""
        if "pythonfmu" not in (self.md.generationTool or "").lower():
            return
        res = Path(self.unzip_dir) / "resources"
        slave = res / "slavemodule.txt"
        if not slave.exists():
            raise MasterError(f"{self.name}: {self.path} is damaged: resources/slavemodule.txt is missing")
        module = slave.read_text().strip()
        if not (res / f"{module}.py").exists():
            raise MasterError(f"{self.name}: {self.path} is damaged: resources/{module}.py is missing")

    def instantiate(self, start_time, stop_time, callbacks=None):
        """A new instance, its messages routed to this slave (``callbacks``: the caller's own,
        kept alive by the caller); with ``reuse``, the instance of the last run reset instead."""
        from fmpy.fmi2 import FMU2Slave

        if self.reuse:
            self._messages.clear()          # a run's messages are its own, as in a new instance
            if self.instantiated and self._reset(start_time, stop_time):
                return
            self._free_instance()
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        if callbacks is None:
            callbacks, self._route = _callbacks.instance_callbacks(self.name, self._messages)
        try:
            self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        except Exception as e:  # noqa: BLE001
            self._release_route()
            raise CoSimulationError(f"{self.name}: fmi2Instantiate of {self.path.name} failed ({e}); "
                                    f"FMU messages: {self._fmt_messages()}", component=self.name,
                                    time=start_time, messages=self.messages()) from None
        self.instantiated = True
        self.dead = False
        self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        f = self.fmu._functions
        self._raw_set, self._raw_get = f["fmi2SetReal"], f["fmi2GetReal"]
        self._raw_step = f["fmi2DoStep"]
        self._comp = self.fmu.component

    def _fmt_messages(self):
        return "; ".join(m for _, m in self._messages) or "none"

    #: variable type -> (fmpy setter, cast) for parameters
    _SETTERS = {"Real": ("setReal", float), "Integer": ("setInteger", int), "Enumeration": ("setInteger", int),
                "Boolean": ("setBoolean", bool)}

    def set_parameters(self, values):
        for k, v in values.items():
            var = self.vars.get(k)
            if var is None:
                raise MasterError(f"{self.name}: no variable {k!r} in {self.path.name}")
            if var.type not in self._SETTERS:
                raise MasterError(f"{self.name}: parameter {k} of type {var.type} is not supported")
            setter, cast = self._SETTERS[var.type]
            getattr(self.fmu, setter)([var.valueReference], [cast(v)])

    def enter_init(self):
        self.fmu.enterInitializationMode()

    def exit_init(self):
        self.fmu.exitInitializationMode()

    def _reset(self, start_time, stop_time) -> bool:
        """``fmi2Reset`` and ``fmi2SetupExperiment`` on the live instance; False when it failed
        fatally before or either call does not return fmi2OK or fmi2Warning."""
        if self.dead or self.fmu is None:
            return False
        f = self.fmu._functions
        if f["fmi2Reset"](self._comp) > 1:
            return False
        # as fmpy's setupExperiment: no tolerance, the stop time when there is one
        defined = stop_time is not None
        return f["fmi2SetupExperiment"](self._comp, 0, 0.0, start_time, int(defined),
                                        stop_time if defined else 0.0) <= 1

    def terminate(self):
        if not self.dead:
            self.fmu.terminate()

    def free(self):
        """Free the instance; with ``reuse``, keep a live one for the next run (:meth:`close`
        frees it)."""
        if self.reuse and self.instantiated and not self.dead:
            return
        self._free_instance()

    def close(self):
        """Free the instance whatever ``reuse`` says."""
        self._free_instance()

    def _free_instance(self):
        if self.fmu is not None and self.instantiated:
            self.instantiated = False
            try:
                self.fmu.freeInstance()
            finally:
                self._release_route()

    def _release_route(self):
        if self._route is not None:
            _callbacks.release(self._route)
            self._route = None

    def bind(self, inputs, outputs):
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        for n in list(inputs) + list(outputs):
            if self.types[n] != "Real":
                raise MasterError(f"{self.name}.{n} is of type {self.types[n]}; connections carry Real only")
        self._bin_vr = (fmi2ValueReference * len(inputs))(*[self.vars[n].valueReference for n in inputs])
        self._bin_val = (fmi2Real * len(inputs))()
        self._nin = len(inputs)
        self._bout_vr = (fmi2ValueReference * len(outputs))(*[self.vars[n].valueReference for n in outputs])
        self._bout_val = (fmi2Real * len(outputs))()
        self._nout = len(outputs)

    def _status(self, s):
        if s >= 4:
            self.dead = True      # after fmi2Fatal only fmi2FreeInstance may be called
        return s

    def set_inputs(self, values):
        if self._nin == 0:
            return 0
        self._bin_val[:] = values
        s = self._raw_set(self._comp, self._bin_vr, self._nin, self._bin_val)
        if s > 1:
            self._status(s)
            raise CoSimulationError(f"{self.name}: fmi2SetReal returned {STATUS[s]}; FMU messages: "
                                    f"{self._fmt_messages()}", component=self.name, status=STATUS[s],
                                    messages=self.messages())
        return s

    def get_outputs(self):
        if self._nout == 0:
            return []
        s = self._raw_get(self._comp, self._bout_vr, self._nout, self._bout_val)
        if s > 1:
            self._status(s)
            raise CoSimulationError(f"{self.name}: fmi2GetReal returned {STATUS[s]}; FMU messages: "
                                    f"{self._fmt_messages()}", component=self.name, status=STATUS[s],
                                    messages=self.messages())
        return self._bout_val[:]

    def get_output_values(self, names):
        vrs = [self.vars[n].valueReference for n in names]
        real = [n for n in names if self.types[n] == "Real"]
        if len(real) == len(names):
            return self.fmu.getReal(vrs)
        return [float(self.fmu.getReal([self.vars[n].valueReference])[0]) if self.types[n] == "Real"
                else float(self.fmu.getInteger([self.vars[n].valueReference])[0]) for n in names]

    def do_step(self, t, h):
        s = self._raw_step(self._comp, t, h, 1)
        return self._status(s) if s else 0

    #: fmpy's names of the FMU state calls (FMI 2.0 spells them FMUstate, FMI 3.0 FMUState)
    _STATE_CALLS = ("getFMUstate", "setFMUstate", "freeFMUstate", "serializeFMUstate", "deSerializeFMUstate")

    def get_state(self):
        return getattr(self.fmu, self._STATE_CALLS[0])()

    def set_state(self, s):
        getattr(self.fmu, self._STATE_CALLS[1])(s)

    def serialize_state(self) -> bytes:
        get, _, free, serialize, _ = (getattr(self.fmu, n) for n in self._STATE_CALLS)
        st = get()
        try:
            return bytes(serialize(st))
        finally:
            free(st)

    def restore_state(self, blob: bytes):
        _, set_, free, _, deserialize = (getattr(self.fmu, n) for n in self._STATE_CALLS)
        st = deserialize(bytes(blob))
        try:
            set_(st)
        finally:
            free(st)


# -- the master -----------------------------------------------------------------------------------


class FmuSlave3(FmuSlave):
    """An FMI 3.0 co-simulation FMU on fmpy's ``FMU3Slave`` (fmpy's calls, not raw ctypes:
    FMI 3.0 is the second interface here, FMI 2.0 the fast one)."""

    _STATE_CALLS = ("getFMUState", "setFMUState", "freeFMUState", "serializeFMUState", "deserializeFMUState")
    _SETTERS = {"Float64": ("setFloat64", float), "Int32": ("setInt32", int), "Boolean": ("setBoolean", bool)}

    def _reset(self, start_time, stop_time) -> bool:
        return False        # FMI 3.0 instances are not reused: a new one every run

    def instantiate(self, start_time, stop_time, callbacks=None):
        from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback

        if self.reuse:
            self._messages.clear()
            self._free_instance()

        def log_message(env, status, category, message):
            self._messages.append((status, message.decode(errors="replace") if message else ""))
            log.debug("%s: %s", self.name, self._messages[-1][1])

        self._log_cb = fmi3LogMessageCallback(log_message)
        self.fmu = FMU3Slave(guid=self.md.instantiationToken, unzipDirectory=self.unzip_dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        try:
            self.fmu.instantiate(loggingOn=True, logMessage=self._log_cb)
        except Exception as e:  # noqa: BLE001
            raise CoSimulationError(f"{self.name}: fmi3InstantiateCoSimulation of {self.path.name} failed ({e}); "
                                    f"FMU messages: {self._fmt_messages()}", component=self.name,
                                    time=start_time, messages=self.messages()) from None
        self.instantiated = True
        self._times = (start_time, stop_time)

    def enter_init(self):
        self.fmu.enterInitializationMode(startTime=self._times[0], stopTime=self._times[1])

    def bind(self, inputs, outputs):
        for n in list(inputs) + list(outputs):
            if self.types[n] != "Float64":
                raise MasterError(f"{self.name}.{n} is of type {self.types[n]}; connections carry Float64 only")
        self._bin = [self.vars[n].valueReference for n in inputs]
        self._bout = [self.vars[n].valueReference for n in outputs]

    def _call(self, what, fn, *args):
        from fmpy.fmi1 import FMICallException

        try:
            return fn(*args)
        except FMICallException as e:
            s = self._status(int(e.status))
            raise CoSimulationError(f"{self.name}: {what} returned {STATUS[s]}; FMU messages: "
                                    f"{self._fmt_messages()}", component=self.name, status=STATUS[s],
                                    messages=self.messages()) from None

    def set_inputs(self, values):
        if self._bin:
            self._call("fmi3SetFloat64", self.fmu.setFloat64, self._bin, list(values))
        return 0

    def get_outputs(self):
        return self._call("fmi3GetFloat64", self.fmu.getFloat64, self._bout) if self._bout else []

    def get_output_values(self, names):
        return [float(self.fmu.getFloat64([self.vars[n].valueReference])[0]) if self.types[n] == "Float64"
                else float(self.fmu.getInt32([self.vars[n].valueReference])[0]) for n in names]

    def do_step(self, t, h):
        from fmpy.fmi1 import FMICallException

        try:
            self.fmu.doStep(t, h)
        except FMICallException as e:
            return self._status(int(e.status))
        return 0
