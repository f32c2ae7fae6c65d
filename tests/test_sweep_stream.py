"""Large sweeps: points streamed to disk as they finish, a stopped sweep resumed where it stopped
(only the missing points computed, the table of an uninterrupted sweep), the throughput line and
the Monte-Carlo command."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from camless_fmu.studies.sweep import SweepError, run_sweep

#: a grid with a failing point per speed: each value within its declared range, the piezo FMU
#: refuses C_z = 1e-6 F at its first step (the coupling k^2 = D_x D_y K_x / C_z reaches 5)
GRID = {"lift.rpm": [7000.0, 7500.0, 8000.0], "piezo.C_z": [10e-6, 1e-6]}


def _records(folder):
    lines = (folder / "points.jsonl").read_text().splitlines()
    return json.loads(lines[0])["sweep"], [json.loads(x) for x in lines[1:]]


def test_a_stopped_sweep_resumed_computes_only_the_missing_points(fmu_dir, tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    rows = run_sweep(GRID, full, fmu_dir=fmu_dir, workers=2, progress=False)
    header, records = _records(full)
    assert header["points"] == 6 and sorted(r["i"] for r in records) == list(range(6))   # each point once
    assert [r["status"] for r in rows].count("failed") == 3 and all("coupling" in r["error"] for r in rows[1::2])
    assert not (full / "INCOMPLETE").exists()

    # the sweep as a kill leaves it: two points written, a third cut in the middle, no table
    part.mkdir()
    lines = (full / "points.jsonl").read_text().splitlines(keepends=True)
    (part / "points.jsonl").write_text("".join(lines[:3]) + lines[3][:40])
    kept = {json.loads(x)["i"] for x in lines[1:3]}
    resumed = run_sweep(GRID, part, fmu_dir=fmu_dir, workers=2, progress=False, resume=True)
    tp = run_sweep.last_throughput
    assert (tp["computed"], tp["resumed"]) == (4, 2)
    _, after = _records(part)
    assert [r["i"] for r in after[:2]] == sorted(kept) and {r["i"] for r in after[2:]} == set(range(6)) - kept
    assert (part / "sweep.csv").read_bytes() == (full / "sweep.csv").read_bytes()
    assert [r["status"] for r in resumed] == [r["status"] for r in rows]
    assert not (part / "INCOMPLETE").exists()

    # resumed once more: nothing left to compute, no cluster started, the same table
    run_sweep(GRID, part, fmu_dir=fmu_dir, workers=2, progress=False, resume=True)
    assert run_sweep.last_throughput["computed"] == 0
    assert (part / "sweep.csv").read_bytes() == (full / "sweep.csv").read_bytes()
    # a folder of another sweep is not resumed
    with pytest.raises(SweepError, match=r"another sweep \(the number of points, the points differ\)"):
        run_sweep({"lift.rpm": [6000.0]}, part, fmu_dir=fmu_dir, progress=False, resume=True)
    with pytest.raises(SweepError, match=r"another sweep \(the settings differ\)"):
        run_sweep(GRID, part, fmu_dir=fmu_dir, progress=False, resume=True, cycles=2.0)


@pytest.mark.slow
def test_a_killed_sweep_resumed_from_the_command_line(fmu_dir, tmp_path, capsys):
    """``camless-fmu sweep`` killed halfway (the process and its workers, SIGKILL), then the same
    command with ``--resume``: only the missing points run, and the table is the uninterrupted
    sweep's."""
    from camless_fmu.cli import main

    out = tmp_path / "killed"
    args = ["sweep", "lift.rpm=6000:8000:12lin", "--fmus", str(fmu_dir), "--workers", "1", "--batch", "1",
            "--no-progress"]
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    p = subprocess.Popen([sys.executable, "-m", "camless_fmu.cli", *args, "--out", str(out)],
                         start_new_session=True, env=dict(os.environ, TMPDIR=str(tmp)),
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 240
        while not (out / "points.jsonl").exists() or len((out / "points.jsonl").read_text().splitlines()) < 5:
            assert p.poll() is None and time.time() < deadline, "the sweep ended or did not start"
            time.sleep(0.2)
    finally:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(30)
    done = len(_records(out)[1])
    assert 4 <= done < 12 and not (out / "sweep.csv").exists() and (out / "INCOMPLETE").exists()

    assert main([*args, "--out", str(out), "--resume"]) == 0
    printed = capsys.readouterr().out
    assert f"{12 - done} points in" in printed and f"{done} points kept from the stopped run" in printed
    assert "engine cycles per second per worker" in printed and "x its stepping loop" in printed
    assert sorted(r["i"] for r in _records(out)[1]) == list(range(12))
    assert main([*args, "--out", str(tmp_path / "whole")]) == 0
    assert (out / "sweep.csv").read_bytes() == (tmp_path / "whole" / "sweep.csv").read_bytes()
    assert not (out / "INCOMPLETE").exists()
    shutil.rmtree(tmp, ignore_errors=True)


@pytest.mark.slow
def test_monte_carlo_command(fmu_dir, tmp_path, capsys):
    from camless_fmu.analysis.robustness import draw_plants
    from camless_fmu.cli import main

    out = tmp_path / "mc"
    assert main(["montecarlo", "--plants", "4", "--seed", "5", "--out", str(out), "--fmus", str(fmu_dir),
                 "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "| gauss-seidel | 4 |" in printed and "engine cycles per second per worker" in printed
    summary = json.loads((out / "montecarlo.json").read_text())
    assert summary["n"] == 4 and summary["failed"] == 0 and summary["error_p95"] < 3.0
    with open(out / "sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert [float(r["hydraulic.C_d"]) for r in table] == [p["hydraulic.C_d"] for p in draw_plants(4, seed=5)]
    assert (out / "montecarlo.png").stat().st_size > 0
