"""The FMUs in the reference tools of the FMI community, where this machine has them.

* fmusim, the Modelica Association's reference importer (Reference-FMUs v0.0.39, FMI 2.0 and
  3.0, built from its sources): every FMI 2.0 and 3.0 FMU with its default experiment, in a
  process without ``LD_PRELOAD``: exit 0, one row per 20 us, and the FMI 3.0 FMU's results those
  of its FMI 2.0 twin.
* the FMU Compliance Checker's default run (``tools/fmucheck.sh``): no warning, no error.

Neither tool is part of this project or installable from a package index: set ``FMUSIM`` and
``FMUCHECK`` to the binaries (or put ``fmusim`` on PATH); without them these tests skip. Their
last runs are recorded, by ``tools/fmusim.sh`` and ``tools/fmucheck.sh``, in
``docs/results/fmusim.txt`` and ``docs/results/fmucheck.txt``; those records are checked here on
every machine: each FMU has its line, and each line is clean.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import hostkit
from camless_fmu.fmi.registry import SPECS

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
FMUSIM = os.environ.get("FMUSIM") or shutil.which("fmusim")
FMUCHECK = os.environ.get("FMUCHECK")
RESULTS = ROOT / "docs" / "results"


def _recorded(name: str) -> dict:
    """``{FMU name: its line}`` of a record in docs/results."""
    lines = (RESULTS / name).read_text().splitlines()
    return {line.split(".fmu:")[0]: line for line in lines if ".fmu:" in line}


def test_the_recorded_fmusim_run_is_clean_for_every_fmu_of_both_versions():
    text = (RESULTS / "fmusim.txt").read_text()
    runs = _recorded("fmusim.txt")
    assert sorted(runs) == sorted(SPECS)
    clean = ": FMI 2.0 exit 0, 751 result rows; FMI 3.0 exit 0, 751 result rows; FMI 3.0 result identical"
    assert all(line.endswith(clean) for line in runs.values()), runs
    assert "no LD_PRELOAD, PYTHONHOME, PYTHONPATH or CAMLESS_FMU_PYTHON" in text


def test_the_recorded_compliance_check_is_clean_for_every_fmu():
    text = (RESULTS / "fmucheck.txt").read_text()
    runs = _recorded("fmucheck.txt")
    assert sorted(runs) == sorted(SPECS)
    assert all(line.endswith(": exit 0, 0 Warning(s); 0 Error(s); 500 result rows") for line in runs.values()), runs
    assert "[WARNING]" not in text and "[ERROR]" not in text and "[FATAL]" not in text


def _fmusim(fmu: Path, out: Path):
    p = subprocess.run([FMUSIM, "--interface-type", "cs", "--output-file", str(out), str(fmu)], capture_output=True,
                       text=True, timeout=600, env=hostkit.clean_env(), cwd=out.parent)
    assert p.returncode == 0, (fmu.name, p.returncode, (p.stdout + p.stderr)[-2000:])
    return np.genfromtxt(out, delimiter=",", names=True)


@pytest.mark.skipif(FMUSIM is None, reason="fmusim not found: set FMUSIM to a fmusim of Reference-FMUs v0.0.39 (its last run: docs/results/fmusim.txt)")
@pytest.mark.parametrize("name", list(SPECS))
def test_fmusim_runs_each_fmi2_and_fmi3_fmu_with_its_default_experiment(fmu_dir, fmu3_dir, tmp_path, name):
    r2 = _fmusim(fmu_dir / f"{name}.fmu", tmp_path / "fmi2.csv")
    r3 = _fmusim(fmu3_dir / f"{name}.fmu", tmp_path / "fmi3.csv")
    assert len(r2) == 751 and r2["time"][-1] == pytest.approx(0.015)   # 0.015 s at 20 us
    assert r2.dtype.names == r3.dtype.names
    for k in r2.dtype.names:
        assert np.array_equal(r2[k], r3[k]), k


@pytest.mark.skipif(FMUCHECK is None, reason="FMUCHECK not set: the FMU Compliance Checker's binary (its last run: docs/results/fmucheck.txt)")
def test_the_compliance_checker_finds_nothing(fmu_dir, tmp_path):
    out = tmp_path / "fmucheck.txt"
    p = subprocess.run(["bash", str(ROOT / "tools" / "fmucheck.sh"), str(fmu_dir), str(out)], capture_output=True,
                       text=True, timeout=1800, env=hostkit.clean_env(FMUCHECK=FMUCHECK))
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    lines = [line for line in out.read_text().splitlines() if line.endswith("result rows")]
    assert len(lines) == len(SPECS)
    assert all(", 0 Warning(s); 0 Error(s);" in line for line in lines), lines
    assert "[ERROR]" not in out.read_text() and "[FATAL]" not in out.read_text()
