"""The closed loop of the physics cores alone (no FMU, no master), in configurations that take
every branch of the controllers and the plants: its figures are pinned in
``tests/data/monolithic_golden.json``. A change that moves any of them is a change of behaviour.

Regenerate (only for an intended change, with the reason in the commit):
``python tests/golden.py``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from camless_fmu.studies.monolithic import ActuatorConfig, simulate_monolithic
from camless_fmu.physics.params import (ControllerModel, ControllerParams, HydraulicParams, LiftProfileParams,
                                        PIDParams, PiezoElectricalParams)

GOLDEN = Path(__file__).resolve().parent / "data" / "monolithic_golden.json"
NOMINAL = ControllerModel()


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


def hosted_figures(scheme, order, changes) -> dict:
    master, _ = hosted_master(scheme, order, changes)
    rec = ["hydraulic.x_v", "lift.x_v_ref", "controller.V_in", "servo.x_p", "hydraulic.p", "hydraulic.v_seat"]
    r = master.run(0.015, record=rec)
    s = r.signals
    idx = np.linspace(0, len(r.time) - 1, 40).astype(int)
    out = {k.split(".")[1]: [float(s[k][i]) for i in idx] for k in rec}
    e = s["lift.x_v_ref"] - s["hydraulic.x_v"]
    out["max_abs_error"] = float(np.abs(e).max())
    out["sum_abs_error"] = float(np.abs(e).sum())
    out["sum_V_in"] = float(np.sum(s["controller.V_in"]))
    return out


def sizing_figures() -> dict:
    from camless_fmu.physics.sizing import event_demand

    return {f"{rpm:g}": event_demand(lift=LiftProfileParams(rpm=rpm)) for rpm in (5000.0, 8000.0)}


def main():
    data = {name: figures(cfg, cycles) for name, (cfg, cycles) in CASES.items()}
    data.update({f"hosted-{name}": hosted_figures(*case) for name, case in HOSTED.items()})
    data["event_demand"] = sizing_figures()
    GOLDEN.write_text(json.dumps(data, indent=1))
    print(f"wrote {GOLDEN} ({len(data)} cases)")


if __name__ == "__main__":
    sys.exit(main())
