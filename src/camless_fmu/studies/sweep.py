"""Parameter sweeps on Dask: every point a full co-simulation in a worker process.

The FMUs travel to the workers as bytes (broadcast once), are unpacked once per worker into a
cache keyed by their content hash, and each worker is checked to run the same camless-fmu,
pythonfmu and fmpy as the client: a worker on another machine needs neither a shared file
system nor the project's FMU folder. Each worker loads and instantiates the FMUs once, before
the points start, and keeps its instances from point to point (reset between points, the results
of new instances to the bit: :mod:`camless_fmu.studies.sweep_points`).

A grid is a dict ``{"component.parameter": [values...]}``; the sweep runs the cartesian product
on a ``dask.distributed`` cluster (a local cluster of worker *processes* by default: pythonfmu
FMUs share one interpreter and its lock, so threads would not run in parallel; or an existing
scheduler given by its address), a few points per task, a bounded number of tasks in flight. A
point that fails is a row with its error and does not stop the sweep. Every point is written to
disk as it finishes, and a stopped sweep is resumed where it stopped
(:mod:`camless_fmu.studies.sweep_store`). Results: one table (``sweep.csv``) and ``sweep.json``;
the plots of the error against each swept quantity are drawn from the rows by
:func:`camless_fmu.analysis.plots.plot_sweep`.

Every point's parameter names and values are checked against the FMUs' declarations before the
cluster starts (:func:`check_points`): a misspelt name or a value outside its range refuses the
sweep with one line. :func:`claim_out_dir` refuses a folder that holds another sweep unless it is
resumed or replaced.
"""

from __future__ import annotations


import hashlib
import itertools
import json
import time as _time
from pathlib import Path

from camless_fmu.studies.checks import Declaration, check_value
from camless_fmu.studies.paths import default_fmu_dir
from camless_fmu.studies.sweep_points import COLUMNS, run_point, run_shipped_point, worker_fmu_dir

__all__ = ["run_point", "run_points", "run_sweep", "parse_grid", "fmu_bundle", "failures", "SweepError", "COLUMNS",
           "run_shipped_point", "worker_fmu_dir", "throughput_line", "check_points", "claim_out_dir", "SWEEP_FILES",
           "CLUSTER"]


class SweepError(RuntimeError):
    """A sweep that cannot start (e.g. a worker with other versions), with the reason."""


def fmu_bundle(fmu_dir) -> tuple[dict, str]:
    """The FMUs of a folder as ``{file name: bytes}`` and the SHA-256 of the whole set."""
    blobs = {p.name: p.read_bytes() for p in sorted(Path(fmu_dir).glob("*.fmu"))}
    if not blobs:
        raise SweepError(f"no FMUs in {fmu_dir}")
    h = hashlib.sha256()
    for name, data in blobs.items():
        h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    return blobs, h.hexdigest()


def versions() -> dict:
    """What a sweep needs to be the same on every worker: the build of camless-fmu (its
    ``__version__`` names the sources), pythonfmu and fmpy."""
    import fmpy
    import pythonfmu

    import camless_fmu

    return {"camless-fmu": camless_fmu.__version__, "pythonfmu": pythonfmu.__version__, "fmpy": fmpy.__version__}


def parse_grid(items) -> dict:
    """``["lift.rpm=6000,7000,8000", "controller.eta_outer=1e3:1e5:5log"]`` -> grid dict.

    A value list is comma separated, or ``start:stop:Nlog`` / ``start:stop:Nlin`` for N points
    (a value that is not a number stays text, for :func:`check_points` to name).
    """
    import numpy as np

    from camless_fmu.studies.checks import InputError

    grid = {}
    for item in items:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise InputError(f"grid entry {item!r}: expected component.parameter=v1,v2,... or a:b:Nlog")
        key, spec = item.split("=", 1)
        if ":" in spec:
            try:
                a, b, n = spec.split(":")
                kind = "log" if n.endswith("log") else "lin"
                k = int(n.removesuffix(kind))
                lo, hi = float(a), float(b)
                if k < 1 or (kind == "log" and min(lo, hi) <= 0):
                    raise ValueError
            except ValueError:
                raise InputError(f"grid entry {item!r}: expected a:b:Nlog or a:b:Nlin (N at least 1, a and b "
                                 f"positive for log)") from None
            vals = np.logspace(np.log10(lo), np.log10(hi), k) if kind == "log" else np.linspace(lo, hi, k)
            grid[key] = [float(v) for v in vals]
        else:
            grid[key] = [_num(v) for v in spec.split(",")]
    return grid


