"""Reports: the paper's figures and claims, measured on the co-simulated FMUs.

``camless-fmu report NAME`` runs one of these and writes a markdown table and figures into
``docs/results/`` (or ``--out``), the raw points its tables are made from into ``raw/`` there
(:data:`~camless_fmu.analysis.report_common.RAW`, not kept with the documents), and the JSON record
the documents' quoted sentences are made from (:mod:`camless_fmu.analysis.quotes`). Every figure in
``docs/results.md`` comes from here.

* ``controllers``: the paper's Figs. 10-12 with the paper's law and the default controller,
  Backward and Forward Euler on one grid of applied gains, the paper's law with the choices the
  printed law leaves open undone, the PID-PID cascade (:mod:`camless_fmu.analysis.controllers_report`).
* ``force``: claim (c), the part of the force at the piezo that the gas load causes.
* ``eta``: claims (a) and (b) in closed loop: an eta sweep for both methods with a model mismatch.
* ``error-models``: claims (a) and (b) on the discrete error models (38)-(41) themselves.
* ``coupling``: coupling error of the co-simulation against the tightly coupled reference.
* ``loops``: hysteresis loops of the sandwich and the Preisach model.
* ``faults``: the fault scenarios (``scenarios/fault-*.toml``).
* ``hosts``: the closed-loop figures in every host (:mod:`camless_fmu.analysis.hosts_report`).
* ``orders``: every schedule and communication step (:mod:`camless_fmu.analysis.schedules_report`).
* ``robustness``: the controller at its defaults on plants that differ from its model
  (:mod:`camless_fmu.analysis.robustness`).
* ``ablation``: each addition to the paper's law switched off alone (:mod:`camless_fmu.analysis.ablation`).
* ``learning``: the controller learning from past cycles (:mod:`camless_fmu.analysis.learning_report`).
* ``margins``: the loop margins of the default controller in every host, at every operating point and
  plant corner (:mod:`camless_fmu.analysis.margins_report`).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from camless_fmu.physics.error_models import error_recursion  # noqa: E402
from camless_fmu.physics.params import ControllerParams, PiezoElectricalParams  # noqa: E402
from camless_fmu.studies.runner import ensure_fmus, metrics, simulate_system  # noqa: E402

from camless_fmu.analysis import REPORT_NAMES  # noqa: E402
from camless_fmu.analysis.docgen import between_markers  # noqa: E402
from camless_fmu.analysis.ablation import report_ablation  # noqa: E402
from camless_fmu.analysis.hosts_report import report_hosts  # noqa: E402
from camless_fmu.analysis.quotes import splice_quotes  # noqa: E402
from camless_fmu.analysis.schedules_report import report_orders  # noqa: E402
from camless_fmu.analysis.robustness import report_robustness  # noqa: E402
from camless_fmu.analysis.learning_report import report_learning  # noqa: E402
from camless_fmu.analysis.margins_report import report_margins  # noqa: E402

__all__ = ["REPORTS", "run_report"]

from camless_fmu.analysis.report_common import LIFT, PAPER_LAW  # noqa: E402,F401
from camless_fmu.analysis.report_common import md_table as _md_table, system_with as _system  # noqa: E402
from camless_fmu.analysis.controllers_report import report_controllers  # noqa: E402
from camless_fmu.analysis.eta_report import report_eta, report_force  # noqa: E402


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


#: the model-based law without switching on what it measures: the modelled gas force fed forward,
#: no observer, no lift-off charge (its trajectory varies smoothly with the communication step; the
#: default's lift-off detection moves by whole samples, and the paper's law as printed, with no
#: landing, reopens the valve after the event by an amount that jumps with the step)
MODEL_BASED = dict(gas_feedforward=True, disturbance_observer=False, liftoff_lift=0.0)


def report_coupling(out: Path, fmu_dir) -> str:
    from camless_fmu.studies.monolithic import ActuatorConfig, simulate_monolithic

    rows = []
    for label, ctrl in (("model-based law (gas model, no observer)", MODEL_BASED), ("default controller", {})):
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
            "Jacobi row includes what the controller's delay compensation recovers. The model-based law shows the "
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
    ax.set_ylabel("free stroke dx_p [µm]")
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
           "ablation": report_ablation, "learning": report_learning,
           "margins": report_margins}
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
    beside ``out`` and in its ``decisions/`` folder, and the ``README.md`` above them) that carry
    its markers."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    docs = ([Path(d) for d in docs] if docs is not None
            else sorted(out.parent.glob("*.md")) + sorted((out.parent / "decisions").glob("*.md"))
            + [out.parent.parent / "README.md"])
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
