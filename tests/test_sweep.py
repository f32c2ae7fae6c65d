"""A tiny sweep on a local Dask cluster of worker processes."""

import csv
import os

import dask.distributed  # noqa: F401 - a dependency: a broken install fails here, it is not skipped
import pytest

from camless_fmu.studies.sweep import parse_grid, run_sweep
from conftest import scratch_package


def test_parse_grid():
    g = parse_grid(["lift.rpm=6000,8000", "controller.eta_outer=1e3:1e5:3log", "controller.method=0"])
    assert g["lift.rpm"] == [6000, 8000] and g["controller.method"] == [0]
    assert g["controller.eta_outer"] == pytest.approx([1e3, 1e4, 1e5])
    with pytest.raises(ValueError, match="component.parameter"):
        parse_grid(["rpm=1"])


@pytest.mark.slow
def test_tiny_sweep_on_a_local_cluster_with_a_failing_point(fmu_dir, tmp_path):
    grid = {"lift.rpm": [7000.0, 8000.0], "piezo.C_z": [10e-6, 1e-6]}     # the second: coupling k^2 = 5
    rows = run_sweep(grid, tmp_path, fmu_dir=fmu_dir, workers=2, progress=False)
    assert len(rows) == 4
    good = [r for r in rows if r["status"] == "complete"]
    bad = [r for r in rows if r["status"] != "complete"]
    assert len(good) == 2 and len(bad) == 2
    assert all(r["max_position_error_rel"] < 0.01 for r in good)
    assert all("coupling" in r["error"] for r in bad)           # reported with its error
    with open(tmp_path / "sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert [float(r["lift.rpm"]) for r in table] == [7000.0, 7000.0, 8000.0, 8000.0]
    assert not list(tmp_path.glob("*.png"))                       # the sweep does not draw
    from camless_fmu.analysis.plots import plot_sweep

    assert plot_sweep(rows, list(grid), tmp_path) == [tmp_path / "error_vs_lift_rpm.png",
                                                      tmp_path / "error_vs_piezo_C_z.png"]
    assert all(p.stat().st_size > 0 for p in tmp_path.glob("*.png"))


@pytest.mark.slow
def test_random_plants_on_a_local_cluster_in_order_and_quietly(fmu_dir, tmp_path, caplog):
    """The Monte-Carlo path: a list of points (plants drawn at random), rows in their order,
    and none of the cluster's INFO log unless asked for."""
    import logging

    from camless_fmu.analysis.robustness import draw_plants
    from camless_fmu.studies.sweep import run_points

    plants = draw_plants(3, seed=5)
    with caplog.at_level(logging.INFO):
        rows = run_points(plants, tmp_path, fmu_dir=fmu_dir, workers=2, progress=False)
    assert [r["hydraulic.C_d"] for r in rows] == [p["hydraulic.C_d"] for p in plants]
    assert all(r["status"] == "complete" and r["max_position_error_rel"] < 0.03 for r in rows)
    assert not [r for r in caplog.records if r.name.startswith("distributed") and r.levelno < logging.WARNING]


@pytest.mark.slow
def test_a_separate_worker_runs_points_from_shipped_fmus(fmu_dir, tmp_path):
    """A scheduler and a worker started as their own processes (``dask scheduler``, ``dask
    worker``), the worker in a folder of its own; the FMUs reach it as bytes and the folder they
    came from is gone before the sweep starts."""
    import shutil
    import subprocess
    import sys
    import time

    from camless_fmu.studies.sweep import SweepError, fmu_bundle, run_points, versions

    src = tmp_path / "fmus"
    shutil.copytree(fmu_dir, src)
    bundle = fmu_bundle(src)
    shutil.rmtree(src)                        # nothing on disk for anyone to find
    port = 8786 + (os.getpid() % 500)
    wdir = tmp_path / "worker"
    wdir.mkdir()
    cache = tmp_path / "cache"
    env = {**os.environ, "TMPDIR": str(cache)}
    cache.mkdir()
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--port", str(port),
                              "--dashboard-address", ":0"], cwd=wdir, env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                               "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                               "--preload", "camless_fmu.studies.worker_path"], cwd=wdir, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        from dask.distributed import Client

        deadline = time.time() + 60
        while True:
            try:
                with Client(f"tcp://127.0.0.1:{port}", timeout=5) as c:
                    if c.scheduler_info()["workers"]:
                        break
            except OSError:
                pass
            assert time.time() < deadline, "the scheduler or the worker did not start"
            time.sleep(0.5)
        rows = run_points([{"lift.rpm": 8000.0}, {"lift.rpm": 7000.0}], tmp_path / "out",
                          scheduler=f"tcp://127.0.0.1:{port}", progress=False, bundle=bundle)
        assert [r["status"] for r in rows] == ["complete", "complete"], rows
        assert all(r["max_position_error_rel"] < 0.005 for r in rows)
        unpacked = list((cache / "camless-fmu-cache").iterdir())
        assert [p.name for p in unpacked] == [bundle[1]]          # once, by content hash
        assert sorted(p.name for p in unpacked[0].glob("*.fmu")) == sorted(bundle[0])
        # a worker with other versions than the client is named, with what differs
        from camless_fmu.studies.sweep import check_workers

        with Client(f"tcp://127.0.0.1:{port}") as c:
            assert check_workers(c) == 1
            with pytest.raises(SweepError, match=r"tcp://127\.0\.0\.1:\d+: pythonfmu \S+ \(here 0\.0\.1\)"):
                check_workers(c, mine={**versions(), "pythonfmu": "0.0.1"})
        # a worker of another build: the same release and dependencies, one comment more in the
        # sources; it is refused by name, and so is the sweep, before any point runs
        other = scratch_package(tmp_path / "other", [("physics/sizing.py", "from __future__ import annotations\n",
                                                      "from __future__ import annotations\n\n# an edit\n")])
        stranger = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                                     "--nworkers", "1", "--nthreads", "1", "--no-dashboard", "--name", "stranger",
                                     "--preload", "camless_fmu.studies.worker_path"], cwd=wdir,
                                    env={**env, "PYTHONPATH": str(other)},
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        with Client(f"tcp://127.0.0.1:{port}") as c:
            c.wait_for_workers(2, timeout=60)
            builds = c.run(versions)
            theirs = {v["camless-fmu"] for v in builds.values()} - {versions()["camless-fmu"]}
            assert len(builds) == 2 and len(theirs) == 1
            with pytest.raises(SweepError) as e:
                check_workers(c)
            (line,) = [ln for ln in str(e.value).splitlines() if "camless-fmu" in ln]
            assert f"camless-fmu {theirs.pop()} (here {versions()['camless-fmu']})" in line
        with pytest.raises(SweepError, match="another build"):
            run_points([{"lift.rpm": 8000.0}], tmp_path / "refused", scheduler=f"tcp://127.0.0.1:{port}",
                       progress=False, bundle=bundle)
        assert not (tmp_path / "refused" / "sweep.csv").exists()
    finally:
        for p in [worker, sched] + ([stranger] if "stranger" in locals() else []):
            p.terminate()
        for p in [worker, sched] + ([stranger] if "stranger" in locals() else []):
            p.wait(30)
