"""Build the FMUs with pythonfmu: one command, every FMU into ``fmus/``.

Each FMU carries the whole ``camless_fmu`` package in its resources, so it runs without the
source tree (it needs a Python of the same version with numpy and scipy, as every pythonfmu FMU
needs its interpreter).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from .fmu_specs import SPECS

__all__ = ["build_fmus", "PACKAGE_DIR", "SCRIPTS_DIR", "DEFAULT_FMU_DIR"]

PACKAGE_DIR = Path(__file__).resolve().parent
SCRIPTS_DIR = PACKAGE_DIR / "fmu_scripts"
DEFAULT_FMU_DIR = Path("fmus")


def _clean_package_copy(tmp: Path) -> Path:
    dest = tmp / "camless_fmu"
    shutil.copytree(PACKAGE_DIR, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return dest


def build_fmus(dest: str | Path = DEFAULT_FMU_DIR, names=None, quiet: bool = True) -> list[Path]:
    """Build the FMUs named (default: all six) into ``dest``; returns the .fmu paths."""
    from pythonfmu import FmuBuilder

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    names = list(SPECS) if names is None else list(names)
    unknown = sorted(set(names) - set(SPECS))
    if unknown:
        raise ValueError(f"unknown FMU(s) {', '.join(unknown)}; known: {', '.join(SPECS)}")
    out = []
    with tempfile.TemporaryDirectory(prefix="camless_build_") as tmp:
        pkg = _clean_package_copy(Path(tmp))
        for name in names:
            script = SCRIPTS_DIR / f"{name}.py"
            fmu = FmuBuilder.build_FMU(script, dest=dest, project_files=[pkg])
            out.append(Path(fmu))
    return out
