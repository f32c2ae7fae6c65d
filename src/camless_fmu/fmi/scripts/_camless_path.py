"""Let several camless-fmu FMUs share one interpreter (shipped at the top of each FMU's resources).

All pythonfmu FMUs of a process run in one Python interpreter, and each FMU carries only the
part of ``camless_fmu`` it needs. The first FMU loaded imports the package from its own
resources; a second one then finds ``camless_fmu`` already imported, with a ``__path__`` that
holds only the first FMU's modules. :func:`extend` adds the calling FMU's folders to the
``__path__`` of every ``camless_fmu`` package already imported, so its own modules are found.
(Every FMU checks at instantiation that the loaded code matches its model description.)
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
