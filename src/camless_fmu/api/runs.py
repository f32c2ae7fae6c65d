"""The functions of the API: runs, checks, result folders, the FMUs, sweeps and Monte-Carlo runs."""

from __future__ import annotations

import json
from pathlib import Path

from camless_fmu.api.results import SimulationResult, SweepResult
from camless_fmu.studies.checks import InputError

__all__ = ["simulate_scenario", "validate_scenario", "load_result", "build_fmus", "run_sweep", "run_monte_carlo",
           "list_scenarios", "list_parameters", "DEFAULT_SCENARIO"]

DEFAULT_SCENARIO = "exhaust-8000rpm"


def simulate_scenario(scenario=DEFAULT_SCENARIO, parameters: dict | None = None, *, scheme: str | None = None,
                      step_size: float | None = None, cycles: float | None = None, stop_time: float | None = None,
                      engine: str = "master", output_dir=None, fmu_dir=None, progress: bool = False
                      ) -> SimulationResult:
    """Run a scenario and return its result.

    Parameters
    ----------
    scenario : str or pathlib.Path
        A scenario's name (``'exhaust-8000rpm'``, one of :func:`list_scenarios`) or the path of
        a scenario file (``.toml``).
    parameters : dict, optional
        ``{'component.parameter': value}`` in SI units, e.g. ``{'lift.rpm': 7000.0,
        'hydraulic.p_S': 160e5}`` (engine speed [1/min], supply pressure [Pa]); each is checked
        against its FMU's declared range (:func:`list_parameters`).
    scheme : {'gauss-seidel', 'jacobi'}, optional
        Co-simulation scheme (default: the scenario's).
    step_size : float, optional
        Communication step [s], in (0, 0.01] (default: the scenario's, 20e-6).
    cycles : float, optional
        Engine cycles to simulate (720 crank degrees each at ``lift.rpm``), in (0, 10000].
    stop_time : float, optional
        Stop time [s] instead of ``cycles``: a whole number of steps.
    engine : str, optional
        ``'master'`` (this package's master), or another host: ``'libcosim'``,
        ``'fmu-container'``, ``'ssp'`` (fmpy.ssp), ``'ecos'``.
    output_dir : str or pathlib.Path, optional
        Write a result folder (signals as CSV, MAT and NPZ, metadata, PNG plots) under it, named
        after the run and the time; default: none (:meth:`SimulationResult.save` writes one later).
    fmu_dir : str or pathlib.Path, optional
        Folder of the FMUs, built there when missing or stale (default: the package's own,
        :func:`camless_fmu.studies.paths.default_fmu_dir`).
    progress : bool, optional
        Show a progress bar.

    Returns
    -------
    SimulationResult

    Raises
    ------
    InputError
        A value outside its declaration, an unknown component or parameter (before any FMU runs).
    camless_fmu.cosim.result.CoSimulationError
        An FMU failed during the run; its ``result`` holds what was computed, and the folder
        (when written) is marked ``INCOMPLETE``.
    """
    from camless_fmu.cosim.master import CoSimulationError
    from camless_fmu.studies.runner import run_scenario

    try:
        out = run_scenario(scenario, out_dir=output_dir or "results", fmu_dir=fmu_dir, progress=progress,
                           write=output_dir is not None, overrides=parameters, engine=engine, scheme=scheme,
                           step=step_size, cycles=cycles, stop_time=stop_time)
    except CoSimulationError as e:
        _plot(getattr(e, "folder", None), e.result, getattr(e, "run", None))      # the partial result too
        raise
    _plot(out.folder, out.result, out.run)
    return SimulationResult(out.result, out.meta, out.folder)


def _plot(folder, result, run):
    """Draw a run's plots into its result folder (when it wrote one, of more than one sample)."""
    if folder is not None and result is not None and len(result.time) > 1:
        from camless_fmu.analysis.plots import plot_result

        plot_result(folder, result, run.scenario.plots, title=run.scenario.name)


