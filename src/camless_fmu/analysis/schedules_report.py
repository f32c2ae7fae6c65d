"""The closed loop in every schedule a host can give, wired as a user wires it (``camless-fmu
report orders``).

The twelve physical connections, default parameters, two engine cycles (the worst one is
reported), this project's master as a plain host that exchanges nothing during initialization:

* every one of the 120 Gauss-Seidel orders of the five FMUs, and Jacobi, at 8000 and 7000 rpm;
  the orders grouped by what a schedule does to the loop (the inner loop's extra delay, found by
  the controller) and by the reference's offset from the valve measurement, which no signal
  shows (docs/model.md 5.7);
* the named orders (controller first, lift first, plant first), lift first with
  ``reference_lead = 1``;
* communication steps of 10, 20, 30 (off the grid), 40 and 100 us;
* the start: how far V_in and x_p move in the first 2 ms.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np

from camless_fmu.cosim.system import default_system
from camless_fmu.studies.cycles import ORDERS
from camless_fmu.studies.metrics import cycle_metrics
from camless_fmu.studies.runner import simulate_system

__all__ = ["report_orders", "schedule_delays"]

#: the five components, in the order of the ideal loop (their permutations are the 120 orders)
NAMES = ORDERS["controller first"]
RECORD = ["lift.x_v_ref", "lift.v_v_ref", "hydraulic.x_v", "hydraulic.v_v", "hydraulic.v_seat",
          "hydraulic.seated", "controller.V_in", "servo.x_p"]


def schedule_delays(order) -> dict:
    """What a Gauss-Seidel order (``None``: Jacobi) does to the loop: a connection is a step late
    when its destination steps before its source. ``n_p``: extra samples of the inner loop
    (controller -> piezo -> servo -> controller), ``n_v``: of the outer one (... -> valve ->
    controller), ``offset``: samples by which the reference leads the valve measurement."""
    if order is None:
        return dict(n_p=2, n_v=3, offset=0)
    pos = {n: i for i, n in enumerate(order)}

    def late(a, b):
        return 1 if pos[b] < pos[a] else 0

    n_p = late("controller", "piezo") + late("piezo", "servo") + late("servo", "controller") - 1
    n_v = late("controller", "piezo") + late("piezo", "servo") + late("servo", "hydraulic") + late("hydraulic", "controller") - 1
    lead = 1 - late("lift", "controller")
    fresh = 1 - late("hydraulic", "controller")
    return dict(n_p=n_p, n_v=n_v, offset=lead - fresh)


def _run(fmu_dir, scheme, order=None, rpm=8000.0, step=20e-6, cycles=2, **params) -> dict:
    s = default_system(fmu_dir)
    s.component("lift").parameters["rpm"] = rpm
    for key, value in params.items():
        comp, name = key.split(".", 1)
        s.component(comp).parameters[name] = value
    res = simulate_system(s, step=step, scheme=scheme, order=order, record=RECORD, cycles=cycles,
                          exchange_init=False, raise_on_error=False)
    cyc = cycle_metrics(res, 120.0 / rpm) if res.status == "complete" else []
    landed = bool(cyc) and all(m["landed"] for m in cyc)
    out = dict(status=res.status,
               error=max((m["max_position_error_rel"] for m in cyc), default=None),
               landed=landed,
               landing=max(m["seating_velocity"] for m in cyc) if landed else None,
               cycles=[dict(error=m["max_position_error_rel"], landing=m["seating_velocity"]) for m in cyc])
    first = res.time <= 2e-3
    if first.any():
        out["V_in_move_2ms"] = float(np.ptp(res["controller.V_in"][first]))
        out["x_p_move_2ms"] = float(np.ptp(res["servo.x_p"][first]))
    return out


def _cell(r: dict) -> str:
    if r["error"] is None:
        return r["status"]
    land = f"{r['landing']:.3f}" if r["landed"] else "not landed"
    return f"{100 * r['error']:.2f} / {land}"


def _md(header, rows) -> str:
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                     + ["| " + " | ".join(map(str, r)) + " |" for r in rows]) + "\n"


def report_orders(out: Path, fmu_dir) -> str:
    data = {"orders": {}, "named": {}, "steps": {}, "start": {}}
    for rpm in (8000.0, 7000.0):
        key = f"{rpm:.0f}"
        rows = {"jacobi": dict(_run(fmu_dir, "jacobi", None, rpm), **schedule_delays(None))}
        for order in itertools.permutations(NAMES):
            rows[",".join(order)] = dict(_run(fmu_dir, "gauss-seidel", list(order), rpm), **schedule_delays(order))
        data["orders"][key] = rows
        named = {label: rows[",".join(order)] for label, order in ORDERS.items()}
        named["lift first, reference_lead = 1"] = _run(fmu_dir, "gauss-seidel", list(ORDERS["lift first"]), rpm,
                                                      **{"controller.reference_lead": 1.0})
        named["Jacobi"] = rows["jacobi"]
        data["named"][key] = named
    for scheme in ("gauss-seidel", "jacobi"):
        data["steps"][scheme] = {f"{h * 1e6:.0f}": _run(fmu_dir, scheme, None, 8000.0, step=h, cycles=1)
                                 for h in (10e-6, 20e-6, 30e-6, 40e-6, 100e-6)}
        data["start"][scheme] = data["steps"][scheme]["20"]
    (out / "orders.json").write_text(json.dumps(data, indent=1))
    return orders_text(data)


def orders_text(data: dict) -> str:
    text = ("Physical wiring only, default parameters, two engine cycles (the worst cycle), this "
            "master as a plain host (no exchange during initialization). Cells: max position error "
            "[% of the lift] / seating velocity [m/s].\n\n")
    rows = []
    for label in data["named"]["8000"]:
        rows.append([label] + [_cell(data["named"][rpm][label]) for rpm in ("8000", "7000")])
    text += _md(["schedule", "8000 rpm", "7000 rpm"], rows)
    text += ("\n**All 120 Gauss-Seidel orders**, grouped by the reference's offset from the valve "
             "measurement (samples; not observable from the signals, docs/model.md 5.7):\n\n")
    rows = []
    for rpm in ("8000", "7000"):
        gs = {k: v for k, v in data["orders"][rpm].items() if k != "jacobi"}
        for off in (-1, 0, 1):
            sel = [v for v in gs.values() if v["offset"] == off]
            errs = np.array([v["error"] if v["error"] is not None else np.inf for v in sel])
            lands = [v["landing"] for v in sel if v["landed"]]
            rows.append([rpm, f"{off:+d}", len(sel), f"{100 * np.median(errs):.2f}", f"{100 * errs.max():.2f}",
                         int((errs > 0.005).sum()), int((errs > 0.01).sum()), sum(not v["landed"] for v in sel),
                         f"{max(lands):.3f}" if lands else "-"])
    text += _md(["rpm", "offset", "orders", "median error [%]", "max error [%]", "> 0.5 %", "> 1.0 %",
                 "not landed", "max landing [m/s]"], rows)
    text += "\n**Communication steps** (8000 rpm, one cycle; the loop was designed for Ts = 20 us):\n\n"
    rows = [[f"{h} us"] + [_cell(data["steps"][s][h]) for s in ("gauss-seidel", "jacobi")]
            for h in data["steps"]["gauss-seidel"]]
    text += _md(["step", "Gauss-Seidel, controller first", "Jacobi"], rows)
    text += "\n**Start** in a host that exchanges nothing during initialization (first 2 ms, valve seated):\n\n"
    rows = [[s, f"{data['start'][s]['V_in_move_2ms']:.3f}", f"{data['start'][s]['x_p_move_2ms'] * 1e6:.4f}"]
            for s in ("gauss-seidel", "jacobi")]
    text += _md(["scheme", "V_in moves [V]", "x_p moves [um]"], rows)
    return text