def _num(v):
    v = v.strip()
    if v.lower() in ("true", "false"):
        return v.lower() == "true"
    for kind in (int, float):
        try:
            return kind(v)
        except ValueError:
            pass
    return v


#: the numbers of a sweep's cluster, with their ranges (checked before it starts)
CLUSTER = {"workers": Declaration("workers", "Integer", "", 1, None, description="worker processes of a local cluster"),
           "batch": Declaration("batch", "Integer", "", 1, None, description="points per task")}

#: the files a sweep or a Monte-Carlo run writes into its folder (and the plots drawn there)
SWEEP_FILES = ("points.jsonl", "sweep.csv", "sweep.json", "INCOMPLETE", "montecarlo.json", "montecarlo.png")


def claim_out_dir(out_dir, resume: bool = False, force: bool = False, remove: bool = False) -> Path:
    """The folder of a new sweep: refused (:class:`SweepError`) when it holds a sweep's files
    already, unless the sweep is resumed (``resume``) or replaced (``force``; ``remove``: the old
    sweep's files and plots are removed now, as :func:`run_points` does once the new points are
    checked)."""
    out = Path(out_dir)
    held = [n for n in SWEEP_FILES if (out / n).exists()] + sorted(p.name for p in out.glob("error_vs_*.png"))
    if held and not resume:
        if not force:
            raise SweepError(f"{out} holds a sweep already ({', '.join(held)}): resume it (--resume), replace it "
                             f"(--force) or give another folder (--out)")
        for name in held if remove else ():
            (out / name).unlink()
    return out


def check_points(points: list, fmu_dir, controller: str = "CascadeController", base: dict | None = None,
                 settings: dict | None = None) -> dict:
    """Check every point's names and values (and ``base``) against the declarations of the
    default system's FMUs in ``fmu_dir``, and the run ``settings`` (``cycles``, ``step`` [s],
    ``scheme``), before anything runs; returns the points as the FMUs take their values and
    ``{key: Declaration}`` of the keys. Raises :class:`~camless_fmu.studies.checks.InputError`
    (one line) for the first that is not."""
    from camless_fmu.cosim.result import SCHEMES
    from camless_fmu.cosim.system import default_system, fmu_ports
    from camless_fmu.studies.checks import InputError, check_parameters, check_value, declarations, split_key
    from camless_fmu.studies.scenario import SETTINGS

    for k, v in (settings or {}).items():
        if k in ("cycles", "step"):
            check_value(SETTINGS[k], v)
        elif k == "scheme" and v not in SCHEMES:
            raise InputError(f"scheme = {v!r} is not one of {', '.join(SCHEMES)}")
    if not points:
        raise InputError("no points to run")

    system = default_system(fmu_dir, controller=controller)
    ports = {c.name: fmu_ports(c.source) for c in system.components}
    check_parameters(dict(base or {}), ports)
    checked = [check_parameters(p, ports) for p in points]
    keys = dict.fromkeys(k for p in points for k in p)
    decl = {}
    for k in keys:
        comp, name = split_key(k)
        decl[k] = declarations(comp, ports[comp])[name]
    return dict(points=checked, declarations=decl)


