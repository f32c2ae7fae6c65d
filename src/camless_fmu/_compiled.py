"""Which modules of the step path run compiled, and how to run them all as Python.

The step path (the physics cores, the exact flows, the parameter views) is written once, in
Python. Next to some of those modules sits a ``.pxd`` file that declares, for Cython, the C
types of their attributes and locals. When the package is installed with a C compiler
(``pip install``, see ``setup.py``), Cython compiles each of those modules from the same
``.py`` file into an extension module beside it, which Python then imports instead of the
``.py``; a build without Cython or a compiler installs the Python modules alone, and an FMU
carries both (a Python whose ABI does not match the extension's tag imports the ``.py``).

The compiled module is the same code: every result is the same to the bit, which
``tests/test_compiled.py`` checks by running the same trajectories with and without the
compiled modules.

``CAMLESS_FMU_PURE=1`` in the environment, set before ``camless_fmu`` is first imported, makes
every ``camless_fmu`` module load from its ``.py`` (mutation testing, debugging, coverage). The
same happens, with a warning, when a compiled file of this interpreter's tag cannot be loaded
(an FMU moved to a Linux with an older C library, a damaged file): the FMU then runs on its
``.py`` modules instead of failing to import.

**An extension is used only with the sources it was compiled from.** An edit of a ``.py``
would otherwise change nothing: the extension beside it wins the import. The build (``setup.py``,
``build_ext``) writes :data:`MANIFEST` beside ``__init__.py``: for each module it compiled, the
SHA-256 of its ``.py`` and ``.pxd``. At ``import camless_fmu`` (:func:`stale`) each extension
file present is compared with its sources; if one differs, or is not in the manifest, every
``camless_fmu`` module is loaded from its ``.py`` (compiled modules declare each other's types,
so they are used all together or not at all), with one warning naming the stale modules and
the command that rebuilds them. An FMU carries the manifest's entries of its extensions and no
``.pxd``; there the ``.py`` is compared, and the extension file itself (its SHA-256, recorded by
the FMU build): an extension from another build counts as stale. ``camless-fmu build`` never
ships a stale extension (:mod:`camless_fmu.fmi.build`).

**All or none.** A set of extensions with one missing (an FMU with a file taken out) cannot be
imported: the others were compiled against its types. :func:`unloadable` names the missing one
and every module is loaded from its ``.py``. Where no extension matches the interpreter (another
Python version) the ``.py`` modules run without a word, as intended. Why the ``.py`` modules run
instead of the extensions is kept in :data:`FALLBACK`, which an FMU logs at instantiation.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.abc
import importlib.machinery
import json
import os
import sys
from pathlib import Path

__all__ = ["COMPILED_MODULES", "MANIFEST", "REBUILD", "FALLBACK", "beside_source", "compiled_modules",
           "pure_requested", "install_pure_finder", "unloadable", "source_hashes", "file_hash", "read_manifest",
           "write_manifest", "stale"]

ROOT = Path(__file__).resolve().parent
#: the file beside ``__init__.py`` that records the sources each extension was compiled from
MANIFEST = "_compiled.json"
#: what rebuilds the extensions of an editable install (from the checkout)
REBUILD = "pip install -e ."
#: why the ``.py`` modules run instead of the extensions beside them (None: they do not, or on request)
FALLBACK: str | None = None


def beside_source(suffixes, root: Path = ROOT) -> dict:
    """``{module: file}`` for the ``camless_fmu`` modules below ``root`` whose ``.py`` has a file
    ending in one of ``suffixes`` beside it (``x.pxd``, ``x.cpython-311-x86_64-linux-gnu.so``);
    of several, the first suffix's, as the import system would choose. Sorted by module."""
    found = {}
    for folder, _, names in os.walk(root):
        for suffix in suffixes:
            for n in names:
                source = n[: -len(suffix)] + ".py"
                if n.endswith(suffix) and source in names:
                    rel = Path(folder, source).relative_to(root).with_suffix("")
                    found.setdefault(".".join(("camless_fmu", *rel.parts)), Path(folder, n))
    return dict(sorted(found.items()))


#: the modules ``setup.py`` compiles: those with a ``.pxd`` beside their ``.py`` (found by a walk
#: of the source tree, so that adding a ``.pxd`` is all it takes; an FMU carries no ``.pxd``, and
#: there :func:`unloadable` looks at the extension files it carries instead)
COMPILED_MODULES = tuple(beside_source([".pxd"]))


