"""The FMUs' Linux binary: a loader that finds its Python at instantiation (camless_fmu/fmi/loader).

What it is: it exports what pythonfmu's own library exports, adds no glibc requirement beyond
manylinux2014's, carries no path of the build machine, and the import guide states the names
it reads. What it does, in a plain C host (``tests/c/fmi2_importer.c``, ``fmi3_importer.c``) and in
Python hosts: every failure to find a usable Python is one error message through the host's
logger naming what is missing and how to supply it, a NULL instance, and a host that goes on and
exits 0; a ``PYTHONHOME`` or ``PYTHONPATH`` meant for another Python is not used (one warning
says so); a partial or foreign set of the compiled modules runs the ``.py`` files, with the same
numbers and one warning.
"""

from __future__ import annotations

import glob
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import pytest

import hostkit
from camless_fmu.fmi import binary
from conftest import without_the_project

ROOT = Path(__file__).resolve().parents[1]
HEADER = binary.LOADER_DIR / "loader.h"
GUIDE = ROOT / "docs" / "import-guide.md"
SECTION = "## What your machine needs"
EXT = sysconfig.get_config_var("EXT_SUFFIX")


def _define(name: str) -> str:
    m = re.search(rf'^#define {name} (.+)$', HEADER.read_text(), re.M)
    assert m, name
    return m.group(1).strip().strip('"')


def _section() -> str:
    text = GUIDE.read_text()
    assert SECTION in text
    body = text.split(SECTION, 1)[1]
    return body.split("\n## ", 1)[0]


def test_the_import_guide_states_what_the_loader_reads():
    """The variable, the resource file and the versions in the guide are the loader's own."""
    text = " ".join(_section().split())
    env, file = _define("PYTHON_ENV"), _define("PYTHON_FILE")
    assert f"`{env}`" in text and f"`resources/{file}`" in text
    low, high = int(_define("PYTHON_MIN_MINOR")), int(_define("PYTHON_MAX_MINOR"))
    assert f"Python 3.{low} to 3.{high}" in text
    assert _define("STOCK_LIBRARY") == binary.STOCK_LIBRARY and f"`{binary.STOCK_LIBRARY}`" in text
    for words in ("first `python3` on PATH", "`PYTHONHOME` and `PYTHONPATH`", "Windows", "untested here",
                  "macOS", "no binary", "`.py`"):
        assert words in text, words
    assert (low, high) == (10, 13)          # the versions tests/test_host_matrix.py runs


# -- what the loader is ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def loaders(tmp_path_factory):
    """The loader of each FMI version, compiled as the build compiles it, and with every warning
    an error (at -O2: some of gcc's warnings need its flow analysis)."""
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler")
    out = {}
    for fmi in (2, 3):
        data, why = binary.build_loader(fmi)
        assert data is not None, why
        out[fmi] = tmp_path_factory.mktemp(f"loader{fmi}") / "loader.so"
        out[fmi].write_bytes(data)
        cc = shutil.which("cc") or shutil.which("gcc")
        subprocess.run([cc, "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(hostkit.fmi_headers()),
                        "-o", str(out[fmi].with_suffix(".strict.so")), str(binary.LOADER_DIR / "python.c"),
                        str(binary.LOADER_DIR / f"fmi{fmi}.c"), "-ldl"], check=True)
    return out


def _stock(fmi: int) -> Path:
    import pythonfmu
    import pythonfmu3

    if fmi == 2:
        return Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    return Path(pythonfmu3.__file__).parent / "resources" / "binaries" / "x86_64-linux" / "libpythonfmu-export.so"


