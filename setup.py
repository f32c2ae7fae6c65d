"""Build of the compiled step path (see ``src/camless_fmu/_compiled.py``).

Everything else is in ``pyproject.toml``. Each module of ``COMPILED_MODULES`` is compiled by
Cython from its ``.py`` with the ``.pxd`` beside it, and the hashes of the two are recorded in
the package's ``_compiled.json`` (``camless_fmu._compiled.MANIFEST``): an extension whose source
has changed since is not used. Without Cython, without a C compiler, or with
``CAMLESS_FMU_PURE=1`` at install time, the package installs as Python alone (a warning says
so): the results are the same, only slower.
"""

import os
import sys

from setuptools import setup
from setuptools.command.build_ext import build_ext

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "src"))
from camless_fmu._compiled import (COMPILED_MODULES, pure_requested, read_manifest, source_hashes,  # noqa: E402
                                   write_manifest)

sys.path.pop(0)

#: Cython directives: Python semantics kept (division by zero raises, no wraparound tricks)
DIRECTIVES = dict(language_level=3, infer_types=True, binding=True, embedsignature=True,
                  annotation_typing=False, cpow=True)


class OptionalBuildExt(build_ext):
    """Build the extension modules if possible; install the Python modules alone otherwise."""

    def run(self):
        self._built = {}      # module -> hashes of the sources it was built from
        try:
            super().run()     # setuptools builds into build_lib, then copies to the source tree if inplace
        except Exception as e:  # noqa: BLE001 - a failed optional build is not a failed install
            self._skip(e)
        if not self._built:
            return
        roots = [os.path.join(self.build_lib, "camless_fmu")]          # what a wheel packs
        if self.inplace:                                                # an editable install
            roots.append(os.path.join(HERE, "src", "camless_fmu"))
        for root in roots:
            if os.path.isdir(root):
                write_manifest(root, {**read_manifest(root), **self._built})

    def build_extension(self, ext):
        # the hashes of the sources as they are now, before Cython's C file is compiled
        hashes = source_hashes(os.path.join(HERE, "src", *ext.name.split(".")) + ".py")
        try:
            super().build_extension(ext)
        except Exception as e:  # noqa: BLE001
            self._skip(e)
            return
        self._built[ext.name] = hashes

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
