"""Scenarios: what happens in a run, kept apart from the system (the wiring).

A scenario is a TOML file in ``scenarios/``::

    name = "exhaust-8000rpm"             # required
    description = "..."
    system = "default"                   # the five FMUs wired by port name, or a path to an .ssp
    controller = "CascadeController"     # default system only: which controller FMU
    position_sensor = false              # default system only: a PositionSensor (noise, freeze)
    cycles = 1.0                         # stop time in engine cycles (720 crank degrees) ...
    # stop_time = 0.015                  # ... or in seconds
    step = 20e-6                         # communication step [s]
    scheme = "gauss-seidel"              # or "jacobi"
    order = ["controller", "piezo", "servo", "hydraulic", "lift"]   # optional
    record = ["hydraulic.x_v", ...]      # optional: 'component.variable'
    record_every = 1
    plots = ["position", "velocity", "voltage", "servo", "forces", "error"]

    [parameters.lift]                    # parameter values per component, SI units
    rpm = 8000.0                         # checked against the FMU's declaration before the run

    [replace]                            # optional: component = "path/to/other.fmu"
    controller = "my_controller.fmu"

Parsing is strict: an unknown key, a wrong type, a missing file or an unknown component stops
before any simulation with a :class:`ScenarioError` naming the file and the key; a step, a number
of cycles or a stop time outside :data:`SETTINGS` names its value, unit and range. The parameter
values are checked against the declarations of the FMUs they set where the system is known
(:func:`camless_fmu.studies.runner.prepare_run`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

from camless_fmu.cosim.result import SCHEMES
from camless_fmu.physics.params.base import P
from camless_fmu.studies.checks import InputError, check_value, declaration_of_field

__all__ = ["Scenario", "ScenarioError", "load_scenario", "find_scenario", "list_scenarios",
           "DEFAULT_RECORD", "PLOTS", "SCENARIO_DIR", "RunSettings", "SETTINGS"]

PLOTS = ("position", "velocity", "voltage", "servo", "forces", "error")
DEFAULT_RECORD = [
    "lift.x_v_ref", "lift.v_v_ref", "lift.crank_angle", "hydraulic.x_v", "hydraulic.v_v", "hydraulic.F_gas",
    "hydraulic.F_sk", "hydraulic.p", "hydraulic.Q_th", "hydraulic.v_seat", "hydraulic.seated",
    "controller.V_in", "controller.x_sk_ref", "controller.Q_th_ref", "piezo.V_z", "piezo.i", "piezo.dx_p",
    "servo.x_p", "servo.x_sk", "servo.F_z", "servo.F_load",
]
SCENARIO_DIR = Path(__file__).resolve().parents[3] / "scenarios"


@dataclass(frozen=True)
class RunSettings:
    """The numbers of a run besides the FMUs' parameters, with their ranges (the declarations
    :data:`SETTINGS` the scenario files, the command line and the API are checked against)."""

    step: float = P(20e-6, "s", 0, 1e-2, "communication step (beyond 10 ms the valve event, 2-6 ms "
                    "of lift, falls between two exchanges)", lo_open=True)
    cycles: float = P(1.0, "", 0, 1e4, "stop time in engine cycles (720 crank degrees at the lift "
                      "profile's speed)", lo_open=True)
    stop_time: float = P(0.015, "s", 0, 3600.0, "stop time", lo_open=True)
    record_every: int = P(1, "", 1, 10 ** 9, "record every n-th communication point", kind="int")


#: name -> :class:`~camless_fmu.studies.checks.Declaration` of each run setting
SETTINGS = {f.name: declaration_of_field(f) for f in fields(RunSettings)}

_KEYS = {"name": str, "description": str, "system": str, "controller": str, "cycles": float,
         "stop_time": float, "step": float, "scheme": str, "order": list, "record": list,
         "record_every": int, "plots": list, "parameters": dict, "replace": dict, "position_sensor": bool}


class ScenarioError(InputError):
    """A scenario that cannot run; the message names the file and the key."""


@dataclass
class Scenario:
    name: str
    path: Path | None = None
    description: str = ""
    system: str = "default"
    controller: str = "CascadeController"
    cycles: float | None = None
    stop_time: float | None = None
    step: float = 20e-6
    scheme: str = "gauss-seidel"
    order: list | None = None
    record: list = field(default_factory=lambda: list(DEFAULT_RECORD))
    record_every: int = 1
    plots: list = field(default_factory=lambda: list(PLOTS))
    parameters: dict = field(default_factory=dict)
    replace: dict = field(default_factory=dict)
    position_sensor: bool = False

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in _KEYS if getattr(self, k) is not None}
        d["path"] = str(self.path) if self.path else None
        return d

    def resolve(self, relative: str) -> Path:
        p = Path(relative)
        if not p.is_absolute() and self.path is not None:
            p = self.path.parent / p
        return p


def _fail(where, msg):
    raise ScenarioError(f"{where}: {msg}")


def load_scenario(path) -> Scenario:
    """Parse and check a scenario file."""
    path = Path(path)
    if not path.exists():
        raise ScenarioError(f"scenario file {path} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{path}: not valid TOML: {e}") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{path}: not UTF-8 text: {e}") from None
    return scenario_from_dict(data, path)


def scenario_from_dict(data: dict, path: Path | None = None) -> Scenario:
    where = str(path) if path else "<scenario>"
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        _fail(where, f"unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(_KEYS))}")
    if "name" not in data:
        _fail(where, "missing required key 'name'")
    for k, v in data.items():
        if k in SETTINGS:
            continue            # checked below, against its declaration
        t = _KEYS[k]
        ok = isinstance(v, t) and not isinstance(v, bool) if t in (int, float) else isinstance(v, t)
        if t is float and isinstance(v, int) and not isinstance(v, bool):
            ok = True
        if not ok:
            _fail(where, f"key '{k}' must be of type {t.__name__}, not {type(v).__name__} ({v!r})")
    sc = Scenario(name=data["name"], path=path)
    for k in ("description", "system", "controller", "scheme", "position_sensor"):
        if k in data:
            setattr(sc, k, data[k])
    for k in SETTINGS:
        if k in data:
            try:
                setattr(sc, k, check_value(SETTINGS[k], data[k]))
            except InputError as e:
                _fail(where, str(e))
    if "cycles" in data and "stop_time" in data:
        _fail(where, "give either 'cycles' or 'stop_time', not both")
    if sc.scheme not in SCHEMES:
        _fail(where, f"key 'scheme' = {sc.scheme!r} must be {' or '.join(repr(x) for x in SCHEMES)}")
    for k in ("order", "record", "plots"):
        if k in data:
            if not all(isinstance(x, str) for x in data[k]):
                _fail(where, f"key '{k}' must be a list of strings")
            setattr(sc, k, list(data[k]))
    for r in sc.record:
        if "." not in r:
            _fail(where, f"record entry {r!r} must be 'component.variable'")
    bad = sorted(set(sc.plots) - set(PLOTS))
    if bad:
        _fail(where, f"unknown plot(s) {', '.join(bad)}; known: {', '.join(PLOTS)}")
    params = data.get("parameters", {})
    for comp, values in params.items():
        if not isinstance(values, dict):
            _fail(where, f"[parameters.{comp}] must be a table of parameter = value")
        for pname, v in values.items():
            if isinstance(v, dict):
                _fail(where, f"[parameters.{comp}] {pname}: nested tables are not parameters "
                              f"(write dotted names in quotes, e.g. \"model.K_q\" = 3.0)")
            if not isinstance(v, (int, float, bool, str)):
                _fail(where, f"[parameters.{comp}] {pname} = {v!r} must be a number, a boolean or a text")
    sc.parameters = {c: dict(v) for c, v in params.items()}
    for comp, src in data.get("replace", {}).items():
        if not isinstance(src, str):
            _fail(where, f"[replace] {comp} must be a path to an .fmu")
        if not sc.resolve(src).exists():
            _fail(where, f"[replace] {comp} = {src!r}: file {sc.resolve(src)} does not exist")
    sc.replace = dict(data.get("replace", {}))
    if sc.system != "default" and not sc.resolve(sc.system).exists():
        _fail(where, f"key 'system' = {sc.system!r}: file {sc.resolve(sc.system)} does not exist")
    return sc


def find_scenario(name_or_path) -> Path:
    """A scenario path from a path, or a name in ./scenarios or the project's scenarios/."""
    p = Path(name_or_path)
    if p.exists():
        return p
    for d in (Path("scenarios"), SCENARIO_DIR):
        for cand in (d / name_or_path, d / f"{name_or_path}.toml"):
            if cand.exists():
                return cand
    raise ScenarioError(f"no scenario {name_or_path!r} (looked for the path, and in ./scenarios and "
                        f"{SCENARIO_DIR})")


def list_scenarios(directory=None) -> list:
    d = Path(directory) if directory else (Path("scenarios") if Path("scenarios").is_dir() else SCENARIO_DIR)
    return sorted(d.glob("*.toml"))
