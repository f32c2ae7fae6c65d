"""The five-FMU actuator in the hosts this machine can be: fmpy on every Python from 3.10 to 3.13
it has, and a plain C host, on this machine and on a view of it without libpython3.11.

Each host runs one engine cycle at 8000 rpm (0.015 s, 20 us, this project's Jacobi scheme, the
FMUs only: ``tests/hosts/fmpy_cosim.py`` imports fmpy and nothing of this project, and
``tests/c/fmi2_cosim.c`` knows nothing of Python) and its figures must lie within the bands of
the pinned hosted Jacobi loop (``tests/golden.py``, ``hosted-jacobi``). The FMUs carry their step
path compiled for CPython 3.11 and as Python: 3.11 runs the compiled modules, every other version
the ``.py`` files; both give figures within the bands, and on 3.11 the two paths agree within
them too.

The view without libpython3.11 is a private mount namespace (``unshare -m``, as root) in which
every libpython3.11 file of the machine is an empty file: a machine with Python 3.10, 3.12 or 3.13
only. The FMUs were built with 3.11; there they run on the Python the host brings (fmpy) or the
first ``python3`` on PATH (the C host).
"""

from __future__ import annotations

import json
import os
import re
import subprocess

import numpy as np
import pytest

import golden
import hostkit

pytestmark = pytest.mark.slow

PYTHONS = hostkit.interpreters()
MINORS = ["3.10", "3.11", "3.12", "3.13"]
#: the system's own python3 as a host of its own (Debian's 3.11 here: another build of 3.11)
SYSTEM = "/usr/bin/python3"
SCRIPT = hostkit.TESTS / "hosts" / "fmpy_cosim.py"
#: the figures of each run, for the comparison of the two step paths
RUNS: dict = {}


@pytest.fixture(scope="module")
def plan(fmu_dir, tmp_path_factory):
    return hostkit.jacobi_plan(fmu_dir, tmp_path_factory.mktemp("matrix"))


@pytest.fixture(scope="module")
def cosim(tmp_path_factory):
    return hostkit.compile_c("fmi2_cosim", tmp_path_factory.mktemp("c"))


def _python(minor):
    if minor not in PYTHONS:
        pytest.skip(f"no Python {minor} on this machine (found {', '.join(PYTHONS) or 'none'})")
    return hostkit.host_python(PYTHONS[minor])


