"""The Linux binaries of the FMUs: pythonfmu's library, corrected, behind a loader.

**A loader in front.** pythonfmu's export library (pythonfmu 0.7 for FMI 2.0, pythonfmu3 0.3 for
FMI 3.0) runs the model's Python code but does not link libpython: a native host cannot load it
unless a Python is already in the process (``undefined symbol: _Py_NoneStruct``). Each FMU
therefore carries, as ``binaries/<platform>/<modelIdentifier>.so``, a small C library compiled
here from ``loader/`` (:func:`build_loader`): at the first ``fmi2Instantiate`` (or
``fmi3Instantiate*``) it finds a Python, checks it in a child process (version, shared libpython,
numpy), starts it isolated from ``PYTHONHOME`` and ``PYTHONPATH``, then loads pythonfmu's library,
shipped beside it as :data:`STOCK_LIBRARY`, and hands every FMI call to it. Every failure is one
log message through the host's logger and a NULL instance (``loader/loader.h`` says how the
Python is found; docs/import-guide.md, "What your machine needs"). pythonfmu's library starts
Python itself only where none is running (``Py_IsInitialized``, ``PyState.hpp`` of both
projects), so the interpreter the loader started is the one it uses. The loader is compiled with
the system's C compiler (``$CC``, else ``cc``, ``gcc`` or ``clang``) and the FMI headers fmpy ships;
where there is none (or the build does not run on x86-64 Linux), the FMU carries pythonfmu's
library alone as ``<modelIdentifier>.so``, with a warning: it then loads only into a process
that already holds libpython (a Python host, or ``LD_PRELOAD``).

**A clean exit.** The library keeps its interpreter state in a namespace-scope
``std::shared_ptr<PyState> pyState``. At process exit its destructor runs among the exit
handlers, and afterwards the library destructor ``onLibraryUnload()`` (an entry of
``.fini_array``) calls ``finalizePythonInterpreter()``, which assigns ``pyState = nullptr`` on
the already destroyed shared pointer: a second release of a freed control block, a corrupt heap,
and in a native host an abort at exit (``free(): corrupted unsorted chunks``). The fix upstream is
a holder that is not destroyed at exit, or no second release from the library destructor. Here,
without rebuilding the library, :func:`disable_unload_finalizer` points that ``.fini_array``
entry (its ``R_X86_64_RELATIVE`` relocation and the stored address) at the library's own empty
``_fini``: the shared pointer is then released once, by its destructor, and nothing else changes.
pythonfmu3's library has the same destructor and gets the same fix.

:func:`linux_binaries` applies both when the FMUs are built; each is skipped with a warning where
it cannot apply.
"""

from __future__ import annotations

import hashlib
import logging
import os
import platform
import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["disable_unload_finalizer", "build_loader", "linux_binaries", "loader_digest", "LOADER_DIR", "STOCK_LIBRARY",
           "LINUX_PLATFORM"]

log = logging.getLogger("camless_fmu.fmi.binary")

#: the loader's C sources
LOADER_DIR = Path(__file__).resolve().parent / "loader"
#: the name of pythonfmu's library beside the loader (``STOCK_LIBRARY`` in ``loader/loader.h``)
STOCK_LIBRARY = "libpythonfmu-export.so"
#: the folder of the Linux binary in an FMU of each FMI version
LINUX_PLATFORM = {2: "linux64", 3: "x86_64-linux"}

_DT_FINI, _R_X86_64_RELATIVE, _EM_X86_64 = 13, 8, 62
_UNLOAD = b"onLibraryUnload"


def _sections(data: bytes):
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise ValueError("not a little-endian 64-bit ELF file")
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    heads = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
    names_off = heads[shstrndx][4]

    def name(h):
        end = data.index(b"\0", names_off + h[0])
        return data[names_off + h[0]:end].decode()

    return {name(h): dict(type=h[1], addr=h[3], offset=h[4], size=h[5], link=h[6], entsize=h[9]) for h in heads}