def validate_scenario(scenario=DEFAULT_SCENARIO, parameters: dict | None = None, *, scheme: str | None = None,
                      step_size: float | None = None, cycles: float | None = None, stop_time: float | None = None,
                      fmu_dir=None) -> dict:
    """Check a run without running it: everything :func:`simulate_scenario` checks before any FMU
    runs, with the same arguments.

    Parameters
    ----------
    scenario, parameters, scheme, step_size, cycles, stop_time, fmu_dir
        As for :func:`simulate_scenario` (the FMUs are built into ``fmu_dir`` when missing: their
        model descriptions hold the declarations).

    Returns
    -------
    dict
        ``name`` (the run's), ``based_on``, ``changes``, ``scheme``, ``step_size`` [s],
        ``stop_time`` [s], ``steps``, ``components``.

    Raises
    ------
    InputError
        What :func:`simulate_scenario` would refuse, in one line.
    """
    from camless_fmu.studies.runner import prepare_run

    run = prepare_run(scenario, parameters, fmu_dir, scheme=scheme, step=step_size, cycles=cycles,
                      stop_time=stop_time)
    sc = run.scenario
    return dict(name=sc.name, based_on=run.based_on, changes=run.changes, scheme=sc.scheme, step_size=sc.step,
                stop_time=run.stop_time, steps=round(run.stop_time / sc.step),
                components=[c.name for c in run.system.components])


def load_result(folder) -> SimulationResult:
    """The result in a result folder (written by :func:`simulate_scenario` or ``camless-fmu
    run``).

    Parameters
    ----------
    folder : str or pathlib.Path
        The folder holding ``signals.npz`` and ``metadata.json``.

    Returns
    -------
    SimulationResult

    Raises
    ------
    FileNotFoundError
        A folder without ``metadata.json`` or ``signals.npz``.
    """
    from camless_fmu.cosim.result import read_result

    res, meta = read_result(folder)
    return SimulationResult(res, meta, folder)


def build_fmus(dest=None, *, fmi: int = 2, rebuild: bool = False) -> list:
    """Build the FMUs: the components of the actuator, each a standalone co-simulation FMU.

    Parameters
    ----------
    dest : str or pathlib.Path, optional
        The folder (default: the package's own, :func:`camless_fmu.studies.paths.default_fmu_dir`).
    fmi : {2, 3}, optional
        FMI version (3: with pythonfmu3; always built anew).
    rebuild : bool, optional
        Build every FMU again; by default only those missing or built from other code.

    Returns
    -------
    list of pathlib.Path
        The ``.fmu`` files, one per component.
    """
    from camless_fmu.fmi.build import build_fmus as _build, ensure_fmus
    from camless_fmu.fmi.registry import SPECS
    from camless_fmu.studies.paths import default_fmu_dir

    if fmi not in (2, 3):
        raise InputError(f"fmi = {fmi!r} is not 2 or 3")
    dest = Path(dest) if dest is not None else default_fmu_dir() / ("fmi3" if fmi == 3 else "")
    if fmi == 3:
        return [Path(p) for p in _build(dest, fmi=3)]
    ensure_fmus(dest, rebuild=rebuild)
    return [dest / f"{n}.fmu" for n in SPECS]


def list_scenarios() -> list:
    """The scenarios shipped with the package.

    Returns
    -------
    list of str
        Their names (``scenarios/*.toml``), each one a :func:`simulate_scenario` takes.
    """
    from camless_fmu.studies.scenario import list_scenarios as _list

    return [p.stem for p in _list()]


def list_parameters(scenario=DEFAULT_SCENARIO, fmu_dir=None) -> dict:
    """Every parameter a scenario's system takes, with its declaration.

    Parameters
    ----------
    scenario : str or pathlib.Path
        A scenario's name or file: its system (the default five FMUs, or its ``.ssp``).
    fmu_dir : str or pathlib.Path, optional
        Folder of the FMUs (default: the package's own).

    Returns
    -------
    dict
        ``'component.parameter'`` -> :class:`Declaration` (``type``, ``unit``, ``min``,
        ``max``, ``lo_open``, ``start``, ``description``), from the FMUs' model descriptions.
    """
    from camless_fmu.studies.checks import declarations
    from camless_fmu.studies.runner import prepare_run

    run = prepare_run(scenario, None, fmu_dir)
    return {d.name: d for c, p in run.ports.items() for d in declarations(c, p).values()}


