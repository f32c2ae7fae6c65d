"""The FMI 3.0 co-simulation interface: the same slave as :mod:`camless_fmu.fmi.slave` on pythonfmu3.

Value access under FMI 3.0's names (``Float64``, ``Int32``, ``Boolean``), the independent
variable ``time`` readable at its value reference, the FMI 3.0 model description
(:mod:`camless_fmu.fmi.model_description3`); everything else is
:class:`~camless_fmu.fmi.slave_core.SpecSlaveCore`, shared with FMI 2.0.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element

from pythonfmu3 import Fmi3Slave
from pythonfmu3.enums import Fmi3Status

from camless_fmu import __version__
from camless_fmu.fmi.model_description3 import model_description3, time_value_reference
from camless_fmu.fmi.slave_core import SpecSlaveCore
from camless_fmu.fmi.spec import FmuSpec

__all__ = ["CamlessSlave3"]


class CamlessSlave3(SpecSlaveCore, Fmi3Slave):
    """pythonfmu3 (FMI 3.0) slave driven by the class attribute ``spec`` (an :class:`FmuSpec`)."""

    spec: FmuSpec = None
    author = "camless-fmu"
    license = "MIT"
    version = __version__

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._time_vr = time_value_reference(type(self).spec)

    def to_xml(self, model_options: dict | None = None) -> Element:
        return model_description3(type(self).spec, self.log_categories, type(self).author, type(self).license)

    def _log_error(self, msg: str) -> None:
        self.log(msg, Fmi3Status.error, "logStatusError")

    def _log_warning(self, msg: str) -> None:
        self.log(msg, Fmi3Status.warning, "logStatusWarning")

    def get_float64(self, vrs):
        if self._time_vr in vrs:
            return [self._time if vr == self._time_vr else self._get_floats([vr])[0] for vr in vrs]
        return self._get_floats(vrs)

    def get_int32(self, vrs):
        return self._get_ints(vrs)

    def get_boolean(self, vrs):
        return self._get_bools(vrs)

    set_float64 = SpecSlaveCore._set_reals

    def set_int32(self, vrs, values):
        self._set(vrs, values, self._int_set, int)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, self._bool_set, bool)
