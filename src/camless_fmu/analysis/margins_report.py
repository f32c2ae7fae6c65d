"""The loop margins of the default controller in every host, at every operating point and plant corner
(``camless-fmu report margins``).

For each host schedule (:data:`HOSTS`) and plant (the nominal one and each parameter of the
robustness report at either end of its engine range, :data:`camless_fmu.analysis.robustness.PARAMETERS`),
the five FMU cores run wired by their physical connections (:class:`camless_fmu.studies.cycles.CycleHost`)
into the second engine cycle and stop at each operating point (:data:`POINTS`). There the controller is
linearised at its state (:mod:`camless_fmu.analysis.linearise`), the plant about its own
(:mod:`camless_fmu.analysis.linear_loop`), and the loop is cut in two places, loop at a time:

* ``drive``: at the drive voltage, the whole cascade seen from the actuator;
* ``position``: at the valve position measurement, the outer loop with the inner one closed.

Each row gives the gain margin, the phase margin and its crossover, the delay margin in samples of
20 us, and the closed loop's least damped mode above 1 krad/s (frequency, damping ratio); a mode
growing slower than :data:`GROWTH` (a time constant beyond 10 ms: the held parts of the controller's
state, and drifts slower than an event) is not counted as instability. Beside them, what the same run
measured: how the drive rang over the millisecond after the point (the rms of its second difference,
:func:`_ringing`), the largest tracking error of the two cycles [% of the lift] and the landing speed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from camless_fmu.analysis.linear_loop import (CONTROL_LINKS, PLANT_LINKS, Loop, dominant_mode, hydraulic_block,
                                              margins, piezo_block, servo_block)
from camless_fmu.analysis.linearise import linearise_controller
from camless_fmu.analysis.report_common import md_table
from camless_fmu.analysis.robustness import PARAMETERS, nominal_value
from camless_fmu.studies.cycles import ORDERS, CycleHost, cycle_figures

__all__ = ["HOSTS", "POINTS", "CUTS", "corners", "loop_at", "analyse_host"]

Ts = 20e-6
LIFT = 8e-3
#: host schedules: (name, scheme, order, host step [s])
HOSTS = [("Gauss-Seidel, controller first", "gauss-seidel", ORDERS["controller first"], 20e-6),
         ("Gauss-Seidel, plant first", "gauss-seidel", ORDERS["plant first"], 20e-6),
         ("Jacobi", "jacobi", ORDERS["controller first"], 20e-6),
         ("Gauss-Seidel, 10 us", "gauss-seidel", ORDERS["controller first"], 10e-6),
         ("Jacobi, 10 us", "jacobi", ORDERS["controller first"], 10e-6)]
#: where each loop is cut (block, output)
CUTS = {"drive": ("controller", "V_in"), "position": ("hydraulic", "x_v")}
#: the mode of the closed loop that counts as unstable grows faster than this [1/s]
GROWTH = 100.0
#: the measured drive's ringing is taken over this time after an operating point [s]
RINGING = 1e-3


def _ringing(V) -> float:
    """What the host measured after the operating point: the rms of the drive voltage's second
    difference [V] (zero for a drive that moves smoothly, large for one that rings or hunts)."""
    V = np.asarray(V, dtype=float)
    return float(np.sqrt(np.mean(np.diff(V, 2) ** 2))) if len(V) > 2 else math.nan


def _piezo_on_edge(host) -> bool:
    pz = host.units["piezo"]
    return abs(pz.core.V_a) >= pz.records[""].V_h


def _lifted(host) -> bool:
    """Two samples past the controller's own lift-off (its charge ended, the load found)."""
    c = host.controller
    if getattr(c, "charging", True) or host.units["lift"].y["x_v_ref"] <= 0.0:
        host._since = 0
        return False
    host._since = getattr(host, "_since", 0) + 1
    return host._since >= 3 and _piezo_on_edge(host)


