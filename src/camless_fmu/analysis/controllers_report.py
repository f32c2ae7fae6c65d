"""The paper's two discretisations and their gains: ``camless-fmu report controllers`` (BE and
FE at the same eta, at the same applied gain, each at its best inner eta; the PID-PID cascade)
and ``camless-fmu report eta`` (the sweep of each loop's eta with the other at the same applied
gain)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from camless_fmu.analysis.report_common import LIFT, PAPER_LAW, fig_event as _fig_event, landing_text  # noqa: E402,F401
from camless_fmu.analysis.report_common import md_table as _md_table, system_with as _system  # noqa: E402
from camless_fmu.physics.params import ControllerModel, ControllerParams  # noqa: E402
from camless_fmu.studies.runner import metrics, simulate_system  # noqa: E402

TS = ControllerParams().Ts
DEFAULT_ETA = {"outer": ControllerParams().eta_outer, "inner": ControllerParams().eta_inner}


def effective_eta(eta: float, method: int) -> float:
    """The gain the realisable law applies: eta / (1 + eta Ts) for Backward Euler, eta for
    Forward Euler (docs/model.md 5.2): BE at eta is FE at this gain, to the bit."""
    return eta / (1.0 + eta * TS) if method == 0 else eta


def eta_for(effective: float, method: int) -> float:
    """The parameter eta that gives the law the gain ``effective`` (BE: below 1/Ts only)."""
    return effective / (1.0 - effective * TS) if method == 0 else effective


def _gains(eta_o: float, eta_i: float, method: int) -> str:
    return (f"eta_o {eta_o:.3g}, eta_i {eta_i:.3g} (applied {effective_eta(eta_o, method):.3g}, "
            f"{effective_eta(eta_i, method):.3g}; FE limit 2/Ts = {2 / TS:.0e})")


def _best_inner(fmu_dir, laws: dict, method: int) -> float:
    """The inner eta of ``method`` with the smallest error in the eta sweep's grid (8000 rpm,
    nominal model, the outer law at BE's default applied gain)."""
    best, best_e = None, float("inf")
    eta_o = eta_for(effective_eta(DEFAULT_ETA["outer"], 0), method)
    for eta in ETAS["inner"]:
        res = simulate_system(_system(fmu_dir, controller__method=method, controller__eta_inner=float(eta),
                                      controller__eta_outer=eta_o, **laws), raise_on_error=False)
        m = metrics(res)
        e = m.get("max_position_error", float("inf")) if res.status == "complete" else float("inf")
        if m.get("landed") and e is not None and e < best_e:
            best, best_e = float(eta), e
    return best


