"""A sweep's exit status says whether its points ran, and a sweep never replaces another by
surprise: a failed point exits 1 and is listed, ``--allow-failures`` exits 0 unless every point
failed, a misspelt name or a value outside its range is refused before any worker starts, and a
folder holding a sweep is refused unless resumed or replaced with ``--force``."""

from __future__ import annotations

import pytest

from camless_fmu.cli import main


@pytest.fixture
def no_cluster(monkeypatch):
    """Any attempt to start a Dask cluster or connect to one fails the test."""
    import dask.distributed

    def refuse(*a, **k):
        raise AssertionError("a cluster was started")

    monkeypatch.setattr(dask.distributed, "LocalCluster", refuse)
    monkeypatch.setattr(dask.distributed, "Client", refuse)


@pytest.mark.parametrize("grid,expected", [
    (["lift.rmp=7000,8000"], "component lift has no parameter 'rmp'; did you mean 'rpm'?"),
    (["lift.rpm=0,8000"], "lift.rpm = 0 1/min is outside its range [1, 20000] 1/min"),
    (["lift.rpm=7000", "piezo.start_charged=yes"], "piezo.start_charged = 'yes' is not a Boolean"),
    (["lift.rpm=fast"], "lift.rpm = 'fast' is not a number; its range is [1, 20000] 1/min"),
    (["rpm=7000"], "expected component.parameter=v1,v2,... or a:b:Nlog"),
    (["lift.rpm=1:2:0log"], "expected a:b:Nlog or a:b:Nlin"),
])
def test_a_bad_grid_is_refused_before_any_worker_starts(grid, expected, fmu_dir, tmp_path, capsys, no_cluster):
    out = tmp_path / "sweep"
    assert main(["sweep", *grid, "--fmus", str(fmu_dir), "--out", str(out), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert expected in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert not (out / "points.jsonl").exists()


@pytest.mark.parametrize("argv,expected", [
    (["sweep", "lift.rpm=7000", "--cycles", "0"], "cycles = 0 is outside its range (0, 10000] (no unit)"),
    (["sweep", "lift.rpm=7000", "--workers", "0"], "workers = 0 is outside its range [1, inf) (no unit)"),
    (["sweep", "lift.rpm=7000", "--batch", "0"], "batch = 0 is outside its range [1, inf) (no unit)"),
    (["montecarlo", "--plants", "0"], "plants = 0 is outside its range [1, inf) (no unit)"),
    (["montecarlo", "--plants", "-5"], "plants = -5 is outside its range [1, inf) (no unit)"),
    (["montecarlo", "--plants", "3", "--workers", "0"], "workers = 0 is outside its range [1, inf) (no unit)"),
])
def test_bad_settings_and_plant_counts_are_refused_too(argv, expected, fmu_dir, tmp_path, capsys, no_cluster):
    """Refused before a cluster starts and before anything is written (a folder left holding a
    sweep's files would refuse the next sweep)."""
    out = tmp_path / "out"
    assert main([*argv, "--fmus", str(fmu_dir), "--out", str(out), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert expected in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists() or not list(out.iterdir())


def test_the_api_refuses_a_count_below_one_before_a_cluster_starts(fmu_dir, tmp_path, no_cluster):
    import camless_fmu

    with pytest.raises(camless_fmu.InputError, match=r"^plants = 0 is outside its range \[1, inf\) \(no unit\)$"):
        camless_fmu.run_monte_carlo(0, tmp_path / "mc", fmu_dir=fmu_dir)
    with pytest.raises(camless_fmu.InputError, match=r"^workers = 0 is outside its range"):
        camless_fmu.run_sweep({"lift.rpm": [7000.0]}, tmp_path / "sw", workers=0, fmu_dir=fmu_dir)
    assert not list(tmp_path.iterdir())


def test_a_folder_holding_a_sweep_is_refused_without_force(fmu_dir, tmp_path, capsys, no_cluster):
    out = tmp_path / "old"
    out.mkdir()
    for name in ("sweep.csv", "points.jsonl", "error_vs_lift_rpm.png"):
        (out / name).write_text("the last sweep's\n")
    assert main(["sweep", "lift.rpm=7000,8000", "--fmus", str(fmu_dir), "--out", str(out), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert f"{out} holds a sweep already (points.jsonl, sweep.csv, error_vs_lift_rpm.png)" in err
    assert "--resume" in err and "--force" in err
    # --force with a grid that is refused: the old sweep stays as it was
    assert main(["sweep", "lift.rmp=7000", "--force", "--fmus", str(fmu_dir), "--out", str(out)]) == 1
    assert (out / "sweep.csv").read_text() == "the last sweep's\n"
    assert main(["montecarlo", "--plants", "2", "--fmus", str(fmu_dir), "--out", str(out)]) == 1
    assert "holds a sweep already" in capsys.readouterr().err


def test_the_exit_status_of_points():
    from camless_fmu.cli import _points_status

    assert _points_status(3, [], "points", allow=False) == 0
    assert _points_status(3, ["a"], "points", allow=False) == 1
    assert _points_status(3, ["a"], "points", allow=True) == 0
    assert _points_status(3, ["a", "b", "c"], "points", allow=True) == 1


@pytest.mark.slow
def test_a_failing_point_exits_1_and_is_listed(fmu_dir, tmp_path, capsys):
    """One point of two fails (its values in range, their combination refused by the piezo FMU
    at its first step: coupling k^2 = 5): exit 1 with the point and its error listed;
    ``--allow-failures`` (here on the same points, resumed: no point runs again) exits 0; a sweep
    whose every point fails exits 1 even so, and ``--force`` replaces the folder's old sweep, its
    plots included."""
    out = tmp_path / "sweep"
    args = ["sweep", "lift.rpm=8000", "piezo.C_z=1e-5,1e-6", "--fmus", str(fmu_dir), "--workers", "1",
            "--no-progress", "--out", str(out)]
    assert main(args) == 1
    captured = capsys.readouterr()
    assert "2 points, 1 failed" in captured.out
    (line,) = [ln for ln in captured.err.splitlines() if ln.startswith("  failed:")]
    assert "lift.rpm=8000.0, piezo.C_z=1e-06:" in line and "coupling" in line
    assert "error: 1 of the 2 points failed (--allow-failures: exit 0 when some fail)" in captured.err
    assert (out / "error_vs_lift_rpm.png").exists()

    assert main(args + ["--resume", "--allow-failures"]) == 0
    assert "lift.rpm=8000.0, piezo.C_z=1e-06:" in capsys.readouterr().err

    assert main(["sweep", "piezo.C_z=1e-6", "--fmus", str(fmu_dir), "--workers", "1", "--no-progress",
                 "--out", str(out), "--force", "--allow-failures"]) == 1
    assert "error: every one of the 1 points failed" in capsys.readouterr().err
    assert not (out / "error_vs_lift_rpm.png").exists() and (out / "error_vs_piezo_C_z.png").exists()
