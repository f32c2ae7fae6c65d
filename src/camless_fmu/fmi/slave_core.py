"""The slave of an :class:`~camless_fmu.fmi.spec.FmuSpec`, written once for FMI 2.0 and 3.0.

* value access through one flat list indexed by value reference (pythonfmu's per-variable
  getter and setter closures cost more than the step itself);
* the complete internal state for get/set FMU state (the core's state, not only the registered
  variables), serialisable;
* no Python exception ever reaches pythonfmu during a step: pythonfmu turns an exception into a
  fatal status and destroys the Python instance. A bad parameter, a NaN or infinite input, a
  step off the controller's grid or a failing core is logged as an error naming the variable and
  value, and the step returns "discard" (``False``); the instance then refuses further steps
  until Reset.
"""

from __future__ import annotations

import copy
import math
from math import isfinite
from pathlib import Path
from xml.etree import ElementTree

from camless_fmu import __version__, _compiled
from camless_fmu.fmi.model_description import model_guid
from camless_fmu.fmi.spec import FmuSpec
from camless_fmu.physics.params import ParameterError

__all__ = ["SpecSlaveCore", "hold_script_namespace"]


#: the variables of each model description read, by path, time and size: ``fmi2Reset`` builds an
#: instance's slave anew (and checks again) while the file stays what it was
_MD_VARIABLES: dict = {}


def hold_script_namespace(namespace: dict) -> None:
    """Take one reference to an FMU script's module namespace; call it at the script's top level.

    pythonfmu 0.7's ``findClass()`` executes the script's source again in the module namespace on
    every ``fmi2Instantiate`` and then calls ``Py_DECREF`` on ``PyModule_GetDict()``'s borrowed
    reference. A script with no functions of its own holds few references to its namespace, so
    the second instance in a process frees it and crashes. One reference taken per execution of
    the script balances the release.
    """
    import ctypes

    ctypes.pythonapi.Py_IncRef(ctypes.py_object(namespace))


def _finite(x: float) -> bool:
    """``math.isfinite(x)``: ``x - x`` is 0 for a finite float and NaN otherwise."""
    return x - x == 0.0