#: operating points: (name, what it is, the predicate that stops the run there)
POINTS = [
    ("lift-off", "3 samples after the controller sees the valve lift", _lifted),
    ("stroke", "opening, the reference between 0.5 and 2 mm, the piezo on a band edge",
     lambda h: h.units["lift"].y["v_v_ref"] > 0 and 0.5e-3 < h.units["lift"].y["x_v_ref"] < 2e-3 and _piezo_on_edge(h)),
    ("closing", "the closing stroke's last 2 % of the lift, the piezo on a band edge",
     lambda h: h.units["lift"].y["v_v_ref"] < 0 and h.units["lift"].y["x_v_ref"] < 0.02 * LIFT
     and h.units["hydraulic"].y["x_v"] > 5e-6 and _piezo_on_edge(h)),
    ("hold", "the dwell: the valve seated and held for 1 ms", lambda h: _held_for(h, 1e-3)),
]


def _held_for(host, t: float) -> bool:
    """The reference resting and the valve seated for ``t`` [s] in a row."""
    rest = host.units["lift"].y["x_v_ref"] <= 0.0 and host.units["hydraulic"].core.seated
    host._seated_n = getattr(host, "_seated_n", 0) + 1 if rest else 0
    return host._seated_n * host.h >= t


def corners() -> list:
    """``(name, parameters)``: the nominal plant and each parameter at either end of its engine range."""
    out = [("nominal", {})]
    for key, _, lo, hi in PARAMETERS:
        comp, name = key.split(".", 1)
        for f in (lo, hi):
            out.append((f"{key} x{f:.2f}", {comp: {name: nominal_value(key) * f}}))
    return out


def loop_at(host) -> Loop:
    """The loop linearised at the host's present state: the controller about its recorded state, the
    plant about its own (the piezo's band region, the valve seated or in flight, the gas stiffness
    while the gas force acts, the servo opening and pressure of the flow force)."""
    u = host.units
    pz, sv, hy = (u[c].records[""] for c in ("piezo", "servo", "hydraulic"))
    pzc, hyc = u["piezo"].core, u["hydraulic"].core
    region = 0 if abs(pzc.V_a) < pz.V_h else (1 if pzc.V_a > 0 else -1)
    k_gas = hyc.F_gas / hy.x_gas if (hyc.gas_armed and not hyc.seated and hyc.v >= 0.0) else 0.0
    blocks = [linearise_controller(host.controller, list(u["controller"].u)), piezo_block(pz, host.h, region),
              servo_block(sv, host.h),
              hydraulic_block(hy, host.h, k_gas, hyc.x_sk - hy.x_sk_null, hyc.pressure, hyc.seated)]
    order = [c for c in host.order if c != "lift"]
    return Loop(blocks, PLANT_LINKS + CONTROL_LINKS, order, host.scheme, int(round(Ts / host.h)))


def _row(L: Loop) -> dict:
    """The margins of both cuts and the closed loop's least damped mode."""
    M = L.closed()
    rho = float(np.max(np.abs(np.linalg.eigvals(M))))
    row = dict(stable=rho <= math.exp(GROWTH * Ts), rho=rho)
    for cut, where in CUTS.items():
        m = margins(*L.lifted(where), Ts)
        row[cut] = dict(m, dm_samples=m["dm"] / Ts)
    mode = dominant_mode(M, Ts)
    row["mode"] = None if mode is None else dict(w=mode[0], zeta=mode[1])
    return row


