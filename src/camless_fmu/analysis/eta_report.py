"""Claims (a) and (b) in closed loop, and claim (c).

``camless-fmu report eta``: the sweep of each loop's eta, both discretisations, the controller's
model equal to the plant and 20 % off, on the paper's law (the claims are about it), the other
loop at the same applied gain for both methods. ``camless-fmu report force``: the part of the
force at the piezo that the gas load causes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from camless_fmu.analysis.controllers_report import DEFAULT_ETA, effective_eta, eta_for  # noqa: E402
from camless_fmu.analysis.report_common import LIFT, PAPER_LAW  # noqa: E402
from camless_fmu.analysis.report_common import md_table as _md_table, system_with as _system  # noqa: E402
from camless_fmu.physics.params import ControllerModel, ControllerParams  # noqa: E402
from camless_fmu.studies.runner import metrics, simulate_system  # noqa: E402

__all__ = ["ETAS", "eta_sweep", "report_eta", "report_force"]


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
