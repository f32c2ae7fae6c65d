"""tools/fmucheck.sh with a stand-in for the FMU Compliance Checker: the FMUs' folder given as a
relative path reaches the checker as an absolute one (the checker runs in a scratch folder), each
FMU gets its line, and a checker that fails, or a folder without FMUs, fails the script."""

import os
import stat
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "tools" / "fmucheck.sh"

CHECKER = """#!/usr/bin/env bash
# a stand-in: fails unless given an absolute path to an existing file
case "$1" in /*) ;; *) echo "[FATAL][FMUCHK] not absolute: $1" >&2; exit 2;; esac
[ -f "$1" ] || { echo "[FATAL][FMUCHK] Cannot open FMU file" >&2; exit 1; }
printf 'time,x\\n0,1\\n1,2\\n'
printf '\\t%s Warning(s)\\n\\t0 Error(s)\\n' "${WARN:-0}" >&2
[ "${WARN:-0}" = 0 ] || echo "[WARNING][FMUCHK] a stand-in warning" >&2
exit "${RC:-0}"
"""


@pytest.fixture
def checker(tmp_path):
    path = tmp_path / "fmuCheck"
    path.write_text(CHECKER)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    (tmp_path / "fmus").mkdir()
    for name in ("A.fmu", "B.fmu"):
        (tmp_path / "fmus" / name).write_bytes(b"PK")
    return path


def run(tmp_path, checker, folder="fmus", **env):
    out = tmp_path / "out.txt"
    r = subprocess.run(["bash", str(SCRIPT), folder, str(out)], cwd=tmp_path, capture_output=True, text=True,
                       env=dict(os.environ, FMUCHECK=str(checker), **env), timeout=60)
    return r, out.read_text() if out.exists() else ""


def test_each_fmu_of_a_relative_folder_is_checked(tmp_path, checker):
    r, text = run(tmp_path, checker)
    assert r.returncode == 0, r.stderr
    assert "A.fmu: exit 0, 0 Warning(s); 0 Error(s); 2 result rows" in text
    assert "B.fmu: exit 0, 0 Warning(s); 0 Error(s); 2 result rows" in text
    assert "FATAL" not in text


def test_a_failing_checker_fails_the_script_and_its_messages_are_kept(tmp_path, checker):
    r, text = run(tmp_path, checker, RC="1", WARN="1")
    assert r.returncode == 1
    assert "A.fmu: exit 1, 1 Warning(s); 0 Error(s);" in text and "[WARNING][FMUCHK] a stand-in warning" in text


def test_a_folder_without_fmus_is_an_error(tmp_path, checker):
    (tmp_path / "empty").mkdir()
    r, _ = run(tmp_path, checker, folder="empty")
    assert r.returncode == 1 and "no .fmu in empty" in r.stderr
