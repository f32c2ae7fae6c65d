"""Build the FMUs with pythonfmu: one command, every FMU into ``fmus/``.

An FMU's resources hold only what its script imports of ``camless_fmu``: the package's
``__init__``, the FMI layer it runs on (``fmi/spec.py``, ``fmi/slave.py``,
``fmi/model_description.py``), its own spec module and the physics it steps (its core, the
parameter records, the exact flows). :func:`runtime_files` finds that set by walking the
``camless_fmu`` imports of the script, statically, so the build, the staleness check of the
runner and the archive test all use the same list. The FMU then runs without the source tree
(it needs a Python of the same version with numpy, as every pythonfmu FMU needs its
interpreter).
"""

from __future__ import annotations

import ast
import importlib.machinery
import logging
import zipfile
from xml.etree import ElementTree
import tempfile
from pathlib import Path

from camless_fmu.fmi.registry import SPEC_MODULES, SPECS, select

__all__ = ["build_fmus", "ensure_fmus", "runtime_files", "PACKAGE_DIR", "SCRIPTS_DIR", "DEFAULT_FMU_DIR"]

PACKAGE_DIR = Path(__file__).resolve().parents[1]
SCRIPTS_DIR = PACKAGE_DIR / "fmi" / "scripts"
DEFAULT_FMU_DIR = Path("fmus")

log = logging.getLogger("camless_fmu.fmi.build")


def _module_file(name: str) -> Path:
    """The source file of the ``camless_fmu`` module ``name`` (a package: its ``__init__``)."""
    rel = Path(*name.split(".")[1:])
    pkg = PACKAGE_DIR / rel / "__init__.py"
    return pkg if pkg.exists() else PACKAGE_DIR / rel.with_suffix(".py")


def _imports(path: Path) -> set[str]:
    """The ``camless_fmu`` modules a source file imports, at any depth of its code."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] == "camless_fmu":
                found.add(node.module)
                for a in node.names:  # ``from camless_fmu import x``: x may be a module
                    sub = f"{node.module}.{a.name}"
                    if _module_file(sub).exists():
                        found.add(sub)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "camless_fmu")
    return found


#: the FMI 3.0 script of every FMU, made at build time from the spec module (the FMI 2.0 scripts
#: are files in ``fmi/scripts`` that pythonfmu copies into the archive)
SCRIPT3 = '''"""FMU entry point for pythonfmu3: {model} (see {module}.{spec})."""

import _camless_path

_camless_path.extend(__file__)  # before the first import of camless_fmu: see _camless_path

from camless_fmu.fmi.slave_core import hold_script_namespace
from camless_fmu.fmi.slave3 import CamlessSlave3 as Fmi3Slave
from {module} import {spec}


hold_script_namespace(globals())  # balances the reference findClass releases on each instantiation


class {model}(Fmi3Slave):
    spec = {spec}
'''


def script3(model_name: str) -> str:
    module, spec = SPEC_MODULES[model_name]
    return SCRIPT3.format(model=model_name, module=module, spec=spec)


def runtime_files(model_name: str, fmi: int = 2) -> dict[str, Path]:
    """Archive name under ``resources/`` -> source file, for what the FMU's script imports."""
    if fmi == 3:
        todo, seen = [SPEC_MODULES[model_name][0], "camless_fmu.fmi.slave3", "camless_fmu.fmi.slave_core"], set()
        return _closure(todo, seen)
    script = SCRIPTS_DIR / f"{model_name}.py"
    if not script.exists():
        raise ValueError(f"no FMU script for {model_name!r} in {SCRIPTS_DIR}")
    return _closure(list(_imports(script)), set(), script)


