"""The name of a build: the release and a content hash of the package's sources.

``__version__`` is ``RELEASE + "+" + 10 hex digits`` (a PEP 440 local version): the SHA-256 of
every ``.py`` and ``.pxd`` file of the package, by path, so any edit of the code gives another
name, in a checkout, an editable install or a wheel alike. The release (the distribution's
version, ``pyproject.toml`` reads it from here) changes by hand.

An FMU carries only the part of the package its script imports, whose hash would name nothing:
the build writes the name of the package it came from into the FMU's copy (:data:`RECORD`,
beside ``__init__.py``), and a package that holds that file takes its name from it. Only the
FMU build writes it (``camless_fmu.fmi.build``).

This module imports nothing outside the standard library (``setup.py`` and the FMUs import it).
"""

from __future__ import annotations

import hashlib
import os

__all__ = ["RELEASE", "RECORD", "source_digest", "build_name"]

#: the release: the distribution's version
RELEASE = "0.2.0"
#: the file an FMU's copy of the package carries its build name in
RECORD = "_build_name.txt"

_ROOT = os.path.dirname(os.path.abspath(__file__))
_SOURCE_SUFFIXES = (".py", ".pxd")


def source_digest(root: str = _ROOT) -> str:
    """SHA-256 (hex) of the package's source files below ``root``: each one's path relative to
    ``root`` (``/``-separated) and its bytes, in sorted order."""
    files = []
    for folder, dirs, names in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        files.extend(os.path.join(folder, n) for n in names if n.endswith(_SOURCE_SUFFIXES))
    h = hashlib.sha256()
    for rel, path in sorted((os.path.relpath(p, root).replace(os.sep, "/"), p) for p in files):
        with open(path, "rb") as f:
            data = f.read()
        h.update(rel.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return h.hexdigest()


def build_name(root: str = _ROOT) -> str:
    """The build name of the package at ``root``: its :data:`RECORD` if it has one (an FMU's
    copy), otherwise :data:`RELEASE` and the first 10 hex digits of :func:`source_digest`."""
    record = os.path.join(root, RECORD)
    if os.path.isfile(record):
        with open(record, encoding="utf-8") as f:
            return f.read().strip()
    return f"{RELEASE}+{source_digest(root)[:10]}"
