"""Run a scenario: FMUs, system, master, result folder with signals, metadata and plots."""

from __future__ import annotations

import json
import logging
import math
import platform
import time as _time
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree
import zipfile

import numpy as np

from camless_fmu import __version__
from camless_fmu.fmi.registry import SPECS
from camless_fmu.cosim.master import CoSimulationError, Master, Result
from camless_fmu.cosim.scenario import DEFAULT_RECORD, Scenario, load_scenario
from camless_fmu.cosim.system import System, default_system, read_ssp, validate_system

__all__ = ["ensure_fmus", "system_for", "run_scenario", "RunOutput", "metrics", "write_result",
           "read_result", "versions", "simulate_system"]

log = logging.getLogger("camless_fmu.cosim.runner")


def _fmu_matches_spec(path: Path, spec) -> bool:
    """True when the FMU has the spec's variables and carries the current package code."""
    from camless_fmu.fmi.build import SCRIPTS_DIR, runtime_files

    try:
        with zipfile.ZipFile(path) as z:
            root = ElementTree.fromstring(z.read("modelDescription.xml"))
            names = [v.get("name") for v in root.iter("ScalarVariable")]
            if names != [v["name"] for v in spec.variables()]:
                return False
            files = runtime_files(spec.model_name)
            shipped = {n[len("resources/"):] for n in z.namelist()
                       if n.startswith("resources/camless_fmu/") and n.endswith(".py")}
            if shipped != set(files):
                return False
            files["_camless_path.py"] = SCRIPTS_DIR / "_camless_path.py"
            for arc, f in files.items():
                if z.read("resources/" + arc) != f.read_bytes():
                    return False
    except Exception:  # noqa: BLE001 - a missing or broken file is rebuilt
        return False
    return True


def ensure_fmus(fmu_dir="fmus", names=None, rebuild=False) -> list:
    """Build the FMUs that are missing or were built from other code; returns those built."""
    from camless_fmu.fmi.build import build_fmus

    fmu_dir = Path(fmu_dir)
    todo = [n for n in (names or SPECS) if rebuild or not _fmu_matches_spec(fmu_dir / f"{n}.fmu", SPECS[n])]
    if todo:
        log.info("building %s into %s", ", ".join(todo), fmu_dir)
        build_fmus(fmu_dir, todo)
    return todo


def system_for(sc: Scenario, fmu_dir="fmus") -> System:
    """The system a scenario runs: default or from its .ssp, with its replacements and parameters."""
    if sc.system == "default":
        ensure_fmus(fmu_dir)
        system = default_system(fmu_dir, controller=sc.controller, position_sensor=sc.position_sensor)
    else:
        system = read_ssp(sc.resolve(sc.system))
    for comp, src in sc.replace.items():
        system = system.replace_source(comp, sc.resolve(src))
    for comp, values in sc.parameters.items():
        system.component(comp).parameters.update(values)
    return system


def stop_time_for(sc: Scenario, system: System) -> float:
    if sc.stop_time is not None:
        return sc.stop_time
    rpm = None
    try:
        lift = system.component("lift")
        rpm = lift.parameters.get("rpm")
        if rpm is None:
            from camless_fmu.cosim.system import fmu_ports

            rpm = float(fmu_ports(lift.source)["parameters"]["rpm"][2])
    except Exception:  # noqa: BLE001 - a system without the lift profile
        pass
    cycles = sc.cycles if sc.cycles is not None else 1.0
    if rpm is None:
        raise ValueError(f"scenario {sc.name}: give stop_time (no lift profile to count engine cycles)")
    cycle = 720.0 / (6.0 * float(rpm))
    n = round(cycles * cycle / sc.step)
    return n * sc.step


def _recordable(master: Master, names, strict: bool) -> list:
    """The recorded signals that the system's components have. Of the default list, a signal a
    component does not have (a third-party FMU without diagnostics) is skipped; of a list the
    user gave, only signals of components not in the system are."""
    out = []
    for r in names:
        comp, _, var = r.partition(".")
        slave = master.by_name.get(comp)
        if slave is None:
            continue
        if strict or var in slave.outputs or var in slave.inputs:
            out.append(r)
    return out


