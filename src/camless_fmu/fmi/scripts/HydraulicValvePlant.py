"""FMU entry point for pythonfmu: HydraulicValvePlant (see camless_fmu.fmi.specs.hydraulic.HYDRAULIC)."""

from camless_fmu.fmi.slave import CamlessSlave as Fmi2Slave, hold_script_namespace
from camless_fmu.fmi.specs.hydraulic import HYDRAULIC


hold_script_namespace(globals())  # works around a reference-count bug of pythonfmu 0.7


class HydraulicValvePlant(Fmi2Slave):
    spec = HYDRAULIC
