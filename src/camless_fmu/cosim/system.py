"""System descriptions: components, connections and parameter values, read and written as SSP.

A :class:`System` is what an SSP 1.0 ``SystemStructure.ssd`` holds: components (an FMU each),
the connections between their ports and the parameter values bound to each component. The
same file runs in this project's master, in ``fmpy.ssp.simulate_ssp`` and in any SSP tool.
Swapping a component (the controller for the PID one, a plant for a third-party FMU with the
same ports) is a change of one component's ``source``.
"""

from __future__ import annotations

import logging
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, tostring

from camless_fmu.cosim.units import check_connections, variable_unit

__all__ = ["Component", "Connection", "System", "SystemError_", "default_system", "write_ssp",
           "read_ssp", "fmu_ports", "validate_system", "DEFAULT_COMPONENTS"]

log = logging.getLogger("camless_fmu.cosim.system")

NS = dict(ssd="http://ssp-standard.org/SSP1/SystemStructureDescription",
          ssc="http://ssp-standard.org/SSP1/SystemStructureCommon",
          ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues")

#: component name -> FMU model name, in the order the system lists them (the Gauss-Seidel
#: tie-break: controller first, then the plant along the signal flow, the source last).
DEFAULT_COMPONENTS = {
    "controller": "CascadeController",
    "piezo": "PiezoElectrical",
    "servo": "MechanicalServoValve",
    "hydraulic": "HydraulicValvePlant",
    "lift": "ValveLiftProfile",
}


class SystemError_(ValueError):
    """A system that cannot run: the message says what and where."""


@dataclass
class Component:
    name: str
    source: str                                   # path of the .fmu (absolute, or relative to the .ssp)
    parameters: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self):
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class System:
    name: str
    components: list
    connections: list
    start_time: float = 0.0
    stop_time: float | None = None

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise SystemError_(f"system {self.name!r} has no component {name!r}; "
                           f"components: {', '.join(c.name for c in self.components)}")

    def replace_source(self, name: str, source) -> "System":
        """A copy with component ``name`` taken from another FMU (the same ports expected: a
        connection to a port the new FMU lacks is reported where the system is checked)."""
        self.component(name)
        comps = [Component(c.name, str(source) if c.name == name else c.source, dict(c.parameters))
                 for c in self.components]
        return System(self.name, comps, list(self.connections), self.start_time, self.stop_time)


def fmu_ports(fmu_path) -> dict:
    """Ports and parameters of an FMU from its model description (validated by fmpy).

    Returns ``{'inputs': {name: unit}, 'outputs': {name: unit}, 'parameters': {name: (type, unit, start)},
    'model_name': ..., 'md': ModelDescription}``.
    """
    from fmpy import read_model_description

    path = Path(fmu_path)
    if not path.exists():
        raise SystemError_(f"FMU {path} does not exist")
    try:
        md = read_model_description(str(path), validate=True)
    except Exception as e:  # noqa: BLE001 - fmpy raises plain exceptions for broken files
        raise SystemError_(f"FMU {path} is not a valid FMI 2.0 FMU: {e}") from None
    if md.coSimulation is None:
        raise SystemError_(f"FMU {path} does not support co-simulation")
    ports = dict(inputs={}, outputs={}, parameters={}, types={}, model_name=md.modelName, md=md)
    for v in md.modelVariables:
        unit = variable_unit(v)
        ports["types"][v.name] = v.type
        if v.causality == "input":
            ports["inputs"][v.name] = unit
        elif v.causality == "output":
            ports["outputs"][v.name] = unit
        elif v.causality == "parameter":
            ports["parameters"][v.name] = (v.type, unit, v.start)
    return ports


def default_system(fmu_dir="fmus", controller: str = "CascadeController", name="CamlessActuator",
                   position_sensor: bool = False) -> System:
    """The five FMUs of the actuator wired by port name (``F_ext`` stays free).

    ``position_sensor``: a ``PositionSensor`` (noise, frozen reading) between the valve position
    of the plant and the controller's measurement.
    """
    fmu_dir = Path(fmu_dir)
    models = dict(DEFAULT_COMPONENTS, controller=controller)
    comps = [Component(n, str(fmu_dir / f"{m}.fmu")) for n, m in models.items()]
    ports = {c.name: fmu_ports(c.source) for c in comps}
    conns = auto_connect(comps, ports)
    if position_sensor:
        comps.append(Component("sensor", str(fmu_dir / "PositionSensor.fmu")))
        conns = [c for c in conns if not (c.end_element == "controller" and c.end_connector == "x_v")]
        conns += [Connection("hydraulic", "x_v", "sensor", "x_v_true"), Connection("sensor", "x_v", "controller", "x_v")]
    return System(name, comps, conns)