def simulate_system(system: System, step=20e-6, scheme="gauss-seidel", stop_time=None, cycles=1.0,
                    record=None, order=None, raise_on_error=True) -> Result:
    """Run a system with the master; ``stop_time`` defaults to ``cycles`` engine cycles."""
    from camless_fmu.cosim.scenario import DEFAULT_RECORD, Scenario

    sc = Scenario(name="adhoc", step=step, scheme=scheme, cycles=cycles, stop_time=stop_time)
    stop = stop_time_for(sc, system)
    master = Master.from_system(system, step=step, scheme=scheme, order=order)
    rec = _recordable(master, record or DEFAULT_RECORD, strict=bool(record))
    try:
        return master.run(stop, record=rec)
    except CoSimulationError as e:
        if raise_on_error:
            raise
        return e.result


@dataclass
class RunOutput:
    result: Result
    folder: Path | None
    metrics: dict
    system: System


def versions() -> dict:
    import fmpy
    import pythonfmu

    return dict(camless_fmu=__version__, fmpy=fmpy.__version__, pythonfmu=pythonfmu.__version__,
                numpy=np.__version__, python=platform.python_version())


def metrics(res: Result, lift: float | None = None) -> dict:
    """Tracking and force figures of a run (SI units)."""
    s = res.signals
    out = {}
    if "hydraulic.x_v" in s and "lift.x_v_ref" in s and len(res.time):
        e = s["lift.x_v_ref"] - s["hydraulic.x_v"]
        event = s["lift.x_v_ref"] > 0.0
        lift = lift or float(np.nanmax(s["lift.x_v_ref"])) or 1.0
        out["max_position_error"] = float(np.nanmax(np.abs(e[event]))) if event.any() else 0.0
        out["max_position_error_rel"] = out["max_position_error"] / lift
        out["max_position_error_any"] = float(np.nanmax(np.abs(e)))
        out["lift"] = float(np.nanmax(s["hydraulic.x_v"]))
    if "hydraulic.v_v" in s and "lift.v_v_ref" in s:
        ev = s["lift.v_v_ref"] - s["hydraulic.v_v"]
        out["max_velocity_error"] = float(np.nanmax(np.abs(ev)))
    if "hydraulic.v_seat" in s:
        out["seating_velocity"] = float(np.nanmax(s["hydraulic.v_seat"]))
    if "hydraulic.x_v" in s and "lift.x_v_ref" in s and len(res.time):
        # a valve that is not back on its seat at the end of a run whose reference is, has not
        # landed: no seating velocity, but the lift it was left at
        x_end, ref_end = float(s["hydraulic.x_v"][-1]), float(s["lift.x_v_ref"][-1])
        seated_end = float(s["hydraulic.seated"][-1]) > 0.5 if "hydraulic.seated" in s else x_end <= 0.0
        out["landed"] = bool(seated_end or ref_end > 0.0)
        out["residual_lift"] = 0.0 if seated_end else x_end
        if not out["landed"]:
            out["seating_velocity"] = None
    if "controller.V_in" in s:
        out["V_in_min"], out["V_in_max"] = float(np.nanmin(s["controller.V_in"])), float(np.nanmax(s["controller.V_in"]))
    if "hydraulic.F_gas" in s:
        out["F_gas_peak"] = float(np.nanmax(s["hydraulic.F_gas"]))
    if "servo.F_load" in s:
        out["F_load_peak"] = float(np.nanmax(np.abs(s["servo.F_load"])))
    if "servo.F_z" in s:
        out["F_z_min"], out["F_z_max"] = float(np.nanmin(s["servo.F_z"])), float(np.nanmax(s["servo.F_z"]))
    if "servo.x_sk" in s:
        out["x_sk_min"], out["x_sk_max"] = float(np.nanmin(s["servo.x_sk"])), float(np.nanmax(s["servo.x_sk"]))
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


