"""FMU entry point for pythonfmu: PiezoElectrical (see camless_fmu.fmi.specs.piezo.PIEZO)."""

import _camless_path

_camless_path.extend(__file__)  # before the first import of camless_fmu: see _camless_path

from camless_fmu.fmi.slave import CamlessSlave as Fmi2Slave, hold_script_namespace
from camless_fmu.fmi.specs.piezo import PIEZO


hold_script_namespace(globals())  # works around a reference-count bug of pythonfmu 0.7


class PiezoElectrical(Fmi2Slave):
    spec = PIEZO
