"""Figures of merit of a run: tracking, landing, drive and forces (SI units)."""

from __future__ import annotations

import math

import numpy as np

from camless_fmu.cosim.result import Result

__all__ = ["metrics", "cycle_metrics"]


def _longest_at_extreme(t, V) -> float:
    """Longest time [s] the drive voltage stays at its lowest or its highest value of the run:
    one sample for a drive that touches a limit and leaves, long for a saturation lock-up."""
    if len(V) < 2 or not np.isfinite(V).all():
        return float("nan")
    dt = float(t[1] - t[0])
    longest = 0
    for ext in (V.min(), V.max()):
        at = np.concatenate(([0], (V == ext).astype(np.int8), [0]))
        edges = np.flatnonzero(np.diff(at))
        longest = max(longest, int((edges[1::2] - edges[::2]).max()))
    return longest * dt


def metrics(res: Result, lift: float | None = None, drive_limit: float | None = None) -> dict:
    """Tracking and force figures of a run (SI units).

    ``drive_limit`` [V]: the top of the drive voltage range (the lower of the controller's clamp
    and the piezo stack's rating);
    ``drive_at_limit_time`` [s] is then the time the drive ``V_in`` spends at it (or above).

    ``max_position_error`` counts every sample in which the reference is above zero (so the
    landing margins, which keep the valve above a reference that ends on the seat on purpose,
    count); ``max_position_error_in_flight_rel`` only those in which it is above 2 % of the lift,
    as the cycle reports (:func:`camless_fmu.studies.cycles.cycle_figures`) count."""
    s = res.signals
    out = {}
    if "hydraulic.x_v" in s and "lift.x_v_ref" in s and len(res.time):
        e = s["lift.x_v_ref"] - s["hydraulic.x_v"]
        event = s["lift.x_v_ref"] > 0.0
        lift = lift or float(np.nanmax(s["lift.x_v_ref"])) or 1.0
        out["max_position_error"] = float(np.nanmax(np.abs(e[event]))) if event.any() else 0.0
        out["max_position_error_rel"] = out["max_position_error"] / lift
        flight = s["lift.x_v_ref"] > 0.02 * lift
        out["max_position_error_in_flight_rel"] = (float(np.nanmax(np.abs(e[flight]))) / lift
                                                   if flight.any() else 0.0)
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
        V = s["controller.V_in"]
        out["V_in_min"], out["V_in_max"] = float(np.nanmin(V)), float(np.nanmax(V))
        out["drive_at_extreme_time"] = _longest_at_extreme(res.time, V)
        if drive_limit is not None and len(res.time) > 1:
            out["drive_limit"] = float(drive_limit)
            # within a part in 1e9 of the limit: a drive clamped there, not one passing near it
            at = np.asarray(V) >= drive_limit * (1.0 - 1e-9)
            out["drive_at_limit_time"] = float(at.sum()) * float(res.time[1] - res.time[0])
    if "hydraulic.F_gas" in s:
        out["F_gas_peak"] = float(np.nanmax(s["hydraulic.F_gas"]))
    if "servo.F_load" in s:
        out["F_load_peak"] = float(np.nanmax(np.abs(s["servo.F_load"])))
    if "servo.F_z" in s:
        out["F_z_min"], out["F_z_max"] = float(np.nanmin(s["servo.F_z"])), float(np.nanmax(s["servo.F_z"]))
    if "servo.x_sk" in s:
        out["x_sk_min"], out["x_sk_max"] = float(np.nanmin(s["servo.x_sk"])), float(np.nanmax(s["servo.x_sk"]))
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


def cycle_metrics(res: Result, cycle_time: float) -> list:
    """The figures of :func:`metrics` for each whole engine cycle of a run (``cycle_time`` [s],
    120 / rpm); the lift of the whole run is the reference of the relative error."""
    t = res.time
    n = int(round((t[-1] - t[0]) / cycle_time + 1e-9)) if len(t) else 0
    lift = float(np.nanmax(res.signals["lift.x_v_ref"])) if n else None
    out = []
    for k in range(n):
        lo, hi = t[0] + k * cycle_time, t[0] + (k + 1) * cycle_time
        sel = (t >= lo - 1e-12) & (t <= hi + 1e-12)
        part = Result(time=t[sel], signals={name: v[sel] for name, v in res.signals.items()}, units=res.units)
        m = metrics(part, lift)
        if "hydraulic.v_seat" in res.signals and m.get("landed"):
            # the seating velocity output holds the last landing: this cycle's is its value at the end
            m["seating_velocity"] = float(res.signals["hydraulic.v_seat"][sel][-1])
        out.append(m)
    return out