def run_scenario(scenario, out_dir="results", fmu_dir="fmus", progress=False, write=True,
                 overrides=None, engine="master") -> RunOutput:
    """Run a scenario (a :class:`Scenario` or a path); write its result folder under ``out_dir``.

    A run that fails or is interrupted still writes what it computed, with ``status`` in the
    metadata set to 'failed' or 'interrupted' (and a file ``INCOMPLETE``); a failure is then
    raised again.
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    system = system_for(sc, fmu_dir)
    for key, value in (overrides or {}).items():
        comp, pname = key.split(".", 1)
        system.component(comp).parameters[pname] = value
    ports = validate_system(system)
    stop = stop_time_for(sc, system)
    master = Master.from_system(system, step=sc.step, scheme=sc.scheme, order=sc.order)
    record = _recordable(master, sc.record, strict=sc.record != DEFAULT_RECORD)
    folder = _new_folder(out_dir, sc.name) if write else None
    meta = dict(scenario=sc.as_dict(), status="running", started=_time.strftime("%Y-%m-%dT%H:%M:%S"),
                versions=versions(), scheme=sc.scheme, step=sc.step, stop_time=stop, order=master.order,
                parameters=_effective_parameters(system, ports))
    if folder is not None:
        (folder / "metadata.json").write_text(json.dumps(meta, indent=2, default=str))
    error = None
    try:
        if engine == "libcosim":
            from camless_fmu.cosim.hosts import run_libcosim

            meta.update(scheme="libcosim fixed step (Jacobi)", order=None, engine="libcosim")
            res = run_libcosim(system, stop, sc.step, record=record)
        elif engine == "fmu-container":
            from camless_fmu.cosim.hosts import run_fmu_container

            meta.update(scheme="FMU Container, parallel (Jacobi)", order=None, engine="fmu-container")
            res = run_fmu_container(system, stop, sc.step, record=record)
        elif engine == "master":
            res = master.run(stop, record=record, record_every=sc.record_every, progress=progress)
        else:
            raise ValueError(f"engine {engine!r} is not 'master', 'libcosim' or 'fmu-container'")
    except CoSimulationError as e:
        error, res = e, e.result
    m = metrics(res)
    meta.update(status=res.status, message=res.message, wall_time=res.wall_time, steps_done=res.steps_done,
                metrics=m, units=res.units)
    if folder is not None:
        write_result(folder, res, meta)
    out = RunOutput(res, folder, m, system)
    if error is not None:
        error.folder = folder
        raise error
    return out


def _effective_parameters(system, ports):
    out = {}
    for c in system.components:
        vals = {n: t[2] for n, t in ports[c.name]["parameters"].items()}
        vals.update(c.parameters)
        out[c.name] = dict(source=str(c.source), parameters=vals)
    return out


def _new_folder(out_dir, name):
    base = Path(out_dir)
    base.mkdir(parents=True, exist_ok=True)
    stamp = _time.strftime("%Y%m%d-%H%M%S")
    folder = base / f"{name}_{stamp}"
    i = 1
    while folder.exists():
        folder = base / f"{name}_{stamp}_{i}"
        i += 1
    folder.mkdir()
    return folder


def write_result(folder, res: Result, meta: dict) -> Path:
    """signals.csv (quoted header, time first), signals.npz and metadata.json (the plots are
    drawn from them by :func:`camless_fmu.analysis.plots.plot_result`)."""
    folder = Path(folder)
    names = list(res.signals)
    cols = [res.time] + [res.signals[n] for n in names]
    data = np.column_stack(cols) if len(res.time) else np.zeros((0, len(cols)))
    header = ",".join(f'"{n}"' for n in ["time"] + names)
    np.savetxt(folder / "signals.csv", data, delimiter=",", header=header, comments="", fmt="%.17g")
    np.savez_compressed(folder / "signals.npz", time=res.time, **{n: res.signals[n] for n in names})
    (folder / "metadata.json").write_text(json.dumps(meta, indent=2, default=str))
    incomplete = folder / "INCOMPLETE"
    if res.status != "complete":
        incomplete.write_text(f"{res.status}: {res.message}\n")
    elif incomplete.exists():
        incomplete.unlink()
    return folder


def read_result(folder) -> tuple[Result, dict]:
    folder = Path(folder)
    meta = json.loads((folder / "metadata.json").read_text())
    z = np.load(folder / "signals.npz")
    sig = {k: z[k] for k in z.files if k != "time"}
    res = Result(z["time"], sig, meta.get("units", {}), status=meta.get("status", "?"),
                 message=meta.get("message", ""), scheme=meta.get("scheme", ""), step=meta.get("step", 0.0))
    return res, meta
