"""Pinned figures of the closed loop, each with the band that floating point can move it by.

The closed loop of the physics cores alone (no FMU, no master), in configurations that take every
branch of the controllers and the plants (:data:`CASES`), and through the master with the FMUs'
cores as stand-ins under Jacobi and a source-first order (:data:`HOSTED`); and the sizing figures
of the event. ``tests/data/monolithic_golden.json`` holds, per case, its figures (40 samples of
each signal, the largest and the summed tracking error, the summed drive) and the *spread* of
each figure. A change that moves a figure out of its band is a change of behaviour.

Regenerate (after an intended change, with the reason in the commit)::

    python tests/golden.py

It writes the figures and their spreads in one go, and prints the cases whose figures are too
sensitive to pin (see below).

**How the band is derived.** On another x86-64 machine the same code gives the same figures up
to their last bits: another libm (``exp``, ``log``, ``pow``), another order of summation in
numpy's reductions, and the closed loop carries such differences along (measured between an
Intel and an AMD machine: up to 6e-12 of the piezo current's range, 2e-6 relative to one of its
small samples). How far rounding moves each figure is measured rather than assumed: every case is
run again with one input moved by ``ULPS`` units in the last place, up and down, for each of
:data:`PERTURBED` (the valve mass, the servo piston's mass, the piezo capacitance and the engine
speed: each plant core and the timing of the loop). The largest change of a figure over those
runs is its spread. A figure passes when it is within ``BAND`` times its spread of the pinned
value, and always within ``FLOOR_ULPS`` units in the last place of its largest magnitude (a
figure no perturbation moves, such as a signal that stays exactly 0). Rounding differences
between machines were measured at 0.01-0.8 times the spread, so the band leaves a margin of more
than 100; a change of a gain, a branch or an equation moves figures by orders of magnitude more
than the band (half the bands are below 2e-10 of their figure's magnitude, all below 1e-6: the
widest are landing speeds, where rounding moves the instant of contact).

**Sensitive cases.** A case whose loop amplifies rounding to the size of its own signals (a
spread above ``SENSITIVE`` of a figure's magnitude) has no reproducible figures: a band that
wide would check nothing. Such a case is declared in :data:`SENSITIVE_CASES` with the reason;
its figures are recorded but not compared, and tests check properties that every one of its
perturbed runs has (``tests/test_physics_closed_loop.py``). A test fails when the measured
spreads disagree with the declaration, in either direction.

Bit-exact comparisons are kept where both sides run on one machine in one test: the compiled
and the Python step path (``tests/test_compiled.py``, ``tools/trajectories.py``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

from camless_fmu.studies.monolithic import ActuatorConfig, simulate_monolithic
from camless_fmu.physics.params import (ControllerModel, ControllerParams, HydraulicParams, LiftProfileParams,
                                        PIDParams, PiezoElectricalParams, ServoValveParams)

GOLDEN = Path(__file__).resolve().parent / "data" / "monolithic_golden.json"
NOMINAL = ControllerModel()

#: the inputs moved by a few units in the last place to measure each figure's spread
PERTURBED = ("hydraulic.m_v", "servo.M_SK", "piezo.C_z", "lift.rpm")
#: how many units in the last place each of them is moved, up and down
ULPS = 4
#: a figure may differ from its pinned value by this many times its spread
BAND = 100.0
#: ... and always by this many units in the last place of its largest magnitude
FLOOR_ULPS = 16
#: a case is sensitive when a figure's spread exceeds this share of the figure's magnitude
SENSITIVE = 1e-6
#: cases whose figures are not reproducible, with the reason (their physics is tested instead)
SENSITIVE_CASES = {
    "forward-euler": "forward Euler at the nominal gains (beyond its stability limit) chatters between the "
                     "drive's rails; which sample sees which rail changes with the last bit of any input",
}


def _cfg(ctrl=None, pid=None, hyd=None, pz=None, lift=None):
    c = PIDParams(**pid) if pid is not None else ControllerParams(**(ctrl or {}))
    return ActuatorConfig(controller=c, hydraulic=HydraulicParams(**(hyd or {})),
                          piezo=PiezoElectricalParams(**(pz or {})), lift=LiftProfileParams(**(lift or {})),
                          model=NOMINAL)


#: name -> (configuration, engine cycles)
CASES = {
    "nominal": (_cfg(), 1),
    "forward-euler": (_cfg({"method": 1}), 1),
    "paper-laws": (_cfg({"gas_feedforward": True, "disturbance_observer": False, "liftoff_lift": 0.0}), 1),
    "gas-model-on": (_cfg({"gas_feedforward": True}), 1),
    "observer-order-1": (_cfg({"dob_order": 1, "omega_dob": 2e4}), 1),
    "pressure-observer": (_cfg({"accel_estimate": 0, "observer_flow": 0}), 1),
    "outer-integral": (_cfg({"integral_outer": 1.0}), 1),
    "no-compensation": (_cfg({"hysteresis_compensation": False}), 1),
    "power-on": (_cfg({"power_on_start": True}), 1),
    "hold-branch-0": (_cfg({"hold_branch": 0}), 1),
    "pid": (_cfg(pid={}), 1),
    "pid-no-gas-model": (_cfg(pid={"gas_feedforward": False}), 1),
    "pid-saturating": (_cfg(pid={"V_max": 110.0}), 1),
    "pid-no-compensation": (_cfg(pid={"hysteresis_compensation": False}), 1),
    "pid-integral": (_cfg(pid={"ki_outer": 1e5}), 1),
    "discharge-low": (_cfg(hyd={"C_d": 0.488}), 1),
    "stiff-stack": (_cfg(pz={"D_x": 70e-6 / 150.0 * 1.2}), 2),
    "gas-1000N": (_cfg(hyd={"F_gas_peak": 1000.0}), 1),
    "gas-varies": (_cfg(hyd={"gas_variation": 0.3, "gas_seed": 3}), 3),
    "5000rpm": (_cfg(lift={"rpm": 5000.0}), 1),
    "preisach": (_cfg(pz={"hysteresis_model": 1}), 1),
    "saturating": (_cfg({"V_max": 110.0}), 1),
}
#: name -> (scheme, order, plant overrides "component.parameter": value), run through the
#: master with spec-backed stand-ins (the FMUs' cores and specs, no pythonfmu): the loop delays
#: of Jacobi and of a source-first order reach the controller's timing code
HOSTED = {
    "jacobi": ("jacobi", None, {}),
    "jacobi-discharge-high": ("jacobi", None, {"hydraulic.C_d": 0.732}),
    "gs-source-first": ("gauss-seidel", ["lift", "controller", "piezo", "servo", "hydraulic"], {}),
    "jacobi-pid": ("jacobi", None, {"controller": "PIDCascadeController"}),
}
SIGNALS = ("x_v", "V_in", "V_z", "i", "x_p", "x_sk", "F_load", "F_gas", "p", "v_seat")


def figures(cfg: ActuatorConfig, cycles: int) -> dict:
    stop = round(cycles * 120.0 / cfg.lift.rpm / 20e-6) * 20e-6
    r = simulate_monolithic(cfg, stop_time=stop)
    n = len(r["time"])
    idx = np.linspace(0, n - 1, 40).astype(int)
    out = {s: [float(r[s][i]) for i in idx] for s in SIGNALS if s in r}
    e = r["x_v_ref"] - r["x_v"]
    out["max_abs_error"] = float(np.abs(e).max())
    out["sum_abs_error"] = float(np.abs(e).sum())
    out["sum_V_in"] = float(np.sum(r["V_in"]))
    return out


def hosted_master(scheme, order, changes):
    """The master on the FMUs' cores as stand-ins (spec_slave), with plant changes
    ``{"component.parameter": value}`` (``"controller"``: the controller FMU's model name).
    Returns (master, {component: model name})."""
    from camless_fmu.cosim.master import Master
    from camless_fmu.cosim.system import DEFAULT_COMPONENTS, Component, auto_connect
    from camless_fmu.fmi.registry import SPECS
    from standins import spec_slave

    changes = dict(changes)
    models = dict(DEFAULT_COMPONENTS, controller=changes.pop("controller", "CascadeController"))
    comps = [Component(n, m) for n, m in models.items()]
    ports = {n: dict(inputs={p.name: p.unit for p in SPECS[m].inputs},
                     outputs={p.name: p.unit for p in SPECS[m].outputs}) for n, m in models.items()}
    slaves = [spec_slave(n, SPECS[m]) for n, m in models.items()]
    conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in auto_connect(comps, ports)]
    params = {n: {} for n in models}
    for key, value in changes.items():
        comp, name = key.split(".", 1)
        params[comp][name] = value
    return Master(slaves, conns, step=20e-6, scheme=scheme, order=order, parameters=params), models


#: the signals of a hosted case
HOSTED_SIGNALS = ["hydraulic.x_v", "lift.x_v_ref", "controller.V_in", "servo.x_p", "hydraulic.p", "hydraulic.v_seat"]


def hosted_figures(scheme, order, changes) -> dict:
    master, _ = hosted_master(scheme, order, changes)
    return signal_figures(master.run(0.015, record=HOSTED_SIGNALS).signals)


def signal_figures(s: dict) -> dict:
    """The figures of a hosted case from its recorded signals (:data:`HOSTED_SIGNALS`, every
    communication point of 0.015 s): what another host's run is compared with."""
    n = len(s[HOSTED_SIGNALS[0]])
    idx = np.linspace(0, n - 1, 40).astype(int)
    out = {k.split(".")[1]: [float(s[k][i]) for i in idx] for k in HOSTED_SIGNALS}
    e = s["lift.x_v_ref"] - s["hydraulic.x_v"]
    out["max_abs_error"] = float(np.abs(e).max())
    out["sum_abs_error"] = float(np.abs(e).sum())
    out["sum_V_in"] = float(np.sum(s["controller.V_in"]))
    return out


def sizing_figures(piezo=None, servo=None, hyd=None, rpm_scale: float = 1.0) -> dict:
    """The event's demand on the actuator at 5000 and 8000 rpm, as ``{"<rpm>.<figure>": value}``."""
    from camless_fmu.physics.sizing import event_demand

    out = {}
    for rpm in (5000.0, 8000.0):
        demand = event_demand(piezo=piezo, servo=servo, hyd=hyd, lift=LiftProfileParams(rpm=rpm * rpm_scale))
        out.update({f"{rpm:g}.{k}": float(v) for k, v in demand.items()})
    return out


# -- every case as a function of one perturbed input ----------------------------------------------------
RECORDS = {"hydraulic": HydraulicParams, "servo": ServoValveParams, "piezo": PiezoElectricalParams,
           "lift": LiftProfileParams}


def _moved(record, where: str | None, ulps: int):
    """``record`` with the field of ``where`` ("record.field") moved by ``ulps`` * 2**-52 of
    its value (a few units in the last place), or ``record`` itself."""
    if where is None or where.split(".")[0] != _record_name(record):
        return record
    field = where.split(".")[1]
    return dataclasses.replace(record, **{field: getattr(record, field) * (1.0 + ulps * 2.0 ** -52)})


def _record_name(record) -> str:
    return next(n for n, cls in RECORDS.items() if isinstance(record, cls))


def _loop_case(name):
    cfg, cycles = CASES[name]

    def run(where=None, ulps=0):
        moved = {n: _moved(getattr(cfg, n), where, ulps) for n in RECORDS}
        return figures(dataclasses.replace(cfg, **moved), cycles)
    return run


def _hosted_case(name):
    scheme, order, changes = HOSTED[name]

    def run(where=None, ulps=0):
        ch = dict(changes)
        if where is not None:
            record, field = where.split(".")
            value = ch.get(where, getattr(RECORDS[record](), field))
            ch[where] = value * (1.0 + ulps * 2.0 ** -52)
        return hosted_figures(scheme, order, ch)
    return run


def _sizing_case(where=None, ulps=0):
    scale = 1.0 + ulps * 2.0 ** -52 if where == "lift.rpm" else 1.0
    return sizing_figures(piezo=_moved(PiezoElectricalParams(), where, ulps), servo=_moved(ServoValveParams(), where, ulps),
                          hyd=_moved(HydraulicParams(), where, ulps), rpm_scale=scale)


def all_cases() -> dict:
    """name -> run(where=None, ulps=0): the figures with the input ``where`` moved by ``ulps``."""
    out = {name: _loop_case(name) for name in CASES}
    out.update({f"hosted-{name}": _hosted_case(name) for name in HOSTED})
    out["event_demand"] = _sizing_case
    return out


def spread(run, base: dict) -> dict:
    """Per figure, the largest change over the perturbed runs (:data:`PERTURBED`, +-:data:`ULPS`)."""
    out = {k: 0.0 for k in base}
    for where in PERTURBED:
        for ulps in (-ULPS, ULPS):
            moved = run(where, ulps)
            for k, want in base.items():
                d = np.abs(np.asarray(moved[k], dtype=float) - np.asarray(want, dtype=float))
                out[k] = max(out[k], float(np.max(d)))
    return out


def magnitude(value) -> float:
    return float(np.max(np.abs(np.asarray(value, dtype=float))))


def tolerance(value, spread_: float) -> float:
    """The band of a figure: :data:`BAND` times its spread, at least :data:`FLOOR_ULPS` ulp."""
    return BAND * spread_ + FLOOR_ULPS * 2.0 ** -52 * magnitude(value)


def sensitive_figures(entry: dict) -> list:
    """The figures of a stored case whose spread exceeds :data:`SENSITIVE` of their magnitude."""
    return sorted(k for k, v in entry["figures"].items()
                  if entry["spread"][k] > SENSITIVE * max(magnitude(v), math.ulp(0.0)))


def main():
    cases = {}
    for name, run in all_cases().items():
        base = run()
        cases[name] = dict(figures=base, spread=spread(run, base))
        loud = sensitive_figures(cases[name])
        if loud:
            print(f"{name}: spread above {SENSITIVE:g} of the magnitude in {', '.join(loud)}"
                  + ("" if name in SENSITIVE_CASES else "  <- not declared in SENSITIVE_CASES"))
    about = dict(command="python tests/golden.py", perturbed=list(PERTURBED), ulps=ULPS, band=BAND,
                 floor_ulps=FLOOR_ULPS, note="see the docstring of tests/golden.py")
    GOLDEN.write_text(json.dumps(dict(about=about, cases=cases), indent=1))
    print(f"wrote {GOLDEN} ({len(cases)} cases)")


if __name__ == "__main__":
    sys.exit(main())
