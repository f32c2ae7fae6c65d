"""The compiled step path (camless_fmu._compiled): built, the same code, the same bits."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from camless_fmu import _compiled
from camless_fmu.physics.params import views
from camless_fmu.physics.params import control, plant

ROOT = Path(__file__).resolve().parents[1]


def _env(pure: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "CAMLESS_FMU_PURE"}
    if pure:
        env["CAMLESS_FMU_PURE"] = "1"
    return env


def _loaded(pure: bool) -> dict:
    code = "import json; from camless_fmu._compiled import compiled_modules; print(json.dumps(compiled_modules()))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(pure), timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_setup_py_finds_the_modules_with_declarations():
    """``COMPILED_MODULES`` is a walk for the ``.pxd`` files beside the ``.py`` files: the same
    list when ``_compiled`` is imported as setup.py imports it (the source tree on the path, no
    site-packages, so no numpy), and it holds the FMI slave and the parameter views that every
    FMU's step path runs through."""
    code = ("import json, sys; sys.path.insert(0, 'src'); "
            "from camless_fmu._compiled import COMPILED_MODULES; print(json.dumps(COMPILED_MODULES))")
    out = subprocess.run([sys.executable, "-S", "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env=_env(False), timeout=120)
    assert out.returncode == 0, out.stderr
    assert tuple(json.loads(out.stdout)) == _compiled.COMPILED_MODULES
    assert {"camless_fmu.fmi.slave", "camless_fmu.fmi.slave_core", "camless_fmu.fmi.spec",
            "camless_fmu.physics.params.views"} <= set(_compiled.COMPILED_MODULES)
    for name in _compiled.COMPILED_MODULES:
        f = ROOT / "src" / Path(*name.split("."))
        assert f.with_suffix(".py").is_file() and f.with_suffix(".pxd").is_file(), name


def test_every_module_of_the_step_path_is_compiled():
    """The install compiled each module that has declarations (a failed build would leave the
    Python modules, silently slower: this says which were not built), and no other: an
    extension module without a ``.pxd`` is a leftover that Python would import instead of the
    ``.py`` beside it."""
    if _compiled.pure_requested():
        pytest.skip("CAMLESS_FMU_PURE is set: the Python modules are used on purpose")
    loaded = _loaded(pure=False)
    missing = [m for m, c in loaded.items() if not c]
    assert not missing, f"not compiled (reinstall with Cython and a C compiler: pip install -e .): {missing}"
    import importlib.machinery

    extensions = tuple(_compiled.beside_source(importlib.machinery.EXTENSION_SUFFIXES))
    assert extensions == _compiled.COMPILED_MODULES, sorted(set(extensions) ^ set(_compiled.COMPILED_MODULES))


def test_camless_fmu_pure_loads_every_module_from_its_source():
    assert not any(_loaded(pure=True).values())


def test_the_views_declare_every_field_of_their_records():
    """The views' C fields are the record's names (views.pxd is written from the records)."""
    pxd = (ROOT / "src/camless_fmu/physics/params/views.pxd").read_text()
    declared = {}
    cls = None
    for line in pxd.splitlines():
        line = line.strip()
        if line.startswith("cdef class "):
            cls = line[len("cdef class "):].split("(")[0]
            declared[cls] = set()
        elif line.startswith("cdef public ") and cls:
            declared[cls] |= {n.strip() for n in line.split(None, 3)[3].split(",")}
    for name in views.__all__[1:]:
        view = getattr(views, name)
        have = set(declared[name])
        for base in type.mro(view)[1:]:
            have |= declared.get(base.__name__, set())
        assert set(view.NAMES) <= have, (name, sorted(set(view.NAMES) - have))


@pytest.mark.parametrize("view, record", [
    (views.PiezoView, plant.PiezoElectricalParams()), (views.ServoView, plant.ServoValveParams()),
    (views.HydraulicView, plant.HydraulicParams()), (views.LiftView, plant.LiftProfileParams()),
    (views.ModelView, control.ControllerModel()), (views.ControllerParamsView, control.ControllerParams()),
    (views.PIDParamsView, control.PIDParams())])
def test_a_view_holds_every_value_of_its_record_to_the_bit(view, record):
    v = view(record)
    for name in view.NAMES:
        assert getattr(v, name) == getattr(record, name), name
        assert type(getattr(v, name)) is type(getattr(record, name)), name
    assert v.record is record


def test_compiled_and_python_step_paths_give_the_same_trajectories(tmp_path):
    """Every closed-loop case of tests/golden.py (the monolithic loop in configurations that take
    every branch of the cores, and the master under Jacobi and a source-first order) run with
    the compiled modules and with the Python ones, on this machine: every signal at every sample
    equal to the bit."""
    out = {}
    for pure in (False, True):
        f = tmp_path / f"{pure}.npz"
        r = subprocess.run([sys.executable, str(ROOT / "tools/trajectories.py"), "dump", str(f)],
                           capture_output=True, text=True, env=_env(pure), timeout=600, cwd=ROOT)
        assert r.returncode == 0, r.stderr
        out[pure] = np.load(f)
    a, b = out[False], out[True]
    assert sorted(a.files) == sorted(b.files) and len(a.files) > 500
    differ = [k for k in a.files if not np.array_equal(a[k], b[k], equal_nan=True)]
    assert not differ, differ[:10]
