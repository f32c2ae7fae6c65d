"""The Python API: run the actuator's scenarios, sweeps and Monte-Carlo runs from a script.

In the manner of fmpy's ``simulate_fmu``: one call runs a scenario and returns its result, with
named signals, their units, the figures of merit and a plot method::

    import camless_fmu

    r = camless_fmu.simulate_scenario("exhaust-8000rpm", {"hydraulic.p_S": 160e5})
    r["hydraulic.x_v"], r.unit("hydraulic.x_v")      # array [m], 'm'
    r.metrics["max_position_error"]                 # [m]
    r.plot("overview.png")

Every value is checked before any FMU runs against the declaration of what it sets (the FMU's
model description, or :data:`camless_fmu.studies.scenario.SETTINGS`): a value outside its range
raises :class:`InputError`, whose message names the parameter, the value, its unit and the range.
Every quantity is SI (seconds, metres, pascals, volts), as the FMUs declare it. The functions are
importable from the package itself (``camless_fmu.simulate_scenario``); docs/api.md lists them.
"""

from __future__ import annotations

from camless_fmu import __version__
from camless_fmu.api.results import SimulationResult, SweepResult
from camless_fmu.api.runs import (build_fmus, list_parameters, list_scenarios, load_result, run_monte_carlo,
                                  run_sweep, simulate_scenario, validate_scenario)
from camless_fmu.studies.checks import Declaration, InputError

__all__ = ["__version__", "simulate_scenario", "validate_scenario", "load_result", "SimulationResult", "build_fmus",
           "run_sweep", "run_monte_carlo", "SweepResult", "list_scenarios", "list_parameters", "InputError",
           "Declaration"]
