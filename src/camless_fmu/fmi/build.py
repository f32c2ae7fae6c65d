"""Build the FMUs with pythonfmu: one command, every FMU into ``fmus/``.

Each FMU's script (the entry point pythonfmu loads) is written at build time from the
declaration of the FMU (:data:`camless_fmu.fmi.registry.FMUS`, :func:`script`): it imports the
generic slave and the FMU's spec, nothing else. An FMU's resources hold only what its script
imports of ``camless_fmu``: the package's ``__init__``, the FMI layer it runs on
(``fmi/spec.py``, ``fmi/slave.py``, ``fmi/model_description.py``), its own spec module and the
physics it steps (its core, the parameter records, the exact flows). :func:`runtime_files` finds that set by walking the
``camless_fmu`` imports of the script, statically, so the build, the staleness check of the
runner and the archive test all use the same list. The FMU then runs without the source tree
(it needs a Python 3.10 to 3.13 with numpy; its Linux binary finds one, ``camless_fmu.fmi.binary``).

Beside those files the FMU's package carries three records (:func:`build_records`): the build
name of the package it came from (``camless_fmu.__version__``, which names its model description,
its GUID and every run's metadata), the manifest entries of the compiled modules it carries
(``camless_fmu._compiled``), and the digest of the sources of its loader (:data:`LOADER_RECORD`,
so that an FMU built before the loader changed counts as stale). A compiled module whose source
changed since it was compiled is never shipped: if the package has one, the FMUs carry the
``.py`` modules alone, with a warning saying how to rebuild.
"""

from __future__ import annotations

import ast
import importlib.machinery
import json
import logging
import sys
import zipfile
from xml.etree import ElementTree
import tempfile
from pathlib import Path

from camless_fmu import __version__, _compiled, _version
from camless_fmu.fmi.registry import FMUS, SPECS, select

__all__ = ["build_fmus", "ensure_fmus", "runtime_files", "build_records", "script", "PACKAGE_DIR", "PATH_HELPER",
           "DEFAULT_FMU_DIR"]

PACKAGE_DIR = Path(__file__).resolve().parents[1]
#: shipped at the top of every FMU's resources, beside its script
PATH_HELPER = PACKAGE_DIR / "fmi" / "scripts" / "_camless_path.py"
DEFAULT_FMU_DIR = Path("fmus")
#: the record of the loader's sources in the FMU's package (``camless_fmu.fmi.binary``)
LOADER_RECORD = "_loader_sources.txt"

log = logging.getLogger("camless_fmu.fmi.build")


def _module_file(name: str) -> Path:
    """The source file of the ``camless_fmu`` module ``name`` (a package: its ``__init__``)."""
    rel = Path(*name.split(".")[1:])
    pkg = PACKAGE_DIR / rel / "__init__.py"
    return pkg if pkg.exists() else PACKAGE_DIR / rel.with_suffix(".py")


_IMPORTS: dict = {}     # (path, mtime, size) -> the camless_fmu modules the file imports


def _imports(path: Path, source: str | None = None) -> set[str]:
    """The ``camless_fmu`` modules a source file (or its ``source`` text) imports, at any depth
    of its code (a file's answer is kept while it is unchanged)."""
    if source is None:
        st = path.stat()
        key = (str(path), st.st_mtime_ns, st.st_size)
        if key not in _IMPORTS:
            _IMPORTS[key] = _imports(path, path.read_text())
        return set(_IMPORTS[key])
    found = set()
    for node in ast.walk(ast.parse(source, str(path))):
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


#: the script of every FMU, written at build time from its declaration (pythonfmu copies it
#: into the archive's resources); :data:`PATH_HELPER` is shipped beside it.
SCRIPT = '''"""FMU entry point for {tool}: {model} (see {module}.{spec})."""

import _camless_path

_camless_path.extend(__file__)  # before the first import of camless_fmu: see _camless_path

{imports}
from {module} import {spec}


hold_script_namespace(globals())  # {hold}


class {model}({base}):
    spec = {spec}
{tail}'''

