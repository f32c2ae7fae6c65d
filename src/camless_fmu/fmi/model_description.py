"""The FMI 2.0 model description of an :class:`~camless_fmu.fmi.spec.FmuSpec`.

Units with their SI base-unit exponents, ``min`` and ``max``, descriptions, a
``DefaultExperiment``, a ``ModelStructure`` with honest ``dependencies`` (no output depends
directly on an input while stepping: outputs are computed by ``doStep``) and a complete
``InitialUnknowns`` list (at initialization some outputs do depend on inputs).

The description names its build: ``version`` and ``generationTool`` carry
``camless_fmu.__version__`` (the release and a hash of the package's sources), and the GUID is
derived from it and from the FMU's variables (:func:`model_guid`), so two builds of other code
never share a GUID, and the FMU can tell whether the code loaded in its process is its own
(:meth:`camless_fmu.fmi.slave_core.SpecSlaveCore._check_model_description`).
"""

from __future__ import annotations

import datetime
import hashlib
import uuid
from xml.etree.ElementTree import Element, SubElement

from camless_fmu import __version__
from camless_fmu.fmi.spec import UNIT_EXPONENTS, UNIT_FACTOR, FmuSpec

__all__ = ["model_description", "model_guid", "root_attributes", "common_sections", "unit_definitions", "fmt"]


def fmt(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    return repr(float(x))


def model_guid(spec: FmuSpec, fmi: int = 2) -> str:
    """The GUID (FMI 2.0) or instantiation token (FMI 3.0) of ``spec``'s FMU from this build:
    a name-based UUID of the build name, the FMI version, the model name and every variable
    (name, causality, kind, unit, range, start)."""
    variables = repr([tuple(sorted(v.items())) for v in spec.variables()]).encode()
    key = f"camless-fmu/{__version__}/fmi{fmi}/{spec.model_name}/{hashlib.sha256(variables).hexdigest()}"
    return "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, key)


def unit_definitions(root: Element, model_name: str, units) -> None:
    """``UnitDefinitions`` with the SI base-unit exponents (and factor) of every unit used."""
    if not units:
        return
    ud = SubElement(root, "UnitDefinitions")
    for u in sorted(units):
        if u not in UNIT_EXPONENTS:
            raise ValueError(f"{model_name}: unit {u!r} has no SI definition in UNIT_EXPONENTS")
        ue = SubElement(ud, "Unit", dict(name=u))
        base = {k: str(e) for k, e in UNIT_EXPONENTS[u].items()}
        if u in UNIT_FACTOR:
            base["factor"] = fmt(UNIT_FACTOR[u])
        SubElement(ue, "BaseUnit", base)


def common_sections(root: Element, spec: FmuSpec, log_categories: dict, units) -> None:
    """The sections both FMI versions share: units, log categories, default experiment."""
    unit_definitions(root, spec.model_name, units)
    cats = SubElement(root, "LogCategories")
    for name, desc in log_categories.items():
        SubElement(cats, "Category", dict(name=name, description=desc))
    SubElement(root, "DefaultExperiment", dict(startTime="0.0", stopTime=fmt(spec.stop_time),
                                                stepSize=fmt(spec.step_size)))


def root_attributes(spec: FmuSpec, fmi: int, author: str, license: str, tool: str) -> dict:
    """The attributes of ``fmiModelDescription`` that both FMI versions carry: the model and the
    build (``version``, ``generationTool``, the GUID or instantiation token of :func:`model_guid`)."""
    return {"fmiVersion": f"{fmi}.0", "modelName": spec.model_name,
            ("guid" if fmi == 2 else "instantiationToken"): model_guid(spec, fmi),
            "description": spec.description, "author": author, "version": __version__, "license": license,
            "generationTool": f"camless-fmu {__version__} on {tool}",
            "generationDateAndTime": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "variableNamingConvention": "structured"}


def model_description(spec: FmuSpec, log_categories: dict, author: str = "camless-fmu",
                      license: str = "MIT") -> Element:
    """The FMI 2.0 ``modelDescription.xml`` of ``spec`` as an element tree."""
    variables = spec.variables()
    out_vrs = [i for i, v in enumerate(variables) if v["causality"] == "output"]
    root = Element("fmiModelDescription", dict(root_attributes(spec, 2, author, license, "pythonfmu"),
                                               numberOfEventIndicators="0"))
    SubElement(root, "CoSimulation", dict(
        modelIdentifier=spec.model_name, needsExecutionTool="true",
        canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
        maxOutputDerivativeOrder="0", canRunAsynchronuously="false",
        canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="true",
        canGetAndSetFMUstate="true", canSerializeFMUstate="true",
        providesDirectionalDerivative="false"))
    common_sections(root, spec, log_categories, {v["unit"] for v in variables if v["unit"]})
    mv = SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        attrs = dict(name=v["name"], valueReference=str(vr), description=v["description"],
                     causality=v["causality"])
        if v["causality"] == "parameter":
            attrs.update(variability="fixed", initial="exact")
        elif v["causality"] == "input":
            attrs["variability"] = "continuous" if v["kind"] == "real" else "discrete"
        else:
            attrs["variability"] = "continuous" if v["kind"] == "real" else "discrete"
            attrs["initial"] = "calculated"
        sv = SubElement(mv, "ScalarVariable", attrs)
        tag = {"real": "Real", "int": "Integer", "bool": "Boolean"}[v["kind"]]
        ta = {}
        if v["kind"] == "real" and v["unit"]:
            ta["unit"] = v["unit"]
        if v["kind"] in ("real", "int"):
            if v["min"] is not None:
                ta["min"] = fmt(v["min"] if v["kind"] == "real" else int(v["min"]))
            if v["max"] is not None:
                ta["max"] = fmt(v["max"] if v["kind"] == "real" else int(v["max"]))
        if v["start"] is not None:
            start = v["start"]
            if v["kind"] == "bool":
                ta["start"] = "true" if start else "false"
            elif v["kind"] == "int":
                ta["start"] = str(int(start))
            else:
                ta["start"] = fmt(float(start))
        SubElement(sv, tag, ta)
    ms = SubElement(root, "ModelStructure")
    index = {v["name"]: i + 1 for i, v in enumerate(variables)}
    outs = SubElement(ms, "Outputs")
    for vr in out_vrs:
        SubElement(outs, "Unknown", dict(index=str(vr + 1), dependencies=""))
    init = SubElement(ms, "InitialUnknowns")
    for vr in out_vrs:
        deps = variables[vr].get("init_depends", ())
        attrs = dict(index=str(vr + 1), dependencies=" ".join(str(index[d]) for d in deps))
        if deps:
            attrs["dependenciesKind"] = " ".join("dependent" for _ in deps)
        SubElement(init, "Unknown", attrs)
    return root

