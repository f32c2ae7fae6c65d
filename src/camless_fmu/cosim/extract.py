"""FMU files unpacked once per process and content, removed when the process exits."""

from __future__ import annotations

import atexit
import hashlib
import shutil
import tempfile
import threading
from pathlib import Path

__all__ = ["extracted", "process_temp_dir", "remove_extracted"]

_EXTRACTED: dict[str, str] = {}     # sha256 of an FMU file -> the folder it was unpacked into
_TEMP_DIRS: list[str] = []          # other folders of this process, removed with them
_EXTRACT_LOCK = threading.Lock()


def remove_extracted() -> None:
    """Remove the folders :func:`extracted` and :func:`process_temp_dir` made (registered to
    run at exit)."""
    for d in [*_EXTRACTED.values(), *_TEMP_DIRS]:
        shutil.rmtree(d, ignore_errors=True)
    _EXTRACTED.clear()
    _TEMP_DIRS.clear()


def _register_exit() -> None:
    if not (_EXTRACTED or _TEMP_DIRS):
        atexit.register(remove_extracted)


def process_temp_dir(prefix: str) -> str:
    """A new temporary folder that lives as long as the process (removed at exit)."""
    with _EXTRACT_LOCK:
        _register_exit()
        d = tempfile.mkdtemp(prefix=prefix)
        _TEMP_DIRS.append(d)
        return d


def extracted(fmu_path) -> str:
    """The folder an FMU file is unpacked into: once per process and content, removed at exit.

    Every slave of the same FMU content shares the folder, as a native host shares one loaded
    binary between the instances of an FMU (fmpy's ``dlopen`` of the same path returns the same
    library). The folders are removed when the interpreter exits, so that runs, sweeps and test
    sessions leave nothing behind in the temporary directory.
    """
    from fmpy import extract

    digest = hashlib.sha256(Path(fmu_path).read_bytes()).hexdigest()
    with _EXTRACT_LOCK:
        d = _EXTRACTED.get(digest)
        if d is None or not Path(d).is_dir():
            _register_exit()
            d = extract(str(fmu_path), unzipdir=tempfile.mkdtemp(prefix=f"camless-fmu-{digest[:12]}-"))
            _EXTRACTED[digest] = d
        return d
