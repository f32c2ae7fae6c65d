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
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import ctypes
import os
import sys
from pathlib import Path

__all__ = ["COMPILED_MODULES", "compiled_modules", "pure_requested", "install_pure_finder", "unloadable"]

#: the modules ``setup.py`` compiles (each has a ``.pxd`` beside it)
COMPILED_MODULES = (
    "camless_fmu.physics.params.views",
    "camless_fmu.physics.linear",
    "camless_fmu.physics.gas",
    "camless_fmu.physics.piezo",
    "camless_fmu.physics.servo",
    "camless_fmu.physics.hydraulic",
    "camless_fmu.physics.lift",
    "camless_fmu.physics.timing",
    "camless_fmu.physics.observer",
    "camless_fmu.physics.sampling",
    "camless_fmu.physics.controller",
    "camless_fmu.fmi.spec",
    "camless_fmu.fmi.slave_core",
    "camless_fmu.fmi.slave",
    "camless_fmu.fmi.specs.piezo",
    "camless_fmu.fmi.specs.servo",
    "camless_fmu.fmi.specs.hydraulic",
    "camless_fmu.fmi.specs.lift",
    "camless_fmu.fmi.specs.controllers",
)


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


def install_pure_finder() -> None:
    """Make every later import of a ``camless_fmu`` submodule load its ``.py``."""
    if not any(isinstance(f, _SourceOnlyFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _SourceOnlyFinder())


def unloadable() -> str | None:
    """Why a compiled module beside its ``.py`` cannot be loaded here (the first one), or None.

    Each extension file of this interpreter's tag is opened with the dynamic loader, which
    resolves its C library symbols: what importing it would do first."""
    root = Path(__file__).resolve().parent
    for name in COMPILED_MODULES:
        source = root.joinpath(*name.split(".")[1:]).with_suffix(".py")
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            f = source.with_name(source.stem + suffix)
            if f.exists():
                try:
                    ctypes.CDLL(str(f))
                except OSError as e:
                    return f"{f.name}: {e}"
                break
    return None


def compiled_modules() -> dict:
    """``{module: True if it was loaded from an extension module}`` for :data:`COMPILED_MODULES`
    (imports them)."""
    out = {}
    for name in COMPILED_MODULES:
        __import__(name)
        loader = getattr(sys.modules[name], "__loader__", None)
        out[name] = isinstance(loader, importlib.machinery.ExtensionFileLoader)
    return out
