"""A tiny sweep on a local Dask cluster of worker processes."""

import csv

import pytest

from camless_fmu.cosim.sweep import parse_grid, run_sweep

pytest.importorskip("dask.distributed")


def test_parse_grid():
    g = parse_grid(["lift.rpm=6000,8000", "controller.eta_outer=1e3:1e5:3log", "controller.method=0"])
    assert g["lift.rpm"] == [6000, 8000] and g["controller.method"] == [0]
    assert g["controller.eta_outer"] == pytest.approx([1e3, 1e4, 1e5])
    with pytest.raises(ValueError, match="component.parameter"):
        parse_grid(["rpm=1"])


def test_tiny_sweep_on_a_local_cluster_with_a_failing_point(fmu_dir, tmp_path):
    grid = {"lift.rpm": [7000.0, 8000.0], "controller.model.K_q": [3.2749405, -1.0]}
    rows = run_sweep(grid, tmp_path, fmu_dir=fmu_dir, workers=2, progress=False)
    assert len(rows) == 4
    good = [r for r in rows if r["status"] == "complete"]
    bad = [r for r in rows if r["status"] != "complete"]
    assert len(good) == 2 and len(bad) == 2
    assert all(r["max_position_error_rel"] < 0.01 for r in good)
    assert all("model.K_q" in r["error"] for r in bad)          # reported with its error
    with open(tmp_path / "sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert [float(r["lift.rpm"]) for r in table] == [7000.0, 7000.0, 8000.0, 8000.0]
    assert (tmp_path / "error_vs_lift_rpm.png").exists()


def test_random_plants_on_a_local_cluster_in_order_and_quietly(fmu_dir, tmp_path, caplog):
    """The Monte-Carlo path: a list of points (plants drawn at random), rows in their order,
    and none of the cluster's INFO log unless asked for."""
    import logging

    from camless_fmu.analysis.robustness import draw_plants
    from camless_fmu.cosim.sweep import run_points

    plants = draw_plants(3, seed=5)
    with caplog.at_level(logging.INFO):
        rows = run_points(plants, tmp_path, fmu_dir=fmu_dir, workers=2, progress=False)
    assert [r["hydraulic.C_d"] for r in rows] == [p["hydraulic.C_d"] for p in plants]
    assert all(r["status"] == "complete" and r["max_position_error_rel"] < 0.03 for r in rows)
    assert not [r for r in caplog.records if r.name.startswith("distributed") and r.levelno < logging.WARNING]