def _closure(todo, seen, script=None) -> dict[str, Path]:
    while todo:
        mod = todo.pop()
        parts = mod.split(".")
        for i in range(1, len(parts) + 1):  # parent packages are imported first
            name = ".".join(parts[:i])
            if name in seen:
                continue
            seen.add(name)
            f = _module_file(name)
            if not f.exists():
                raise ValueError(f"{script.name if script else 'the FMU'} imports {name}, which has no source file")
            todo.extend(_imports(f))
    files = {}
    for name in sorted(seen):
        f = _module_file(name)
        for g in (f, _extension_file(f)):
            if g is not None:
                files["camless_fmu/" + g.relative_to(PACKAGE_DIR).as_posix()] = g
    return files


def _extension_file(source: Path) -> Path | None:
    """The compiled extension module built from ``source`` for this interpreter, if there is one
    (``camless_fmu._compiled``): the FMU carries it beside the ``.py``, which a Python of
    another ABI imports instead."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        f = source.with_name(source.stem + suffix)
        if f.exists():
            return f
    return None


def _correct_linux_binary(fmu: Path, name: str) -> None:
    """Rewrite the archive with pythonfmu's Linux library corrected (``camless_fmu.fmi.binary``)."""
    import zipfile

    from camless_fmu.fmi.binary import correct_export_library

    member = f"binaries/linux64/{name}.so"
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == member:
                data = correct_export_library(data, name)
            zout.writestr(item, data)
    tmp.replace(fmu)


def build_fmus(dest: str | Path = DEFAULT_FMU_DIR, names=None, quiet: bool = True, fmi: int = 2) -> list[Path]:
    """Build the FMUs named (default: all) into ``dest``; returns the .fmu paths. ``fmi = 3``
    builds FMI 3.0 FMUs with pythonfmu3 (the same specs, the same physics)."""
    if fmi == 3:
        from pythonfmu3 import FmuBuilder
    else:
        from pythonfmu import FmuBuilder

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    names = select(names, SPECS)
    out = []
    for name in names:
        with tempfile.TemporaryDirectory(prefix="camless_build_") as tmp:
            tmp = Path(tmp)
            for arc, src in runtime_files(name, fmi=fmi).items():
                target = tmp / arc
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(src.read_bytes())
            if fmi == 3:
                script = tmp / f"{name}.py"
                script.write_text(script3(name))
            else:
                script = SCRIPTS_DIR / f"{name}.py"
            fmu = Path(FmuBuilder.build_FMU(script, dest=dest,
                                            project_files=[tmp / "camless_fmu", SCRIPTS_DIR / "_camless_path.py"]))
            if fmi == 2:
                _correct_linux_binary(fmu, name)
            out.append(fmu)
    return out


# -- staleness ---------------------------------------------------------------------------------
def _fmu_matches_spec(path: Path, spec) -> bool:
    """True when the FMU has the spec's variables and carries the current package code."""
    try:
        with zipfile.ZipFile(path) as z:
            root = ElementTree.fromstring(z.read("modelDescription.xml"))
            names = [v.get("name") for v in root.iter("ScalarVariable")]
            if names != [v["name"] for v in spec.variables()]:
                return False
            files = runtime_files(spec.model_name)
            shipped = {n[len("resources/"):] for n in z.namelist()
                       if n.startswith("resources/camless_fmu/") and not n.endswith("/")}
            if shipped != set(files):
                return False
            files["_camless_path.py"] = SCRIPTS_DIR / "_camless_path.py"
            for arc, f in files.items():
                if z.read("resources/" + arc) != f.read_bytes():
                    return False
    except Exception:  # noqa: BLE001 - a missing or broken file is rebuilt
        return False
    return True


def ensure_fmus(fmu_dir="fmus", names=None, rebuild=False) -> list:
    """Build the FMUs that are missing or were built from other code; returns those built."""
    fmu_dir = Path(fmu_dir)
    todo = [n for n in (names or SPECS) if rebuild or not _fmu_matches_spec(fmu_dir / f"{n}.fmu", SPECS[n])]
    if todo:
        log.info("building %s into %s", ", ".join(todo), fmu_dir)
        build_fmus(fmu_dir, todo)
    return todo
