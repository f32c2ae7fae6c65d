"""Where the FMUs are built when the user names no folder.

The FMUs are build artefacts (about 18 MB for the seven): they go to the package's own folder,
never to the current one. That folder is, in this order, ``$CAMLESS_FMU_DIR``; the checkout's
``fmus/`` when the package runs from a checkout (an editable install); otherwise the user's
cache folder (``$XDG_CACHE_HOME/camless-fmu/fmus``, by default ``~/.cache/camless-fmu/fmus``;
``%LOCALAPPDATA%\\camless-fmu\\fmus`` on Windows). Each command that builds says where.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["default_fmu_dir", "CHECKOUT"]

_ROOT = Path(__file__).resolve().parents[3]
#: the checkout the package runs from, or None (an installed wheel)
CHECKOUT = _ROOT if (_ROOT / "pyproject.toml").is_file() and (_ROOT / "fmus").is_dir() else None


def default_fmu_dir() -> Path:
    """The folder the FMUs are built into and read from when none is named (see the module)."""
    if os.environ.get("CAMLESS_FMU_DIR"):
        return Path(os.environ["CAMLESS_FMU_DIR"])
    if CHECKOUT is not None:
        return CHECKOUT / "fmus"
    if sys.platform == "win32" and os.environ.get("LOCALAPPDATA"):
        return Path(os.environ["LOCALAPPDATA"]) / "camless-fmu" / "fmus"
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(cache) / "camless-fmu" / "fmus"
