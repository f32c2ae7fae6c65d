"""The package by layer, lean FMU archives, and an FMU runtime without scipy."""

import ast
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from camless_fmu.fmi.build import build_records, runtime_files, script
from camless_fmu.fmi.registry import SPECS

PKG = Path(__file__).resolve().parents[1] / "src" / "camless_fmu"
#: each layer may import the layers listed before it (and itself)
LAYERS = ["physics", "fmi", "cosim", "studies", "analysis", "api", "cli"]
#: the layers that are one module at the top of the package
MODULES = ("cli",)
#: the only layer that draws (imports matplotlib)
PLOTS = "analysis"


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "camless_fmu" or len(parts) == 1:
        return None
    return parts[1]


def _imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.level:
                raise AssertionError(f"{path}: relative import of {node.module!r}; use absolute imports")
            yield node.module, node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno


def test_no_import_from_a_lower_layer_to_a_higher_one():
    bad = []
    for f in PKG.rglob("*.py"):
        rel = f.relative_to(PKG)
        own = rel.parts[0].removesuffix(".py") if len(rel.parts) > 1 or rel.stem in MODULES else None
        if own not in LAYERS:
            continue
        for mod, line in _imports(f):
            target = _layer(mod)
            if target in LAYERS and LAYERS.index(target) > LAYERS.index(own):
                bad.append(f"{rel}:{line} ({own}) imports {mod} ({target})")
    assert not bad, "imports running up the layers:\n" + "\n".join(bad)


def test_every_package_is_a_layer():
    """A new package joins the order above, or the import walk would not see it."""
    packages = sorted(d.name for d in PKG.iterdir() if (d / "__init__.py").exists())
    assert packages == sorted(set(LAYERS) - set(MODULES)), packages


def test_only_the_analysis_layer_draws():
    bad = []
    for f in PKG.rglob("*.py"):
        rel = f.relative_to(PKG)
        if rel.parts[0] == PLOTS:
            continue
        bad += [f"{rel}:{line} imports {mod}" for mod, line in _imports(f) if mod.split(".")[0] == "matplotlib"]
    assert not bad, "plots drawn outside analysis/:\n" + "\n".join(bad)


def test_physics_knows_nothing_of_fmi():
    for f in (PKG / "physics").rglob("*.py"):
        for mod, line in _imports(f):
            assert mod.split(".")[0] not in ("pythonfmu", "fmpy", "pythonfmu3"), f"{f.name}:{line} imports {mod}"


def test_no_module_over_about_400_lines():
    long = {str(f.relative_to(PKG)): n for f in PKG.rglob("*.py")
            if (n := len(f.read_text().splitlines())) > 420}
    assert not long, long


def test_the_controllers_parts_are_small():
    """The controller is the paper's law and named parts: no function of its modules longer than
    about 50 lines (the phases, the learning and the sampling included)."""
    long = {}
    for name in ("controller", "phases", "sampling", "learning", "timing", "observer"):
        tree = ast.parse((PKG / "physics" / f"{name}.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > 55:
                    long[f"{name}.{node.name}"] = n
    assert not long, long


def test_each_fmu_is_declared_once_and_its_script_written_from_it():
    """``FMUS`` is the one list of the FMUs: the specs are looked up from it (a name that is not
    its spec's model name is refused), and the build writes each FMU's script from it (no script
    is written by hand). A script imports the slave and its own spec, and defines one class of
    the FMU's name on the slave of its FMI version."""
    from camless_fmu.fmi import registry
    from camless_fmu.fmi.build import PATH_HELPER, script

    assert list(SPECS) == list(registry.FMUS)
    assert sorted(p.name for p in PATH_HELPER.parent.glob("*.py")) == [PATH_HELPER.name]
    for name, (module, attribute) in registry.FMUS.items():
        assert SPECS[name] is getattr(__import__(module, fromlist=[attribute]), attribute)
        for fmi, slave in ((2, "camless_fmu.fmi.slave"), (3, "camless_fmu.fmi.slave3")):
            tree = ast.parse(script(name, fmi))
            own = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and "camless_fmu" in n.module}
            assert own == {slave, module} | ({"camless_fmu.fmi.slave_core"} if fmi == 3 else set()), (name, fmi)
            classes = [n for n in tree.body if isinstance(n, ast.ClassDef)]
            assert [(c.name, c.bases[0].id) for c in classes] == [(name, f"Fmi{fmi}Slave")]
    with pytest.raises(ValueError, match="model_name is 'PiezoElectrical'"):
        registry._spec("Piezo", "camless_fmu.fmi.specs.piezo", "PIEZO")
    with pytest.raises(ValueError, match="no FMU 'NoSuchModel' is declared"):
        script("NoSuchModel")


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SPECS))
def test_fmu_archive_holds_only_what_it_imports(fmu_dir, name, tmp_path):
    """The archive lists its own core and the FMI layer; a clean interpreter with only the
    resources on its path imports the FMU's script and uses every shipped module (the compiled
    one where the archive has it for this interpreter, and the ``.py`` when the compiled file's
    ABI tag is not this interpreter's), and scipy is not among the modules loaded."""
    with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
        shipped = sorted(n[len("resources/"):] for n in z.namelist()
                         if n.startswith("resources/camless_fmu/") and not n.endswith("/"))
        size = sum(i.file_size for i in z.infolist() if i.filename.startswith("resources/")
                   and i.filename.endswith(".py"))
        z.extractall(tmp_path)
    records = build_records(name)
    assert shipped == sorted(set(runtime_files(name)) | set(records))
    for arc, data in records.items():                      # the build name, the compiled modules' sources
        assert (tmp_path / "resources" / arc).read_bytes() == data
    assert (tmp_path / "resources" / f"{name}.py").read_text() == script(name)   # the script as written
    for forbidden in ("cosim/", "studies/", "analysis/", "cli.py", "registry.py", "build.py"):
        assert not any(forbidden in s for s in shipped), (name, forbidden)
    # measured 128-230 kB (the cascade controller's carry its learning, physics/learning.py)
    assert size < 250_000, f"{name}: {size} bytes of Python in the resources"
    import importlib.machinery

    sources = [s for s in shipped if s.endswith(".py")]
    compiled = {s.split(".")[0] + ".py": s for s in shipped if s.endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES))}
    assert set(compiled) <= set(sources), "a compiled module without its .py"
    resources = tmp_path / "resources"
    used = _modules_used(resources, name, tmp_path)
    assert used == sorted(compiled.get(s, s) for s in sources), \
        f"{name}: shipped but not imported: {sorted(set(shipped) - set(used))}"
    assert _modules_used(resources, name, tmp_path, pure=True) == sources   # CAMLESS_FMU_PURE=1
    if not compiled:
        return
    # a compiled file this interpreter cannot load (an older C library, a damaged file): the
    # .py modules run, with a warning
    first = resources / sorted(compiled.values())[0]
    good = first.read_bytes()
    first.write_bytes(b"not a shared object")
    assert _modules_used(resources, name, tmp_path) == sources
    first.write_bytes(good)
    if name == "HydraulicValvePlant":
        # a shipped .py edited after the build (its compiled module is then stale): the .py
        # modules run (the same check for every FMU: camless_fmu._compiled.stale)
        edited = resources / "camless_fmu/physics/gas.py"
        text = edited.read_text()
        edited.write_text(text + "\n# edited\n")
        assert _modules_used(resources, name, tmp_path) == sources
        edited.write_text(text)
    # a Python of another ABI ignores the compiled files: the .py modules run
    for s in compiled.values():
        f = resources / s
        f.rename(f.with_name(f.name.split(".")[0] + ".cpython-399-x86_64-linux-gnu.so"))
    assert _modules_used(resources, name, tmp_path) == sources


