"""Two build-time corrections of pythonfmu 0.7's Linux export library (``binaries/linux64/*.so``).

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

**Loading without LD_PRELOAD.** The library does not link libpython, so a native host cannot
``dlopen`` it unless libpython is already in the process. :func:`link_libpython` adds it as a
needed library with a run path to the build interpreter's library folder (``patchelf``); the FMU
script then promotes libpython to the global symbol scope before the first extension module is
imported (``_camless_path.promote_libpython``), as extension modules expect.

Both are applied by :func:`correct_export_library` when the FMUs are built; each is skipped with
a warning where it cannot apply (another architecture, no symbol table, no ``patchelf``).
"""

from __future__ import annotations

import logging
import os
import shutil
import struct
import subprocess
import sysconfig
import tempfile
from pathlib import Path

__all__ = ["disable_unload_finalizer", "link_libpython", "correct_export_library", "libpython"]

log = logging.getLogger("camless_fmu.fmi.binary")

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


def libpython() -> Path | None:
    """The shared libpython of this interpreter, or None (a static build)."""
    libdir, name = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY")
    if not libdir or not name or not name.endswith(".so") and ".so." not in name:
        return None
    path = Path(libdir) / name
    return path if path.exists() else None


def _patchelf() -> str | None:
    exe = shutil.which("patchelf")
    if exe:
        return exe
    import importlib.util

    if importlib.util.find_spec("patchelf") is None:   # the PyPI wheel puts it beside the interpreter
        return None
    return shutil.which("patchelf", path=os.path.dirname(os.path.realpath(os.sys.executable)))


def link_libpython(data: bytes) -> tuple[bytes, bool]:
    """``data`` with libpython as a needed library and its folder as the run path."""
    lib, exe = libpython(), _patchelf()
    if lib is None or exe is None:
        return data, False
    with tempfile.TemporaryDirectory() as tmp:
        so = Path(tmp) / "lib.so"
        so.write_bytes(data)
        needed = subprocess.run([exe, "--print-needed", str(so)], capture_output=True, text=True, check=True).stdout
        soname = lib.name
        real = subprocess.run([exe, "--print-soname", str(lib)], capture_output=True, text=True)
        if real.returncode == 0 and real.stdout.strip():
            soname = real.stdout.strip()
        if soname in needed.split():
            return data, False
        subprocess.run([exe, "--add-needed", soname, "--set-rpath", str(lib.parent), str(so)], check=True,
                       capture_output=True)
        return so.read_bytes(), True


def correct_export_library(data: bytes, name: str = "") -> bytes:
    """Both corrections, each skipped with a warning where it cannot apply."""
    try:
        data, _ = disable_unload_finalizer(data)
    except ValueError as e:
        log.warning("%s: the exit fix of pythonfmu's library is not applied (%s); a native host may "
                    "abort at exit", name, e)
    try:
        data, done = link_libpython(data)
        if not done and (libpython() is None or _patchelf() is None):
            log.warning("%s: libpython is not linked (%s); a native host must preload it", name,
                        "no shared libpython" if libpython() is None else "patchelf not found")
    except (OSError, subprocess.CalledProcessError) as e:
        log.warning("%s: patchelf failed (%s); a native host must preload libpython", name, e)
    return data
