"""FMU entry point for pythonfmu: HydraulicValvePlant (see camless_fmu.fmu_specs.HYDRAULIC)."""

from camless_fmu.fmu_interface import CamlessSlave as Fmi2Slave, hold_script_namespace
from camless_fmu.fmu_specs import HYDRAULIC


hold_script_namespace(globals())  # works around a reference-count bug of pythonfmu 0.7


class HydraulicValvePlant(Fmi2Slave):
    spec = HYDRAULIC