def report_controllers(out: Path, fmu_dir) -> str:
    """The cascade in both discretisations, fairly: at the same eta, at the same applied gain
    (where the two are one law), and each at its own best inner eta; the paper's law and the
    default controller; the PID-PID alternative."""
    rows, data = [], {}
    eo, ei = DEFAULT_ETA["outer"], DEFAULT_ETA["inner"]
    for law_label, laws in (("default controller", {}), ("the paper's law", {"controller__paper_law": True})):
        best = {method: _best_inner(fmu_dir, laws, method) for method in (0, 1)}
        cases = [("BE, default eta", 0, eo, ei),
                 ("FE, the same eta", 1, eo, ei),
                 ("FE at BE's applied gains", 1, effective_eta(eo, 0), effective_eta(ei, 0)),
                 ("BE, best inner eta of the sweep", 0, eo, best[0]),
                 ("FE, best inner eta of the sweep", 1, eta_for(effective_eta(eo, 0), 1), best[1])]
        for rpm in (8000.0, 7000.0):
            for label, method, eta_o, eta_i in cases:
                if eta_i is None:
                    continue
                res = simulate_system(_system(fmu_dir, lift__rpm=rpm, controller__method=method,
                                              controller__eta_outer=eta_o, controller__eta_inner=eta_i, **laws),
                                      raise_on_error=False)
                m = metrics(res)
                data[f"{rpm:.0f} {law_label}, {label}"] = dict(m, eta_outer=eta_o, eta_inner=eta_i, method=method)
                rows.append([f"{rpm:.0f}", law_label, label, _gains(eta_o, eta_i, method),
                             f"{m['max_position_error'] * 1e6:.1f}" if m.get("max_position_error") is not None else "-",
                             f"{100 * m['max_position_error_rel']:.2f}" if m.get("max_position_error_rel") is not None else "-",
                             landing_text(m) if res.status == "complete" else res.status])
                if law_label == "default controller" and label == "BE, default eta":
                    _fig_event(res, f"Exhaust valve, {rpm:.0f} rpm, 700 N gas force, cascade (Backward Euler)",
                               out / f"event_{rpm:.0f}rpm.png")
    for rpm in (8000.0, 7000.0):
        for label, ctrl, params in (("PID-PID with feed-forward", "PIDCascadeController", {}),
                                    ("default controller, no hysteresis compensation", "CascadeController",
                                     {"controller__hysteresis_compensation": False})):
            m = metrics(simulate_system(_system(fmu_dir, ctrl, lift__rpm=rpm, **params)))
            data[f"{rpm:.0f} {label}"] = m
            rows.append([f"{rpm:.0f}", label, "", "", f"{m['max_position_error'] * 1e6:.1f}",
                         f"{100 * m['max_position_error_rel']:.2f}", landing_text(m)])
    (out / "controllers.json").write_text(json.dumps(data, indent=2))
    return ("Gauss-Seidel, controller first, the physical wiring, 20 us, one engine cycle, nominal "
            "parameters, 8 mm lift, 700 N gas force. The realisable Backward Euler law at eta is the "
            "Forward Euler law at eta / (1 + eta Ts): the rows at the same applied gain are one law. "
            "The best inner eta is the sweep's (report eta) at 8000 rpm, the outer law at BE's "
            "default applied gain.\n\n" + _md_table(
                ["rpm", "controller", "discretisation", "gains [1/s]", "max position error [um]",
                 "[% of lift]", "seating velocity [m/s]"], rows))


def report_force(out: Path, fmu_dir) -> str:
    with_gas = simulate_system(_system(fmu_dir))
    no_gas = simulate_system(_system(fmu_dir, hydraulic__F_gas_peak=0.0))
    dF = with_gas["servo.F_load"] - no_gas["servo.F_load"]
    dFz = with_gas["servo.F_z"] - no_gas["servo.F_z"]
    fig, ax = plt.subplots(figsize=(8, 3.6))
    t = with_gas.time * 1e3
    ax.plot(t, with_gas["hydraulic.F_gas"], label="gas force on the valve [N]")
    ax.plot(t, dF, label="its share of the hydraulic force at the piezo, W dF_sk [N]")
    ax.set_xlabel("time [ms]")
    ax.set_xlim(2.5, 5.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "force_at_piezo.png", dpi=100)
    plt.close(fig)
    d = dict(F_gas_peak=float(with_gas["hydraulic.F_gas"].max()), dF_load_peak=float(np.abs(dF).max()),
             dF_z_peak=float(np.abs(dFz).max()), F_load_peak=float(np.abs(with_gas["servo.F_load"]).max()))
    (out / "force.json").write_text(json.dumps(d, indent=2))
    return _md_table(["quantity", "value [N]"], [
        ["gas force on the valve, peak", f"{d['F_gas_peak']:.0f}"],
        ["part of the hydraulic force at the piezo caused by it (W dF_sk), peak", f"{d['dF_load_peak']:.1f}"],
        ["hydraulic force at the piezo, peak, with the gas force (W F_sk)", f"{d['F_load_peak']:.1f}"],
        ["change of the stack force F_z, peak (mostly the controller's own reaction: it drives the servo "
         "harder to build the opening pressure)", f"{d['dF_z_peak']:.0f}"],
    ])


ETAS = {"outer": np.logspace(2.5, 6.0, 8), "inner": np.logspace(3.0, 6.5, 8)}