def run_sweep(grid: dict, out_dir, fmu_dir=None, workers: int = 2, scheduler: str | None = None,
              progress: bool = True, **kw) -> list:
    """Run the grid on Dask; write ``sweep.csv`` and ``sweep.json`` into ``out_dir`` (the grid, its
    units and the rows; see :func:`run_points`)."""
    keys = list(grid)
    points = [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]
    rows = run_points(points, out_dir, fmu_dir, workers, scheduler, progress, **kw)
    run_sweep.last_throughput = run_points.last_throughput
    out = Path(out_dir)
    data = json.loads((out / "sweep.json").read_text())
    (out / "sweep.json").write_text(json.dumps(dict(grid=grid, **data), indent=2, default=str))
    return rows


def _quiet_cluster_logs():
    """Raise every ``distributed`` logger to WARNING (importing dask.distributed sets them to
    INFO from its own configuration); returns what to restore."""
    import logging

    names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    saved = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.WARNING)
    return saved


#: entries the local cluster's workers keep of their task transitions (measured: 3 MB of growth
#: over 600 points with 10, 6.5-8.5 MB with 100 to the default 10,000)
WORKER_LOG_LENGTH = 10


def _batch_size(n: int, workers: int) -> int:
    """Points per task: tasks enough to keep every worker busy to the end and the table streamed
    often, few enough that the scheduler's cost per task stays small against the points'."""
    return max(1, min(8, n // (8 * max(workers, 1))))


def run_points(points: list, out_dir, fmu_dir=None, workers: int = 2, scheduler: str | None = None,
               progress: bool = True, verbose: bool = False, bundle=None, resume: bool = False,
               batch: int | None = None, replace: bool = False, **kw) -> list:
    """Run a list of points (``{"component.parameter": value}`` each, e.g. plants drawn at
    random) on Dask; rows in the order of ``points``.

    Each point is written to ``out_dir/points.jsonl`` as it finishes, and ``sweep.csv`` and
    ``sweep.json`` at the end (:class:`~camless_fmu.studies.sweep_store.SweepStore`; also when the
    sweep is stopped, with a file ``INCOMPLETE``). ``resume``: keep the points a stopped sweep
    of the same points, settings and FMUs finished in ``out_dir``, and compute the others only.
    ``batch``: points per task (default: :func:`_batch_size`). ``replace``: remove the files and
    plots of another sweep in ``out_dir`` once the points are checked (:func:`claim_out_dir`).
    The cluster's own log is shown only with ``verbose`` (its warnings and errors always).
    ``bundle`` (``fmu_bundle(...)``) gives the FMUs as bytes instead of ``fmu_dir``. ``kw``: the
    settings of every point (:func:`~camless_fmu.studies.sweep_points.run_point`). Nothing is
    written and no cluster starts before the points, ``workers`` and ``batch`` are checked."""
    import logging

    from dask.distributed import as_completed

    from camless_fmu.studies.sweep_points import run_shipped_points, warm_up

    t_start = _time.perf_counter()
    if not scheduler:
        workers = check_value(CLUSTER["workers"], workers)
    if batch is not None:
        batch = check_value(CLUSTER["batch"], batch)
    points, units, (blobs, digest), store, done = _open_store(points, out_dir, fmu_dir, bundle, resume, replace, kw)
    rows = [done.get(i) for i in range(len(points))]
    todo = [i for i in range(len(points)) if rows[i] is None]
    saved = {} if verbose else _quiet_cluster_logs()
    cluster = client = None
    n_workers, t0, computed = 0, None, []
    try:
        if todo:
            client, cluster = _start_client(scheduler, workers, verbose)
            n_workers = check_workers(client)
            shipped = client.scatter(blobs, broadcast=True)
            # every worker unpacks and instantiates the FMUs before the clock of the points starts
            client.gather([client.submit(warm_up, shipped, digest, workers=[w], allow_other_workers=False,
                                         pure=False, **kw) for w in client.scheduler_info()["workers"]])
        t0 = _time.perf_counter()
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(points), initial=len(points) - len(todo), unit="point", dynamic_ncols=True,
                       bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_noinv_fmt}]")
        size = batch or _batch_size(len(todo), n_workers)
        batches = iter([todo[j:j + size] for j in range(0, len(todo), size)])
        pending, running = {}, as_completed([]) if todo else ()

        def submit_next():
            b = next(batches, None)
            if b is not None:
                fut = client.submit(run_shipped_points, [(i, points[i]) for i in b], shipped, digest,
                                    pure=False, **kw)
                pending[fut] = b
                running.add(fut)

        for _ in range(2 * max(n_workers, 1)):    # one task running and one waiting per worker
            submit_next()
        for fut in running:
            b = pending.pop(fut)
            try:
                got = fut.result()
            except Exception as e:  # noqa: BLE001 - a lost worker: report its points, go on
                got = [(i, {**points[i], "status": "failed", "error": f"{type(e).__name__}: {e}"}) for i in b]
            for i, row in got:
                rows[i] = store.add(i, row)
                computed.append(rows[i])
            if bar is not None:
                bar.update(len(got))
            submit_next()
        if bar is not None:
            bar.close()
    finally:
        wall = _time.perf_counter() - t0 if t0 is not None else 0.0
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        for name, level in saved.items():
            logging.getLogger(name).setLevel(level)
        throughput = _throughput(computed, len(points), n_workers, (t0 or t_start) - t_start, wall,
                                 float(kw.get("cycles", 1.0)))
        run_points.last_throughput = throughput
        if t0 is not None:      # refused before any point ran (the workers' check): no table
            store.finish(rows, dict(wall_time=wall, workers=n_workers, throughput=throughput, units=units))
    return rows


