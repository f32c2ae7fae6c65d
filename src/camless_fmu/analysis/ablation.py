"""What each addition to the paper's law buys (``camless-fmu report ablation``).

The default controller; then each addition of :mod:`camless_fmu.physics.controller` switched off
alone (the gas-force feed-forward, off by default, switched on); then the paper's law as printed
(``paper_law``: every addition off). A row switches off what its name says; where another
addition works only through it, the row's name says that too (the hold arms the lift-off
charge, the load capture works through the disturbance observer, ...). For each: the nominal
plant under Gauss-Seidel (controller first) and under Jacobi, the twelve physical connections,
two engine cycles (the worst), and the 200-plant Monte-Carlo of the robustness report under
Gauss-Seidel (one cycle; 95th percentiles, an unlanded valve counted as the worst landing, a
plant whose valve leaves the lift's range as diverged: its error is no tracking error). The
Monte-Carlo's points go to ``raw/ablation-mc/`` (:data:`~camless_fmu.analysis.report_common.RAW`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from camless_fmu.analysis.report_common import raw_dir
from camless_fmu.analysis.robustness import draw_plants
from camless_fmu.cosim.system import default_system
from camless_fmu.studies.metrics import cycle_metrics
from camless_fmu.studies.runner import simulate_system

__all__ = ["ADDITIONS", "report_ablation", "ablation_text", "diverged"]

#: (row, controller parameters, what the row switches: docs/model.md)
ADDITIONS = [
    ("default controller", {}, "every addition on"),
    ("velocity surface of (62)", {"outer_surface": 0}, "position surface (5.4)"),
    ("no feed-forward reference of the inner law", {"inner_ff_reference": False},
     "the inner law's reference velocity from the feed-forward part (5.4)"),
    ("no inner integral, and so no hold integral", {"integral_inner": 0.0},
     "inner integral (5.3); the hold integral is its part in the dwell (5.10)"),
    ("no hold integral", {"hold_integral": 0.0}, "hold integral (5.10)"),
    ("branch from the direction of motion", {"branch_from_play": False}, "branch from the play (5.3)"),
    ("no disturbance observer, and so no load capture", {"disturbance_observer": False},
     "disturbance observer (5.8); the load found at lift-off goes through it (5.9), and the charge "
     "pulls the (v, p) observer's pressure instead"),
    ("no lift-off charge", {"liftoff_lift": 0.0}, "lift-off charge (5.9)"),
    ("no load capture, and so no load model", {"load_capture": False},
     "load found at lift-off (5.9); the load model feeds that load forward"),
    ("load handed to the observer", {"load_model": False}, "found load fed forward with the gas decay (5.9)"),
    ("no hold, and so no lift-off charge and no load capture", {"hold": False},
     "hold of the seated valve (5.7, 5.10); the hold arms the lift-off charge and the load capture (5.9)"),
    ("no set-down, and so no landing margin", {"set_down": False},
     "set-down along a virtual reference (5.7); the landing margin aims for it"),
    ("no landing margin", {"landing_margin": 0.0}, "landing margin (5.7)"),
    ("no delay compensation", {"delay_compensation": False},
     "loop delay found and predicted over (5.7); the rules that use the found delay (the hold's branch, "
     "the observer's and the charge's slowing) then take none"),
    ("gas model fed forward", {"gas_feedforward": True},
     "(off by default) the modelled gas force (5.4), its peak replaced by the load found at lift-off"),
    ("the paper's law", {"paper_law": True}, "eqs. (35) and (62) as printed, corrected: every addition off"),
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


def diverged(row: dict) -> bool:
    """A plant's run that failed, or whose valve left the lift's range (an error larger than the
    lift itself): a divergence, not a tracking error."""
    e = row.get("max_position_error_rel")
    return row.get("status") != "complete" or e is None or not np.isfinite(e) or e >= 1.0


def _monte_carlo(fmu_dir, params: dict, out: Path, n: int, workers: int) -> dict:
    from camless_fmu.studies.sweep import run_points

    points = [dict(p, **{f"controller.{k}": v for k, v in params.items()}) for p in draw_plants(n)]
    res = run_points(points, out, fmu_dir, workers=workers, progress=False, scheme="gauss-seidel")
    gone = np.array([diverged(r) for r in res])
    err = np.array([np.inf if g else r["max_position_error_rel"] for g, r in zip(gone, res)])
    land = np.array([r["seating_velocity"] if r.get("landed") and r.get("seating_velocity") is not None else np.inf
                     for r in res])
    pct = lambda a, q: float(np.percentile(a, q, method="inverted_cdf"))  # noqa: E731 - an order statistic
    return dict(error_p95=pct(err, 95), landing_p95=pct(land, 95), not_landed=int(np.isinf(land).sum()),
                diverged=int(gone.sum()))


def _folder(label: str) -> str:
    return label.split(",")[0].replace(" ", "-").replace("'", "")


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
    elif mc.get("diverged"):
        parts.append(f"MC: {mc['diverged']} plants diverged")
    return "; ".join(parts)


def report_ablation(out: Path, fmu_dir, n: int = 200, workers: int = 2) -> str:
    data = {}
    for label, params, what in ADDITIONS:
        row = {scheme: _nominal(fmu_dir, params, scheme) for scheme in ("gauss-seidel", "jacobi")}
        row["mc"] = _monte_carlo(fmu_dir, params, raw_dir(out, "ablation-mc", _folder(label)), n, workers)
        row["params"], row["addition"] = params, what
        data[label] = row
    (out / "ablation.json").write_text(json.dumps(
        data, indent=1, default=lambda x: None if isinstance(x, float) and not np.isfinite(x) else x))
    return ablation_text(data, n)


def _mc_cell(mc: dict) -> str:
    """p95 error / p95 landing / not landed, or the divergence where the 95th percentile diverged."""
    err = mc["error_p95"]
    if err is None or not np.isfinite(err):
        return f"diverged ({mc.get('diverged', 0)} plants) / - / {mc['not_landed']}"
    land = mc["landing_p95"]
    land = f"{land:.3f}" if land is not None and np.isfinite(land) else "not landed"
    return f"{_pct(err)} / {land} / {mc['not_landed']}" + (f" ({mc['diverged']} diverged)" if mc.get("diverged") else "")


def ablation_text(data: dict, n: int = 200) -> str:
    default = data["default controller"]
    rows = []
    for label, r in data.items():
        rows.append([label, r["addition"],
                     f"{_pct(r['gauss-seidel']['error'])} / {_land(r['gauss-seidel'])}",
                     f"{_pct(r['jacobi']['error'])} / {_land(r['jacobi'])}",
                     _mc_cell(r["mc"]), "" if label == "default controller" else _buys(r, default)])
    head = ["row", "what it switches", "GS nominal [%] / landing [m/s]", "Jacobi nominal [%] / landing [m/s]",
            f"GS Monte-Carlo ({n} plants) p95 [%] / p95 landing [m/s] / not landed",
            "what it buys (this row - default)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    return ("8000 rpm, 700 N, 20 us, the twelve physical connections; nominal runs two cycles (the "
            "worst), the Monte-Carlo one cycle. Each row switches off what its name says (the gas model "
            "row switches it on); a Monte-Carlo whose 95th percentile plant left the lift's range is "
            "reported as diverged.\n\n" + "\n".join(lines) + "\n")