def auto_connect(comps, ports) -> list:
    """Connect every input to the one output of the same name of another component."""
    conns = []
    for c in comps:
        for inp in ports[c.name]["inputs"]:
            sources = [o.name for o in comps if o.name != c.name and inp in ports[o.name]["outputs"]]
            if len(sources) > 1:
                raise SystemError_(f"input {c.name}.{inp} matches outputs of several components: {sources}")
            if sources:
                conns.append(Connection(sources[0], inp, c.name, inp))
    return conns


#: one physical quantity that two FMUs each need as a parameter (each must also work alone):
#: name -> [(model name, parameter)]; a system must give them one value
SHARED_QUANTITIES = {
    "stiffness of the piezo stack": [("PiezoElectrical", "K_x"), ("MechanicalServoValve", "K_x")],
}


def _check_shared(system: System, ports: dict):
    for quantity, members in SHARED_QUANTITIES.items():
        values = []
        for c in system.components:
            model = ports[c.name].get("model_name")
            for m, pname in members:
                if model == m and pname in ports[c.name]["parameters"]:
                    start = ports[c.name]["parameters"][pname][2]
                    values.append((f"{c.name}.{pname}", float(c.parameters.get(pname, start))))
        if len({v for _, v in values}) > 1:
            listed = ", ".join(f"{n} = {v:g}" for n, v in values)
            raise SystemError_(f"system {system.name!r}: the {quantity} is one quantity but {listed}; "
                               f"give them the same value")


def validate_system(system: System, ports: dict | None = None) -> dict:
    """Check components, ports, causality, units and parameter names; returns the ports per component."""
    names = [c.name for c in system.components]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SystemError_(f"system {system.name!r}: duplicate component name(s) {dup}")
    ports = ports or {c.name: fmu_ports(c.source) for c in system.components}
    check_connections([(c.start_element, c.start_connector, c.end_element, c.end_connector)
                       for c in system.connections],
                      {n: p["outputs"] for n, p in ports.items()}, {n: p["inputs"] for n, p in ports.items()},
                      SystemError_)
    for c in system.components:
        params = ports[c.name]["parameters"]
        for pname, value in c.parameters.items():
            if pname not in params:
                raise SystemError_(f"component {c.name}: FMU {Path(c.source).name} has no parameter {pname!r}")
            if isinstance(value, float) and not math.isfinite(value):
                raise SystemError_(f"component {c.name}: parameter {pname} = {value!r} is not finite")
    _check_shared(system, ports)
    return ports


# -- SSP ------------------------------------------------------------------------------------------
def _q(prefix, tag):
    return "{%s}%s" % (NS[prefix], tag)