def _open_store(points: list, out_dir, fmu_dir, bundle, resume: bool, replace: bool, kw: dict):
    """What :func:`run_points` runs, checked before any cluster starts: the FMUs built in
    ``fmu_dir`` (or given as ``bundle``), every point checked against their declarations, another
    sweep's files removed (``replace``) and the store opened (``resume``: with the points a
    stopped run finished). Returns the checked points, the unit of each key, the bundle, the store
    and the finished rows by index."""
    from camless_fmu.fmi.build import ensure_fmus
    from camless_fmu.studies.sweep_store import StoreMismatch, SweepStore

    if bundle is None:
        fmu_dir = str(Path(default_fmu_dir() if fmu_dir is None else fmu_dir).resolve())
        ensure_fmus(fmu_dir)
        bundle = fmu_bundle(fmu_dir)
    else:
        fmu_dir = worker_fmu_dir(*bundle)
    checked = check_points(points, fmu_dir, kw.get("controller", "CascadeController"), kw.get("base"), kw)
    if replace:
        claim_out_dir(out_dir, resume, force=True, remove=True)
    store = SweepStore(out_dir, checked["points"], settings=kw, fmu_bundle=bundle[1])
    try:
        done = store.open(resume)
    except StoreMismatch as e:
        raise SweepError(str(e)) from None
    units = {k: d.unit for k, d in checked["declarations"].items()}
    return checked["points"], units, bundle, store, done


def _start_client(scheduler: str | None, workers: int, verbose: bool):
    """``(client, cluster)``: a client of the cluster at ``scheduler`` (``cluster`` None), or of a
    new local cluster of ``workers`` processes."""
    import logging

    import dask
    from dask.distributed import Client, LocalCluster

    from camless_fmu.studies import worker_path

    if scheduler:
        return Client(scheduler), None
    # a worker's logs of its task transitions (10,000 entries by default, each holding the task's
    # data) grow by about 10 kB a point until full: they read as a leak
    with dask.config.set({"distributed.admin.low-level-log-length": WORKER_LOG_LENGTH,
                          "distributed.admin.log-length": WORKER_LOG_LENGTH}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.INFO if verbose else logging.WARNING,
                               preload=[worker_path.__file__])
    try:
        return Client(cluster), cluster
    except BaseException:
        cluster.close()
        raise


