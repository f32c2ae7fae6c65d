"""FMU entry point for pythonfmu: MechanicalServoValve (see camless_fmu.fmi.specs.servo.SERVO)."""

import _camless_path

_camless_path.extend(__file__)  # before the first import of camless_fmu: see _camless_path

from camless_fmu.fmi.slave import CamlessSlave as Fmi2Slave, hold_script_namespace
from camless_fmu.fmi.specs.servo import SERVO


hold_script_namespace(globals())  # works around a reference-count bug of pythonfmu 0.7


class MechanicalServoValve(Fmi2Slave):
    spec = SERVO
