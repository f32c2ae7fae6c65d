"""Reports: the paper's figures and claims, measured on the co-simulated FMUs.

``camless-fmu report NAME`` runs one of these and writes a markdown table and figures into
``docs/results/`` (or ``--out``). Every number in ``docs/results.md`` comes from here.

* ``controllers``: the 8000 and 7000 rpm events (the paper's Figs. 10-12) with the cascade
  (Backward and Forward Euler, hysteresis compensation on and off) and the PID-PID cascade.
* ``force``: claim (c), the part of the force at the piezo that the gas load causes.
* ``eta``: claims (a) and (b) in closed loop: an eta sweep for both methods with a model mismatch.
* ``error-models``: claims (a) and (b) on the discrete error models (38)-(41) themselves.
* ``coupling``: coupling error of the co-simulation against the tightly coupled reference.
* ``loops``: hysteresis loops of the sandwich and the Preisach model.
* ``hosts``: the closed-loop figures in every host (:mod:`camless_fmu.analysis.hosts_report`).
* ``robustness``: the controller at its defaults on plants that differ from its model
  (:mod:`camless_fmu.analysis.robustness`).
* ``learning``: the controller learning from past cycles (:mod:`camless_fmu.analysis.learning_report`).
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from camless_fmu.physics.error_models import error_recursion  # noqa: E402
from camless_fmu.physics.params import ControllerModel  # noqa: E402
from camless_fmu.physics.params import ControllerParams, PiezoElectricalParams  # noqa: E402
from camless_fmu.studies.runner import ensure_fmus, metrics, simulate_system  # noqa: E402
from camless_fmu.cosim.system import default_system  # noqa: E402

from camless_fmu.analysis import REPORT_NAMES  # noqa: E402
from camless_fmu.analysis.docgen import between_markers  # noqa: E402
from camless_fmu.analysis.ablation import report_ablation  # noqa: E402
from camless_fmu.analysis.hosts_report import report_hosts  # noqa: E402
from camless_fmu.analysis.quotes import splice_quotes  # noqa: E402
from camless_fmu.analysis.schedules_report import report_orders  # noqa: E402
from camless_fmu.analysis.robustness import report_robustness  # noqa: E402
from camless_fmu.analysis.learning_report import report_learning  # noqa: E402

__all__ = ["REPORTS", "run_report"]

LIFT = 8e-3



def landing_text(m: dict) -> str:
    """The seating velocity [m/s], or 'not landed (x um)' for a valve left open."""
    if not m.get("landed", True):
        return f"not landed ({m.get('residual_lift', float('nan')) * 1e6:.0f} um)"
    return f"{m['seating_velocity']:.3f}"

def _md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _system(fmu_dir, controller="CascadeController", **params):
    s = default_system(fmu_dir, controller=controller)
    for key, value in params.items():
        comp, name = key.split("__", 1)
        s.component(comp).parameters[name.replace("__", ".")] = value
    return s


def _fig_event(res, title, path):
    t = res.time * 1e3
    s = res.signals
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax[0].plot(t, s["lift.x_v_ref"] * 1e3, label="desired")
    ax[0].plot(t, s["hydraulic.x_v"] * 1e3, "--", label="obtained")
    ax[0].set_ylabel("valve position [mm]")
    ax[1].plot(t, s["lift.v_v_ref"], label="desired")
    ax[1].plot(t, s["hydraulic.v_v"], "--", label="obtained")
    ax[1].set_ylabel("valve velocity [m/s]")
    ax[2].plot(t, (s["lift.x_v_ref"] - s["hydraulic.x_v"]) * 1e6)
    ax[2].set_ylabel("position error [um]")
    ax[2].set_xlabel("time [ms]")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend()
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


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
    axes[0].set_ylabel("max position error during the event [um]\n(x: diverged, or the valve lost)")
    axes[1].legend(fontsize=8)
    fig.suptitle("Closed loop on the co-simulated FMUs, the paper's laws, 8000 rpm, 20 us, Gauss-Seidel")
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


def report_error_models(out: Path, fmu_dir=None) -> str:
    Ts = 20e-6
    etas = np.logspace(2, 7, 60)
    delta = np.ones(4000) * 1.0          # a constant cancellation error of 1 (unit/s)
    rows, ss = [], {"forward": [], "backward": []}
    for eta in etas:
        for meth in ("forward", "backward"):
            e = np.array(error_recursion(meth, eta, Ts, delta))
            ss[meth].append(abs(e[-1]) if np.all(np.isfinite(e)) and abs(e[-1]) < 1e6 else np.inf)
    fig, ax = plt.subplots(figsize=(7, 4))
    for meth, mk in (("forward", "s--"), ("backward", "o-")):
        v = np.array(ss[meth])
        f = np.isfinite(v)
        ax.loglog(etas[f], v[f], mk, ms=3, label=f"{meth} Euler, |e| after 4000 samples")
    ax.loglog(etas, 1 / etas, "k:", lw=1, label="Delta/eta")
    ax.axvline(2 / Ts, color="k", ls=":")
    ax.set_xlabel("eta [1/s]")
    ax.set_ylabel("error for Delta = 1")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "error_models.png", dpi=100)
    plt.close(fig)
    for eta in (1e3, 1e4, 5e4, 9.9e4, 1.01e5, 1e6):
        fe = np.array(error_recursion("forward", eta, Ts, delta))
        be = np.array(error_recursion("backward", eta, Ts, delta))
        rows.append([f"{eta:.3g}", f"{1 - eta * Ts:.3f}", f"{abs(fe[-1]):.3g}" if abs(fe[-1]) < 1e6 else "diverges",
                     f"{1 / (1 + eta * Ts):.3f}", f"{abs(be[-1]):.3g}"])
    return _md_table(["eta [1/s]", "FE factor 1 - Ts eta", "FE error", "BE factor 1/(1 + Ts eta)", "BE error"], rows)


#: the paper's laws alone: the modelled gas force fed forward, no observer, no lift-off charge
#: (a controller without switching on what it measures, whose trajectory varies smoothly with
#: the communication step; the default's lift-off detection moves by whole samples)
#: the paper's law as printed (signs and misprints corrected), every addition off
PAPER_LAW = dict(paper_law=True)


def report_coupling(out: Path, fmu_dir) -> str:
    from camless_fmu.studies.monolithic import ActuatorConfig, simulate_monolithic

    rows = []
    for label, ctrl in (("the paper's law", PAPER_LAW), ("default controller", {})):
        cfg = ActuatorConfig(controller=ControllerParams(**ctrl))
        ref = simulate_monolithic(cfg, step=1e-6)
        mono20 = simulate_monolithic(cfg, step=20e-6)
        params = {f"controller__{k}": v for k, v in ctrl.items()}
        for h in (20e-6, 10e-6, 5e-6):
            res = simulate_system(_system(fmu_dir, **params), step=h)
            k = int(round(20e-6 / h))
            x = res["hydraulic.x_v"][::k]
            d = np.abs(x - ref["x_v"]).max()
            same = np.abs(x - mono20["x_v"]).max() if h == 20e-6 else None
            rows.append([label, f"{h * 1e6:g}", f"{d * 1e6:.1f}", f"{100 * d / LIFT:.2f}", f"{res.wall_time:.2f}",
                         "" if same is None else f"{same:.1e}"])
        res = simulate_system(_system(fmu_dir, **params), step=20e-6, scheme="jacobi")
        d = np.abs(res["hydraulic.x_v"] - ref["x_v"]).max()
        rows.append([label, "20 (Jacobi)", f"{d * 1e6:.1f}", f"{100 * d / LIFT:.2f}", f"{res.wall_time:.2f}", ""])
        r = simulate_monolithic(cfg, step=2e-6)
        d = np.abs(r["x_v"] - ref["x_v"]).max()
        rows.append([label, "2 (monolithic)", f"{d * 1e6:.1f}", f"{100 * d / LIFT:.2f}", f"{r['wall_time']:.2f}", ""])
    return ("Valve position against the monolithic loop of the same controller exchanging every 1 us "
            "(controller at Ts = 20 us throughout), 8000 rpm, Gauss-Seidel unless marked; closed loop, so the "
            "Jacobi row includes what the controller's delay compensation recovers. The paper's laws show the "
            "coupling error's order; the default controller detects the lift-off on the sample grid, so its "
            "error is set by where the detection falls, not by the exchange step.\n\n" + _md_table(
                ["controller", "communication step [us]", "max coupling error [um]", "[% of lift]", "wall time [s]",
                 "vs monolithic loop at the same step [m]"], rows))


def report_loops(out: Path, fmu_dir=None) -> str:
    from camless_fmu.physics.piezo import PiezoElectrical

    V = np.concatenate([np.linspace(0, 150, 500), np.linspace(150, 20, 400), np.linspace(20, 110, 300),
                        np.linspace(110, 0, 400)])
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    widths = {}
    for model, label in ((0, "sandwich model (I-layer R_a/C_a)"), (1, "discrete Preisach operator")):
        pz = PiezoElectrical(PiezoElectricalParams(hysteresis_model=model))
        xs = []
        for v in V:
            pz.step(v, 0.0, 20e-6)
            xs.append(pz.dx_p)
        xs = np.array(xs)
        ax.plot(V, xs * 1e6, label=label)
        up = np.interp(75, V[:500], xs[:500])
        down = np.interp(75, V[500:900][::-1], xs[500:900][::-1])
        widths[label] = (down - up) * 1e6
    ax.set_xlabel("V_in [V]")
    ax.set_ylabel("free stroke dx_p [um]")
    ax.set_title("Hysteresis loops (major loop and an inner loop), quasi-static")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "hysteresis_loops.png", dpi=100)
    plt.close(fig)
    return _md_table(["model", "loop width at 75 V [um]"], [[k, f"{v:.2f}"] for k, v in widths.items()])


def report_faults(out: Path, fmu_dir) -> str:
    """One row per fault scenario (scenarios/fault-*.toml), plus the nominal run."""
    from camless_fmu.studies.runner import run_scenario
    from camless_fmu.studies.scenario import SCENARIO_DIR, load_scenario, scenario_from_dict

    cases = [scenario_from_dict({"name": "nominal", "description": "no fault"})]
    cases += [load_scenario(p) for p in sorted(SCENARIO_DIR.glob("fault-*.toml"))]
    rows, data = [], {}
    for sc in cases:
        try:
            res = run_scenario(sc, fmu_dir=fmu_dir, write=False).result
        except Exception as e:  # noqa: BLE001 - a fault that stops the run is a row too
            res = getattr(e, "result", None)
        m = metrics(res) if res is not None else {}
        e = m.get("max_position_error", float("nan"))
        e_any = m.get("max_position_error_any", float("nan"))
        vs = m.get("seating_velocity") if m.get("landed", True) else None
        vs = float("nan") if vs is None else vs
        bounded = res is not None and res.status == "complete" and np.isfinite(e_any) and e_any < LIFT
        survived = bounded and e < 0.02 * LIFT and 0 < vs < 0.3
        data[sc.name] = dict(m, bounded=bool(bounded), survived=bool(survived))
        rows.append([sc.name, sc.description, f"{e * 1e6:.0f}", f"{100 * e / LIFT:.2f}",
                     f"{vs:.3f}" if vs > 0 else "no landing", "yes" if bounded else "NO",
                     "yes" if survived else "NO"])
    (out / "faults.json").write_text(json.dumps(data, indent=2, default=float))
    return ("8000 rpm, one cycle, Gauss-Seidel, 20 us. Survived: position error below 2 % of the lift "
            "during the event and a landing below 0.3 m/s.\n\n" + _md_table(
                ["scenario", "fault", "max position error [um]", "[% of lift]", "seating velocity [m/s]",
                 "bounded", "survived"], rows))


REPORTS = {"controllers": report_controllers, "faults": report_faults, "force": report_force, "eta": report_eta,
           "error-models": report_error_models, "coupling": report_coupling, "loops": report_loops,
           "robustness": report_robustness, "hosts": report_hosts, "orders": report_orders,
           "ablation": report_ablation, "learning": report_learning}
assert tuple(REPORTS) == REPORT_NAMES, "camless_fmu.analysis.REPORT_NAMES must list REPORTS"


def splice(doc: Path, name: str, text: str, out: Path | None = None) -> bool:
    """Put ``text`` between the markers of report ``name`` in ``doc``; False without markers.

    The markers, ``<!-- begin: camless-fmu report NAME -->`` and ``<!-- end: camless-fmu report
    NAME -->``, make the document's figures those of the last run of the command. Links to the
    report's figures (``](name.png)``) are made relative to the document (``out``: their folder)."""
    if not doc.exists():
        return False
    if out is not None:
        rel = os.path.relpath(Path(out).resolve(), doc.parent.resolve())
        text = re.sub(r"\]\(([^)/]+\.png)\)", lambda mt: f"]({rel}/{mt.group(1)})", text)
    body = between_markers(doc.read_text(), f"camless-fmu report {name}", text)
    if body is None:
        return False
    doc.write_text(body)
    return True


def run_report(name: str, out="docs/results", fmu_dir="fmus", docs=None) -> Path:
    """Run report ``name`` (or ``all``) into ``out``; splice each report's text, and the
    sentences that quote its figures, into the documents ``docs`` (default: every ``*.md``
    beside ``out`` and the ``README.md`` above them) that carry its markers."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    docs = ([Path(d) for d in docs] if docs is not None
            else sorted(out.parent.glob("*.md")) + [out.parent.parent / "README.md"])
    names = list(REPORTS) if name == "all" else [name]
    for n in names:
        if n not in REPORTS:
            raise ValueError(f"unknown report {n!r}; known: {', '.join(REPORTS)}, all")
    ensure_fmus(fmu_dir)
    for n in names:
        text = REPORTS[n](out, fmu_dir)
        (out / f"{n}.md").write_text(f"<!-- generated by: camless-fmu report {n} -->\n\n{text}")
        spliced = [str(d) for d in docs if splice(d, n, text, out)]
        spliced += [d for d in splice_quotes(n, out, docs) if d not in spliced]
        print(f"{out / (n + '.md')}" + (f" (and {', '.join(spliced)})" if spliced else "") + f"\n{text}")
    return out