def _throughput(computed: list, n_points: int, workers: int, startup: float, wall: float, cycles: float) -> dict:
    """What the points of this run cost: engine cycles per second per worker (of the points that
    completed), points per second, and per point on a worker its time and its stepping loop."""
    ok = [r for r in computed if r.get("status") == "complete"]
    mean = lambda xs: float(sum(xs) / len(xs)) if xs else None  # noqa: E731
    per_worker = wall * workers / len(computed) if computed and wall > 0 else None
    loop = mean([r["loop_time"] for r in ok if r.get("loop_time")])
    return dict(workers=workers, points=n_points, computed=len(computed), resumed=n_points - len(computed),
                startup_time=startup, wall_time=wall,
                cycles_per_second_per_worker=len(ok) * cycles / wall / workers if wall > 0 and workers else None,
                points_per_second=len(computed) / wall if wall > 0 else None,
                point_time_mean=mean([r.get("wall_time") or 0.0 for r in computed]),
                point_time_per_worker=per_worker, loop_time_mean=loop,
                per_point_over_loop=per_worker / loop if per_worker and loop else None)


def throughput_line(tp: dict) -> str | None:
    """The sweep's throughput: engine cycles per second per worker, points per second, start-up;
    per point and worker its time against its stepping loop (the cost of one co-simulation)."""
    if not tp.get("cycles_per_second_per_worker"):
        return None
    line = (f"{tp['workers']} workers: {tp['cycles_per_second_per_worker']:.2f} engine cycles per second per worker, "
            f"{tp['points_per_second']:.2f} points per second ({tp['computed']} points in {tp['wall_time']:.1f} s "
            f"after {tp['startup_time']:.1f} s to start the cluster, ship the FMUs and instantiate them on every worker")
    if tp.get("resumed"):
        line += f"; {tp['resumed']} points kept from the stopped run"
    line += ")"
    if tp.get("per_point_over_loop"):
        line += (f"; a point takes {1e3 * tp['point_time_per_worker']:.1f} ms of a worker, "
                 f"{tp['per_point_over_loop']:.2f}x its stepping loop ({1e3 * tp['loop_time_mean']:.1f} ms)")
    return line


def check_workers(client, mine: dict | None = None) -> int:
    """The number of workers; :class:`SweepError` naming each worker whose versions differ from
    ``mine`` (default: this client's)."""
    mine = mine or versions()
    theirs = client.run(versions)
    if not theirs:
        raise SweepError("the scheduler has no workers")
    bad = {w: v for w, v in theirs.items() if v != mine}
    if bad:
        lines = [f"{w}: {', '.join(f'{k} {v[k]} (here {mine[k]})' for k in mine if v.get(k) != mine[k])}"
                 for w, v in bad.items()]
        raise SweepError("workers with another build or other versions than this client:\n  " + "\n  ".join(lines))
    return len(theirs)


def failures(n: int, failed: list, what: str, allow: bool) -> tuple[str, int]:
    """What a sweep or a Monte-Carlo run of ``n`` points with the failures ``failed`` (one line
    each) says, and its exit status: 1 when every point failed, or some did without
    ``allow`` (``--allow-failures``); each failure listed, the first twenty."""
    more = [f"  ... and {len(failed) - 20} more (the table lists them all)"] if len(failed) > 20 else []
    lines = [f"  failed: {line}" for line in failed[:20]] + more
    if failed and (len(failed) == n or not allow):
        lines.append(f"error: {'every one' if len(failed) == n else len(failed)} of the {n} {what} failed"
                     + ("" if len(failed) == n else " (--allow-failures: exit 0 when some fail)"))
        return "\n".join(lines) + "\n", 1
    return "\n".join(lines) + ("\n" if lines else ""), 0
