"""FMU entry point for pythonfmu: PIDCascadeController (see camless_fmu.fmu_specs.PID)."""

from camless_fmu.fmu_interface import CamlessSlave as Fmi2Slave, hold_script_namespace
from camless_fmu.fmu_specs import PID


hold_script_namespace(globals())  # works around a reference-count bug of pythonfmu 0.7


class PIDCascadeController(Fmi2Slave):
    spec = PID