def disable_unload_finalizer(data: bytes) -> tuple[bytes, bool]:
    """``data`` with the ``onLibraryUnload`` entry of ``.fini_array`` pointing at ``_fini``;
    ``(data, False)`` if there is no such entry (already corrected, or another library)."""
    machine, = struct.unpack_from("<H", data, 0x12)
    if machine != _EM_X86_64:
        raise ValueError(f"ELF machine {machine}, not x86_64")
    sec = _sections(data)
    for needed in (".symtab", ".strtab", ".fini_array", ".rela.dyn", ".dynamic"):
        if needed not in sec:
            raise ValueError(f"no {needed} section")
    symtab, strtab = sec[".symtab"], sec[".strtab"]
    target = None
    for off in range(symtab["offset"], symtab["offset"] + symtab["size"], 24):
        st_name, _, _, _, st_value, _ = struct.unpack_from("<IBBHQQ", data, off)
        start = strtab["offset"] + st_name
        if _UNLOAD in data[start:data.index(b"\0", start)]:
            target = st_value
            break
    if target is None:
        return data, False
    fini = None
    dyn = sec[".dynamic"]
    for off in range(dyn["offset"], dyn["offset"] + dyn["size"], 16):
        tag, val = struct.unpack_from("<qQ", data, off)
        if tag == _DT_FINI:
            fini = val
    if fini is None:
        raise ValueError("no DT_FINI entry")
    fa, rela = sec[".fini_array"], sec[".rela.dyn"]
    slots = {fa["addr"] + i: fa["offset"] + i for i in range(0, fa["size"], 8)}
    out = bytearray(data)
    changed = False
    for off in range(rela["offset"], rela["offset"] + rela["size"], 24):
        r_offset, r_info, r_addend = struct.unpack_from("<QQq", data, off)
        if r_offset in slots and (r_info & 0xFFFFFFFF) == _R_X86_64_RELATIVE and r_addend == target:
            struct.pack_into("<QQq", out, off, r_offset, r_info, fini)
            struct.pack_into("<Q", out, slots[r_offset], fini)
            changed = True
    return bytes(out), changed




def _compiler() -> str | None:
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc.split()[0]) and cc
    return next((c for c in ("cc", "gcc", "clang") if shutil.which(c)), None)


def _fmi_headers() -> Path | None:
    """The folder of the FMI 2.0 and 3.0 headers (fmpy ships the standard ones)."""
    try:
        import fmpy
    except ImportError:
        return None
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    return folder if (folder / "fmi2Functions.h").is_file() and (folder / "fmi3Functions.h").is_file() else None


def loader_digest() -> str:
    """SHA-256 of the loader's sources (name and bytes of each, in order)."""
    h = hashlib.sha256()
    for f in sorted(LOADER_DIR.glob("*.[ch]")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


_BUILT: dict = {}       # fmi version -> the loader's bytes, or the reason there is none


def build_loader(fmi: int = 2) -> tuple[bytes | None, str]:
    """The loader for FMI ``fmi`` (2 or 3), compiled once per process: ``(bytes, "")``, or
    ``(None, why not)``. No debug information, no symbol table, no run path: nothing of the
    build machine in the file."""
    if fmi not in _BUILT:
        _BUILT[fmi] = _compile(fmi)
    return _BUILT[fmi]


def _compile(fmi: int) -> tuple[bytes | None, str]:
    if not sys.platform.startswith("linux") or platform.machine() != "x86_64":
        return None, f"the build runs on {sys.platform} {platform.machine()}, not x86-64 Linux"
    cc, headers = _compiler(), _fmi_headers()
    if cc is None:
        return None, "no C compiler (set CC, or install cc, gcc or clang)"
    if headers is None:
        return None, "fmpy's FMI headers (fmpy/c-code) are missing"
    with tempfile.TemporaryDirectory(prefix="camless_loader_") as tmp:
        out = Path(tmp) / "loader.so"
        cmd = [*cc.split(), "-shared", "-fPIC", "-O2", "-g0", "-fvisibility=hidden", "-Wall", "-I", str(headers),
               "-o", str(out), str(LOADER_DIR / "python.c"), str(LOADER_DIR / f"fmi{fmi}.c"),
               # libdl.so.2 provides dlopen on a glibc before 2.34 (python.c binds its old version)
               "-Wl,--no-as-needed", "-l:libdl.so.2", "-Wl,-z,defs", "-s"]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.TimeoutExpired) as e:
            return None, f"{cc} failed: {e}"
        if p.returncode != 0:
            return None, f"{cc} failed: {p.stderr.strip()[-500:]}"
        return out.read_bytes(), ""


def linux_binaries(stock: bytes, name: str, fmi: int = 2) -> dict[str, bytes]:
    """The files of ``binaries/<platform>/`` for the FMU ``name``, from pythonfmu's library
    ``stock``: ``{file name: contents}``, the loader as ``<name>.so`` and the corrected library
    beside it, or, without a loader, the corrected library as ``<name>.so`` (with a warning)."""
    try:
        stock, _ = disable_unload_finalizer(stock)
    except ValueError as e:
        log.warning("%s: the exit fix of pythonfmu's library is not applied (%s); a native host may "
                    "abort at exit", name, e)
    loader, why = build_loader(fmi)
    if loader is None:
        log.warning("%s: the FMU carries pythonfmu's library without the loader (%s): it loads only into a "
                    "process that already holds libpython (a Python host, or LD_PRELOAD)", name, why)
        return {f"{name}.so": stock}
    return {f"{name}.so": loader, STOCK_LIBRARY: stock}