def _modules_used(resources, name, tmp_path, pure=False):
    """The camless_fmu files a clean interpreter loads for the FMU script (relative paths)."""
    script = resources / f"{name}.py"
    code = (
        "import sys, json, runpy\n"
        f"sys.path[:] = [{str(resources)!r}] + [p for p in sys.path if 'site-packages' in p or 'lib/python' in p and 'src' not in p]\n"
        f"runpy.run_path({str(script)!r})\n"
        "mods = sorted(m for m in sys.modules if m.startswith('camless_fmu'))\n"
        "files = sorted(getattr(sys.modules[m], '__file__', '') for m in mods)\n"
        "print(json.dumps(dict(files=files, scipy=any(m == 'scipy' or m.startswith('scipy.') for m in sys.modules))))\n")
    env = {k: v for k, v in os.environ.items() if k != "CAMLESS_FMU_PURE"}
    if pure:
        env["CAMLESS_FMU_PURE"] = "1"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120,
                         env=env)
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout.strip().splitlines()[-1])
    assert not info["scipy"], f"{name} imports scipy at run time"
    return sorted(str(Path(f).relative_to(resources)) for f in info["files"])


def test_own_matrix_exponential_matches_scipy_and_a_40_digit_reference():
    from scipy.linalg import expm as scipy_expm
    import mpmath

    from camless_fmu.physics.hydraulic import HydraulicPlant
    from camless_fmu.physics.linear import expm
    from camless_fmu.physics.servo import ServoValve

    mpmath.mp.dps = 40
    mats = [HydraulicPlant().free.A, ServoValve().flow.A, np.array([[0.0, 1.0], [0.0, 0.0]]),
            np.array([[-2.0, 1.0, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -2.0]])]  # defective
    rng = np.random.default_rng(1)
    mats += [rng.normal(size=(4, 4)) * 3.0 for _ in range(3)]
    for A in mats:
        n = A.shape[0]
        for h in (1e-7, 20e-6, 1e-4, 1e-3, 1.0):
            M = np.zeros((2 * n, 2 * n))
            M[:n, :n] = A * h
            M[:n, n:] = np.eye(n) * h
            if np.abs(M).max() > 50:
                continue
            ref = np.array(mpmath.expm(mpmath.matrix(M.tolist())).tolist(), dtype=float)
            scale = np.abs(ref).max(axis=1, keepdims=True)
            mine = expm(M)
            assert np.max(np.abs(mine - ref) / scale) < 1e-13, (A, h)
            assert np.max(np.abs(mine - scipy_expm(M)) / scale) < 1e-9, (A, h)
    assert np.allclose(expm(np.zeros((3, 3))), np.eye(3))
    with pytest.raises(ValueError, match="square"):
        expm(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        expm(np.array([[np.nan]]))
