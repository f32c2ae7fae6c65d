"""The FMI 2.0 co-simulation interface, written once for every component.

Each FMU is described by an :class:`FmuSpec`: its parameter records (whose field metadata give
name, unit, range and description), its input and output ports, and an adapter that builds and
steps the FMI-free physics core. :class:`CamlessSlave` turns a spec into a pythonfmu slave:

* the complete ``modelDescription.xml``: units with their SI base-unit exponents, ``min`` and
  ``max``, descriptions, a ``DefaultExperiment`` with the 20 us step, a ``ModelStructure`` with
  honest ``dependencies`` (no output depends directly on an input while stepping: outputs are
  computed by ``doStep``) and a complete ``InitialUnknowns`` list (at initialization some outputs
  do depend on inputs, e.g. the hydraulic seated pressure on the servo position);
* value access through one flat list indexed by value reference (pythonfmu's per-variable
  getter and setter closures cost more than the step itself);
* ``fmi2GetFMUstate``/``fmi2SetFMUstate`` with the complete internal state (the core's state,
  not only the registered variables), serialisable;
* no Python exception ever reaches pythonfmu during a step: pythonfmu 0.7 turns an exception into
  ``fmi2Fatal`` and destroys the Python instance. A bad parameter, a NaN or infinite input, a
  step off the controller's grid or a failing core is logged with the ``logStatusError``
  category naming the variable and value, and ``fmi2DoStep`` returns ``fmi2Discard`` (the only
  non-fatal failure status a pythonfmu slave can return); the instance then refuses further
  steps until ``fmi2Reset``.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from camless_fmu import __version__
from camless_fmu.fmi.model_description import model_description
from camless_fmu.fmi.slave_core import SpecSlaveCore, hold_script_namespace
from camless_fmu.fmi.spec import FmuSpec

__all__ = ["CamlessSlave", "hold_script_namespace"]


class CamlessSlave(SpecSlaveCore, Fmi2Slave):
    """pythonfmu (FMI 2.0) slave driven by the class attribute ``spec`` (an :class:`FmuSpec`)."""

    spec: FmuSpec = None
    author = "camless-fmu"
    license = "MIT"
    version = __version__

    def to_xml(self, model_options: dict | None = None) -> Element:
        return model_description(type(self).spec, self.log_categories, type(self).author, type(self).license)

    def _log_error(self, msg: str) -> None:
        self.log(msg, Fmi2Status.error, "logStatusError")

    def _log_warning(self, msg: str) -> None:
        self.log(msg, Fmi2Status.warning, "logStatusWarning")

    get_real = SpecSlaveCore._get_floats

    def get_integer(self, vrs):
        return self._get_ints(vrs)

    def get_boolean(self, vrs):
        return self._get_bools(vrs)

    set_real = SpecSlaveCore._set_reals

    def set_integer(self, vrs, values):
        self._set(vrs, values, self._int_set | self._bool_set, int)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, self._bool_set, bool)