def run_sweep(grid: dict, output_dir="results/sweep", *, cycles: float = 1.0, scheme: str = "gauss-seidel",
              controller: str = "CascadeController", workers: int = 2, scheduler: str | None = None,
              resume: bool = False, overwrite: bool = False, fmu_dir=None, progress: bool = False,
              plot: bool = True) -> SweepResult:
    """Run a grid of parameter values on a Dask cluster, one co-simulation per point.

    Parameters
    ----------
    grid : dict
        ``{'component.parameter': [values]}``; every combination is a point, e.g.
        ``{'lift.rpm': [6000.0, 7000.0, 8000.0], 'hydraulic.p_S': [160e5, 200e5]}``
        ([1/min], [Pa]). Names and values are checked before the cluster starts.
    output_dir : str or pathlib.Path
        The sweep's folder: ``sweep.csv``, ``sweep.json``, ``points.jsonl`` and the plots.
    cycles : float
        Engine cycles per point.
    scheme : {'gauss-seidel', 'jacobi'}
    controller : str
        The controller FMU of the default system.
    workers : int
        Worker processes of the local cluster (at least 1).
    scheduler : str, optional
        Address of an existing Dask scheduler instead of a local cluster.
    resume : bool
        Go on with a stopped sweep in ``output_dir``.
    overwrite : bool
        Replace a sweep in ``output_dir``; without it (or ``resume``) such a folder is refused.
    fmu_dir : str or pathlib.Path, optional
        Folder of the FMUs (default: the package's own).
    progress : bool
        Show a progress bar.
    plot : bool
        Draw the error against each parameter into the folder.

    Returns
    -------
    SweepResult
        A failed point is a row with its error (:attr:`SweepResult.failed`); the sweep goes on.

    Raises
    ------
    InputError
        A misspelt parameter, a value outside its range or fewer than one worker, before any
        worker starts.
    camless_fmu.studies.sweep.SweepError
        A folder that holds another sweep, or workers of another build.
    """
    from camless_fmu.studies.sweep import claim_out_dir, run_sweep as _run

    out = claim_out_dir(output_dir, resume=resume, force=overwrite)
    rows = _run({k: list(v) for k, v in grid.items()}, out, fmu_dir=fmu_dir, workers=workers, scheduler=scheduler,
                progress=progress, resume=resume, cycles=cycles, scheme=scheme, controller=controller,
                replace=overwrite)
    units = json.loads((out / "sweep.json").read_text()).get("units", {})
    result = SweepResult(rows, list(grid), units, out)
    if plot:
        result.plot()
    return result


def run_monte_carlo(plants: int = 100, output_dir="results/montecarlo", *, seed: int = 2026,
                    scheme: str = "gauss-seidel", workers: int = 2, scheduler: str | None = None,
                    resume: bool = False, overwrite: bool = False, fmu_dir=None, progress: bool = False) -> SweepResult:
    """Run plants drawn at random, every plant parameter at once from the robustness report's
    ranges (supply pressure, discharge coefficient, bulk modulus, leakage, moving mass, gas force,
    piezo stroke and hysteresis, ...), the controller at its defaults, on a Dask cluster.

    Parameters
    ----------
    plants : int
        How many plants (at least 1).
    output_dir : str or pathlib.Path
        The run's folder: ``sweep.csv``, ``montecarlo.json`` (the statistics), ``montecarlo.png``.
    seed : int
        Seed of the draw (the same seed, the same plants).
    scheme, workers, scheduler, resume, overwrite, fmu_dir, progress
        As for :func:`run_sweep`.

    Returns
    -------
    SweepResult
        With :attr:`SweepResult.statistics`: ``error_p50``, ``error_p95``, ``error_max`` [% of
        the lift], ``landing_p50``, ``landing_p95``, ``landing_max`` [m/s], ``failed``,
        ``not_landed``, ``saturated`` (plants whose drive sat at a limit for over 0.1 ms).

    Raises
    ------
    InputError
        A number of plants or workers below 1, before any worker starts.
    camless_fmu.studies.sweep.SweepError
        As for :func:`run_sweep`.
    """
    from camless_fmu.analysis.robustness import run_monte_carlo as _run
    from camless_fmu.studies.sweep import claim_out_dir

    out = claim_out_dir(output_dir, resume=resume, force=overwrite)
    summary = _run(plants, out, fmu_dir=fmu_dir, workers=workers, scheduler=scheduler, scheme=scheme, seed=seed,
                   resume=resume, progress=progress, replace=overwrite)
    data = json.loads((out / "sweep.json").read_text())
    rows = data["rows"]
    stats = {k: v for k, v in summary.items() if k not in ("throughput", "failed_rows", "table", "errors", "landings")}
    return SweepResult(rows, list(data.get("units", {})), data.get("units", {}), out, stats)