#: pythonfmu 0.7 runs the script again at every fmi2Instantiate (the module's namespace as its
#: globals, a new dict as its locals) and keeps a reference to every class it finds in those
#: locals: a class statement run there would leave a new class behind per instantiation
_ONE_CLASS = '''

# pythonfmu runs this script again at every instantiation and keeps every class it finds: give it
# the class made when the module was imported, not a new one (and not the imported base)
{model} = globals().get("{model}", {model})
del {base}
'''

#: what the script of each FMI version imports its slave from
_SCRIPT_FMI = {
    2: dict(tool="pythonfmu", base="Fmi2Slave",
            imports="from camless_fmu.fmi.slave import CamlessSlave as Fmi2Slave, hold_script_namespace",
            hold="works around a reference-count bug of pythonfmu 0.7", tail=_ONE_CLASS),
    3: dict(tool="pythonfmu3", base="Fmi3Slave",
            imports="from camless_fmu.fmi.slave_core import hold_script_namespace\n"
                    "from camless_fmu.fmi.slave3 import CamlessSlave3 as Fmi3Slave",
            hold="balances the reference findClass releases on each instantiation", tail=""),
}


def script(model_name: str, fmi: int = 2) -> str:
    """The FMU script of ``model_name`` for FMI ``fmi`` (2 or 3)."""
    if model_name not in FMUS:
        raise ValueError(f"no FMU {model_name!r} is declared in camless_fmu.fmi.registry.FMUS")
    module, spec = FMUS[model_name]
    fields = dict(model=model_name, module=module, spec=spec, **_SCRIPT_FMI[fmi])
    fields["tail"] = fields["tail"].format(**fields)
    return SCRIPT.format(**fields)


def runtime_files(model_name: str, fmi: int = 2) -> dict[str, Path]:
    """Archive name under ``resources/`` -> source file, for what the FMU's script imports."""
    name = f"{model_name}.py"
    return _closure(list(_imports(Path(name), script(model_name, fmi))), set(), name)


def _closure(todo, seen, script: str) -> dict[str, Path]:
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
                raise ValueError(f"{script} imports {name}, which has no source file")
            todo.extend(_imports(f))
    files = {}
    # compiled modules are shipped together or not at all: none while any one is stale
    compiled = not stale_extensions()
    for name in sorted(seen):
        f = _module_file(name)
        for g in (f, _extension_file(f) if compiled else None):
            if g is not None:
                files["camless_fmu/" + g.relative_to(PACKAGE_DIR).as_posix()] = g
    return files


def _extension_file(source: Path) -> Path | None:
    """The compiled extension module built from ``source`` for this interpreter, if there is one
    (``camless_fmu._compiled``): the FMU carries it beside the ``.py``, which a Python of
    another ABI imports instead (unless a compiled module of the package is stale,
    :func:`stale_extensions`)."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        f = source.with_name(source.stem + suffix)
        if f.exists():
            return f
    return None


_WARNED: set = set()


def stale_extensions() -> list:
    """The package's compiled modules built from other sources than their ``.py`` and ``.pxd``
    now (:func:`camless_fmu._compiled.stale`); warned about once per process and list."""
    found = _compiled.stale(PACKAGE_DIR)
    if found and tuple(found) not in _WARNED:
        _WARNED.add(tuple(found))
        log.warning("compiled from other sources than their .py: %s; the FMUs carry the .py modules alone "
                    "(rebuild the extensions with %s, then the FMUs)", ", ".join(found), _compiled.REBUILD)
    return found


def build_records(model_name: str, fmi: int = 2, files: dict | None = None) -> dict[str, bytes]:
    """Archive name under ``resources/`` -> contents, for the records the build writes into the
    FMU's package: its build name, the manifest entries of the compiled modules it carries
    (of ``files``, default :func:`runtime_files`) and the digest of its loader's sources."""
    from camless_fmu.fmi.binary import loader_digest

    out = {f"camless_fmu/{_version.RECORD}": (__version__ + "\n").encode(),
           f"camless_fmu/{LOADER_RECORD}": f"{loader_digest()}  camless_fmu/fmi/loader\n".encode()}
    modules = {}
    manifest = _compiled.read_manifest(PACKAGE_DIR)
    for arc, f in (files if files is not None else runtime_files(model_name, fmi)).items():
        if not arc.endswith(".py"):
            rel = f.relative_to(PACKAGE_DIR).parts
            name = ".".join(("camless_fmu", *rel[:-1], f.name.split(".", 1)[0]))
            modules[name] = {"py": manifest[name]["py"], "so": _compiled.file_hash(f)}
    if modules:
        out[f"camless_fmu/{_compiled.MANIFEST}"] = (json.dumps({"modules": dict(sorted(modules.items()))},
                                                               indent=1) + "\n").encode()
    return out


