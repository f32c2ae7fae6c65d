"""Run a scenario: its system, the master (or another host), the metrics and the result folder.

The FMUs are built by :func:`camless_fmu.fmi.build.ensure_fmus`, the figures computed by
:mod:`camless_fmu.studies.metrics`, the folders written by :mod:`camless_fmu.cosim.result`; the
plots are drawn by the analysis layer.
"""

from __future__ import annotations

import contextlib
import json
import logging
import platform
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camless_fmu import __version__
from camless_fmu.cosim.master import CoSimulationError, Master, Result
from camless_fmu.studies.metrics import metrics
from camless_fmu.cosim.result import new_result_folder, read_result, write_result
from camless_fmu.fmi.build import ensure_fmus
from camless_fmu.studies.scenario import DEFAULT_RECORD, Scenario, load_scenario
from camless_fmu.cosim.system import System, default_system, read_ssp, validate_system

__all__ = ["ensure_fmus", "system_for", "run_scenario", "RunOutput", "metrics", "write_result",
           "read_result", "versions", "simulate_system"]

log = logging.getLogger("camless_fmu.studies.runner")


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


def stop_time_for(sc: Scenario, system: System, ports: dict | None = None) -> float:
    """The scenario's stop time, or its engine cycles at the lift profile's speed (``ports``:
    the components' :func:`~camless_fmu.cosim.system.fmu_ports`, when already read)."""
    if sc.stop_time is not None:
        return sc.stop_time
    rpm = None
    try:
        lift = system.component("lift")
        rpm = lift.parameters.get("rpm")
        if rpm is None:
            from camless_fmu.cosim.system import fmu_ports

            lift_ports = ports["lift"] if ports and "lift" in ports else fmu_ports(lift.source)
            rpm = float(lift_ports["parameters"]["rpm"][2])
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


def _slaves(system: System, reuse: bool):
    """The FMU instances of a run: this process's kept ones (reset, the same results as new ones;
    :mod:`camless_fmu.cosim.pool`), or, with ``reuse=False``, new ones freed after the run."""
    if reuse:
        from camless_fmu.cosim.pool import process_pool

        return process_pool().borrow(system)
    return contextlib.nullcontext(None)


def simulate_system(system: System, step=20e-6, scheme="gauss-seidel", stop_time=None, cycles=1.0,
                    record=None, order=None, raise_on_error=True, exchange_init=True, reuse=True,
                    ports=None) -> Result:
    """Run a system with the master; ``stop_time`` defaults to ``cycles`` engine cycles.
    ``exchange_init=False``: a host that exchanges nothing during initialization; ``reuse``: on
    this process's kept FMU instances (see :func:`_slaves`); ``ports``: the components' ports when
    already read."""
    from camless_fmu.studies.scenario import DEFAULT_RECORD, Scenario

    sc = Scenario(name="adhoc", step=step, scheme=scheme, cycles=cycles, stop_time=stop_time)
    stop = stop_time_for(sc, system, ports)
    with _slaves(system, reuse) as slaves:
        master = Master.from_system(system, step=step, scheme=scheme, order=order, slaves=slaves,
                                    exchange_init=exchange_init)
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


def run_scenario(scenario, out_dir="results", fmu_dir="fmus", progress=False, write=True,
                 overrides=None, engine="master", reuse=True) -> RunOutput:
    """Run a scenario (a :class:`Scenario` or a path); write its result folder under ``out_dir``.

    A run that fails or is interrupted still writes what it computed, with ``status`` in the
    metadata set to 'failed' or 'interrupted' (and a file ``INCOMPLETE``); a failure is then
    raised again. ``reuse``: on this process's kept FMU instances (the same results as new ones;
    ``False``: new instances, freed after the run).
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    system = system_for(sc, fmu_dir)
    for key, value in (overrides or {}).items():
        comp, pname = key.split(".", 1)
        system.component(comp).parameters[pname] = value
    ports = validate_system(system)
    stop = stop_time_for(sc, system, ports)
    with _slaves(system, reuse and engine == "master") as slaves:
        return _run_scenario(sc, system, ports, stop, slaves, out_dir, progress, write, engine)


def _run_scenario(sc, system, ports, stop, slaves, out_dir, progress, write, engine) -> RunOutput:
    master = Master.from_system(system, step=sc.step, scheme=sc.scheme, order=sc.order, slaves=slaves)
    record = _recordable(master, sc.record, strict=sc.record != DEFAULT_RECORD)
    folder = new_result_folder(out_dir, sc.name) if write else None
    meta = dict(scenario=sc.as_dict(), status="running", started=_time.strftime("%Y-%m-%dT%H:%M:%S"),
                versions=versions(), scheme=sc.scheme, step=sc.step, stop_time=stop, order=master.order,
                parameters=_effective_parameters(system, ports))
    if folder is not None:
        (folder / "metadata.json").write_text(json.dumps(meta, indent=2, default=str))
    error = None
    try:
        if engine == "master":
            res = master.run(stop, record=record, record_every=sc.record_every, progress=progress)
        else:
            from camless_fmu.studies.hosts import ENGINES

            if engine not in ENGINES:
                raise ValueError(f"engine {engine!r} is not one of master, {', '.join(ENGINES)}")
            run, scheme = ENGINES[engine]
            meta.update(scheme=scheme, order=None, engine=engine)
            res = run(system, stop, sc.step, record=record)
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


