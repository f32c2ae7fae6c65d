"""What a sweep worker runs: points on the FMUs shipped to it, on FMU instances it keeps.

The FMUs reach a worker as bytes and are unpacked once per machine into a folder named by their
content hash (:func:`worker_fmu_dir`). A worker process reads the FMUs' model descriptions once
(the system of each FMU folder and controller, :func:`_system`) and keeps its FMU instances from
point to point: every point runs on this process's pool (:mod:`camless_fmu.cosim.pool`), whose
instances are reset, given the point's parameters and initialised again, with the results of new
instances to the bit. A point that fails (an FMU's discard or error, a parameter the FMU refuses,
an unknown component) is a row with its error; the instances it used are reset, or replaced
after a fatal error, before the next point runs.
"""

from __future__ import annotations

import os
import resource
import tempfile
import time as _time
from pathlib import Path

__all__ = ["COLUMNS", "worker_fmu_dir", "run_point", "run_shipped_point", "run_shipped_points", "warm_up"]

#: the figures of a point in the sweep's table (of :func:`camless_fmu.studies.metrics.metrics`)
COLUMNS = ["max_position_error", "max_position_error_rel", "seating_velocity", "landed", "residual_lift",
           "max_velocity_error", "V_in_min", "V_in_max", "drive_at_extreme_time"]

_SYSTEMS: dict = {}     # (FMU folder, controller) -> (system, its components' ports)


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


def _system(fmu_dir, controller: str):
    """A new copy of the default system on ``fmu_dir`` and its ports (read once per process)."""
    from camless_fmu.cosim.system import Component, System, default_system, fmu_ports

    key = (str(fmu_dir), controller)
    if key not in _SYSTEMS:
        system = default_system(fmu_dir, controller=controller)
        _SYSTEMS[key] = (system, {c.name: fmu_ports(c.source) for c in system.components})
    system, ports = _SYSTEMS[key]
    comps = [Component(c.name, c.source, dict(c.parameters)) for c in system.components]
    return System(system.name, comps, list(system.connections), system.start_time, system.stop_time), ports


def _rss() -> int | None:
    """Resident memory of this process [bytes] (Linux), None elsewhere."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * resource.getpagesize()
    except OSError:
        return None


def run_point(point: dict, fmu_dir: str, base: dict | None = None, cycles: float = 1.0, step: float = 20e-6,
              scheme: str = "gauss-seidel", controller: str = "CascadeController", reuse: bool = True) -> dict:
    """One point: the default system with the point's parameters (over ``base``), run, its
    metrics (or its error). The row also carries ``wall_time`` (the point on this worker),
    ``loop_time`` (its stepping loop) and ``worker_rss`` (this process's resident memory after it).
    ``reuse=False``: new FMU instances for the point, freed after it."""
    from camless_fmu.studies.runner import metrics, simulate_system

    row = dict(point)
    t0 = _time.perf_counter()
    loop = None
    try:
        system, ports = _system(fmu_dir, controller)
        for key, value in {**(base or {}), **point}.items():
            comp, name = key.split(".", 1)
            system.component(comp).parameters[name] = value
        res = simulate_system(system, step=step, scheme=scheme, cycles=cycles, raise_on_error=False,
                              reuse=reuse, ports=ports)
        loop = getattr(res, "loop_time", None)
        m = metrics(res)
        row.update({k: m.get(k) for k in COLUMNS})
        row["status"] = res.status
        row["error"] = res.message if res.status != "complete" else ""
    except Exception as e:  # noqa: BLE001 - a failed point is a row, not the end of the sweep
        row.update({k: None for k in COLUMNS})
        row["status"], row["error"] = "failed", f"{type(e).__name__}: {e}"
    row["wall_time"] = _time.perf_counter() - t0
    row["loop_time"] = loop
    row["worker_rss"] = _rss()
    return row


def run_shipped_point(point: dict, blobs: dict, digest: str, **kw) -> dict:
    """:func:`run_point` on the shipped FMUs (unpacked once per worker)."""
    return run_point(point, str(worker_fmu_dir(blobs, digest)), **kw)


def run_shipped_points(batch: list, blobs: dict, digest: str, **kw) -> list:
    """``[(index, point), ...]`` -> ``[(index, row), ...]``: a task of several points."""
    fmu_dir = str(worker_fmu_dir(blobs, digest))
    return [(i, run_point(p, fmu_dir, **kw)) for i, p in batch]


def warm_up(blobs: dict, digest: str, controller: str = "CascadeController", step: float = 20e-6,
            scheme: str = "gauss-seidel", **_) -> dict:
    """Unpack the FMUs, read their model descriptions and instantiate them on this worker (one
    step of the nominal system), so that the first point costs what every other does."""
    from camless_fmu.studies.runner import simulate_system

    t0 = _time.perf_counter()
    try:
        system, ports = _system(worker_fmu_dir(blobs, digest), controller)
        simulate_system(system, step=step, scheme=scheme, stop_time=step, raise_on_error=False, ports=ports)
        error = ""
    except Exception as e:  # noqa: BLE001 - the points report what is wrong, each in its row
        error = f"{type(e).__name__}: {e}"
    return dict(pid=os.getpid(), time=_time.perf_counter() - t0, error=error)
