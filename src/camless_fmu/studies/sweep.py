"""Parameter sweeps on Dask: every grid point a full co-simulation in a worker process.

The FMUs travel to the workers as bytes (broadcast once), are unpacked once per worker into a
cache keyed by their content hash, and each worker is checked to run the same camless-fmu,
pythonfmu and fmpy as the client: a worker on another machine needs neither a shared file
system nor the project's FMU folder.

A grid is a dict ``{"component.parameter": [values...]}``; the sweep runs the cartesian product
on a ``dask.distributed`` cluster (a local cluster of worker *processes* by default: pythonfmu
FMUs share one interpreter and its lock, so threads would not run in parallel; or an existing
scheduler given by its address). A point that fails is reported with its error and does not stop
the sweep. Results: one table (``sweep.csv``) and ``sweep.json``; the plots of the error against
each swept quantity are drawn from the rows by :func:`camless_fmu.analysis.plots.plot_sweep`.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import os
import tempfile
import time as _time
from pathlib import Path

__all__ = ["run_point", "run_points", "run_sweep", "parse_grid", "fmu_bundle", "SweepError"]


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


def worker_fmu_dir(blobs: dict, digest: str, root=None) -> Path:
    """The bundle unpacked on this worker, once: ``<tmp>/camless-fmu-cache/<digest>/``."""
    folder = Path(root or tempfile.gettempdir()) / "camless-fmu-cache" / digest
    if (folder / ".complete").exists():
        return folder
    part = folder.with_name(f"{digest}.{os.getpid()}.part")
    part.mkdir(parents=True, exist_ok=True)
    for name, data in blobs.items():
        (part / name).write_bytes(data)
    (part / ".complete").write_text(digest)
    try:
        part.rename(folder)
    except OSError:      # another process of this worker machine was first: use its copy
        import shutil

        shutil.rmtree(part, ignore_errors=True)
    return folder


def versions() -> dict:
    """What a sweep needs to be the same on every worker: the build of camless-fmu (its
    ``__version__`` names the sources), pythonfmu and fmpy."""
    import fmpy
    import pythonfmu

    import camless_fmu

    return {"camless-fmu": camless_fmu.__version__, "pythonfmu": pythonfmu.__version__, "fmpy": fmpy.__version__}


def run_shipped_point(point: dict, blobs: dict, digest: str, **kw) -> dict:
    """:func:`run_point` on the shipped FMUs (unpacked once per worker)."""
    return run_point(point, str(worker_fmu_dir(blobs, digest)), **kw)

COLUMNS = ["max_position_error", "max_position_error_rel", "seating_velocity", "landed", "residual_lift", "max_velocity_error",
           "V_in_min", "V_in_max", "drive_at_extreme_time"]


def parse_grid(items) -> dict:
    """``["lift.rpm=6000,7000,8000", "controller.eta_outer=1e3:1e5:5log"]`` -> grid dict.

    A value list is comma separated, or ``start:stop:Nlog`` / ``start:stop:Nlin`` for N points.
    """
    import numpy as np

    grid = {}
    for item in items:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise ValueError(f"grid entry {item!r}: expected component.parameter=v1,v2,... or a:b:Nlog")
        key, spec = item.split("=", 1)
        if ":" in spec:
            a, b, n = spec.split(":")
            kind = "log" if n.endswith("log") else "lin"
            k = int(n.rstrip("login"))
            vals = (np.logspace(np.log10(float(a)), np.log10(float(b)), k) if kind == "log"
                    else np.linspace(float(a), float(b), k))
            grid[key] = [float(v) for v in vals]
        else:
            grid[key] = [_num(v) for v in spec.split(",")]
    return grid


def _num(v):
    v = v.strip()
    if v.lower() in ("true", "false"):
        return v.lower() == "true"
    try:
        return int(v)
    except ValueError:
        return float(v)


def run_point(point: dict, fmu_dir: str, base: dict | None = None, cycles: float = 1.0, step: float = 20e-6,
              scheme: str = "gauss-seidel", controller: str = "CascadeController") -> dict:
    """One grid point: build the system, run it, return its metrics (or its error)."""
    from camless_fmu.studies.runner import metrics, simulate_system
    from camless_fmu.cosim.system import default_system

    row = dict(point)
    t0 = _time.perf_counter()
    try:
        system = default_system(fmu_dir, controller=controller)
        for key, value in {**(base or {}), **point}.items():
            comp, name = key.split(".", 1)
            system.component(comp).parameters[name] = value
        res = simulate_system(system, step=step, scheme=scheme, cycles=cycles, raise_on_error=False)
        m = metrics(res)
        row.update({k: m.get(k) for k in COLUMNS})
        row["status"] = res.status
        row["error"] = res.message if res.status != "complete" else ""
    except Exception as e:  # noqa: BLE001 - a failed point is a row, not the end of the sweep
        row.update({k: None for k in COLUMNS})
        row["status"], row["error"] = "failed", f"{type(e).__name__}: {e}"
    row["wall_time"] = _time.perf_counter() - t0
    return row


def run_sweep(grid: dict, out_dir, fmu_dir="fmus", workers: int = 2, scheduler: str | None = None,
              progress: bool = True, **kw) -> list:
    """Run the grid on Dask; write ``sweep.csv`` and ``sweep.json`` into ``out_dir``."""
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


def run_points(points: list, out_dir, fmu_dir="fmus", workers: int = 2, scheduler: str | None = None,
               progress: bool = True, verbose: bool = False, bundle=None, **kw) -> list:
    """Run a list of points (``{"component.parameter": value}`` each, e.g. plants drawn at
    random) on Dask; rows in the order of ``points``, written to ``sweep.csv`` and ``sweep.json``.
    The cluster's own log is shown only with ``verbose`` (its warnings and errors always).
    ``bundle`` (``fmu_bundle(...)``) gives the FMUs as bytes instead of ``fmu_dir``."""
    import logging

    from dask.distributed import Client, LocalCluster, as_completed

    saved = {} if verbose else _quiet_cluster_logs()
    t_start = _time.perf_counter()

    from camless_fmu.fmi.build import ensure_fmus

    if bundle is None:
        fmu_dir = str(Path(fmu_dir).resolve())
        ensure_fmus(fmu_dir)
        bundle = fmu_bundle(fmu_dir)
    blobs, digest = bundle
    keys = list(dict.fromkeys(k for p in points for k in p))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        from camless_fmu.studies import worker_path

        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.INFO if verbose else logging.WARNING,
                               preload=[worker_path.__file__])
        client = Client(cluster)
    rows = [None] * len(points)
    try:
        n_workers = check_workers(client)
        shipped = client.scatter(blobs, broadcast=True)
        t0 = _time.perf_counter()
        futures = {client.submit(run_shipped_point, p, shipped, digest, pure=False, **kw): i
                   for i, p in enumerate(points)}
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(futures), unit="point")
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                rows[i] = fut.result()
            except Exception as e:  # noqa: BLE001 - a lost worker: report the point, go on
                rows[i] = {**points[i], "status": "failed", "error": f"{type(e).__name__}: {e}"}
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        for name, level in saved.items():
            logging.getLogger(name).setLevel(level)
    wall = _time.perf_counter() - t0
    cycles = float(kw.get("cycles", 1.0))
    done = sum(1 for r in rows if r and r.get("status") == "complete")
    throughput = dict(workers=n_workers, points=len(points), startup_time=t0 - t_start, wall_time=wall,
                      cycles_per_second_per_worker=done * cycles / wall / max(n_workers, 1) if wall > 0 else None,
                      point_time_mean=float(sum(r.get("wall_time") or 0.0 for r in rows if r) / max(len(rows), 1)))
    cols = keys + COLUMNS + ["status", "error", "wall_time"]
    with open(out / "sweep.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    (out / "sweep.json").write_text(json.dumps(dict(wall_time=wall, workers=n_workers, throughput=throughput,
                                                    fmu_bundle=digest, rows=rows), indent=2, default=str))
    run_points.last_throughput = throughput
    return rows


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