@pytest.fixture(scope="module")
def no_311(tmp_path_factory):
    """The libpython3.11 files to hide, once checked to be empty inside the view."""
    why = hostkit.unshare_reason()
    if why:
        pytest.skip(why)
    files = hostkit.libpython_files(11)
    assert files, "no libpython3.11 on this machine: nothing to hide"
    empty = tmp_path_factory.mktemp("view") / "empty"
    check = ["sh", "-c", 'for f; do test ! -s "$f" || { echo "$f"; exit 1; }; done', "sh", *files]
    p = hostkit.without(files, check, empty, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, (p.stdout, p.stderr)
    return files, empty


def _run_fmpy(python, plan, out, view=None, **env):
    cmd = [str(python), str(SCRIPT), str(plan["json"]), str(out)]
    kw = dict(capture_output=True, text=True, timeout=600, env=hostkit.clean_env(**env))
    p = hostkit.without(*view[:1], cmd, view[1], **kw) if view else subprocess.run(cmd, **kw)
    assert p.returncode == 0, p.stderr[-3000:]
    return p.stdout.strip().splitlines()[-1]


def test_the_machine_offers_three_minor_versions():
    """The matrix needs at least three of 3.10-3.13 (this machine: pyenv's and the system's)."""
    if len(PYTHONS) < 3:
        pytest.skip(f"only {', '.join(PYTHONS) or 'no'} Python 3.10-3.13 here; the matrix needs three")
    assert set(PYTHONS) <= set(MINORS)


@pytest.mark.parametrize("minor", MINORS + ["system"])
def test_fmpy_host_runs_the_actuator_within_the_golden_bands(minor, plan, tmp_path):
    if minor == "system":
        version = hostkit.python_version(SYSTEM) if os.path.exists(SYSTEM) else None
        if not version or not 10 <= version[1] <= 13:
            pytest.skip(f"{SYSTEM} is not a Python 3.10-3.13")
        minor, python = f"3.{version[1]}", hostkit.host_python(SYSTEM)
    else:
        python = _python(minor)
    said = _run_fmpy(python, plan, tmp_path / "out.csv")
    assert said.startswith(f"Python {minor}.")
    assert said.endswith("step path " + ("compiled" if minor == "3.11" else "python")), said
    signals = hostkit.read_signals(tmp_path / "out.csv")
    RUNS.setdefault(("fmpy", minor), signals)
    assert hostkit.golden_misses(signals) == {}, (said, hostkit.numpy_version(python))


def test_the_python_step_path_agrees_with_the_compiled_one_within_the_bands(plan, tmp_path):
    """On 3.11, the same host with ``CAMLESS_FMU_PURE=1`` (the FMUs' ``.py`` modules): within the
    bands of the pinned figures, and of the compiled run's."""
    python = _python("3.11")
    compiled = RUNS.get(("fmpy", "3.11"))
    if compiled is None:
        _run_fmpy(python, plan, tmp_path / "compiled.csv")
        compiled = hostkit.read_signals(tmp_path / "compiled.csv")
    said = _run_fmpy(python, plan, tmp_path / "py.csv", CAMLESS_FMU_PURE="1")
    assert said.endswith("step path python"), said
    pure = hostkit.read_signals(tmp_path / "py.csv")
    assert hostkit.golden_misses(pure) == {}
    ref = golden.signal_figures(compiled)
    spread = json.loads(golden.GOLDEN.read_text())["cases"]["hosted-jacobi"]["spread"]
    for k, v in golden.signal_figures(pure).items():
        d = float(np.max(np.abs(np.asarray(v) - np.asarray(ref[k]))))
        assert d <= golden.tolerance(ref[k], spread[k]), (k, d)


def test_c_host_runs_the_actuator_within_the_golden_bands(plan, cosim, tmp_path):
    """The first python3 on PATH (3.11, the compiled step path) runs the FMUs."""
    python = _python("3.11")
    p = subprocess.run([str(cosim), str(plan["text"]), str(tmp_path / "out.csv")], capture_output=True, text=True,
                       timeout=600, env=hostkit.clean_env(PATH=f"{python.parent}:{os.environ['PATH']}"))
    assert p.returncode == 0, p.stderr[-3000:]
    assert "runs in Python 3.11." in p.stderr and "the first python3 on PATH" in p.stderr, p.stderr[-2000:]
    assert hostkit.golden_misses(hostkit.read_signals(tmp_path / "out.csv")) == {}


@pytest.mark.parametrize("minor", ["3.10", "3.12", "3.13"])
def test_fmpy_host_without_libpython311(minor, plan, no_311, tmp_path):
    python = _python(minor)
    said = _run_fmpy(python, plan, tmp_path / "out.csv", view=no_311)
    assert said.startswith(f"Python {minor}.") and said.endswith("step path python"), said
    assert hostkit.golden_misses(hostkit.read_signals(tmp_path / "out.csv")) == {}


@pytest.fixture(scope="module")
def importer(tmp_path_factory):
    return hostkit.compile_c("fmi2_importer", tmp_path_factory.mktemp("importer"))


@pytest.mark.parametrize("which", ["system", "3.11"])
def test_c_host_with_python311_first_on_path_but_no_libpython311(which, plan, importer, no_311):
    """The machine of issue 35: a Python 3.11 first on PATH (the system's, whose executable links
    no libpython, or pyenv's, which does), its libpython unusable. The C host gets one error that
    names the library and how to choose another Python, and exits 0."""
    if which == "system" and not (os.path.exists(SYSTEM) and hostkit.python_version(SYSTEM) == (3, 11)):
        pytest.skip(f"{SYSTEM} is not a Python 3.11")
    python = hostkit.host_python(SYSTEM) if which == "system" else _python("3.11")
    fmu = json.loads(plan["json"].read_text())["fmus"][0]
    cmd = [importer, "-f", fmu["dir"], fmu["id"], fmu["guid"], "2e-05", "1", "-1", "0", fmu["outputs"][0]]
    p = hostkit.without(no_311[0], cmd, no_311[1], capture_output=True, text=True, timeout=300,
                        env=hostkit.clean_env(PATH=f"{python.parent}:/usr/bin:/bin"))
    assert p.returncode == 0 and "returned NULL" in p.stdout, (p.returncode, p.stderr[-2000:])
    errors = [m for s, m in re.findall(r"^\[c_host status (\d)\] (.*)$", p.stderr, re.M) if s == "3"]
    assert len(errors) == 1 and "libpython3.11" in errors[0] and "CAMLESS_FMU_PYTHON" in errors[0], p.stderr


def test_c_host_without_libpython311(plan, cosim, no_311, tmp_path):
    """A machine with Python 3.12 only (first on PATH): the C host runs the FMUs on it."""
    python = _python("3.12")
    env = hostkit.clean_env(PATH=f"{python.parent}:/usr/bin:/bin")
    p = hostkit.without(no_311[0], [cosim, plan["text"], tmp_path / "out.csv"], no_311[1], capture_output=True,
                        text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "runs in Python 3.12." in p.stderr and "the first python3 on PATH" in p.stderr, p.stderr[-2000:]
    assert hostkit.golden_misses(hostkit.read_signals(tmp_path / "out.csv")) == {}
