"""Dask worker preload: drop the resource folders of loaded FMUs from ``sys.path``.

pythonfmu adds each FMU's ``resources`` folder to ``sys.path`` of the process that loads it, and
a spawned worker process starts with its parent's ``sys.path``. An FMU's resources hold a lean
copy of ``camless_fmu`` (its core and the FMI layer only), which would then shadow the installed
package in the worker and hide ``camless_fmu.studies``. The worker loads its own FMUs later, and
pythonfmu adds their folders again.
"""

import os
import sys


def _is_fmu_resources(path: str) -> bool:
    return (os.path.basename(os.path.normpath(path)) == "resources"
            and os.path.isfile(os.path.join(os.path.dirname(os.path.normpath(path)), "modelDescription.xml")))


sys.path[:] = [p for p in sys.path if not _is_fmu_resources(p)]
