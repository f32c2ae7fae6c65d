"""What each addition to the paper's law buys (``camless-fmu report ablation``).

The default controller; then each addition of :mod:`camless_fmu.physics.controller` switched off
alone (the gas-force feed-forward, off by default, switched on); then the paper's law as printed
(``paper_law``: every addition off). For each: the nominal plant under Gauss-Seidel (controller
first) and under Jacobi, the twelve physical connections, two engine cycles (the worst), and the
200-plant Monte-Carlo of the robustness report under Gauss-Seidel (one cycle; 95th percentiles,
an unlanded valve counted as the worst landing).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from camless_fmu.analysis.robustness import draw_plants
from camless_fmu.cosim.system import default_system
from camless_fmu.studies.metrics import cycle_metrics
from camless_fmu.studies.runner import simulate_system

__all__ = ["ADDITIONS", "report_ablation"]

#: (row, controller parameters, what the addition does: docs/model.md)
ADDITIONS = [
    ("default controller", {}, "every addition on"),
    ("velocity surface of (62)", {"outer_surface": 0}, "position surface (5.4)"),
    ("no inner integral", {"integral_inner": 0.0}, "inner integral (5.3)"),
    ("branch from the direction of motion", {"branch_from_play": False}, "branch from the play (5.3)"),
    ("no disturbance observer", {"disturbance_observer": False}, "disturbance observer (5.8)"),
    ("no lift-off charge", {"liftoff_lift": 0.0}, "lift-off charge (5.9)"),
    ("no load capture", {"load_capture": False}, "load found at lift-off (5.9)"),
    ("load handed to the observer", {"load_model": False}, "found load fed forward with the gas decay (5.9)"),
    ("no hold", {"hold": False}, "hold of the seated valve (5.7, 5.10)"),
    ("no set-down", {"set_down": False}, "set-down along a virtual reference (5.7)"),
    ("no landing margin", {"landing_margin": 0.0}, "landing margin (5.7)"),
    ("no delay compensation", {"delay_compensation": False}, "loop delay found and predicted over (5.7)"),
    ("gas model fed forward", {"gas_feedforward": True}, "(off by default) the modelled gas force (5.4)"),
    ("the paper's law", {"paper_law": True}, "eqs. (35) and (62) as printed, corrected"),
]
RECORD = ["lift.x_v_ref", "lift.v_v_ref", "hydraulic.x_v", "hydraulic.v_v", "hydraulic.v_seat",
          "hydraulic.seated", "controller.V_in"]


def _nominal(fmu_dir, params: dict, scheme: str) -> dict:
    s = default_system(fmu_dir)
    s.component("controller").parameters.update(params)
    res = simulate_system(s, scheme=scheme, cycles=2, record=RECORD, raise_on_error=False)
    cyc = cycle_metrics(res, 120.0 / 8000.0) if res.status == "complete" else []
    landed = bool(cyc) and all(m["landed"] for m in cyc)
    return dict(status=res.status, error=max((m["max_position_error_rel"] for m in cyc), default=None),
                landed=landed, landing=max(m["seating_velocity"] for m in cyc) if landed else None)


def _monte_carlo(fmu_dir, params: dict, out: Path, n: int, workers: int) -> dict:
    from camless_fmu.studies.sweep import run_points

    points = [dict(p, **{f"controller.{k}": v for k, v in params.items()}) for p in draw_plants(n)]
    res = run_points(points, out, fmu_dir, workers=workers, progress=False, scheme="gauss-seidel")
    err = np.array([np.inf if r.get("max_position_error_rel") is None else r["max_position_error_rel"] for r in res])
    land = np.array([r["seating_velocity"] if r.get("landed") and r.get("seating_velocity") is not None else np.inf
                     for r in res])
    pct = lambda a, q: float(np.percentile(a, q, method="inverted_cdf"))  # noqa: E731 - an order statistic
    return dict(error_p95=pct(err, 95), landing_p95=pct(land, 95), not_landed=int(np.isinf(land).sum()))


def _pct(x) -> str:
    return "failed" if x is None or not np.isfinite(x) else f"{100 * x:.2f}"


def _land(r: dict) -> str:
    return f"{r['landing']:.3f}" if r.get("landed") else "not landed"


def _buys(row: dict, default: dict) -> str:
    """One line: what switching the addition off costs (or gains) against the default."""
    parts = []
    for label, key in (("GS", "gauss-seidel"), ("Jacobi", "jacobi")):
        r, d = row[key], default[key]
        if not r["landed"] and d["landed"]:
            parts.append(f"{label}: not landed without it")
        elif r["error"] is not None and d["error"] is not None:
            parts.append(f"{label} {100 * (r['error'] - d['error']):+.2f} %")
    mc, mcd = row["mc"], default["mc"]
    if np.isfinite(mc["error_p95"]):
        parts.append(f"MC p95 {100 * (mc['error_p95'] - mcd['error_p95']):+.2f} %, "
                     f"{mc['not_landed'] - mcd['not_landed']:+d} unlanded")
    return "; ".join(parts)


def report_ablation(out: Path, fmu_dir, n: int = 200, workers: int = 2) -> str:
    data = {}
    for label, params, what in ADDITIONS:
        row = {scheme: _nominal(fmu_dir, params, scheme) for scheme in ("gauss-seidel", "jacobi")}
        row["mc"] = _monte_carlo(fmu_dir, params, out / "ablation-mc" / label.replace(" ", "-").replace("'", ""),
                                 n, workers)
        row["params"], row["addition"] = params, what
        data[label] = row
    (out / "ablation.json").write_text(json.dumps(
        data, indent=1, default=lambda x: None if isinstance(x, float) and not np.isfinite(x) else x))
    return ablation_text(data, n)


def ablation_text(data: dict, n: int = 200) -> str:
    default = data["default controller"]
    rows = []
    for label, r in data.items():
        mc = r["mc"]
        rows.append([label, r["addition"],
                     f"{_pct(r['gauss-seidel']['error'])} / {_land(r['gauss-seidel'])}",
                     f"{_pct(r['jacobi']['error'])} / {_land(r['jacobi'])}",
                     f"{_pct(mc['error_p95'])} / " + (f"{mc['landing_p95']:.3f}" if np.isfinite(mc["landing_p95"])
                                                      else "not landed") + f" / {mc['not_landed']}",
                     "" if label == "default controller" else _buys(r, default)])
    head = ["row", "addition switched", "GS nominal [%] / landing [m/s]", "Jacobi nominal [%] / landing [m/s]",
            f"GS Monte-Carlo ({n} plants) p95 [%] / p95 landing [m/s] / not landed", "what it buys (this row - default)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    return ("8000 rpm, 700 N, 20 us, the twelve physical connections; nominal runs two cycles (the "
            "worst), the Monte-Carlo one cycle. Each row switches one addition off (the gas model on).\n\n"
            + "\n".join(lines) + "\n")
