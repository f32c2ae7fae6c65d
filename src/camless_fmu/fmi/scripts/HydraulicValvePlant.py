"""FMU entry point for pythonfmu: HydraulicValvePlant (see camless_fmu.fmi.specs.hydraulic.HYDRAULIC)."""

import _camless_path

_camless_path.extend(__file__)  # before the first import of camless_fmu: see _camless_path

from camless_fmu.fmi.slave import CamlessSlave as Fmi2Slave, hold_script_namespace
from camless_fmu.fmi.specs.hydraulic import HYDRAULIC


hold_script_namespace(globals())  # works around a reference-count bug of pythonfmu 0.7


class HydraulicValvePlant(Fmi2Slave):
    spec = HYDRAULIC