def _exports(path) -> set:
    out = subprocess.run(["nm", "-D", "--defined-only", str(path)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.split()[-1].startswith("fmi")}


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_loader_exports_what_pythonfmus_library_exports(loaders, fmi):
    if shutil.which("nm") is None:
        pytest.skip("no nm")
    mine, theirs = _exports(loaders[fmi]), _exports(_stock(fmi))
    assert mine == theirs, (sorted(mine - theirs), sorted(theirs - mine))
    everything = subprocess.run(["nm", "-D", "--defined-only", str(loaders[fmi])], capture_output=True,
                                text=True).stdout.split("\n")
    assert all(line.split()[-1].startswith("fmi") for line in everything if line.strip())   # nothing else


def _glibc(path) -> tuple:
    out = subprocess.run(["objdump", "-T", str(path)], capture_output=True, text=True, check=True).stdout
    return max(tuple(map(int, v.split("."))) for v in re.findall(r"GLIBC_(\d+(?:\.\d+)+)", out))


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_loader_needs_no_newer_glibc_than_manylinux2014(loaders, fmi):
    """glibc 2.17 at most (pythonfmu's FMI 2.0 library itself needs 2.32, pythonfmu3's 2.14), and
    it links libc and libdl only."""
    if shutil.which("objdump") is None:
        pytest.skip("no objdump")
    assert _glibc(loaders[fmi]) <= (2, 17)
    dynamic = subprocess.run(["readelf", "-d", str(loaders[fmi])], capture_output=True, text=True).stdout
    assert set(re.findall(r"Shared library: \[(.+?)\]", dynamic)) == {"libc.so.6", "libdl.so.2"}
    assert "(RPATH)" not in dynamic and "(RUNPATH)" not in dynamic


def test_without_a_compiler_the_fmu_carries_pythonfmus_library_alone(monkeypatch, caplog):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    monkeypatch.setattr(binary, "_BUILT", {})
    stock = _stock(2).read_bytes()
    files = binary.linux_binaries(stock, "Model", 2)
    assert list(files) == ["Model.so"]
    assert binary.disable_unload_finalizer(files["Model.so"])[1] is False       # corrected
    assert "without the loader (no C compiler" in caplog.text and "LD_PRELOAD" in caplog.text


# -- the archives -------------------------------------------------------------------------------------------
def _build_paths() -> list:
    import fmpy

    paths = {sys.prefix, sys.base_prefix, sys.exec_prefix, str(ROOT), os.path.expanduser("~"),
             os.path.dirname(fmpy.__file__), sysconfig.get_config_var("LIBDIR"), tempfile.gettempdir() + "/"}
    return sorted(p for p in paths if p and p != "/")


@pytest.mark.slow
def test_no_binary_holds_a_path_of_the_build_machine(fmu_dir, fmu3_dir, tmp_path):
    """Every file under binaries/ of every FMI 2.0 and 3.0 archive: no string of it names a
    folder of this machine (the interpreter, the checkout, home, the temporary folder); the
    Linux ones have no run path and need no libpython."""
    import zipfile

    build = [p.encode() for p in _build_paths()]
    checked = 0
    for fmu in sorted(fmu_dir.glob("*.fmu")) + sorted(fmu3_dir.glob("*.fmu")):
        with zipfile.ZipFile(fmu) as z:
            for name in (n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")):
                data = z.read(name)
                strings = re.findall(rb"[\x20-\x7e]{4,}", data)
                assert not [s for s in strings if any(p in s for p in build)], (fmu.name, name)
                if name.endswith(".so"):
                    f = tmp_path / "x.so"
                    f.write_bytes(data)
                    dynamic = subprocess.run(["readelf", "-d", str(f)], capture_output=True, text=True).stdout
                    assert "(RPATH)" not in dynamic and "(RUNPATH)" not in dynamic, (fmu.name, name)
                    assert "Shared library: [libpython" not in dynamic, (fmu.name, name)
                checked += 1
    assert checked == 2 * 3 * 7             # loader, pythonfmu's library and the DLL of 7 FMUs, twice


@pytest.mark.slow
def test_windows_gets_pythonfmus_dll_and_macos_no_binary(fmu_dir, fmu3_dir):
    import zipfile

    for folder, win, package in ((fmu_dir, "win64", "pythonfmu"), (fmu3_dir, "x86_64-windows", "pythonfmu3")):
        stock = next(Path(__import__(package).__file__).parent.glob(f"resources/binaries/{win}/*.dll")).read_bytes()
        for fmu in folder.glob("*.fmu"):
            with zipfile.ZipFile(fmu) as z:
                platforms = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/")}
                assert z.read(f"binaries/{win}/{fmu.stem}.dll") == stock
            assert not {p for p in platforms if "darwin" in p}, (fmu.name, platforms)


# -- what the loader does: a C host -------------------------------------------------------------------------
MODEL, INPUT, OUTPUTS = "PiezoElectrical", ("V_in", 80.0), ("V_z", "i", "dx_p")
LOG = re.compile(r"^\[c_host status (\d)\] (.*)$", re.M)
LOG3 = re.compile(r"^\[\w* status (\d)\] (.*)$", re.M)


@pytest.fixture(scope="module")
def importers(tmp_path_factory):
    d = tmp_path_factory.mktemp("importers")
    return {2: hostkit.compile_c("fmi2_importer", d), 3: hostkit.compile_c("fmi3_importer", d)}


@pytest.fixture
def unpacked(fmu_dir, fmu3_dir, tmp_path):
    """unpacked(fmi) -> a fresh unpacked PiezoElectrical FMU of that version."""
    def make(fmi=2):
        return hostkit.unzip((fmu_dir if fmi == 2 else fmu3_dir) / f"{MODEL}.fmu", tmp_path / f"fmu{fmi}")
    return make


def run_c(importers, folder, fmi=2, may_fail=False, **env):
    model, token, vr = hostkit.model_info(folder)
    cmd = [str(importers[fmi])] + (["-f"] if may_fail else []) + [
        str(folder), model, token, repr(20e-6), "40", str(vr[INPUT[0]]), repr(INPUT[1]), *(str(vr[o]) for o in OUTPUTS)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=hostkit.clean_env(**env))
    logs = [(int(s), m) for s, m in (LOG if fmi == 2 else LOG3).findall(p.stderr)]
    rows = [line for line in p.stdout.splitlines() if line[:1].isdigit()]
    return p, logs, rows


def _own_minor() -> Path:
    """A Python of this session's version with numpy and without this project (whose editable
    install would be imported instead of the FMU's own copy)."""
    return hostkit.host_python(hostkit.interpreters()[f"3.{sys.version_info[1]}"])


def _without_numpy() -> Path:
    """A Python without numpy: a virtual environment of the system's Python (the user's case of
    a venv first on PATH), else of any Python here."""
    bases = ["/usr/bin/python3.11"] + list(hostkit.interpreters().values())
    base = next(b for b in bases if os.path.exists(b))
    return hostkit.host_python(base, numpy=False)


def _too_old():
    old = sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/3.[6-9].*/bin/python3")))
    if not old:
        pytest.skip("no Python older than 3.10 here")
    return old[-1]


def _answering(tmp, shared="1", gil="", libdir="/nonexistent/lib") -> dict:
    """CAMLESS_FMU_PYTHON naming a program that answers the loader's probe as a CPython 3.12 with
    numpy would, built with ``Py_ENABLE_SHARED`` ``shared`` and ``Py_GIL_DISABLED`` ``gil``, its
    libpython in ``libdir``: the builds this machine does not have."""
    exe = tmp / "python3"
    answer = ["camless-probe 3 12 1", libdir, "libpython3.12.so.1.0", "libpython3.12.so", shared, gil, str(exe),
              "numpy 1.26.4"]
    exe.write_text("#!/bin/sh\nprintf '%s\\n' " + " ".join(shlex.quote(a) for a in answer) + "\n")
    exe.chmod(0o755)
    return dict(CAMLESS_FMU_PYTHON=str(exe))


#: name -> (environment or a change of the unpacked FMU, words the one error message holds)
FAILURES = {
    "no Python": (lambda d, tmp: dict(PATH=str(tmp)), ["no Python found", "CAMLESS_FMU_PYTHON", "python3 on PATH"]),
    "a Python without numpy": (lambda d, tmp: dict(PATH=f"{_without_numpy().parent}:/usr/bin:/bin"),
                               ["cannot import numpy", "No module named 'numpy'", "-m pip install numpy",
                                "first python3 on PATH"]),
    "a named Python that is not there": (lambda d, tmp: dict(CAMLESS_FMU_PYTHON="/nonexistent/bin/python3"),
                                         ["CAMLESS_FMU_PYTHON=/nonexistent/bin/python3: no such executable"]),
    "a named program that is not a Python": (lambda d, tmp: dict(CAMLESS_FMU_PYTHON=shutil.which("true")),
                                             ["cannot be used", "does not start"]),
    "a Python too old": (lambda d, tmp: dict(CAMLESS_FMU_PYTHON=_too_old()), ["is too old", "3.10 to 3.13"]),
    "a Python without a shared libpython": (lambda d, tmp: _answering(tmp, shared="0"),
                                            ["has no shared libpython", "--enable-shared", "CAMLESS_FMU_PYTHON"]),
    "a free-threaded Python": (lambda d, tmp: _answering(tmp, gil="1"), ["free-threaded", "CAMLESS_FMU_PYTHON"]),
    "a Python whose libpython is missing": (
        lambda d, tmp: _answering(tmp),
        ["its libpython (libpython3.12.so.1.0 in /nonexistent/lib) is missing", "the package libpython3.12",
         "CAMLESS_FMU_PYTHON"]),
    "a resources folder without pythonfmu's module name": (
        lambda d, tmp: (d / "resources" / "slavemodule.txt").unlink(), ["lack slavemodule.txt"]),
    "pythonfmu's library missing": (
        lambda d, tmp: next(d.glob(f"binaries/*/{binary.STOCK_LIBRARY}")).unlink(),
        ["cannot load pythonfmu's library", binary.STOCK_LIBRARY]),
}


@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("case", list(FAILURES))
def test_a_c_host_gets_one_error_and_goes_on(importers, unpacked, tmp_path, fmi, case):
    folder = unpacked(fmi)
    change, words = FAILURES[case]
    empty = tmp_path / "empty"
    empty.mkdir()
    env = change(folder, empty) or {}
    p, logs, rows = run_c(importers, folder, fmi, may_fail=True, **env)
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])      # no crash, no abort
    assert "returned NULL" in p.stdout and not rows
    assert [s for s, _ in logs] == [3], logs                         # one message, an error
    assert all(w in logs[0][1] for w in words), logs[0][1]
    assert "Fatal" not in p.stderr


