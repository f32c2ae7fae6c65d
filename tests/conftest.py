"""Shared fixtures: the FMUs are built once per test session into a temporary folder."""

import os
import sys

if "MUTANT_UNDER_TEST" in os.environ:
    # a mutation run (tools/mutation.sh) runs the tests in mutmut's copy of the project: import
    # camless_fmu from that copy, not from the editable install
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
    _src = os.path.abspath("src")
    sys.path.insert(0, _src)
    # mutmut runs pytest more than once in one process: what the first run imported from the copy
    # stays (purged again, the records' classes would be defined twice and an exception class of
    # the one would not be the other's)
    for _name in [m for m in sys.modules if (m == "camless_fmu" or m.startswith("camless_fmu."))
                  and not (getattr(sys.modules[m], "__file__", None) or "").startswith(_src)]:
        del sys.modules[_name]

import pytest


def without_the_project() -> str:
    """Python lines that make this project's ``camless_fmu`` unimportable in a child interpreter
    and leave every other package where it is.

    The folder this session imported ``camless_fmu`` from (``src/`` in an editable install, the
    environment's site-packages in a normal one) may hold the environment itself: a virtual
    environment inside the checkout puts fmpy and numpy below the same root. So nothing is taken
    off ``sys.path``; a finder placed first refuses ``camless_fmu`` from that one folder and finds
    it anywhere else, as in an FMU's ``resources/``."""
    import camless_fmu

    home = os.path.realpath(os.path.dirname(os.path.dirname(camless_fmu.__file__)))
    return (
        "import importlib.abc, importlib.machinery, os, sys\n"
        "class _NotTheProject(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name != 'camless_fmu':\n"
        "            return None\n"
        f"        elsewhere = [p for p in sys.path if os.path.realpath(p or os.curdir) != {home!r}]\n"
        "        spec = importlib.machinery.PathFinder.find_spec(name, elsewhere)\n"
        "        if spec is None:\n"
        "            raise ModuleNotFoundError('the project is hidden', name=name)\n"
        "        return spec\n"
        "sys.meta_path.insert(0, _NotTheProject())\n"
        "try:\n"
        "    import camless_fmu\n"
        "except ModuleNotFoundError:\n"
        "    pass\n"
        "else:\n"
        "    raise AssertionError(f'the project is still importable: {camless_fmu.__file__}')\n")


def pressure_is_driven_to_its_clamp(hy, p_before: float, v_before: float) -> bool:
    """After a step of the hydraulic plant ``hy`` (pressure ``p_before`` and valve velocity
    ``v_before`` before it): the pressure is finite, and it sits on its clamp (+p_S or -p_S)
    only where the chamber's flow drives it there (into the chamber for +p_S: Q_th - A_e v > 0
    at the start or the end of the step; out of it for -p_S) or where it already sat.

    The clamp alone keeps |p| <= p_S, and it maps a NaN pressure to +p_S: neither makes this
    hold, a wrong sign of the flow law or a NaN would break it."""
    import math

    p, limit = hy.pressure, hy.p.p_S
    if not math.isfinite(p) or abs(p) > limit:
        return False
    if abs(p) < limit or p == p_before:
        return True
    flows = [hy.Q_th - hy.A_e * v for v in (v_before, hy.v)]
    return max(flows) > 0 if p > 0 else min(flows) < 0


def scratch_package(tmp_path, edits=()):
    """A copy of the package this session runs (its compiled modules and their manifest
    included) in a folder of its own, with ``edits`` ((file below the package, old, new)) made
    to its sources; returns the folder to put on ``PYTHONPATH`` (:func:`run_in`)."""
    import shutil
    from pathlib import Path

    import camless_fmu

    dest = Path(tmp_path) / "scratch"
    generated = shutil.ignore_patterns("__pycache__", "*.c", "*.html")    # Cython's C files, not the loader's

    def ignore(folder, names):
        return set() if Path(folder).name == "loader" else generated(folder, names)

    shutil.copytree(Path(camless_fmu.__file__).parent, dest / "camless_fmu", ignore=ignore)
    for rel, old, new in edits:
        f = dest / "camless_fmu" / rel
        text = f.read_text()
        assert old in text, (rel, old)
        f.write_text(text.replace(old, new))
    return dest


