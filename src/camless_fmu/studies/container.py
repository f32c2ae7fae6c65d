"""The whole actuator as one FMU: fmpy's container FMU around the component FMUs.

The container (``fmpy.container_fmu``, a compiled FMU that loads the nested FMUs from its
resources and steps them at a fixed internal step, Jacobi-wise) packages the system's FMUs and
connections; the result is a single FMI 2.0 co-simulation FMU whose outputs are chosen variables
of the components, named ``component.variable``.

Three traps of fmpy 0.3.32's container with FMI 2 components are worked around here:

* the connections in ``container.json`` carry the FMI 2 type name ``Real``, where the container
  binary expects ``Float64`` (``Int32`` for ``Integer``): rewritten after fmpy writes the file;
* the container binary reads value reference 0 as the time and maps value reference ``k`` to its
  ``k``-th variable mapping: a variable ``time`` (causality independent) is put first, so that the
  exposed variables start at value reference 1;
* fmpy writes the model description's ``ModelStructure`` and ``UnitDefinitions`` only from what
  the model description object holds: the outputs, their (empty) dependencies, the initial
  unknowns and the units of the exposed variables are filled in, so that ``fmpy validate`` passes.
"""

from __future__ import annotations

import json
import tempfile
import uuid
import zipfile
from pathlib import Path

from camless_fmu import __version__
from camless_fmu.cosim.system import System

__all__ = ["build_container", "DEFAULT_EXPOSED"]

DEFAULT_EXPOSED = [
    ("lift", "x_v_ref"), ("lift", "v_v_ref"), ("hydraulic", "x_v"), ("hydraulic", "v_v"), ("hydraulic", "Q_th"),
    ("hydraulic", "F_gas"), ("hydraulic", "F_sk"), ("hydraulic", "v_seat"), ("controller", "V_in"),
    ("piezo", "V_z"), ("servo", "x_p"), ("servo", "x_sk"), ("servo", "F_z"), ("servo", "F_load"),
]


def build_container(system: System, dest, exposed=None, step: float = 20e-6) -> Path:
    """Write ``system`` as one container FMU at ``dest``; returns the path."""
    from fmpy import read_model_description
    from fmpy.container_fmu import Configuration
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component, Connection
    from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable, Unknown

    exposed = [tuple(e.split(".", 1)) if isinstance(e, str) else tuple(e) for e in (exposed or DEFAULT_EXPOSED)]
    comps, mds = [], {}
    for c in system.components:
        mds[c.name] = read_model_description(c.source)
        comps.append(Component(name=c.name, filename=Path(c.source), modelDescription=mds[c.name]))
    by = {c.name: c for c in comps}

    def var(comp, name):
        for v in mds[comp].modelVariables:
            if v.name == name:
                return v
        raise ValueError(f"{comp} has no variable {name!r}")

    conns = [Connection(startElement=by[c.start_element], startConnectors=[var(c.start_element, c.start_connector)],
                        endElement=by[c.end_element], endConnectors=[var(c.end_element, c.end_connector)])
             for c in system.connections]
    md = ModelDescription()
    md.fmiVersion = "2.0"
    md.modelName = system.name
    # the build, the GUIDs of the FMUs inside, their wiring and what is exposed name the container
    key = json.dumps([__version__, system.name, step, [(c.name, mds[c.name].guid) for c in system.components],
                      sorted(map(str, system.connections)), exposed])
    md.guid = "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, f"camless-fmu/container/{key}")
    md.version = __version__
    md.description = f"{system.name}: {len(comps)} FMUs in fmpy's container FMU (Jacobi, fixed step {step} s)"
    md.generationTool = f"camless-fmu {__version__} with fmpy.container_fmu"
    md.coSimulation = CoSimulation()
    md.coSimulation.modelIdentifier = "container_fmu"
    md.coSimulation.fixedInternalStepSize = step
    md.defaultExperiment = DefaultExperiment()
    md.defaultExperiment.startTime, md.defaultExperiment.stopTime, md.defaultExperiment.stepSize = "0", "0.015", repr(step)
    time = ModelVariable(name="time", valueReference=0)
    time.type, time.causality, time.variability, time.unit = "Real", "independent", "continuous", "s"
    time.description = "simulation time (value reference 0, read by the container as the time)"
    md.modelVariables.append(time)
    mappings = {}
    for comp, name in exposed:
        v0 = var(comp, name)
        if v0.causality != "output":
            raise ValueError(f"{comp}.{name} is not an output")
        v = ModelVariable(name=f"{comp}.{name}", valueReference=len(md.modelVariables))
        v.type, v.causality, v.variability, v.initial = "Real", "output", "continuous", "calculated"
        v.unit, v.description = v0.unit, v0.description
        md.modelVariables.append(v)
        mappings[v] = [(by[comp], v0)]
        u = Unknown(index=len(md.modelVariables), variable=v)
        u.dependencies = []
        md.outputs.append(u)
        md.initialUnknowns.append(u)
    units = {}
    for m in mds.values():
        for u in m.unitDefinitions:
            units.setdefault(u.name, u)
    md.unitDefinitions = [units[n] for n in sorted({v.unit for v in md.modelVariables if v.unit}) if n in units]
    cfg = Configuration(parallelDoStep=False, modelDescription=md, components=comps, connections=conns,
                        variableMappings=mappings)
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="camless_container_") as tmp:
        unzip = Path(tmp) / "unzip"
        unzip.mkdir()
        raw = Path(tmp) / "raw.fmu"
        create_container_fmu(cfg, unzip, raw)
        with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = zin.read(item)
                if item.filename == "resources/container.json":
                    c = json.loads(data)
                    for con in c["connections"]:
                        con["variableType"] = {"Real": "Float64", "Integer": "Int32"}.get(con["variableType"],
                                                                                        con["variableType"])
                    data = json.dumps(c, indent=2).encode()
                zout.writestr(item, data)
    return dest
