"""Let several camless-fmu FMUs share one interpreter (shipped at the top of each FMU's resources).

All pythonfmu FMUs of a process run in one Python interpreter, and each FMU carries only the
part of ``camless_fmu`` it needs. The first FMU loaded imports the package from its own
resources; a second one then finds ``camless_fmu`` already imported, with a ``__path__`` that
holds only the first FMU's modules. :func:`extend` adds the calling FMU's folders to the
``__path__`` of every ``camless_fmu`` package already imported, so its own modules are found.
(Every FMU checks at instantiation that the loaded code matches its model description.)

On its first import it also makes libpython's symbols global in the process
(:func:`promote_libpython`): a native host loads the FMU's library, which links libpython
(see ``camless_fmu.fmi.binary``), with local symbols, and the extension modules numpy imports
look for libpython's symbols in the global scope. ``ctypes`` is itself an extension module, so
the library is opened again through the extension loader with ``RTLD_GLOBAL`` (the load
fails to find a module init function, after the symbols are promoted).
"""

import os
import sys


def extend(script_file: str) -> None:
    resources = os.path.dirname(os.path.abspath(script_file))
    for name, module in list(sys.modules.items()):
        if name != "camless_fmu" and not name.startswith("camless_fmu."):
            continue
        path = getattr(module, "__path__", None)
        if path is None:
            continue
        folder = os.path.join(resources, *name.split("."))
        if os.path.isdir(folder) and folder not in path:
            path.append(folder)


def promote_libpython() -> None:
    import sysconfig
    from importlib.machinery import ExtensionFileLoader
    from importlib.util import module_from_spec, spec_from_file_location

    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        path = os.path.join(libdir, name or "")
        if name and os.path.isfile(path):
            break
    else:
        return                      # a static interpreter: its symbols are the executable's
    flags = sys.getdlopenflags()
    sys.setdlopenflags(os.RTLD_GLOBAL | os.RTLD_NOW)
    try:
        spec = spec_from_file_location("_camless_libpython", path,
                                       loader=ExtensionFileLoader("_camless_libpython", path))
        module_from_spec(spec)
    except ImportError:
        pass                        # expected: libpython has no module init function
    finally:
        sys.setdlopenflags(flags)


if sys.platform.startswith("linux"):
    promote_libpython()