def pure_requested() -> bool:
    """``CAMLESS_FMU_PURE`` is set to something other than ``""`` or ``"0"``."""
    return os.environ.get("CAMLESS_FMU_PURE", "") not in ("", "0")


class _SourceOnlyFinder(importlib.abc.MetaPathFinder):
    """Find ``camless_fmu`` submodules among source files only (no extension modules)."""

    def find_spec(self, name, path, target=None):
        if not name.startswith("camless_fmu.") or path is None:
            return None
        loaders = [(importlib.machinery.SourceFileLoader, importlib.machinery.SOURCE_SUFFIXES)]
        for entry in path:
            spec = importlib.machinery.FileFinder(entry, *loaders).find_spec(name)
            if spec is not None:
                return spec
        return None


def install_pure_finder(reason: str | None = None) -> None:
    """Make every later import of a ``camless_fmu`` submodule load its ``.py``; ``reason``: why,
    where the extensions were not turned off on request (:data:`FALLBACK`)."""
    global FALLBACK
    if reason is not None:
        FALLBACK = reason
    if not any(isinstance(f, _SourceOnlyFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _SourceOnlyFinder())


def unloadable(root: Path = ROOT) -> str | None:
    """Why a compiled module beside its ``.py`` cannot be loaded here (the first one), or None.

    A module of the manifest that has its ``.py`` but no extension of this interpreter's tag,
    while others have one, makes the set partial. Then each extension file of this tag is opened
    with the dynamic loader, which resolves its C library symbols: what importing it would do
    first. The walk finds the extension files present (in an FMU, those of the modules it ships)."""
    present = beside_source(importlib.machinery.EXTENSION_SUFFIXES, root)
    if present:
        sources = beside_source([".py"], root)
        missing = [m for m in read_manifest(root) if m in sources and m not in present]
        if missing:
            return (f"{', '.join(missing)}: no compiled module for this interpreter beside the .py, while the "
                    f"other compiled modules have theirs (a partial set)")
    for f in present.values():
        try:
            ctypes.CDLL(str(f))
        except OSError as e:
            return f"{f.name}: {e}"
    return None


def file_hash(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def source_hashes(source: Path) -> dict:
    """``{"py": sha256, "pxd": sha256}`` of a module's ``.py`` and, if present, its ``.pxd``."""
    out = {}
    for kind in ("py", "pxd"):
        f = Path(source).with_suffix("." + kind)
        if f.is_file():
            out[kind] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def read_manifest(root: Path = ROOT) -> dict:
    """``{module: {"py": sha256, "pxd": sha256}}`` of the extensions built below ``root``
    (empty when there is no manifest)."""
    try:
        return json.loads((Path(root) / MANIFEST).read_text()).get("modules", {})
    except (OSError, ValueError):
        return {}


def write_manifest(root: Path, modules: dict) -> Path:
    """Write :data:`MANIFEST` below ``root`` with ``modules`` (``{module: hashes}``)."""
    path = Path(root) / MANIFEST
    path.write_text(json.dumps({"modules": dict(sorted(modules.items()))}, indent=1) + "\n")
    return path


def stale(root: Path = ROOT) -> list:
    """The modules below ``root`` whose extension file was compiled from other sources than the
    ``.py`` (and ``.pxd``, where there is one) beside it, is not in the manifest, or is not the
    file the manifest records (``"so"``, in an FMU). Sorted."""
    manifest = read_manifest(root)
    out = []
    for name, ext in beside_source(importlib.machinery.EXTENSION_SUFFIXES, root).items():
        built = manifest.get(name)
        now = source_hashes(ext.with_name(ext.name.split(".", 1)[0] + ".py"))
        if built is None or any(built.get(kind) != digest for kind, digest in now.items()):
            out.append(name)
        elif "so" in built and built["so"] != file_hash(ext):
            out.append(name)
    return out


def compiled_modules() -> dict:
    """``{module: True if it was loaded from an extension module}`` for :data:`COMPILED_MODULES`
    (imports them)."""
    out = {}
    for name in COMPILED_MODULES:
        __import__(name)
        loader = getattr(sys.modules[name], "__loader__", None)
        out[name] = isinstance(loader, importlib.machinery.ExtensionFileLoader)
    return out
