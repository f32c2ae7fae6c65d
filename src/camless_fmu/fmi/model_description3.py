"""The FMI 3.0 model description of an :class:`~camless_fmu.fmi.spec.FmuSpec`.

The same variables, units, ranges, descriptions, default experiment and dependencies as the
FMI 2.0 description (:mod:`camless_fmu.fmi.model_description`), in FMI 3.0 form: typed variable
elements (``Float64``, ``Int32``, ``Boolean``) with the unit on the element, the independent
variable ``time`` (value reference after the spec's variables), and ``ModelStructure`` entries
by value reference.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from camless_fmu.fmi.model_description import common_sections, fmt, root_attributes
from camless_fmu.fmi.spec import FmuSpec

__all__ = ["model_description3", "time_value_reference"]

_TAG = {"real": "Float64", "int": "Int32", "bool": "Boolean"}


def time_value_reference(spec: FmuSpec) -> int:
    return len(spec.variables())


def model_description3(spec: FmuSpec, log_categories: dict, author: str = "camless-fmu",
                       license: str = "MIT") -> Element:
    """The FMI 3.0 ``modelDescription.xml`` of ``spec`` as an element tree."""
    variables = spec.variables()
    out_vrs = [i for i, v in enumerate(variables) if v["causality"] == "output"]
    root = Element("fmiModelDescription", root_attributes(spec, 3, author, license, "pythonfmu3"))
    SubElement(root, "CoSimulation", dict(
        modelIdentifier=spec.model_name, needsExecutionTool="true",
        canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUState="true",
        canSerializeFMUState="true", providesDirectionalDerivatives="false",
        canHandleVariableCommunicationStepSize="true", hasEventMode="false"))
    common_sections(root, spec, log_categories, {v["unit"] for v in variables if v["unit"]} | {"s"})
    mv = SubElement(root, "ModelVariables")
    SubElement(mv, "Float64", dict(name="time", valueReference=str(time_value_reference(spec)),
                                   causality="independent", variability="continuous", unit="s",
                                   description="simulation time"))
    for vr, v in enumerate(variables):
        attrs = dict(name=v["name"], valueReference=str(vr), description=v["description"],
                     causality=v["causality"])
        discrete = v["kind"] != "real"
        if v["causality"] == "parameter":
            attrs.update(variability="fixed", initial="exact")
        else:
            attrs["variability"] = "discrete" if discrete else "continuous"
            if v["causality"] == "output":
                attrs["initial"] = "calculated"
        if v["kind"] == "real" and v["unit"]:
            attrs["unit"] = v["unit"]
        if v["kind"] in ("real", "int"):
            for key in ("min", "max"):
                if v[key] is not None:
                    attrs[key] = fmt(v[key] if v["kind"] == "real" else int(v[key]))
        if v["start"] is not None:
            start = v["start"]
            attrs["start"] = ("true" if start else "false") if v["kind"] == "bool" else (
                str(int(start)) if v["kind"] == "int" else fmt(float(start)))
        SubElement(mv, _TAG[v["kind"]], attrs)
    ms = SubElement(root, "ModelStructure")
    for vr in out_vrs:
        SubElement(ms, "Output", dict(valueReference=str(vr), dependencies=""))
    index = {v["name"]: i for i, v in enumerate(variables)}
    for vr in out_vrs:
        deps = variables[vr].get("init_depends", ())
        attrs = dict(valueReference=str(vr), dependencies=" ".join(str(index[d]) for d in deps))
        if deps:
            attrs["dependenciesKind"] = " ".join("dependent" for _ in deps)
        SubElement(ms, "InitialUnknown", attrs)
    return root
