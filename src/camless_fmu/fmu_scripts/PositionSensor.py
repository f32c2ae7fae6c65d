"""FMU entry point for pythonfmu: PositionSensor (see camless_fmu.fmu_specs.SENSOR)."""

from camless_fmu.fmu_interface import CamlessSlave as Fmi2Slave, hold_script_namespace
from camless_fmu.fmu_specs import SENSOR


hold_script_namespace(globals())  # works around a reference-count bug of pythonfmu 0.7


class PositionSensor(Fmi2Slave):
    spec = SENSOR