def _install_loader(fmu: Path, name: str, fmi: int) -> None:
    """Rewrite the archive with pythonfmu's Linux library corrected and the loader in front of it
    (``camless_fmu.fmi.binary``)."""
    from camless_fmu.fmi.binary import LINUX_PLATFORM, linux_binaries

    folder = f"binaries/{LINUX_PLATFORM[fmi]}/"
    member = f"{folder}{name}.so"
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename == member:
                for file, data in linux_binaries(zin.read(item), name, fmi).items():
                    info = zipfile.ZipInfo(folder + file, item.date_time)
                    info.external_attr, info.compress_type = item.external_attr, zipfile.ZIP_DEFLATED
                    zout.writestr(info, data)
            else:
                zout.writestr(item, zin.read(item))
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
            sources = runtime_files(name, fmi=fmi)
            files = {arc: src.read_bytes() for arc, src in sources.items()}
            for arc, data in {**files, **build_records(name, fmi=fmi, files=sources)}.items():
                target = tmp / arc
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(data)
            # the script in a folder of its own, with _camless_path.py beside it: pythonfmu 0.7
            # imports the script from its folder before it copies the project files
            folder = tmp / "script"
            folder.mkdir()
            entry = folder / f"{name}.py"
            entry.write_text(script(name, fmi))
            (folder / PATH_HELPER.name).write_bytes(PATH_HELPER.read_bytes())
            try:
                fmu = Path(FmuBuilder.build_FMU(entry, dest=dest, project_files=[tmp / "camless_fmu", PATH_HELPER]))
            finally:   # pythonfmu 0.7 leaves the script's folder on sys.path; it is about to go
                while str(folder) in sys.path:
                    sys.path.remove(str(folder))
            _install_loader(fmu, name, fmi)
            out.append(fmu)
    return out


# -- staleness ---------------------------------------------------------------------------------
def _fmu_matches_spec(path: Path, spec) -> bool:
    """True when the FMU is of this build (its model description's GUID), has the spec's
    variables and carries the current package code."""
    from camless_fmu.fmi.model_description import model_guid

    try:
        with zipfile.ZipFile(path) as z:
            root = ElementTree.fromstring(z.read("modelDescription.xml"))
            if root.get("guid") != model_guid(spec) or root.get("version") != __version__:
                return False
            names = [v.get("name") for v in root.iter("ScalarVariable")]
            if names != [v["name"] for v in spec.variables()]:
                return False
            sources = runtime_files(spec.model_name)
            files = {arc: f.read_bytes() for arc, f in sources.items()}
            files.update(build_records(spec.model_name, files=sources))
            shipped = {n[len("resources/"):] for n in z.namelist()
                       if n.startswith("resources/camless_fmu/") and not n.endswith("/")}
            if shipped != set(files):
                return False
            if z.read(f"resources/{spec.model_name}.py").decode() != script(spec.model_name):
                return False
            files[PATH_HELPER.name] = PATH_HELPER.read_bytes()
            for arc, data in files.items():
                if z.read("resources/" + arc) != data:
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
