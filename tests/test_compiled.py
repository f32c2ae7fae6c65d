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
from conftest import run_in, scratch_package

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


@pytest.mark.slow
def test_compiled_and_python_step_paths_give_the_same_trajectories(tmp_path):
    """Every closed-loop case of tests/golden.py (the monolithic loop in configurations that take
    every branch of the cores, and the master under Jacobi and a source-first order) run with
    the compiled modules and with the Python ones, on this machine: every signal at every sample
    equal to the bit. The first run must have loaded every compiled module (else it would run the
    Python modules too, and the comparison would compare them with themselves): it fails if not."""
    loaded = _loaded(pure=False)
    assert loaded and all(loaded.values()), \
        f"the compiled step path is not loaded: {sorted(m for m, c in loaded.items() if not c)} (pip install -e .)"
    assert not any(_loaded(pure=True).values())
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


# -- an edit takes effect ------------------------------------------------------------------------------
PROBE = """
import json, warnings
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import camless_fmu
    from camless_fmu._compiled import compiled_modules
    from camless_fmu.physics.gas import gas_force
print(json.dumps(dict(package=camless_fmu.__file__, version=camless_fmu.__version__, F=gas_force(700.0, 1e-3, 0.0),
                      compiled=compiled_modules(), warnings=[str(w.message) for w in caught])))
"""


def probe(folder: Path, code: str = PROBE) -> dict:
    return json.loads(run_in(folder, code).stdout.strip().splitlines()[-1])


TRIPLE_GAS = ("physics/gas.py", "return F_peak * math.exp(", "return 3.0 * F_peak * math.exp(")


@pytest.mark.slow
def test_an_edit_of_a_compiled_module_takes_effect_with_one_warning(tmp_path):
    """A copy of the package as built: its compiled modules run, no warning. The same copy with
    the gas force tripled in ``physics/gas.py``: the edit takes effect (2100 N), every module is
    loaded from its ``.py``, and one warning names the stale module and the rebuild command."""
    if _compiled.pure_requested() or not any(_compiled.compiled_modules().values()):
        pytest.skip("no compiled modules in this install")
    clean = probe(scratch_package(tmp_path / "a"))
    assert "/scratch/camless_fmu/" in clean["package"]
    assert clean["F"] == 700.0 and all(clean["compiled"].values()) and clean["warnings"] == []
    edited = probe(scratch_package(tmp_path / "b", [TRIPLE_GAS]))
    assert edited["F"] == 2100.0
    assert not any(edited["compiled"].values())
    assert len(edited["warnings"]) == 1, edited["warnings"]
    assert "camless_fmu.physics.gas" in edited["warnings"][0] and _compiled.REBUILD in edited["warnings"][0]
    assert "camless_fmu.physics.hydraulic" not in edited["warnings"][0]      # only what changed is named


def test_a_compiled_module_is_stale_when_its_py_or_pxd_changes(tmp_path):
    """:func:`camless_fmu._compiled.stale` on a package of one compiled module: current, then its
    ``.py`` edited, its ``.pxd`` edited, or its manifest entry missing."""
    import importlib.machinery

    pkg = tmp_path / "camless_fmu"
    (pkg / "physics").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "physics" / "__init__.py").write_text("")
    py, pxd = pkg / "physics" / "gas.py", pkg / "physics" / "gas.pxd"
    py.write_text("x = 1\n")
    pxd.write_text("cdef double x\n")
    (pkg / "physics" / ("gas" + importlib.machinery.EXTENSION_SUFFIXES[0])).write_bytes(b"")
    assert _compiled.stale(pkg) == ["camless_fmu.physics.gas"]                 # not in a manifest
    _compiled.write_manifest(pkg, {"camless_fmu.physics.gas": _compiled.source_hashes(py)})
    assert _compiled.stale(pkg) == []
    pxd.write_text("cdef double x, y\n")
    assert _compiled.stale(pkg) == ["camless_fmu.physics.gas"]
    _compiled.write_manifest(pkg, {"camless_fmu.physics.gas": _compiled.source_hashes(py)})
    py.write_text("x = 2\n")
    assert _compiled.stale(pkg) == ["camless_fmu.physics.gas"]
    pxd.unlink()                       # an FMU carries no .pxd: the .py alone is compared
    _compiled.write_manifest(pkg, {"camless_fmu.physics.gas": {"py": _compiled.source_hashes(py)["py"], "pxd": "x"}})
    assert _compiled.stale(pkg) == []


def test_the_install_recorded_the_sources_of_every_extension():
    """The build wrote the manifest, and this install's extensions are current (a stale one
    would make every module run as Python: ``test_every_module_of_the_step_path_is_compiled``)."""
    if _compiled.pure_requested() or not any(_compiled.compiled_modules().values()):
        pytest.skip("no compiled modules in this install")
    assert set(_compiled.read_manifest()) >= set(_compiled.COMPILED_MODULES)
    assert _compiled.stale() == []


BUILD_ONE = """
import sys, zipfile
from camless_fmu.fmi.build import build_fmus
fmu, = build_fmus(sys.argv[1], ["HydraulicValvePlant"])
with zipfile.ZipFile(fmu) as z:
    names = [n for n in z.namelist() if n.startswith("resources/camless_fmu/")]
    gas = z.read("resources/camless_fmu/physics/gas.py").decode()
print(repr((names, gas)))
"""


@pytest.mark.slow
def test_the_build_never_ships_a_stale_extension(tmp_path):
    """``camless-fmu build`` from a package whose ``physics/gas.py`` changed after it was
    compiled: the FMU carries the edited ``.py`` modules and no extension, and the build says
    why and how to rebuild; from the package as built, the FMU carries the extensions."""
    import ast
    import importlib.machinery

    if _compiled.pure_requested() or not any(_compiled.compiled_modules().values()):
        pytest.skip("no compiled modules in this install")

    def built(folder):
        p = run_in(folder, BUILD_ONE, folder / "fmus")
        names, gas = ast.literal_eval(p.stdout.strip().splitlines()[-1])
        extensions = [n for n in names if n.endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES))]
        return extensions, gas, p.stderr

    extensions, gas, log = built(scratch_package(tmp_path / "a"))
    assert "resources/camless_fmu/physics/gas" + importlib.machinery.EXTENSION_SUFFIXES[0] in extensions
    assert "compiled from other sources" not in log
    extensions, gas, log = built(scratch_package(tmp_path / "b", [TRIPLE_GAS]))
    assert extensions == [] and TRIPLE_GAS[2] in gas
    assert "camless_fmu.physics.gas" in log and _compiled.REBUILD in log