@pytest.fixture
def reference(importers, unpacked):
    """The rows of a clean run of each FMI version (the session's Python, compiled modules)."""
    out = {}
    for fmi in (2, 3):
        p, logs, rows = run_c(importers, unpacked(fmi), fmi, CAMLESS_FMU_PYTHON=str(_own_minor()))
        assert p.returncode == 0 and len(rows) == 40, p.stderr[-2000:]
        assert [m for s, m in logs if s] == [], logs
        out[fmi] = rows
    return out


@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
def test_pythonhome_and_pythonpath_meant_for_another_python_are_not_used(importers, unpacked, reference, fmi):
    """A PYTHONHOME without a standard library (the start would end the process) and a PYTHONPATH
    of another Python's packages: the FMU runs its own Python, the same numbers, one warning."""
    other = next((p for m, p in hostkit.interpreters().items() if m != f"3.{sys.version_info[1]}"), None)
    home = str(Path(other).resolve().parents[1]) if other else "/nonexistent"
    for env in (dict(PYTHONHOME="/nonexistent"), dict(PYTHONHOME=home, PYTHONPATH=f"{home}/lib")):
        p, logs, rows = run_c(importers, unpacked(fmi), fmi, CAMLESS_FMU_PYTHON=str(_own_minor()), **env)
        assert p.returncode == 0, p.stderr[-2000:]
        assert rows == reference[fmi]
        warnings = [m for s, m in logs if s == 1]
        assert len(warnings) == 1 and "PYTHONHOME and PYTHONPATH are not used" in warnings[0], logs


