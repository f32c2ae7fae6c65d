"""FMU entry point for pythonfmu: ValveLiftProfile (see camless_fmu.fmu_specs.LIFT)."""

from camless_fmu.fmu_interface import CamlessSlave as Fmi2Slave, hold_script_namespace
from camless_fmu.fmu_specs import LIFT


hold_script_namespace(globals())  # works around a reference-count bug of pythonfmu 0.7


class ValveLiftProfile(Fmi2Slave):
    spec = LIFT