def analyse_host(scheme, order, h, params, cycles: int = 2, start: float = 0.015) -> dict:
    """One run of the cores in this host and plant: the rows of each operating point (passed in turn
    from ``start`` on, the second cycle by default, when the controller has found the host's delay and
    a first load) and the run's figures (the largest error and landing speed over ``cycles``)."""
    host = CycleHost(scheme, order, params, 8000.0, h)
    n = int(round(120.0 / (8000.0 * h)))
    x, v, ref, drive, rows, at, todo = [], [], [], [], {}, {}, list(POINTS)
    for _ in range(cycles * n):
        host.step()
        x.append(host.units["hydraulic"].y["x_v"]), v.append(host.units["hydraulic"].y["v_v"])
        ref.append(host.units["lift"].y["x_v_ref"]), drive.append(host.units["controller"].y["V_in"])
        if todo and host.k * h > start and todo[0][2](host):
            name = todo.pop(0)[0]
            at[name] = len(drive)
            try:
                rows[name] = _row(loop_at(host))
            except ValueError as e:          # a law switching at this very sample: say so
                rows[name] = dict(error=str(e))
    for name, k in at.items():
        rows[name]["ringing"] = _ringing(drive[k:k + int(round(RINGING / h))])
    figs = [cycle_figures(x[i * n:(i + 1) * n], v[i * n:(i + 1) * n], ref[i * n:(i + 1) * n], h) for i in range(cycles)]
    landings = [f["landing"] for f in figs]
    return dict(points=rows, error=max(f["error"] for f in figs),
                landing=None if None in landings else max(landings))


def _cell(row, cut: str) -> str:
    """'GM / PM / delay margin' of one cut, or why there is none."""
    if "error" in row:
        return "law switching"
    m = row[cut]
    gm = "inf" if math.isinf(m["gm"]) else f"{m['gm']:.1f}"
    if math.isinf(m["pm"]):
        return f"{gm} / no crossover"
    return f"{gm} / {m['pm']:.0f} / {m['dm_samples']:.2f}"


def _short(row) -> bool:
    """Below the corner bars: a gain margin under 4 dB or a phase margin under 30 deg at either cut,
    or an unstable closed loop."""
    if "error" in row:
        return False
    if not row["stable"]:
        return True
    return any(row[c]["gm"] < 4.0 or row[c]["pm"] < 30.0 for c in CUTS)


def _table(data: dict) -> str:
    rows = []
    for key, r in data.items():
        host, corner = key.split(" | ")
        for point, row in r["points"].items():
            if corner != "nominal" and not _short(row):
                continue
            mode = row.get("mode") or {}
            rows.append([host, corner, point, "yes" if row.get("stable", True) else "**no**", _cell(row, "drive"),
                         _cell(row, "position"),
                         f"{mode.get('w', float('nan')) / 1e3:.1f} / {mode.get('zeta', float('nan')):.2f}",
                         f"{row.get('ringing', float('nan')):.2f}", f"{100 * r['error']:.2f}", "not landed" if r["landing"] is None else f"{r['landing']:.3f}"])
    return md_table(["host", "plant", "operating point", "stable", "drive: GM [dB] / PM [deg] / DM [samples]",
                     "position: GM / PM / DM", "least damped mode [krad/s] / zeta", "measured drive ringing [V]",
                     "measured error [% lift]",
                     "landing [m/s]"], rows)


def _bode(data_host: dict, host_name: str, out: Path):
    """Bode plots of the nominal loop at each cut, stroke operating point, one host."""
    import control as ct
    import matplotlib.pyplot as plt
    L = data_host["loop"]
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for cut, where in CUTS.items():
        M, N, Z = L.lifted(where)
        sys = ct.ss(M, N.reshape(-1, 1), -Z.reshape(1, -1), np.zeros((1, 1)), Ts)
        w = np.logspace(2, math.log10(math.pi / Ts * 0.999), 600)
        mag, ph, w = ct.frequency_response(sys, w)
        axes[0].semilogx(w, 20 * np.log10(np.abs(mag).ravel()), label=cut)
        axes[1].semilogx(w, np.degrees(np.unwrap(np.asarray(ph).ravel())), label=cut)
    axes[0].axhline(0, color="k", lw=0.7)
    axes[1].axhline(-180, color="k", lw=0.7)
    axes[0].set_ylabel("|L| [dB]")
    axes[1].set_ylabel("phase of L [deg]")
    axes[1].set_xlabel("frequency [rad/s]")
    axes[0].set_title(f"loop gain, nominal plant, stroke: {host_name}")
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
        a.legend()
    fig.tight_layout()
    name = "margins_" + host_name.lower().replace(",", "").replace(" ", "-") + ".png"
    fig.savefig(out / name, dpi=90)
    plt.close(fig)
    return name