def _views(folder) -> Path:
    return folder / "resources" / "camless_fmu" / "physics" / "params" / f"views{EXT}"


#: how a set of compiled modules is made partial or foreign
SETS = {
    "partial": lambda folder: _views(folder).unlink(),
    "foreign": lambda folder: _views(folder).write_bytes((_views(folder).parents[1] / f"gas{EXT}").read_bytes()),
}


@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("kind", list(SETS))
def test_a_partial_or_foreign_set_of_compiled_modules_runs_the_py_files(importers, unpacked, reference, kind, fmi):
    folder = unpacked(fmi)
    if not _views(folder).exists():
        pytest.skip("the FMUs carry no compiled modules for this Python")
    SETS[kind](folder)
    p, logs, rows = run_c(importers, folder, fmi, CAMLESS_FMU_PYTHON=str(_own_minor()))
    assert p.returncode == 0, p.stderr[-2000:]
    assert rows == reference[fmi]                      # the .py modules: the same numbers
    warnings = [m for s, m in logs if s == 1]
    assert len(warnings) == 1 and "camless_fmu.physics.params.views" in warnings[0], logs


@pytest.mark.slow
def test_the_named_python_runs_from_the_variable_or_the_resource_file(importers, unpacked, tmp_path):
    """CAMLESS_FMU_PYTHON, else resources/camless_fmu_python.txt, name the Python; with logging on
    the FMU says which one runs. The first python3 on PATH is then not used."""
    others = {m: p for m, p in hostkit.interpreters().items() if m != f"3.{sys.version_info[1]}"}
    if not others:
        pytest.skip("no second Python version here")
    minor, base = next(iter(others.items()))
    python = hostkit.host_python(base)
    decoy = dict(PATH=f"{_without_numpy().parent}:/usr/bin:/bin")     # a python3 without numpy first on PATH
    folder = unpacked(2)
    p, logs, rows = run_c(importers, folder, 2, CAMLESS_FMU_PYTHON=str(python), **decoy)
    assert p.returncode == 0 and len(rows) == 40, p.stderr[-2000:]
    assert any(f"runs in Python {minor}." in m and "CAMLESS_FMU_PYTHON=" in m for s, m in logs), logs
    (folder / "resources" / _define("PYTHON_FILE")).write_text(f"{python}\n")
    p, logs, rows = run_c(importers, folder, 2, **decoy)
    assert p.returncode == 0 and len(rows) == 40, p.stderr[-2000:]
    assert any(f"runs in Python {minor}." in m and f"resources/{_define('PYTHON_FILE')}" in m for s, m in logs), logs


