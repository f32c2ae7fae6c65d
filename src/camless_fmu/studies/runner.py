"""Run a scenario: its system, the master (or another host), the metrics and the result folder.

:func:`prepare_run` is the boundary of a run: the scenario (by name or path) with the changes a
user asked for, every value checked against its declaration (:mod:`camless_fmu.studies.checks`)
before any FMU runs, and the run named after what it runs. The FMUs are built by
:func:`camless_fmu.fmi.build.ensure_fmus` (into :func:`~camless_fmu.studies.paths.default_fmu_dir`
unless a folder is named), the figures computed by :mod:`camless_fmu.studies.metrics`, the
folders written by :mod:`camless_fmu.cosim.result`; the plots are drawn by the analysis layer.
"""

from __future__ import annotations

import contextlib
import copy
import json
import logging
import platform
import re
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from camless_fmu import __version__
from camless_fmu.cosim.master import CoSimulationError, Master, Result
from camless_fmu.studies.checks import InputError, check_parameters, check_stop_time, check_value, shown
from camless_fmu.studies.metrics import metrics
from camless_fmu.cosim.result import SCHEMES, new_result_folder, read_result, write_result
from camless_fmu.fmi.build import ensure_fmus
from camless_fmu.studies.paths import default_fmu_dir
from camless_fmu.studies.scenario import DEFAULT_RECORD, SETTINGS, Scenario, find_scenario, load_scenario
from camless_fmu.cosim.system import System, default_system, fmu_ports, read_ssp, validate_system

__all__ = ["ensure_fmus", "system_for", "prepare_run", "PreparedRun", "run_scenario", "RunOutput", "metrics",
           "write_result", "read_result", "versions", "simulate_system", "effective_name"]

log = logging.getLogger("camless_fmu.studies.runner")


def system_for(sc: Scenario, fmu_dir=None) -> System:
    """The system a scenario runs: default (its FMUs in ``fmu_dir``, default
    :func:`~camless_fmu.studies.paths.default_fmu_dir`, built by :func:`prepare_run`) or from its
    .ssp, with its replacements and parameters."""
    if sc.system == "default":
        fmu_dir = default_fmu_dir() if fmu_dir is None else fmu_dir
        system = default_system(fmu_dir, controller=sc.controller, position_sensor=sc.position_sensor)
    else:
        system = read_ssp(sc.resolve(sc.system))
    for comp, src in sc.replace.items():
        system = system.replace_source(comp, sc.resolve(src))
    for comp, values in sc.parameters.items():
        system.component(comp).parameters.update(values)
    return system


def _rpm(system: System, ports: dict | None):
    """The lift profile's speed [1/min] in ``system``, or None for a system without it."""
    try:
        lift = system.component("lift")
    except ValueError:
        return None
    rpm = lift.parameters.get("rpm")
    if rpm is None:
        lift_ports = ports["lift"] if ports and "lift" in ports else fmu_ports(lift.source)
        if "rpm" not in lift_ports["parameters"]:
            return None
        rpm = lift_ports["parameters"]["rpm"][2]
    return float(rpm)


def stop_time_for(sc: Scenario, system: System, ports: dict | None = None) -> float:
    """The scenario's stop time, or its engine cycles at the lift profile's speed (``ports``:
    the components' :func:`~camless_fmu.cosim.system.fmu_ports`, when already read), a whole
    number of steps of at least one (:class:`~camless_fmu.studies.checks.InputError` otherwise)."""
    if sc.stop_time is not None:
        check_stop_time(sc.stop_time, sc.step)
        return sc.stop_time
    rpm = _rpm(system, ports)
    cycles = sc.cycles if sc.cycles is not None else 1.0
    if rpm is None:
        raise InputError(f"scenario {sc.name}: give stop_time (no lift profile to count engine cycles)")
    cycle = 720.0 / (6.0 * rpm)
    n = round(cycles * cycle / sc.step)
    check_stop_time(n * sc.step if n else cycles * cycle, sc.step, f"{cycles:g} cycles at {rpm:g} 1/min")
    return n * sc.step


_RPM_IN_NAME = re.compile(r"\d+(\.\d+)?rpm")


def effective_name(name: str, changes: dict) -> str:
    """The name of a run of scenario ``name`` with ``changes`` (``{'lift.rpm': 7000.0,
    'step': 1e-05}``): a speed in the name follows ``lift.rpm``, every other change is appended
    as ``+key=value``."""
    rest = dict(changes)
    if "lift.rpm" in rest and _RPM_IN_NAME.search(name):
        name = _RPM_IN_NAME.sub(f"{rest.pop('lift.rpm'):g}rpm", name)
    return name + "".join(f"+{k}={shown(v).strip(chr(39))}" for k, v in rest.items())


