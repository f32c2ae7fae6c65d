"""A host of many engine cycles on the FMUs' cores, with the engine speed changed between cycles.

The five cores run through their FMI adapters (each :class:`~camless_fmu.fmi.spec.FmuSpec`'s
``create``, ``initialize``, ``step`` and ``read``: what the FMUs run, without pythonfmu and fmpy
around them), wired with the twelve physical connections (:data:`LINKS`) and nothing else,
exchanging nothing during initialization (each core starts from the start values of its inputs,
as a simple host does), stepped every ``h`` under Gauss-Seidel in a given order or under Jacobi.
It gives the same trajectory as this package's master over the FMUs with ``exchange_init=False``
(``tests/test_learning.py``); ``camless-fmu loop`` runs it from the command line.

What no FMU host can do, this one does: change the engine speed between two cycles. A lift
profile's ``rpm`` is a fixed parameter of its FMU; here the profile core is replaced at the cycle
boundary (crank angle 0) by one at the new speed whose time starts there, so the crank angle
runs on continuously and the next event comes at the new speed. A cycle holds
``round(120 / (rpm h))`` steps (an integer at 6000 and 8000 rpm with 20 us; otherwise the crank
angle is rounded to the step at the boundary).

Figures per cycle (:func:`run_cycles`), as a plain host of the physical ports computes them: the largest
distance between the valve and its reference while the reference is above 2 % of the lift
(relative to the lift), and the landing speed, the largest ``|v_v|`` of the two steps around the
step in which the valve came within 1 um of its seat (``None`` if the valve is not within 2 um
of it over the cycle's last millisecond), and ``drive_limited``, the share of the 30 steps up to
the largest error in which the controller's drive voltage stood at its limit.
"""

from __future__ import annotations

import dataclasses
import math

from camless_fmu.fmi.registry import SPECS
from camless_fmu.physics.lift import LiftProfile

__all__ = ["LINKS", "ORDERS", "CycleHost", "run_cycles", "run_loop", "loop_parameters", "loop_order", "loop_speeds",
           "cycles_table"]

#: the components of the actuator by short name, and their models
MODELS = {"lift": "ValveLiftProfile", "controller": "CascadeController", "piezo": "PiezoElectrical",
          "servo": "MechanicalServoValve", "hydraulic": "HydraulicValvePlant"}
#: the twelve physical connections (source, output, destination, input), short names
LINKS = [("lift", "x_v_ref", "controller", "x_v_ref"), ("lift", "v_v_ref", "controller", "v_v_ref"),
         ("lift", "a_v_ref", "controller", "a_v_ref"), ("controller", "V_in", "piezo", "V_in"),
         ("piezo", "dx_p", "servo", "dx_p"), ("servo", "F_z", "piezo", "F_z"),
         ("servo", "x_sk", "hydraulic", "x_sk"), ("hydraulic", "F_sk", "servo", "F_sk"),
         ("hydraulic", "x_v", "controller", "x_v"), ("hydraulic", "v_v", "controller", "v_v"),
         ("servo", "x_p", "controller", "x_p"), ("servo", "v_p", "controller", "v_p")]
#: Gauss-Seidel orders by name
ORDERS = {"controller first": ("controller", "piezo", "servo", "hydraulic", "lift"),
          "lift first": ("lift", "controller", "piezo", "servo", "hydraulic"),
          "plant first": ("lift", "hydraulic", "servo", "piezo", "controller")}


class _Unit:
    """One core behind its adapter: inputs, outputs by name, a step."""

    def __init__(self, model: str, params: dict):
        spec = SPECS[model]
        self.spec = spec
        records = {}
        for prefix, rec in spec.params:
            kw = {k[len(prefix):]: v for k, v in params.items() if k.startswith(prefix) and (prefix or "." not in k)}
            records[prefix] = rec(**kw)
        self.records = records
        self.core = spec.create(records)
        self.inputs = [p.name for p in spec.inputs]
        self.outputs = [p.name for p in spec.outputs]
        self.u = [p.start for p in spec.inputs]
        spec.initialize(self.core, list(self.u), 0.0)
        self.y = dict(zip(self.outputs, spec.read(self.core)))
        self.t_origin = 0.0       # the core's time at the host's t = t_origin (the lift profile's speed change)

    def step(self, t: float, h: float):
        self.y = dict(zip(self.outputs, self.spec.step(self.core, list(self.u), t - self.t_origin, h)))


