"""Figures of merit of a run: tracking, landing, drive and forces (SI units)."""

from __future__ import annotations

import math

import numpy as np

from camless_fmu.cosim.result import Result

__all__ = ["metrics"]


def metrics(res: Result, lift: float | None = None) -> dict:
    """Tracking and force figures of a run (SI units)."""
    s = res.signals
    out = {}
    if "hydraulic.x_v" in s and "lift.x_v_ref" in s and len(res.time):
        e = s["lift.x_v_ref"] - s["hydraulic.x_v"]
        event = s["lift.x_v_ref"] > 0.0
        lift = lift or float(np.nanmax(s["lift.x_v_ref"])) or 1.0
        out["max_position_error"] = float(np.nanmax(np.abs(e[event]))) if event.any() else 0.0
        out["max_position_error_rel"] = out["max_position_error"] / lift
        out["max_position_error_any"] = float(np.nanmax(np.abs(e)))
        out["lift"] = float(np.nanmax(s["hydraulic.x_v"]))
    if "hydraulic.v_v" in s and "lift.v_v_ref" in s:
        ev = s["lift.v_v_ref"] - s["hydraulic.v_v"]
        out["max_velocity_error"] = float(np.nanmax(np.abs(ev)))
    if "hydraulic.v_seat" in s:
        out["seating_velocity"] = float(np.nanmax(s["hydraulic.v_seat"]))
    if "hydraulic.x_v" in s and "lift.x_v_ref" in s and len(res.time):
        # a valve that is not back on its seat at the end of a run whose reference is, has not
        # landed: no seating velocity, but the lift it was left at
        x_end, ref_end = float(s["hydraulic.x_v"][-1]), float(s["lift.x_v_ref"][-1])
        seated_end = float(s["hydraulic.seated"][-1]) > 0.5 if "hydraulic.seated" in s else x_end <= 0.0
        out["landed"] = bool(seated_end or ref_end > 0.0)
        out["residual_lift"] = 0.0 if seated_end else x_end
        if not out["landed"]:
            out["seating_velocity"] = None
    if "controller.V_in" in s:
        out["V_in_min"], out["V_in_max"] = float(np.nanmin(s["controller.V_in"])), float(np.nanmax(s["controller.V_in"]))
    if "hydraulic.F_gas" in s:
        out["F_gas_peak"] = float(np.nanmax(s["hydraulic.F_gas"]))
    if "servo.F_load" in s:
        out["F_load_peak"] = float(np.nanmax(np.abs(s["servo.F_load"])))
    if "servo.F_z" in s:
        out["F_z_min"], out["F_z_max"] = float(np.nanmin(s["servo.F_z"])), float(np.nanmax(s["servo.F_z"]))
    if "servo.x_sk" in s:
        out["x_sk_min"], out["x_sk_max"] = float(np.nanmin(s["servo.x_sk"])), float(np.nanmax(s["servo.x_sk"]))
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}