def _rounded(obj):
    """The record with every real rounded to 4 significant digits (the table's precision and more)."""
    if isinstance(obj, dict):
        return {k: _rounded(v) for k, v in obj.items()}
    if isinstance(obj, float) and math.isfinite(obj) and obj != 0.0:
        return float(f"{obj:.4g}")
    return obj


def report_margins(out: Path, fmu_dir=None, hosts=None, plants=None) -> str:
    """The report (module docstring): ``docs/results/margins.json``, the Bode plots of the nominal
    loop per host, and the table of the nominal rows and of every row below the corner bars."""
    hosts, plants = hosts or HOSTS, plants or corners()
    data, figures = {}, []
    for name, scheme, order, h in hosts:
        for corner, params in plants:
            data[f"{name} | {corner}"] = analyse_host(scheme, order, h, params)
        host = CycleHost(scheme, order, {}, 8000.0, h)
        while not (host.k * h > 0.015 and POINTS[1][2](host)):
            host.step()
        figures.append(_bode({"loop": loop_at(host)}, name, out))
    (out / "margins.json").write_text(json.dumps(_rounded(data), default=float))
    short = sum(_short(row) for r in data.values() for row in r["points"].values())
    return (f"Loop-at-a-time margins of the default controller (8000 rpm, the second cycle), cut at the drive "
            f"voltage and at the valve position measurement, for {len(hosts)} hosts, the nominal plant and "
            f"{len(plants) - 1} plant corners (each robustness parameter at either end of its engine range), at "
            f"{len(POINTS)} operating points. Rows: every nominal point, and the {short} points of a corner below "
            f"4 dB or 30 deg (or unstable). DM: delay margin in samples of 20 us. The measured ringing is the rms "
            f"of the drive's second difference over the next millisecond; in flight it includes the hysteresis "
            f"compensation's branch switching, which the linearised loop holds fixed.\n\n" + _table(data) + "\n"
            + "\n".join(f"![{f}]({f})" for f in figures) + "\n")


def _fmt(m: dict, key: str, unit: str, digits: int = 1) -> str:
    v = m[key]
    return "inf" if math.isinf(v) else f"{v:.{digits}f}{unit}"


def margins_quotes(data: dict) -> dict:
    """The sentences that quote the report (:data:`camless_fmu.analysis.quotes.QUOTES`): the nominal
    margins at the stroke in every host, and per host the corners whose loop is unstable somewhere."""
    hosts = list(dict.fromkeys(k.split(" | ")[0] for k in data))
    nominal, short = [], []
    for host in hosts:
        row = data[f"{host} | nominal"]["points"]["stroke"]
        d, p = row["drive"], row["position"]
        nominal.append(f"{host}: drive {_fmt(d, 'gm', ' dB')}, {_fmt(d, 'pm', ' deg', 0)}, "
                       f"{_fmt(d, 'dm_samples', ' samples', 2)}; position {_fmt(p, 'gm', ' dB')}, {_fmt(p, 'pm', ' deg', 0)}")
        bad = sorted({k.split(" | ")[1] for k, r in data.items() if k.startswith(host + " | ")
                      and any(not pt.get("stable", True) for pt in r["points"].values())})
        short.append(f"{host}: {len(bad)} ({', '.join(bad) if bad else 'none'})")
    return {"nominal": "; ".join(nominal) + " (gain margin, phase margin, delay margin; `camless-fmu report margins`).",
            "unstable": "Plant corners whose linearised loop is unstable at an operating point: " + "; ".join(short) + "."}