class SpecSlaveCore:
    """The FMI-version-independent part of a slave driven by the class attribute ``spec``.

    A subclass adds the pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) base class, the value
    access under that version's names, the model description, ``_log_error`` and ``_log_warning``.
    """

    spec: FmuSpec = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        spec = type(self).spec
        self.modelName = spec.model_name
        self.description = spec.description
        self._vars = spec.variables()
        self._step = spec.step     # the adapter's step, looked up once
        # outputs have no start value in the model description; before the first
        # initialization they read 0
        self._vals = [0.0 if v["start"] is None else v["start"] for v in self._vars]
        self._kind = [v["kind"] for v in self._vars]
        self._param_vrs = [i for i, v in enumerate(self._vars) if v["causality"] == "parameter"]
        self._in_vrs = [i for i, v in enumerate(self._vars) if v["causality"] == "input"]
        self._out_vrs = [i for i, v in enumerate(self._vars) if v["causality"] == "output"]
        self._param_set = frozenset(self._param_vrs)
        # inputs and outputs are contiguous blocks of value references (spec.variables())
        self._in_lo, self._in_hi = len(self._param_vrs), len(self._param_vrs) + len(self._in_vrs)
        self._out_lo, self._out_hi = self._in_hi, len(self._vars)
        if (self._in_vrs != list(range(self._in_lo, self._in_hi))
                or self._out_vrs != list(range(self._out_lo, self._out_hi))):
            raise RuntimeError(f"{spec.model_name}: the inputs and outputs of a spec must be contiguous "
                               "blocks of value references after the parameters (FmuSpec.variables)")
        self._h_ok = math.nan      # the last step size the core accepted (none yet)
        self._vrs_ok = None        # the last list of Real inputs set (checked)
        self._in_slice = slice(self._in_lo, self._in_hi)
        self._out_slice = slice(self._out_lo, self._out_hi)
        self._real_set = frozenset(i for i, k in enumerate(self._kind) if k == "real")
        self._real_inputs = frozenset(i for i in self._in_vrs if self._kind[i] == "real")
        self._int_set = frozenset(i for i, k in enumerate(self._kind) if k == "int")
        self._bool_set = frozenset(i for i, k in enumerate(self._kind) if k == "bool")
        self._core = None
        self._phase = "instantiated"
        self._time = 0.0
        self._start_time = 0.0
        self._failed = None        # message of the error that stopped the instance
        self._init_failed = None   # why the last initialization could not build the model
        self._init_dirty = True
        self.vars.clear()
        self._check_model_description(kwargs.get("resources"))
        if _compiled.FALLBACK:      # the .py modules run where the compiled ones were shipped: say why
            self._log_warning(f"{spec.model_name}: {_compiled.FALLBACK} (an FMU: rebuild it, camless-fmu build)")

    def _check_model_description(self, resources):
        """Refuse to run when the code loaded in this process is not the build of this FMU.

        All pythonfmu FMUs of a process share one interpreter: a ``camless_fmu`` imported earlier
        (another FMU, the host's own copy) is the one every FMU uses. If it is not the build the
        FMU was made from, value references could point at other variables, and the equations
        would be other ones. The model description's GUID (instantiation token in FMI 3.0) names
        the build and the variables (:func:`camless_fmu.fmi.model_description.model_guid`): the
        loaded code must give the same one, and its variables the same names.
        """
        if not resources:
            return
        md = Path(resources).parent / "modelDescription.xml"
        try:
            st = md.stat()
        except OSError:
            return
        key = (str(md), st.st_mtime_ns, st.st_size)
        read = _MD_VARIABLES.get(key)
        if read is None:
            try:
                root = ElementTree.parse(md).getroot()
                mv = root.find("ModelVariables")
                names = sorted((int(v.get("valueReference")), v.get("name")) for v in mv
                               if v.get("causality") != "independent")
                fmi = 3 if root.get("fmiVersion", "").startswith("3") else 2
                guid = root.get("instantiationToken" if fmi == 3 else "guid")
            except Exception as e:  # noqa: BLE001
                self._error(f"cannot read {md}: {e}")
                return
            read = _MD_VARIABLES[key] = (names, fmi, guid, root.get("version"))
        names, fmi, guid, version = read
        model = type(self).spec.model_name
        mine = list(enumerate(v["name"] for v in self._vars))
        if names != mine:
            self._error(f"{model}: the camless_fmu code loaded in this process ({__version__}) does not match "
                        "the variables of this FMU's modelDescription.xml; rebuild the FMU or load it in a "
                        "process without another camless_fmu")
        elif guid != model_guid(type(self).spec, fmi):
            self._error(f"{model}: the camless_fmu code loaded in this process is build {__version__}, this FMU "
                        f"is build {version} (its GUID {guid}); rebuild the FMU or load it in a "
                        "process without another camless_fmu")

    # -- logging -----------------------------------------------------------------------------
    def _error(self, msg: str) -> bool:
        self._failed = msg
        self._log_error(msg)
        return False

    # -- value access ------------------------------------------------------------------------
    def _get_floats(self, vrs):
        if self._init_dirty and self._phase == "init":
            self._initialize_core()
        v = self._vals
        try:
            return [v[i] for i in vrs]
        except (IndexError, TypeError):
            return self._bad_get(vrs, float("nan"))

    def _get_ints(self, vrs):
        if self._phase == "init" and self._init_dirty:
            self._initialize_core()
        v = self._vals
        try:
            return [int(v[i]) for i in vrs]
        except (IndexError, TypeError, ValueError):
            return self._bad_get(vrs, 0)

    def _get_bools(self, vrs):
        v = self._vals
        try:
            return [bool(v[i]) for i in vrs]
        except (IndexError, TypeError):
            return self._bad_get(vrs, False)

    def _bad_get(self, vrs, fill):
        # an exception here would be fmi2Fatal and destroy the instance: log and fill instead
        n = len(self._vals)
        bad = [vr for vr in vrs if not 0 <= vr < n]
        self._log_error(f"{self.modelName}: value reference(s) {bad or list(vrs)} are not readable")
        return [fill if not 0 <= vr < n else self._vals[vr] for vr in vrs]

    def get_string(self, vrs):
        raise TypeError(f"{self.modelName} has no String variables (value references {list(vrs)})")

    def _set_reals(self, vrs, values):
        """Set Real variables. The list of value references a host sets at every step is checked
        once: when it is that of the last good call (Real inputs only), the values are stored
        without looking the references up again."""
        if vrs != self._vrs_ok:
            if not self._real_inputs.issuperset(vrs):
                return self._set(vrs, values, self._real_set, float)
            self._vrs_ok = list(vrs)
        v = self._vals
        for vr, x in zip(vrs, values):
            v[vr] = float(x)
        self._init_dirty = True

    def _set(self, vrs, values, allowed, cast):
        v = self._vals
        for vr, x in zip(vrs, values):
            if vr not in allowed:
                self._log_error(f"value reference {vr} is not a variable of this type")
                self._failed = self._failed or f"set of value reference {vr} of the wrong type"
                continue
            if vr in self._param_set and self._phase == "step":
                name = self._vars[vr]["name"]
                self._error(f"parameter {name} cannot be changed after initialization "
                            f"(set to {x!r} at t={self._time:g} s)")
                continue
            v[vr] = cast(x)
        self._init_dirty = True

    # -- life cycle --------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = self._time = float(start_time)

    def enter_initialization_mode(self, *args):
        self._phase = "init"
        self._init_dirty = True

    def exit_initialization_mode(self):
        self._initialize_core()
        self._phase = "step"

    def _records(self):
        spec = type(self).spec
        records = {}
        for prefix, rec in spec.params:
            kw = {}
            for vr in self._param_vrs:
                var = self._vars[vr]
                if var["prefix"] == prefix:
                    kw[var["field"]] = self._vals[vr]
            try:
                records[prefix] = rec(**kw)
            except ParameterError as e:
                # name the FMU variable, not the Python record
                raise ParameterError(str(e).replace(f"{rec.__name__}.", f"parameter {prefix}")
                                     .replace(f"{rec.__name__}:", f"parameters{' of ' + prefix[:-1] if prefix else ''}:")) from None
        return records

    def _initialize_core(self):
        self._init_dirty = False
        spec = type(self).spec
        try:
            records = self._records()
            self._core = spec.create(records)
            inputs = [self._vals[i] for i in self._in_vrs]
            bad = [(self._vars[i]["name"], x) for i, x in zip(self._in_vrs, inputs) if not math.isfinite(x)]
            if bad:
                raise ParameterError(", ".join(f"input {n} = {x!r} at initialization" for n, x in bad))
            spec.initialize(self._core, inputs, self._start_time)
            y = spec.read(self._core)
            self._initialize_check(y)
            self._write_outputs(y)
            self._h_ok = math.nan
            self._init_failed = None
        except Exception as e:  # noqa: BLE001 - reported through the FMI logger
            self._core = None
            msg = f"{self.modelName} '{self.instance_name}': {e}"
            if msg != self._init_failed:
                self._log_error(msg)
            self._init_failed = msg

    def _write_outputs(self, y):
        self._vals[self._out_lo:self._out_hi] = y

    def _initialize_check(self, y):
        if len(y) != self._out_hi - self._out_lo:
            raise ValueError(f"the adapter of {self.modelName} returned {len(y)} outputs for "
                             f"{self._out_hi - self._out_lo} ports")

    def do_step(self, current_time, step_size):
        """Step the core over [current_time, current_time + step_size].

        Refused (logged, ``False``) after an error, before initialization, with a step size
        that is not positive and finite or that the core refuses (checked when the step size
        changes), off the FMU's time, with a non-finite input, when the core raises, and when
        an output comes out non-finite. The outputs are written only after a good step.
        """
        core = self._core
        if core is None or self._failed is not None or self._init_failed is not None:
            return self._refuse(current_time)
        if step_size != self._h_ok and not self._accept_step(core, current_time, step_size):
            return False
        t0 = self._time
        if current_time != t0:
            tol = 1e-9 * (t0 if t0 > 1.0 else (-t0 if t0 < -1.0 else 1.0)) + 1e-15
            if not -tol <= current_time - t0 <= tol:
                return self._error(f"doStep at t={current_time!r} s but the FMU is at t={t0!r} s "
                                   "(use fmi2SetFMUstate to go back)")
        v = self._vals
        u = v[self._in_slice]
        if not _finite(sum(u)):
            return self._bad_input(current_time)
        try:
            y = self._step(core, u, current_time, step_size)
        except Exception as e:  # noqa: BLE001 - reported through the FMI logger
            return self._error(f"step at t={current_time:g} s failed: {type(e).__name__}: {e}")
        if not _finite(sum(y)):
            return self._bad_output(current_time, y)
        v[self._out_slice] = y
        self._time = current_time + step_size
        return True

    def _accept_step(self, core, current_time, step_size) -> bool:
        """A new communication step size: positive and finite (every core takes any step)."""
        if not (step_size > 0.0 and isfinite(step_size)):
            return self._error(f"communication step {step_size!r} s must be positive and finite")
        self._h_ok = step_size
        return True

    def _bad_input(self, current_time) -> bool:
        v = self._vals
        bad = ", ".join(f"{self._vars[i]['name']} = {v[i]!r}" for i in self._in_vrs if not isfinite(v[i]))
        return self._error(f"non-finite input at t={current_time:g} s: {bad}")

    def _bad_output(self, current_time, y) -> bool:
        bad = ", ".join(f"{p.name} = {x!r}" for p, x in zip(type(self).spec.outputs, y) if not isfinite(x))
        return self._error(f"non-finite output after the step at t={current_time:g} s: {bad}")

    def _refuse(self, current_time) -> bool:
        if self._failed is None and self._init_failed is not None:
            self._failed = self._init_failed
        if self._failed is not None:
            self._log_error(f"{self.modelName} '{self.instance_name}' refuses to step at t={current_time:g} s "
                            f"after an error ({self._failed}); call Reset")
            return False
        return self._error("doStep called before initialization")

    def terminate(self):
        self._phase = "terminated"

    # -- state -------------------------------------------------------------------------------
    def _get_fmu_state(self):
        core = self._core.get_state() if self._core is not None else None
        return copy.deepcopy(dict(vals=self._vals, core=core, time=self._time, phase=self._phase,
                                  start=self._start_time, failed=self._failed, init_failed=self._init_failed))

    def _set_fmu_state(self, state):
        state = copy.deepcopy(state)
        self._vals = list(state["vals"])
        self._time, self._phase = float(state["time"]), state["phase"]
        self._start_time, self._failed = float(state["start"]), state["failed"]
        self._init_failed = state["init_failed"]
        if state["core"] is not None:
            spec = type(self).spec
            self._core = spec.create(self._records())
            self._core.set_state(state["core"])
        else:
            self._core = None