def _ssd_xml(system: System, sources: dict, ports: dict) -> bytes:
    root = Element(_q("ssd", "SystemStructureDescription"), {"version": "1.0", "name": system.name,
                                                              "generationTool": "camless-fmu"})
    sys_el = SubElement(root, _q("ssd", "System"), {"name": system.name})
    elems = SubElement(sys_el, _q("ssd", "Elements"))
    units = set()
    for c in system.components:
        ce = SubElement(elems, _q("ssd", "Component"), {"name": c.name, "type": "application/x-fmu-sharedlibrary",
                                                         "source": sources[c.name]})
        cons = SubElement(ce, _q("ssd", "Connectors"))
        p = ports[c.name]
        for kind in ("inputs", "outputs"):
            for pname, unit in p[kind].items():
                k = SubElement(cons, _q("ssd", "Connector"), {"name": pname, "kind": kind[:-1]})
                vtype = p.get("types", {}).get(pname, "Real")
                attrs = {"unit": unit} if (unit and vtype == "Real") else {}
                units.update([unit] if attrs else [])
                SubElement(k, _q("ssc", vtype if vtype in ("Real", "Integer", "Boolean") else "Real"), attrs)
        if c.parameters:
            pb = SubElement(SubElement(ce, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"))
            pv = SubElement(pb, _q("ssd", "ParameterValues"))
            ps = SubElement(pv, _q("ssv", "ParameterSet"), {"version": "1.0", "name": c.name})
            plist = SubElement(ps, _q("ssv", "Parameters"))
            for pname, value in c.parameters.items():
                ptype = p["parameters"][pname][0]
                pe = SubElement(plist, _q("ssv", "Parameter"), {"name": pname})
                if ptype == "Boolean":
                    SubElement(pe, _q("ssv", "Boolean"), {"value": "true" if value else "false"})
                elif ptype == "Integer":
                    SubElement(pe, _q("ssv", "Integer"), {"value": str(int(value))})
                else:
                    SubElement(pe, _q("ssv", "Real"), {"value": repr(float(value))})
    conns = SubElement(sys_el, _q("ssd", "Connections"))
    for con in system.connections:
        SubElement(conns, _q("ssd", "Connection"), {"startElement": con.start_element,
                                                     "startConnector": con.start_connector,
                                                     "endElement": con.end_element,
                                                     "endConnector": con.end_connector})
    if units:
        from camless_fmu.fmi.spec import UNIT_EXPONENTS

        ue = Element(_q("ssd", "Units"))
        for u in sorted(units):
            ux = SubElement(ue, _q("ssc", "Unit"), {"name": u})
            SubElement(ux, _q("ssc", "BaseUnit"), {k: str(v) for k, v in UNIT_EXPONENTS.get(u, {}).items()})
        root.append(ue)
    de = {"startTime": repr(float(system.start_time))}
    if system.stop_time is not None:
        de["stopTime"] = repr(float(system.stop_time))
    SubElement(root, _q("ssd", "DefaultExperiment"), de)
    xml = tostring(root, encoding="unicode")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + _fix_prefixes(xml)).encode("utf-8")


def _fix_prefixes(xml: str) -> str:
    """ElementTree writes ns0/ns1/... prefixes: give the SSP namespaces their usual ones."""
    import re

    for gen, uri in re.findall(r'xmlns:(ns\d+)="([^"]+)"', xml):
        std = next(k for k, v in NS.items() if v == uri)
        xml = xml.replace(f'xmlns:{gen}="{uri}"', f'xmlns:{std}="{uri}"')
        xml = re.sub(rf"(</?){gen}:", rf"\1{std}:", xml)
    return xml


def write_ssp(system: System, path, ports: dict | None = None) -> Path:
    """Write ``system`` as an .ssp (SystemStructure.ssd plus the FMUs under resources/)."""
    ports = validate_system(system, ports)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sources, files = {}, {}
    for c in system.components:
        fname = Path(c.source).name
        arc = f"resources/{fname}"
        if arc in files and files[arc] != Path(c.source).resolve():
            arc = f"resources/{c.name}_{fname}"
        files[arc] = Path(c.source).resolve()
        sources[c.name] = arc
    tmp = path.with_suffix(".ssp.part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _ssd_xml(system, sources, ports))
        for arc, src in files.items():
            z.write(src, arc)
    tmp.replace(path)
    return path


def read_ssp(path, extract_to=None) -> System:
    """Read an .ssp: validated against the SSP schema by fmpy, FMUs extracted to ``extract_to``
    (by default a temporary folder removed when the process exits).

    Only flat systems of FMU components are supported (what this project writes); anything else
    is refused with a message.
    """
    from fmpy.ssp.ssd import Component as SsdComponent, read_ssd

    path = Path(path)
    if not path.exists():
        raise SystemError_(f"system file {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise SystemError_(f"system file {path} is not an SSP archive (not a zip file)")
    try:
        ssd = read_ssd(str(path), validate=True)
    except KeyError:
        raise SystemError_(f"system file {path} has no SystemStructure.ssd") from None
    except Exception as e:  # noqa: BLE001 - lxml/fmpy raise plain exceptions
        raise SystemError_(f"system file {path}: invalid SystemStructure.ssd: {e}") from None
    if extract_to is None:
        from camless_fmu.cosim.slaves import process_temp_dir

        extract_to = process_temp_dir("camless-ssp-")
    dest = Path(extract_to)
    comps = []
    with zipfile.ZipFile(path) as z:
        for el in ssd.system.elements:
            if not isinstance(el, SsdComponent):
                raise SystemError_(f"system file {path}: element {el.name!r} is not an FMU component "
                                   "(nested systems and signal dictionaries are not supported)")
            try:
                z.extract(el.source, dest)
            except KeyError:
                raise SystemError_(f"system file {path}: component {el.name!r} refers to "
                                   f"{el.source!r}, which the archive does not contain") from None
            params = {}
            for b in el.parameterBindings:
                for ps in b.parameterValues:
                    for prm in ps.parameters:
                        params[prm.name] = _parse_value(prm.type, prm.value, f"{el.name}.{prm.name}", path)
            comps.append(Component(el.name, str(dest / el.source), params))
    conns = [Connection(c.startElement, c.startConnector, c.endElement, c.endConnector)
             for c in ssd.system.connections]
    for c in conns:
        if None in (c.start_element, c.end_element):
            raise SystemError_(f"system file {path}: connection {c} to the system boundary is not supported")
    return System(ssd.name or ssd.system.name, comps, conns)


def _parse_value(ptype, value, where, path):
    try:
        if ptype == "Real":
            return float(value)
        if ptype == "Integer":
            return int(value)
        if ptype == "Boolean":
            if value not in ("true", "false", "1", "0"):
                raise ValueError(value)
            return value in ("true", "1")
    except (TypeError, ValueError):
        raise SystemError_(f"system file {path}: parameter {where} has the invalid {ptype} value {value!r}") from None
    raise SystemError_(f"system file {path}: parameter {where} has the unsupported type {ptype}")
