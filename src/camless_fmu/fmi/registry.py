"""Every FMU of the project, declared once (for the build, the docs and the runner, not for an FMU).

:data:`FMUS` names each FMU's spec; everything else that lists the FMUs is derived from it: the
specs (:data:`SPECS`), the FMU scripts the build writes (:func:`camless_fmu.fmi.build.script`),
the FMU tables of the documentation. Adding a component is its core, its parameter record and
view, its spec module (each compiled module with its ``.pxd``), one line here and its import
test kit (``camless_fmu.analysis.kits.KITS``; a test asks for it).

Port names are the contract between the FMUs: each input is fed by the output of the same name
of another FMU (``F_ext`` stays free). Outputs after ``doStep(t, h)`` are the values at ``t + h``;
no output depends directly on an input while stepping.
"""

from __future__ import annotations

from importlib import import_module

__all__ = ["FMUS", "SPECS", "select"]

#: model name -> (spec module, spec name): what an FMU's script imports, in the order of the docs
FMUS = {
    "PiezoElectrical": ("camless_fmu.fmi.specs.piezo", "PIEZO"),
    "MechanicalServoValve": ("camless_fmu.fmi.specs.servo", "SERVO"),
    "HydraulicValvePlant": ("camless_fmu.fmi.specs.hydraulic", "HYDRAULIC"),
    "ValveLiftProfile": ("camless_fmu.fmi.specs.lift", "LIFT"),
    "CascadeController": ("camless_fmu.fmi.specs.controllers", "CASCADE"),
    "PIDCascadeController": ("camless_fmu.fmi.specs.controllers", "PID"),
    "PositionSensor": ("camless_fmu.fmi.specs.sensor", "SENSOR"),
}


def _spec(name: str, module: str, attribute: str):
    spec = getattr(import_module(module), attribute)
    if spec.model_name != name:
        raise ValueError(f"FMUS[{name!r}] names {module}.{attribute}, whose model_name is {spec.model_name!r}")
    return spec


#: model name -> spec
SPECS = {name: _spec(name, *where) for name, where in FMUS.items()}


def select(names, known, what: str = "FMU") -> list:
    """``names`` (default: all of ``known``), refused with the known ones listed if any is not."""
    names = list(known) if names is None else list(names)
    unknown = sorted(set(names) - set(known))
    if unknown:
        raise ValueError(f"unknown {what}(s) {', '.join(unknown)}; known: {', '.join(known)}")
    return names
