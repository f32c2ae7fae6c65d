"""The paper's two discretisations and their gains, and the paper's figures.

``camless-fmu report controllers``:

* the events of the paper's Figs. 10-12 (the valve's position and velocity at 8000 rpm, its
  position at 7000 rpm), the paper's law as printed (``paper_law``) and the default controller
  in the same axes;
* Backward and Forward Euler on one grid of the gains the laws apply (:data:`GRID`), each at its
  own best, for the paper's law and the default controller, beside each at its defaults;
* the paper's law with each of the choices the printed law leaves open undone
  (:data:`PAPER_CHOICES`: the drive's 0-150 V limits, the start at the hold voltage, the valve
  acceleration differenced from the measured velocity): what each choice does to it;
* the PID-PID cascade, and the default controller without hysteresis compensation.

The eta sweep (``camless-fmu report eta``) and claim (c) (``report force``) are
:mod:`camless_fmu.analysis.eta_report`.

**Backward Euler is Forward Euler at another gain, in this implementation.** The realisable
Backward Euler law applies the gain eta / (1 + eta Ts) in the law (35) (docs/model.md 5.2): at
eta it is the Forward Euler law at eta / (1 + eta Ts), sample for sample (every gain of the law
mapped: the outer, the inner and the holding one, ``eta_hold``). That is a property of
the law as implemented, not of the error recursion (41), which passes a cancellation error as
Ts Delta / (1 + eta Ts) where the implemented law passes Ts Delta
(``tests/test_controller.py``). So one grid of applied gains serves both: Forward Euler runs at
every point, Backward Euler at the points below its limit 1/Ts (its eta = g / (1 - g Ts)).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from camless_fmu.analysis.report_common import LIFT, PAPER_LAW, landing_text, raw_dir  # noqa: E402,F401
from camless_fmu.analysis.report_common import md_table as _md_table, system_with as _system  # noqa: E402
from camless_fmu.physics.params import ControllerModel, ControllerParams  # noqa: E402
from camless_fmu.studies.runner import metrics, simulate_system  # noqa: E402

TS = ControllerParams().Ts
DEFAULT_ETA = {"outer": ControllerParams().eta_outer, "inner": ControllerParams().eta_inner}
#: Forward Euler's defaults, within its stability limit 2/Ts: the outer eta of the controller's
#: defaults, and for the inner law 1/Ts, where the factor 1 - eta Ts of (39) is 0 (the controller's
#: default inner eta, 1e6, is Backward Euler's: ten times Forward Euler's limit)
FE_DEFAULT_ETA = {"outer": ControllerParams().eta_outer, "inner": 1.0 / TS}
#: the laws compared: (label, controller parameters)
LAWS = (("the paper's law", {"paper_law": True}), ("default controller", {}))
#: the choices the printed law leaves open, each undone on the paper's law: (label, what the law
#: does, controller parameters that undo it)
PAPER_CHOICES = (
    ("drive limits", "the drive voltage limited to 0-150 V (the stack's range)", {"V_min": -1000.0, "V_max": 1000.0}),
    ("start", "the start at the hold voltage of the seated valve", {"power_on_start": True}),
    ("valve acceleration", "the valve acceleration of (62) differenced from the measured velocity",
     {"accel_estimate": 0}),
)
RPMS = (8000.0, 7000.0)


def effective_eta(eta: float, method: int) -> float:
    """The gain the realisable law applies: eta / (1 + eta Ts) for Backward Euler, eta for
    Forward Euler (docs/model.md 5.2): BE at eta is FE at this gain, to the bit."""
    return eta / (1.0 + eta * TS) if method == 0 else eta


def eta_for(effective: float, method: int) -> float:
    """The parameter eta that gives the law the gain ``effective`` (BE: below 1/Ts only)."""
    return effective / (1.0 - effective * TS) if method == 0 else effective


def hold_eta(method: int) -> float:
    """The ``eta_hold`` of a grid point: the controller's for Backward Euler; for Forward Euler the
    gain Backward Euler applies with it, so that every gain of the law (outer, inner, holding)
    is the same at the same point."""
    eta = ControllerParams().eta_hold
    return eta if method == 0 else effective_eta(eta, 0)


def grid_eta(g: float, method: int) -> float:
    """The parameter eta that applies the grid's gain ``g``. Below 1/Ts both discretisations apply
    the very gain Backward Euler computes, eta / (1 + eta Ts) with eta = g / (1 - g Ts) (the same
    floating-point value, so at each such point the two runs are one law to the bit); above it,
    Forward Euler alone applies ``g``."""
    if g * TS >= 1.0:
        return g
    eta = eta_for(g, 0)
    return eta if method == 0 else effective_eta(eta, 0)


def _grid(lo: float, hi: float) -> np.ndarray:
    """Gains [1/s] from 10^lo to 10^hi, twelve a decade, and the gains Backward Euler applies at
    eta = 1e6 and 1e7, where its gain crowds towards its limit 1/Ts (4.76e4 and 4.98e4)."""
    g = np.logspace(lo, hi, int(round(12 * (hi - lo))) + 1)
    return np.unique(np.concatenate([g, [effective_eta(1e6, 0), effective_eta(1e7, 0)]]))


#: the gains the laws apply [1/s] on which both discretisations are compared, from well below
#: the defaults to beyond Forward Euler's limit 2/Ts
GRID = {"outer": _grid(3.25, 5.0), "inner": _grid(3.75, 5.5)}


def _gains(eta_o: float, eta_i: float, method: int) -> str:
    return (f"eta_o {eta_o:.3g}, eta_i {eta_i:.3g} (applied {effective_eta(eta_o, method):.3g}, "
            f"{effective_eta(eta_i, method):.3g})")


def _event(fmu_dir, rpm: float, laws: dict, **params):
    """One event at ``rpm`` with the controller parameters ``laws`` and ``params``: the result
    and its figures (``error``: the largest tracking error during the event [m], None for a run
    that did not complete or lost the valve)."""
    ctrl = {f"controller__{k}": v for k, v in dict(laws, **params).items()}
    res = simulate_system(_system(fmu_dir, lift__rpm=rpm, **ctrl), raise_on_error=False)
    m = metrics(res)
    ok = res.status == "complete" and m.get("max_position_error_any") is not None and \
        math.isfinite(m["max_position_error_any"]) and m["max_position_error_any"] < LIFT
    return res, dict(m, status=res.status, bounded=bool(ok))


def euler_grid(fmu_dir, grid=None) -> dict:
    """Both discretisations on one grid of applied gains (:data:`GRID`), per law and speed:
    ``{law: {rpm: {"FE"|"BE": [[figures per inner gain] per outer gain]}}}`` (None where BE cannot
    apply the gain: at or above 1/Ts)."""
    grid = grid or GRID
    out = {}
    for law, laws in LAWS:
        out[law] = {}
        for rpm in RPMS:
            cell = {}
            for name, method in (("FE", 1), ("BE", 0)):
                rows = []
                for g_o in grid["outer"]:
                    row = []
                    for g_i in grid["inner"]:
                        if method == 0 and max(g_o, g_i) * TS >= 1.0:
                            row.append(None)
                            continue
                        _, m = _event(fmu_dir, rpm, laws, method=method, eta_outer=grid_eta(g_o, method),
                                      eta_inner=grid_eta(g_i, method), eta_hold=hold_eta(method))
                        row.append(dict(error=m["max_position_error"] if m["bounded"] else None,
                                        landed=bool(m.get("landed")), landing=m.get("seating_velocity")))
                    rows.append(row)
                cell[name] = rows
            out[law][f"{rpm:.0f}"] = cell
    return out


def grid_best(rows, grid=None, limited: bool = False) -> dict:
    """The best point of one discretisation's grid: the smallest error, its gains and indices, and
    where it lies (``edges``: the edges of the grid it lies on, none when it lies inside; with
    ``limited``, Backward Euler, the highest gain below 1/Ts is the edge of its domain)."""
    grid = grid or GRID
    best, at = math.inf, None
    for i, row in enumerate(rows):
        for j, c in enumerate(row):
            if c is not None and c["error"] is not None and c["error"] < best:
                best, at = c["error"], (i, j)
    if at is None:
        return dict(error=None)
    i, j = at
    edges = []
    for k, loop, n in ((i, "outer", len(grid["outer"])), (j, "inner", len(grid["inner"]))):
        g = grid[loop]
        if k == 0:
            edges.append(f"{loop}: the grid's lowest gain")
        elif k == n - 1:
            edges.append(f"{loop}: the grid's highest gain")
        elif limited and rows_limit(g, k):
            edges.append(f"{loop}: the highest gain below 1/Ts")
    return dict(error=best, i=i, j=j, g_outer=float(grid["outer"][i]), g_inner=float(grid["inner"][j]),
                landed=rows[i][j]["landed"], landing=rows[i][j]["landing"], edges=edges)


def be_fe_difference(grid_data: dict) -> dict:
    """Backward against Forward Euler at the same applied gain, over every point where both ran:
    the number of points, the largest difference of their errors [m], and the points where one
    stayed bounded and the other did not."""
    n, worst, split = 0, 0.0, 0
    for by in grid_data.values():
        for cell in by.values():
            for row_b, row_f in zip(cell["BE"], cell["FE"]):
                for b, f in zip(row_b, row_f):
                    if b is None:
                        continue
                    n += 1
                    if (b["error"] is None) != (f["error"] is None):
                        split += 1
                    elif b["error"] is not None:
                        worst = max(worst, abs(b["error"] - f["error"]))
    return dict(points=n, max_difference=worst, one_bounded=split)


def rows_limit(g, k) -> bool:
    """``g[k]`` is the highest of the gains ``g`` below 1/Ts (Backward Euler's limit)."""
    return g[k] * TS < 1.0 <= g[k + 1] * TS


def _fig_events(runs: dict, out: Path) -> list:
    """The paper's Figs. 10-12: the reference, the paper's law and the default controller in the
    same axes (position at 8000 rpm, velocity at 8000 rpm, position at 7000 rpm)."""
    figs = [("fig10_position_8000rpm.png", 8000.0, "x", "Fig. 10: valve position, 8000 rpm"),
            ("fig11_velocity_8000rpm.png", 8000.0, "v", "Fig. 11: valve velocity, 8000 rpm"),
            ("fig12_position_7000rpm.png", 7000.0, "x", "Fig. 12: valve position, 7000 rpm")]
    written = []
    for name, rpm, what, title in figs:
        fig, ax = plt.subplots(figsize=(8, 4.2))
        ref = runs[("default controller", rpm)]
        t = ref.time * 1e3
        key, scale, unit = (("x_v", 1e3, "valve position [mm]") if what == "x" else ("v_v", 1.0, "valve velocity [m/s]"))
        ax.plot(t, ref[f"lift.{key}_ref"] * scale, "k-", lw=1.2, label="desired (the lift profile)")
        for law, style in (("the paper's law", "--"), ("default controller", "-")):
            r = runs[(law, rpm)]
            lab = ("the paper's law as printed, Backward Euler (paper_law)" if law == "the paper's law" else
                   "the default controller (the paper's cascade with this project's additions)")
            ax.plot(r.time * 1e3, r[f"hydraulic.{key}"] * scale, style, lw=1.0, label=lab)
        on = t[ref["lift.x_v_ref"] > 0.0]
        ax.set_xlim(on[0] - 0.5, on[-1] + 2.0)          # the event, and the landing after it
        ax.set_xlabel("time [ms]")
        ax.set_ylabel(unit)
        ax.set_title(title + (" (in the paper a measurement; both curves here are simulations)" if rpm == 7000.0
                              else " (simulated)"), fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        written.append(name)
    return written


def _fig_grid(grid_data: dict, best: dict, out: Path, grid=None):
    """The error over the grid of applied gains (Forward Euler; Backward Euler is the part below
    1/Ts in both gains), the best of each marked."""
    grid = grid or GRID
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    for r, (law, _) in enumerate(LAWS):
        for c, rpm in enumerate(RPMS):
            ax = axes[r, c]
            key = f"{rpm:.0f}"
            E = np.array([[np.nan if x["error"] is None else x["error"] * 1e6 for x in row]
                          for row in grid_data[law][key]["FE"]])
            mesh = ax.pcolormesh(grid["inner"], grid["outer"], np.log10(E), shading="nearest", cmap="viridis")
            fig.colorbar(mesh, ax=ax, label="log10 of the max position error [µm]")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.axvline(1 / TS, color="w", ls=":", lw=1)
            ax.axhline(1 / TS, color="w", ls=":", lw=1)
            ax.axvline(2 / TS, color="r", ls=":", lw=1)
            for name, mk in (("BE", "o"), ("FE", "s")):
                b = best[law][key][name]
                if b.get("error") is not None:
                    ax.plot(b["g_inner"], b["g_outer"], mk, mfc="none", mec="w" if name == "BE" else "r", ms=12,
                            mew=2, label=f"best {name}: {b['error'] * 1e6:.1f} µm")
            ax.set_xlabel("applied inner gain [1/s]")
            ax.set_ylabel("applied outer gain [1/s]")
            ax.set_title(f"{law}, {rpm:.0f} rpm", fontsize=10)
            ax.legend(fontsize=8, loc="lower left")
    fig.suptitle("One grid of applied gains: Forward Euler everywhere, Backward Euler below 1/Ts (white "
                 "lines); red: 2/Ts", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "euler_grid.png", dpi=80)
    plt.close(fig)


def _rows(data: dict) -> list:
    """The table's rows from the record's runs."""
    rows = []
    for r in data["runs"].values():
        if "method" not in r:
            rows.append([f"{r['rpm']:.0f}", r["law"], "", "", f"{r['max_position_error'] * 1e6:.1f}",
                         f"{100 * r['max_position_error_rel']:.2f}", landing_text(r)])
            continue
        err = r.get("max_position_error") if r["bounded"] else None
        rows.append([f"{r['rpm']:.0f}", r["law"], r["label"], _gains(r["eta_outer"], r["eta_inner"], r["method"]),
                     "diverged" if err is None else f"{err * 1e6:.1f}",
                     "diverged" if err is None else f"{100 * r['max_position_error_rel']:.2f}",
                     landing_text(r) if r["status"] == "complete" else r["status"]])
    return rows


def report_controllers(out: Path, fmu_dir, grid=None) -> str:
    """The paper's figures, the two discretisations on one grid, the paper's law's open choices,
    the PID-PID alternative (module docstring)."""
    grid = grid or GRID
    data, runs = {"runs": {}, "paper_choices": {}}, {}
    gd = euler_grid(fmu_dir, grid)
    best = {law: {rpm: {name: grid_best(cell[name], grid, name == "BE") for name in ("BE", "FE")}
                  for rpm, cell in by.items()} for law, by in gd.items()}
    for law, laws in LAWS:
        for rpm in RPMS:
            key = f"{rpm:.0f}"
            hold = ControllerParams().eta_hold
            cases = [("BE, the defaults", 0, DEFAULT_ETA["outer"], DEFAULT_ETA["inner"], hold),
                     ("FE, its defaults (inner eta 1/Ts)", 1, FE_DEFAULT_ETA["outer"], FE_DEFAULT_ETA["inner"], hold)]
            for name, method in (("BE", 0), ("FE", 1)):
                b = best[law][key][name]
                if b.get("error") is not None:
                    cases.append((f"{name}, its best on the grid", method, grid_eta(b["g_outer"], method),
                                  grid_eta(b["g_inner"], method), hold_eta(method)))
            for label, method, eta_o, eta_i, eta_h in cases:
                res, m = _event(fmu_dir, rpm, laws, method=method, eta_outer=eta_o, eta_inner=eta_i, eta_hold=eta_h)
                data["runs"][f"{key} {law}, {label}"] = dict(m, rpm=rpm, law=law, label=label, eta_outer=eta_o,
                                                             eta_inner=eta_i, method=method)
                if label == "BE, the defaults":
                    runs[(law, rpm)] = res
    for rpm in RPMS:
        for label, ctrl, params in (("PID-PID with feed-forward", "PIDCascadeController", {}),
                                    ("default controller, no hysteresis compensation", "CascadeController",
                                     {"controller__hysteresis_compensation": False})):
            m = metrics(simulate_system(_system(fmu_dir, ctrl, lift__rpm=rpm, **params)))
            data["runs"][f"{rpm:.0f} {label}"] = dict(m, rpm=rpm, law=label)
    for label, what, params in PAPER_CHOICES:
        for rpm in RPMS:
            _, m = _event(fmu_dir, rpm, dict(PAPER_LAW), **params)
            data["paper_choices"][f"{rpm:.0f} {label}"] = dict(m, what=what, undone=params)
    figs = _fig_events(runs, out)
    _fig_grid(gd, best, out, grid)
    data["grid"] = dict(outer=list(map(float, grid["outer"])), inner=list(map(float, grid["inner"])))
    (raw_dir(out) / "controllers-grid.json").write_text(json.dumps(dict(data["grid"], runs=gd), indent=1,
                                                                  default=_json_default))
    data["best"] = best
    data["be_fe"] = be_fe_difference(gd)
    (out / "controllers.json").write_text(json.dumps(data, indent=1, default=_json_default))
    return controllers_text(data, figs)


def _json_default(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    raise TypeError(type(x).__name__)


def _identity(d: dict) -> str:
    """What the grid shows of BE and FE at the same applied gain (:func:`be_fe_difference`)."""
    if d["max_difference"] == 0.0 and d["one_bounded"] == 0:
        return f"at each of the {d['points']} points where both ran their errors are the same to the bit"
    return (f"over the {d['points']} points where both ran the largest difference of their errors is "
            f"{d['max_difference'] * 1e6:.3g} um ({d['one_bounded']} points bounded with one and not the other)")


def _where(b: dict) -> str:
    return "inside the grid" if not b["edges"] else "; ".join(b["edges"])


def controllers_text(data: dict, figs=("fig10_position_8000rpm.png", "fig11_velocity_8000rpm.png",
                                       "fig12_position_7000rpm.png")) -> str:
    """The report's text from its record (``controllers.json``)."""
    head = ("Gauss-Seidel, controller first, the physical wiring, 20 us, one engine cycle, nominal parameters, "
            "8 mm lift, 700 N gas force.\n\n")
    figs_md = "".join(f"![{f.split('_')[0]}]({f})\n" for f in figs)
    best_rows = []
    for law, by in data["best"].items():
        for rpm, cell in by.items():
            for name in ("BE", "FE"):
                b = cell[name]
                if b.get("error") is None:
                    best_rows.append([rpm, law, name, "-", "-", "-", "none bounded"])
                    continue
                best_rows.append([rpm, law, name, f"{b['g_outer']:.3g}", f"{b['g_inner']:.3g}",
                                  f"{b['error'] * 1e6:.1f}", _where(b)])
    g = data["grid"]
    return (head + figs_md + "\n**Backward and Forward Euler on one grid** of the gains the laws apply, "
            f"{len(g['outer'])} x {len(g['inner'])} points (outer {g['outer'][0]:.3g}-{g['outer'][-1]:.3g}, "
            f"inner {g['inner'][0]:.3g}-{g['inner'][-1]:.3g} 1/s, log-spaced); Backward Euler at the points "
            "below its limit 1/Ts = 5e+04 in both loops. At the same applied gain the two are one law in this "
            "implementation (BE at eta is FE at eta / (1 + eta Ts), every gain mapped): " + _identity(data["be_fe"])
            + ", so Forward Euler's best is never worse: it reaches every gain Backward Euler reaches, and more.\n\n"
            + _md_table(["rpm", "law", "method", "best applied outer gain [1/s]", "inner [1/s]",
                         "max position error [um]", "where the best lies"], best_rows)
            + "\n![grid](euler_grid.png)\n\n" + _md_table(
                ["rpm", "controller", "discretisation", "gains [1/s]", "max position error [um]", "[% of lift]",
                 "seating velocity [m/s]"], _rows(data)))
