"""Every FMU of the project by model name (for the build, the docs and the runner, not for an FMU).

Port names are the contract between the FMUs: each input is fed by the output of the same name
of another FMU (``F_ext`` stays free). Outputs after ``doStep(t, h)`` are the values at ``t + h``;
no output depends directly on an input while stepping.
"""

from __future__ import annotations

from camless_fmu.fmi.specs.controllers import CASCADE, PID
from camless_fmu.fmi.specs.hydraulic import HYDRAULIC
from camless_fmu.fmi.specs.lift import LIFT
from camless_fmu.fmi.specs.piezo import PIEZO
from camless_fmu.fmi.specs.sensor import SENSOR
from camless_fmu.fmi.specs.servo import SERVO

__all__ = ["SPECS", "SPEC_MODULES", "select"]

#: model name -> spec
SPECS = {s.model_name: s for s in (PIEZO, SERVO, HYDRAULIC, LIFT, CASCADE, PID, SENSOR)}

#: model name -> (spec module, spec name): what an FMU's script imports
SPEC_MODULES = {
    "PiezoElectrical": ("camless_fmu.fmi.specs.piezo", "PIEZO"),
    "MechanicalServoValve": ("camless_fmu.fmi.specs.servo", "SERVO"),
    "HydraulicValvePlant": ("camless_fmu.fmi.specs.hydraulic", "HYDRAULIC"),
    "ValveLiftProfile": ("camless_fmu.fmi.specs.lift", "LIFT"),
    "CascadeController": ("camless_fmu.fmi.specs.controllers", "CASCADE"),
    "PIDCascadeController": ("camless_fmu.fmi.specs.controllers", "PID"),
    "PositionSensor": ("camless_fmu.fmi.specs.sensor", "SENSOR"),
}


def select(names, known, what: str = "FMU") -> list:
    """``names`` (default: all of ``known``), refused with the known ones listed if any is not."""
    names = list(known) if names is None else list(names)
    unknown = sorted(set(names) - set(known))
    if unknown:
        raise ValueError(f"unknown {what}(s) {', '.join(unknown)}; known: {', '.join(known)}")
    return names