@pytest.mark.slow
def test_fmus_instantiated_at_once_in_threads_start_one_python(fmu_dir, tmp_path):
    """Each FMU carries its own copy of the loader. Four (four unpacked copies of one FMU)
    instantiated at the same moment in four threads of a native host, before any Python runs:
    one Python is started, once, and each FMU gets its instance. (With a lock per copy alone the
    host died: a segmentation fault or "Fatal Python error" in every run.) The Python named is
    the one the first copy started: the others use it without a word."""
    host = hostkit.compile_c("fmi2_threads", tmp_path)
    args = []
    for k in range(4):
        folder = hostkit.unzip(fmu_dir / f"{MODEL}.fmu", tmp_path / f"copy{k}")
        model, guid, _ = hostkit.model_info(folder)
        args += [str(folder), model, guid]
    env = hostkit.clean_env(CAMLESS_FMU_PYTHON=str(_own_minor()))
    for _ in range(3):
        p = subprocess.run([str(host), *args], capture_output=True, text=True, timeout=300, env=env)
        assert p.returncode == 0, (p.returncode, p.stderr[-2000:])
        assert p.stdout.split("\n")[:4] == [f"{MODEL} instance"] * 4, (p.stdout, p.stderr[-2000:])
        logs = [(int(s), m) for s, m in re.findall(r"^\[\w+ status (\d)\] (.*)$", p.stderr, re.M)]
        # one message: the copy that started the Python says which (the others found it running)
        assert len(logs) == 1 and logs[0][0] == 0 and "the FMU runs in Python" in logs[0][1], logs


# -- what the loader does: Python hosts -------------------------------------------------------------------
FMPY_HOST = without_the_project() + """
import sys
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE
from fmpy.fmi2 import fmi2CallbackFreeMemoryTYPE
from fmpy import calloc, free
folder, model, guid, vr = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
logs = []
cb = fmi2CallbackFunctions()
cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: logs.append((status, msg.decode())))
cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
f = FMU2Slave(guid=guid, unzipDirectory=folder, modelIdentifier=model, instanceName='fmpy')
try:
    f.instantiate(callbacks=cb, loggingOn=True)
except Exception as e:
    print('instantiate failed:', e)
else:
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode(); f.exitInitializationMode()
    for k in range(40):
        f.setReal([vr], [80.0]); f.doStep(k * 20e-6, 20e-6)
    print('value', repr(f.getReal([vr + 2])[0]))
    f.terminate(); f.freeInstance()
for status, msg in logs:
    print('log', status, msg)
"""


def run_fmpy(folder, **env):
    model, guid, vr = hostkit.model_info(folder)
    p = subprocess.run([sys.executable, "-c", FMPY_HOST, str(folder), model, guid, str(vr[INPUT[0]])],
                       capture_output=True, text=True, timeout=300, env=hostkit.clean_env(**env))
    logs = [(int(s), m) for s, m in re.findall(r"^log (\d) (.*)$", p.stdout, re.M)]
    value = re.findall(r"^value (.*)$", p.stdout, re.M)
    return p, logs, value