def eta_sweep(fmu_dir, etas=None) -> dict:
    """Max tracking error [m] against eta, per loop, both methods, nominal model and -20 %
    mismatch, on the paper's laws (:data:`PAPER_LAW`: the claims are about them); ``inf`` for
    a run that diverged or lost the valve. Keys ``(loop, "method, model")``.

    Each sweep varies the eta of one loop over three and a half decades; the other loop is at the
    same applied gain for both methods (inner 3.3e4, BE's gain at eta 1e5; outer 8.3e3, BE's at
    its default 1e4), so the sweep compares the methods, not two settings of the other loop.
    """
    etas = etas or ETAS
    m0 = ControllerModel()
    mismatch = {"controller__model__K_q": 0.8 * m0.K_q, "controller__model__a_hyst": 0.8 * m0.a_hyst}
    laws = {f"controller__{k}": v for k, v in PAPER_LAW.items()}
    data = {}
    for loop in ("outer", "inner"):
        for method, label in ((0, "Backward Euler"), (1, "Forward Euler")):
            # the other loop at the same applied gain for both methods (3.3e4 inner, 8.3e3 outer)
            other = ({"controller__eta_inner": eta_for(effective_eta(1e5, 0), method)} if loop == "outer" else
                     {"controller__eta_outer": eta_for(effective_eta(DEFAULT_ETA["outer"], 0), method)})
            for mm_label, mm in (("nominal model", {}), ("-20 % mismatch", mismatch)):
                errs = []
                for eta in etas[loop]:
                    res = simulate_system(_system(fmu_dir, controller__method=method, **laws,
                                                  **{f"controller__eta_{loop}": float(eta)}, **other, **mm),
                                          raise_on_error=False)
                    m = metrics(res)
                    e, e_any = m.get("max_position_error", np.nan), m.get("max_position_error_any", np.nan)
                    ok = res.status == "complete" and np.isfinite(e_any) and e_any < LIFT
                    errs.append(e if ok else float("inf"))
                data[(loop, f"{label}, {mm_label}")] = errs
    return data


def plot_eta_sweep(data: dict, etas: dict, path: Path):
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    Ts = ControllerParams().Ts
    for ax, loop in zip(axes, ("outer", "inner")):
        x = etas[loop]
        for (lp, key), errs in data.items():
            if lp != loop:
                continue
            e = np.array(errs)
            f = np.isfinite(e)
            style = "o-" if key.startswith("Backward") else "s--"
            line, = ax.loglog(x[f], e[f] * 1e6, style, label=key, alpha=1.0 if "mismatch" in key else 0.55)
            if (~f).any():
                ax.loglog(x[~f], np.full((~f).sum(), 9e3), "x", color=line.get_color(), ms=10, mew=2)
        ax.axvline(2 / Ts, color="k", ls=":", lw=1)
        ax.text(2 / Ts, 12, " 2/Ts (FE limit of eq. 39)", fontsize=8)
        ax.axvline(1 / Ts, color="grey", ls=":", lw=1)
        ax.set_xlabel(f"eta of the {loop} loop [1/s]")
        ax.set_title("outer loop swept (eta_inner = 1e5)" if loop == "outer" else "inner loop swept (eta_outer = 1e4)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("max position error during the event [µm]\n(x: diverged, or the valve lost)")
    axes[1].legend(fontsize=8)
    fig.suptitle("Closed loop on the co-simulated FMUs, the paper's laws, 8000 rpm, 20 µs, Gauss-Seidel")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def eta_tables(data: dict, etas: dict) -> str:
    text = ""
    for loop in ("outer", "inner"):
        keys = [k for (lp, k) in data if lp == loop]
        rows = [[f"{eta:.3g}"] + [("diverged" if not math.isfinite(data[(loop, k)][i]) else f"{data[(loop, k)][i] * 1e6:.0f}")
                                  for k in keys] for i, eta in enumerate(etas[loop])]
        text += f"\n**eta of the {loop} loop** (max position error during the event, um)\n\n"
        text += _md_table([f"eta_{loop} [1/s]"] + keys, rows)
    return text


def report_eta(out: Path, fmu_dir, etas=None) -> str:
    """The eta sweep (:func:`eta_sweep`): figure, JSON and tables."""
    etas = etas or ETAS
    data = eta_sweep(fmu_dir, etas)
    plot_eta_sweep(data, etas, out / "eta_sweep.png")
    js = {loop: {"eta": list(map(float, etas[loop])),
                 **{k: [None if not math.isfinite(v) else v for v in errs] for (lp, k), errs in data.items() if lp == loop}}
          for loop in ("outer", "inner")}
    (out / "eta_sweep.json").write_text(json.dumps(js, indent=2))
    return ("The paper's law as printed (paper_law, every addition off): the claims are about it. "
            "The other loop at the same applied gain for both methods; the realisable BE law at eta "
            "is the FE law at eta / (1 + eta Ts), so a BE point is an FE point further left.\n"
            + eta_tables(data, etas))