class CycleHost:
    """The five cores, wired (module docstring); :meth:`cycle` runs one engine cycle."""

    def __init__(self, scheme: str = "gauss-seidel", order=ORDERS["controller first"], params: dict | None = None,
                 rpm: float = 8000.0, h: float = 20e-6):
        if scheme not in ("gauss-seidel", "jacobi"):
            raise ValueError(f"scheme {scheme!r} is not 'gauss-seidel' or 'jacobi'")
        if sorted(order) != sorted(MODELS):
            raise ValueError(f"order {order!r} must name each of {', '.join(MODELS)} once")
        params = {c: dict(v) for c, v in (params or {}).items()}
        unknown = set(params) - set(MODELS)
        if unknown:
            raise ValueError(f"unknown component(s) {', '.join(sorted(unknown))}; known: {', '.join(MODELS)}")
        params.setdefault("lift", {})["rpm"] = float(rpm)
        self.units = {c: _Unit(m, params.get(c, {})) for c, m in MODELS.items()}
        self.scheme, self.order, self.h = scheme, tuple(order), h
        self.feeds = {c: [(self.units[s], sp, self.units[c].inputs.index(dp)) for s, sp, d, dp in LINKS if d == c]
                      for c in MODELS}
        self.k = 0                # steps taken
        self.rpm = float(rpm)

    @property
    def controller(self):
        """The controller's law (``CascadeController`` or ``PIDCascadeController``)."""
        return self.units["controller"].core.ctrl

    def set_rpm(self, rpm: float):
        """The engine speed from now on: a profile at ``rpm`` whose crank angle 0 is now (call it
        at a cycle boundary)."""
        lift = self.units["lift"]
        p = dataclasses.replace(lift.records[""], rpm=float(rpm))
        lift.records[""] = p
        lift.core.profile = LiftProfile(p)
        lift.t_origin = self.k * self.h
        self.rpm = float(rpm)

    def _feed(self, c: str):
        u = self.units[c].u
        for src, port, i in self.feeds[c]:
            u[i] = src.y[port]

    def step(self):
        """One host step of ``h`` under the host's scheme (module docstring)."""
        h, units, t = self.h, self.units, self.k * self.h
        if self.scheme == "jacobi":
            for c in self.order:
                self._feed(c)
            for c in self.order:
                units[c].step(t, h)
        else:
            for c in self.order:
                self._feed(c)
                units[c].step(t, h)
        self.k += 1

    def cycle(self) -> dict:
        """One engine cycle at the present speed: its figures (module docstring) and its traces
        (``x_v``, ``v_v``, ``x_ref`` per step)."""
        n = int(round(120.0 / (self.rpm * self.h)))
        hy, lf, ctl = self.units["hydraulic"], self.units["lift"], self.controller
        x, v, ref, sat = [], [], [], []
        for _ in range(n):
            self.step()
            x.append(hy.y["x_v"])
            v.append(hy.y["v_v"])
            ref.append(lf.y["x_v_ref"])
            sat.append(ctl.saturated)
        return dict(cycle_figures(x, v, ref, self.h, sat), x_v=x, v_v=v, x_ref=ref)


#: samples before the largest error over which ``drive_limited`` is counted (0.6 ms at 20 us)
LIMIT_WINDOW = 30


def cycle_figures(x, v, ref, h: float, saturated=None) -> dict:
    """``error`` (relative to the lift, while the reference is above 2 % of it), ``landing``
    [m/s] or None, ``finite`` (module docstring); with the controller's ``saturated`` flag per
    step, ``drive_limited``: the share of the :data:`LIMIT_WINDOW` steps up to the largest error
    in which the drive voltage stood at its limit (near 1: the actuator gives all it has there,
    and a larger correction of the reference does not drive the valve harder)."""
    lift = max(ref) if ref else 0.0
    d_max, at = None, -1          # the largest distance and its step (as max() picks it)
    if lift > 0.0:
        for k, (a, b) in enumerate(zip(x, ref)):
            if b > 0.02 * lift and (d_max is None or abs(a - b) > d_max):
                d_max, at = abs(a - b), k
    err = d_max / lift if d_max is not None else float("nan")
    seat = [max(abs(v[k]), abs(v[k - 1])) for k in range(1, len(x)) if x[k] <= 1e-6 < x[k - 1]]
    tail = x[-int(round(1e-3 / h)):]
    landed = bool(seat) and max(tail) <= 2e-6
    out = dict(error=err, landing=max(seat) if landed else None, finite=all(map(math.isfinite, x)))
    if saturated is not None:
        w = saturated[max(at - LIMIT_WINDOW + 1, 0):at + 1] if at >= 0 else []
        out["drive_limited"] = sum(map(bool, w)) / len(w) if w else float("nan")
    return out


def run_cycles(cycles: int, scheme: str = "gauss-seidel", order=ORDERS["controller first"],
               params: dict | None = None, rpm=8000.0, h: float = 20e-6, traces: bool = False,
               each=None) -> dict:
    """``cycles`` engine cycles; ``rpm`` a speed or a speed per cycle; ``each(host, k)`` is
    called after cycle ``k`` (0-based). Returns ``cycles``: the figures of each cycle (with the
    norm of the controller's learned correction after it, ``learned`` [m], where it learns), and
    the host."""
    speeds = [float(rpm)] * cycles if isinstance(rpm, (int, float)) else [float(r) for r in rpm]
    if len(speeds) != cycles:
        raise ValueError(f"{len(speeds)} speeds for {cycles} cycles")
    host = CycleHost(scheme, order, params, speeds[0], h)
    out = []
    for k, r in enumerate(speeds):
        if r != host.rpm:
            host.set_rpm(r)
        c = host.cycle()
        if not traces:
            for key in ("x_v", "v_v", "x_ref"):
                del c[key]
        learner = getattr(host.controller, "learner", None)
        c["rpm"] = r
        c["learned"] = learner.norm if learner is not None else None
        out.append(c)
        if each is not None:
            each(host, k)
    return dict(cycles=out, host=host)


