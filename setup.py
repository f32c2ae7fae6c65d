"""Build of the compiled step path (see ``src/camless_fmu/_compiled.py``).

Everything else is in ``pyproject.toml``. Each module of ``COMPILED_MODULES`` is compiled by
Cython from its ``.py`` with the ``.pxd`` beside it. Without Cython, without a C compiler, or
with ``CAMLESS_FMU_PURE=1`` at install time, the package installs as Python alone (a warning
says so): the results are the same, only slower.
"""

import os
import sys

from setuptools import setup
from setuptools.command.build_ext import build_ext

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "src"))
from camless_fmu._compiled import COMPILED_MODULES, pure_requested  # noqa: E402

sys.path.pop(0)

#: Cython directives: Python semantics kept (division by zero raises, no wraparound tricks)
DIRECTIVES = dict(language_level=3, infer_types=True, binding=True, embedsignature=True,
                  annotation_typing=False, cpow=True)


class OptionalBuildExt(build_ext):
    """Build the extension modules if possible; install the Python modules alone otherwise."""

    def run(self):
        try:
            super().run()
        except Exception as e:  # noqa: BLE001 - a failed optional build is not a failed install
            self._skip(e)

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception as e:  # noqa: BLE001
            self._skip(e)

    @staticmethod
    def _skip(e):
        print(f"camless-fmu: the compiled step path was not built ({type(e).__name__}: {e}); "
              "the Python modules are used (the same results, slower)", file=sys.stderr)


def extensions():
    if pure_requested():
        return []
    try:
        from Cython.Build import cythonize
    except ImportError:
        print("camless-fmu: Cython is not available; the Python modules are used", file=sys.stderr)
        return []
    sources = [os.path.join("src", *name.split(".")) + ".py" for name in COMPILED_MODULES]
    exts = cythonize(sources, compiler_directives=DIRECTIVES, quiet=True)
    if os.name == "posix":
        for ext in exts:   # no debug information: the FMUs carry these files
            ext.extra_compile_args = ["-g0"]
            ext.extra_link_args = ["-s"]
    return exts


setup(ext_modules=extensions(), cmdclass={"build_ext": OptionalBuildExt})
