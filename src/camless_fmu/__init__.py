"""camless-fmu: FMI co-simulation components of a piezo-hydraulic camless valve actuator.

The Python API (:mod:`camless_fmu.api`, docs/api.md) is importable from here:
``camless_fmu.simulate_scenario``, ``load_result``, ``build_fmus``, ``run_sweep``,
``run_monte_carlo``, ``validate_scenario``, ``list_scenarios``, ``list_parameters``, and the
classes ``SimulationResult``, ``SweepResult``, ``Declaration`` and ``InputError``. They are
loaded when first used: an FMU carries this package's ``physics`` and ``fmi`` layers only.

Layers, each importing only the ones below it:

* :mod:`camless_fmu.physics`: parameter records, the FMI-free cores (piezo, servo, hydraulic,
  lift profile, controllers, sensor), exact flows, sizing;
* :mod:`camless_fmu.fmi`: the FMU interface written once (spec, slave, model description), one
  spec module per FMU, the one list of the FMUs (``registry.FMUS``) and the build, which writes
  each FMU's script from it; an FMU ships ``physics`` and ``fmi`` only;
* :mod:`camless_fmu.cosim`: the co-simulation engine: FMU slaves, the master, its ordering and
  unit checks, systems (SSP), sources, result containers and folders;
* :mod:`camless_fmu.studies`: what is run on the engine: scenarios, the runner, metrics, other
  hosts, the monolithic reference, sweeps, the container FMU;
* :mod:`camless_fmu.analysis`: reports, plots (the only layer that draws), generated documentation;
* :mod:`camless_fmu.api`, the Python API, and :mod:`camless_fmu.cli`, the command line, on top.

The step path of ``physics`` and ``fmi`` runs compiled where the install could build it
(:mod:`camless_fmu._compiled`: the same ``.py`` files through Cython, the same results), and
only while each compiled module's source is the one it was built from.
"""

from camless_fmu._version import build_name as _build_name

#: the release and a hash of the package's sources (:mod:`camless_fmu._version`): another name
#: for any other code; in an FMU, the name of the package it was built from
__version__ = _build_name()

from camless_fmu import _compiled  # noqa: E402

if _compiled.pure_requested():
    _compiled.install_pure_finder()
elif _stale := _compiled.stale():
    import warnings

    _why = (f"compiled from other sources than the .py beside them: {', '.join(_stale)}; every camless_fmu "
            f"module is loaded from its .py (the same results, slower) until the extensions are rebuilt: "
            f"{_compiled.REBUILD} (in the checkout)")
    warnings.warn(f"camless_fmu: {_why}", RuntimeWarning, stacklevel=2)
    _compiled.install_pure_finder(_why)
elif (_why := _compiled.unloadable()) is not None:
    import warnings

    _why = f"a compiled module cannot be loaded ({_why}); the Python modules are used"
    warnings.warn(f"camless_fmu: {_why}", RuntimeWarning, stacklevel=2)
    _compiled.install_pure_finder(_why)


#: the public names, loaded from :mod:`camless_fmu.api` when first used (by name, through
#: importlib, so that the FMU build, which follows import statements, does not pack the API)
_API = ("simulate_scenario", "validate_scenario", "load_result", "SimulationResult", "build_fmus", "run_sweep",
        "run_monte_carlo", "SweepResult", "list_scenarios", "list_parameters", "InputError", "Declaration")
__all__ = ["__version__", *_API]


def __getattr__(name):
    if name in _API:
        import importlib

        return getattr(importlib.import_module("camless_fmu.api"), name)
    raise AttributeError(f"module 'camless_fmu' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API))