def loop_parameters(values: dict) -> dict:
    """``{'component.parameter': value}`` (a number or the text a user typed) checked against the
    parameter records of the five cores, as ``{component: {parameter: value}}`` for
    :class:`CycleHost`; :class:`~camless_fmu.studies.checks.InputError` (one line) for an unknown
    component or parameter or a value outside its range."""
    from dataclasses import fields

    from camless_fmu.studies.checks import InputError, check_value, declaration_of_field, split_key

    out = {}
    for key, value in values.items():
        comp, name = split_key(key, list(MODELS))
        if comp not in MODELS:
            raise InputError(f"{key}: the loop has no component {comp!r} (components: {', '.join(MODELS)})")
        known = {prefix + f.name: f for prefix, rec in SPECS[MODELS[comp]].params for f in fields(rec)}
        if name not in known:
            raise InputError(f"{key}: component {comp} has no parameter {name!r} (its parameters: "
                             f"{', '.join(known)})")
        out.setdefault(comp, {})[name] = check_value(declaration_of_field(known[name], key), value)
    return out


def loop_order(text: str) -> tuple:
    """A Gauss-Seidel order by its name (:data:`ORDERS`) or as the five components separated by
    commas; :class:`~camless_fmu.studies.checks.InputError` for anything else."""
    from camless_fmu.studies.checks import InputError

    order = ORDERS.get(text) or tuple(x.strip() for x in text.split(","))
    if sorted(order) != sorted(MODELS):
        raise InputError(f"--order {text!r}: a named order ({', '.join(ORDERS)}) or the five components "
                         f"{', '.join(ORDERS['controller first'])} separated by commas, each once")
    return order


def loop_speeds(text: str, cycles: int) -> list:
    """``8000`` or ``8000,6000,...`` [1/min]: one speed a cycle, the last kept to the end, each
    checked against the lift profile's range."""
    from camless_fmu.studies.checks import InputError

    try:
        rpm = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--rpm {text!r}: expected a speed [1/min] or speeds separated by commas") from None
    if len(rpm) > cycles:
        raise InputError(f"--rpm {text!r}: {len(rpm)} speeds for {cycles} cycles")
    for r in rpm:
        loop_parameters({"lift.rpm": r})
    return rpm + [rpm[-1]] * (cycles - len(rpm))


def cycles_table(figures: list, scheme: str, order) -> str:
    """The figures of each cycle of :func:`run_cycles`, as ``camless-fmu loop`` prints them."""
    lines = [scheme + ("" if scheme == "jacobi" else f", order {','.join(order)}")
             + "; error: the largest distance to the reference while it is above 2 % of the lift",
             f"{'cycle':>5s}  {'rpm':>6s}  {'error [%]':>9s}  {'landing [m/s]':>13s}"]
    for k, c in enumerate(figures):
        land = "not landed" if c["landing"] is None else f"{c['landing']:.3f}"
        lines.append(f"{k + 1:5d}  {c['rpm']:6.0f}  {100 * c['error']:9.3f}  {land:>13s}")
    return "\n".join(lines)


def run_loop(cycles, scheme: str = "gauss-seidel", order: str = "controller first", rpm: str | None = None,
             sets: dict | None = None, json_path=None) -> dict:
    """``camless-fmu loop``: the values as a user gives them (text, or numbers), each checked
    before anything runs; returns the figures of each cycle (:func:`run_cycles`), the parameters,
    the order and the speeds, and writes the figures to ``json_path`` if given."""
    from camless_fmu.studies.checks import InputError, check_value
    from camless_fmu.studies.scenario import SETTINGS

    n = check_value(SETTINGS["cycles"], cycles)
    if not float(n).is_integer():
        raise InputError(f"--cycles {cycles}: the loop runs whole engine cycles")
    params = loop_parameters(sets or {})
    speeds = loop_speeds(rpm or str(params.get("lift", {}).pop("rpm", 8000.0)), int(n))
    seq = loop_order(order)
    out = dict(cycles=run_cycles(int(n), scheme, seq, params, speeds)["cycles"], parameters=params, order=seq,
               rpm=speeds)
    if json_path:
        import json
        from pathlib import Path

        keep = ("rpm", "error", "landing", "drive_limited")
        Path(json_path).write_text(json.dumps(dict(scheme=scheme, order=list(seq), parameters=params,
                                                   cycles=[{k: c[k] for k in keep} for c in out["cycles"]]), indent=1))
    return out