@pytest.mark.slow
def test_an_fmpy_host_runs_its_own_python_and_says_a_named_one_is_not_used(unpacked):
    p, logs, value = run_fmpy(unpacked(2), CAMLESS_FMU_PYTHON="/nonexistent/python3")
    assert p.returncode == 0 and value, p.stderr[-2000:]
    warnings = [m for s, m in logs if s == 1]
    assert len(warnings) == 1 and "CAMLESS_FMU_PYTHON=/nonexistent/python3 is not used" in warnings[0], logs
    assert not [m for s, m in logs if "camless-fmu:" in m and s == 0], logs      # nothing to say of the host's
    p, logs, value = run_fmpy(unpacked(2), CAMLESS_FMU_PYTHON=sys.executable)      # the host's own: no word
    assert p.returncode == 0 and value and not [m for s, m in logs if s], (logs, p.stderr[-2000:])


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(SETS))
def test_an_fmpy_host_runs_the_py_files_of_a_partial_or_foreign_set(unpacked, kind):
    clean = run_fmpy(unpacked(2))
    assert clean[0].returncode == 0 and clean[2], clean[0].stderr[-2000:]
    folder = unpacked(2)
    if not _views(folder).exists():
        pytest.skip("the FMUs carry no compiled modules for this Python")
    SETS[kind](folder)
    p, logs, value = run_fmpy(folder)
    assert p.returncode == 0, p.stderr[-2000:]
    assert value == clean[2]
    warnings = [m for s, m in logs if s == 1]
    assert len(warnings) == 1 and "camless_fmu.physics.params.views" in warnings[0], logs


@pytest.mark.slow
def test_an_fmpy_host_gets_one_error_for_a_damaged_fmu_and_goes_on(unpacked):
    folder = unpacked(2)
    next(folder.glob(f"binaries/*/{binary.STOCK_LIBRARY}")).unlink()
    p, logs, value = run_fmpy(folder)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "instantiate failed" in p.stdout and not value
    assert [s for s, _ in logs] == [3] and "cannot load pythonfmu's library" in logs[0][1], logs


CTYPES_HOST = """
import ctypes, sys
folder, model, guid = sys.argv[1:4]
lib = ctypes.CDLL(f'{folder}/binaries/linux64/{model}.so')
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
class Callbacks(ctypes.Structure):
    _fields_ = [('logger', LOGGER), ('allocate', ctypes.c_void_p), ('free', ctypes.c_void_p),
                ('step_finished', ctypes.c_void_p), ('env', ctypes.c_void_p)]
logs = []
cb = Callbacks(LOGGER(lambda env, name, status, cat, msg: logs.append((status, msg.decode()))),
               ctypes.cast(ctypes.CDLL(None).calloc, ctypes.c_void_p), ctypes.cast(ctypes.CDLL(None).free, ctypes.c_void_p),
               None, None)
lib.fmi2Instantiate.restype = ctypes.c_void_p
c = lib.fmi2Instantiate(b'ctypes', 1, guid.encode(), f'file://{folder}/resources'.encode(), ctypes.byref(cb), 0, 0)
print('instance', c)
for status, msg in logs:
    print('log', status, msg)
"""


@pytest.mark.slow
def test_a_python_host_without_numpy_gets_one_error_and_goes_on(unpacked):
    """fmpy needs numpy itself; a Python host without it (ctypes, the FMI calls by hand) gets the
    FMU's error, not a crash."""
    folder = unpacked(2)
    model, guid, _ = hostkit.model_info(folder)
    python = _without_numpy()
    p = subprocess.run([str(python), "-I", "-c", CTYPES_HOST, str(folder), model, guid], capture_output=True,
                       text=True, timeout=300, env=hostkit.clean_env())
    assert p.returncode == 0, p.stderr[-2000:]
    assert "instance None" in p.stdout
    logs = [(int(s), m) for s, m in re.findall(r"^log (\d) (.*)$", p.stdout, re.M)]
    assert [s for s, _ in logs] == [3] and "this process's Python" in logs[0][1] and \
        "cannot import numpy" in logs[0][1], logs