def run_in(folder, code: str, *args, timeout=300):
    """Run Python ``code`` with ``args`` in a new interpreter whose ``camless_fmu`` is the copy
    in ``folder`` (first on ``PYTHONPATH``); the completed process, its exit status checked."""
    import subprocess

    env = {k: v for k, v in os.environ.items() if k != "CAMLESS_FMU_PURE"}
    env["PYTHONPATH"] = str(folder)
    p = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, env=env,
                       timeout=timeout, cwd=folder)
    assert p.returncode == 0, p.stderr[-3000:]
    return p


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    from camless_fmu.fmi.build import ensure_fmus

    d = tmp_path_factory.mktemp("fmus")
    ensure_fmus(d)
    return d


@pytest.fixture(scope="session")
def fmu3_dir(tmp_path_factory):
    """The FMI 3.0 FMUs, built once per session (tests/test_fmi3.py builds its own through the CLI)."""
    from camless_fmu.fmi.build import build_fmus

    d = tmp_path_factory.mktemp("fmi3")
    build_fmus(d, fmi=3)
    return d


@pytest.fixture(scope="session")
def fmu(fmu_dir):
    return lambda name: str(fmu_dir / f"{name}.fmu")


def rewrite_zip(src, dest, edit, extra=()):
    """Copy the archive ``src`` to ``dest``; ``edit(name, data)`` returns the new bytes of a member,
    or None to leave it out; ``extra`` is (file, name in the archive) pairs to add. The members
    are stored uncompressed (what a test changes is their content, and deflating the FMUs an SSP
    packs costs a second)."""
    import zipfile

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = edit(item.filename, zin.read(item))
            if data is not None:
                item.compress_type = zipfile.ZIP_STORED
                zout.writestr(item, data)
        for path, name in extra:
            zout.write(path, name)
    return dest


class FmuRunner:
    """Minimal fmpy driver for component tests: set inputs, step, read outputs."""

    def __init__(self, path, params=None, name="inst", start=0.0):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        from camless_fmu.cosim.slaves import extracted

        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.dir = extracted(path)
        self.messages = []

        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy import calloc, free

        def logger(env, inst, status, cat, msg):
            self.messages.append((status, msg.decode()))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._cb = cb
        self.f = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.f.instantiate(callbacks=cb, loggingOn=True)
        self.f.setupExperiment(startTime=start)
        self.t = start
        self.set(**(params or {}))
        self.f.enterInitializationMode()

    def set(self, **values):
        for k, v in values.items():
            t = self.types[k]
            if t == "Real":
                self.f.setReal([self.vr[k]], [float(v)])
            elif t == "Integer":
                self.f.setInteger([self.vr[k]], [int(v)])
            else:
                self.f.setBoolean([self.vr[k]], [bool(v)])

    def get(self, *names):
        out = []
        for n in names:
            if self.types[n] == "Integer":
                out.append(float(self.f.getInteger([self.vr[n]])[0]))
            else:
                out.append(self.f.getReal([self.vr[n]])[0])
        return out if len(out) > 1 else out[0]

    def init_done(self):
        self.f.exitInitializationMode()

    def step(self, h):
        self.f.doStep(self.t, h)
        self.t += h

    def close(self):
        if getattr(self, "closed", False):
            return
        self.closed = True
        try:
            self.f.terminate()
        except Exception:
            pass
        self.f.freeInstance()


@pytest.fixture
def runner():
    made = []

    def make(path, params=None, **kw):
        r = FmuRunner(path, params, **kw)
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()