@dataclass
class PreparedRun:
    """A run checked and ready: the effective scenario (the changes applied, named after them),
    its system, the components' ports, the stop time [s] and the changes from the scenario file."""

    scenario: Scenario
    system: System
    ports: dict
    stop_time: float
    changes: dict = field(default_factory=dict)
    based_on: str = ""
    #: the folder of the FMUs of the default system, and those built into it for this run
    fmu_dir: Path | None = None
    built: list = field(default_factory=list)


def _scenario(scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return copy.deepcopy(scenario)
    return load_scenario(find_scenario(scenario))


def _settings(sc: Scenario, settings: dict) -> dict:
    """Apply ``scheme``, ``step``, ``cycles``, ``stop_time`` and ``record_every`` (checked) to
    ``sc``; returns those that differ from the scenario's."""
    changes = {}
    unknown = sorted(set(settings) - set(SETTINGS) - {"scheme"})
    if unknown:
        raise InputError(f"unknown run setting(s) {', '.join(unknown)}; known: scheme, {', '.join(SETTINGS)}")
    if settings.get("scheme") is not None:
        if settings["scheme"] not in SCHEMES:
            raise InputError(f"scheme = {settings['scheme']!r} is not one of {', '.join(SCHEMES)}")
        changes["scheme"] = settings["scheme"]
    for k, d in SETTINGS.items():
        if settings.get(k) is not None:
            changes[k] = check_value(d, settings[k])
    if "cycles" in changes and "stop_time" in changes:
        raise InputError("give either cycles or stop_time, not both")
    changes = {k: v for k, v in changes.items() if getattr(sc, k) != v}
    for k, v in changes.items():
        setattr(sc, k, v)
    if "cycles" in changes:
        sc.stop_time = None
    if "stop_time" in changes:
        sc.cycles = None
    return changes


def _differs(before, value) -> bool:
    """Whether a parameter's value differs from ``before`` (a value, or a start value as the
    model description writes it: ``'8000.0'``, ``'true'``)."""
    def number(x):
        if isinstance(x, str) and x.strip().lower() in ("true", "false"):
            return float(x.strip().lower() == "true")
        try:
            return float(x)
        except (TypeError, ValueError):
            return x
    return number(before) != number(value)


def prepare_run(scenario, overrides: dict | None = None, fmu_dir=None, **settings) -> PreparedRun:
    """A scenario (a :class:`Scenario`, a path or the name of one in ``scenarios/``) with
    ``overrides`` (``{'component.parameter': value}``, a value as a number, a Boolean or the text
    a user typed) and run ``settings`` (``scheme``, ``step`` [s], ``cycles``, ``stop_time`` [s],
    ``record_every``), every value checked against its declaration before any FMU runs; the
    FMUs are built into ``fmu_dir`` (default :func:`~camless_fmu.studies.paths.default_fmu_dir`)
    when missing or stale. Raises :class:`~camless_fmu.studies.checks.InputError` (one line) for
    a value outside its declaration."""
    sc = _scenario(scenario)
    based_on = sc.name
    changes = _settings(sc, settings)
    built = []
    if sc.system == "default":
        fmu_dir = Path(default_fmu_dir() if fmu_dir is None else fmu_dir)
        built = ensure_fmus(fmu_dir)
    system = system_for(sc, fmu_dir)
    ports = {c.name: fmu_ports(c.source) for c in system.components}
    try:
        checked = check_parameters({f"{c}.{n}": v for c, vs in sc.parameters.items() for n, v in vs.items()}, ports)
    except InputError as e:
        raise InputError(f"{sc.path or sc.name}: {e}") from None
    asked = check_parameters(dict(overrides or {}), ports)
    bound = {f"{c.name}.{n}": v for c in system.components for n, v in c.parameters.items()}
    try:                                          # the system file's own parameter bindings
        bound = check_parameters({k: v for k, v in bound.items() if k not in checked and k not in asked}, ports)
    except InputError as e:
        raise InputError(f"{sc.resolve(sc.system)}: {e}") from None
    for key, value in {**bound, **checked, **asked}.items():
        comp, name = key.split(".", 1)
        system.component(comp).parameters[name] = value
    for key, value in asked.items():
        comp, name = key.split(".", 1)
        before = sc.parameters.get(comp, {}).get(name, ports[comp]["parameters"][name][2])
        if _differs(before, value):
            changes[key] = value
        sc.parameters.setdefault(comp, {})[name] = value
    validate_system(system, ports)
    stop = stop_time_for(sc, system, ports)
    sc.name = effective_name(based_on, changes)
    return PreparedRun(sc, system, ports, stop, changes, based_on, fmu_dir if sc.system == "default" else None,
                       built)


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
    """A run's result, its folder (None when not written), its figures, its system and the
    checked run it came from (:class:`PreparedRun`)."""

    result: Result
    folder: Path | None
    metrics: dict
    system: System
    run: PreparedRun | None = None
    meta: dict = field(default_factory=dict)


def versions() -> dict:
    import fmpy
    import pythonfmu

    return dict(camless_fmu=__version__, fmpy=fmpy.__version__, pythonfmu=pythonfmu.__version__,
                numpy=np.__version__, python=platform.python_version())


def run_scenario(scenario, out_dir="results", fmu_dir=None, progress=False, write=True,
                 overrides=None, engine="master", reuse=True, **settings) -> RunOutput:
    """Run a scenario (a :class:`Scenario`, a path or a name) with ``overrides`` and ``settings``
    (:func:`prepare_run`, which checks them); write its result folder under ``out_dir``.

    A run that fails or is interrupted still writes what it computed, with ``status`` in the
    metadata set to 'failed' or 'interrupted' (and a file ``INCOMPLETE``); a failure is then
    raised again. ``reuse``: on this process's kept FMU instances (the same results as new ones;
    ``False``: new instances, freed after the run).
    """
    if engine != "master":
        from camless_fmu.studies.hosts import ENGINES

        if engine not in ENGINES:
            raise InputError(f"engine {engine!r} is not one of master, {', '.join(ENGINES)}")
    run = prepare_run(scenario, overrides, fmu_dir, **settings)
    with _slaves(run.system, reuse and engine == "master") as slaves:
        return _run_scenario(run, slaves, out_dir, progress, write, engine)


def _run_scenario(run: PreparedRun, slaves, out_dir, progress, write, engine) -> RunOutput:
    sc, system, ports, stop = run.scenario, run.system, run.ports, run.stop_time
    master = Master.from_system(system, step=sc.step, scheme=sc.scheme, order=sc.order, slaves=slaves)
    record = _recordable(master, sc.record, strict=sc.record != DEFAULT_RECORD)
    folder = new_result_folder(out_dir, sc.name) if write else None
    parameters = _effective_parameters(system, ports)
    meta = dict(scenario=dict(sc.as_dict(), based_on=run.based_on, changes=run.changes), status="running",
                started=_time.strftime("%Y-%m-%dT%H:%M:%S"), versions=versions(), scheme=sc.scheme, step=sc.step,
                stop_time=stop, order=master.order, parameters=parameters,
                fmu_dir=str(run.fmu_dir) if run.fmu_dir is not None else None, fmus_built=run.built)
    if folder is not None:
        (folder / "metadata.json").write_text(json.dumps(meta, indent=2, default=str))
    error = None
    try:
        if engine == "master":
            res = master.run(stop, record=record, record_every=sc.record_every, progress=progress)
        else:
            from camless_fmu.studies.hosts import ENGINES

            host, scheme = ENGINES[engine]
            meta.update(scheme=scheme, order=None, engine=engine)
            res = host(system, stop, sc.step, record=record)
    except CoSimulationError as e:
        error, res = e, e.result
    m = metrics(res, drive_limit=_drive_limit(parameters, ports))
    meta.update(status=res.status, message=res.message, wall_time=res.wall_time, steps_done=res.steps_done,
                metrics=m, units=res.units)
    if folder is not None:
        write_result(folder, res, meta)
    out = RunOutput(res, folder, m, system, run, meta)
    if error is not None:
        error.folder, error.run = folder, run
        raise error
    return out


def _drive_limit(parameters: dict, ports: dict):
    """The top of the drive voltage range [V]: the lower of the ``V_max`` of the component that
    outputs ``V_in`` (the controller's clamp) and of the one driven by it (the piezo stack's
    rating), or None when neither declares one."""
    limits = [float(parameters[name]["parameters"]["V_max"]) for name, p in ports.items()
              if "V_in" in {**p["inputs"], **p["outputs"]} and p["parameters"].get("V_max", (None, None))[1] == "V"]
    return min(limits) if limits else None


def _effective_parameters(system, ports):
    out = {}
    for c in system.components:
        vals = {n: t[2] for n, t in ports[c.name]["parameters"].items()}
        vals.update(c.parameters)
        out[c.name] = dict(source=str(c.source), parameters=vals)
    return out


