"""Learning from the cycles, measured (``camless-fmu report learning``).

The controller with ``learning`` on against the same controller without it, the twelve physical
connections, 8000 rpm, 700 N, 20 us, Gauss-Seidel (controller first) and Jacobi:

* the learning curve: the error and the landing of every cycle, nominal plant, 20 cycles;
* the Monte-Carlo of the robustness report (its 200 plants, every parameter drawn at once), 12
  cycles each, with and without learning: the error and the landing of each cycle;
* the gas-force peak drawn per cycle within +-30 % (``gas_variation = 0.3``, ``gas_seed = 1``),
  50 cycles;
* a change of engine speed within the run, 8000 -> 6000 -> 8000 rpm, 10 cycles each;
* 1000 cycles (soak): the error and the norm of the learned correction;
* other settings of the learning and of the hold (:data:`VARIANTS`: under Gauss-Seidel the
  learning without its hold (``learning_settle = 0``), without the lift-off charge's share
  (``learning_charge = 0``), without both (the learning alone), a larger share and other settling
  times; under Jacobi, where the share is not taken and the lead grows by 3 samples, the learning
  without its hold, without the longer lead (``learning_lead = 12``), without both, other
  settling times, a lower gain and other learned landing heights), against the nominal figure
  and the Monte-Carlo: the trade-off the defaults sit on;
* where the drive is the limit: the Monte-Carlo's plants above 0.5 % in cycle 12 whose drive
  voltage stood at its limit before their largest error;
* whether the loop repeats (:func:`repeatability`): the Monte-Carlo's plants whose error or
  landing scatters from cycle to cycle over cycles 6-12, with and without learning (what does
  not repeat, learning does not remove);
* the convergence condition (L5) of :mod:`camless_fmu.physics.learning` with the outer loop's
  transfer from the correction to the valve measured on the nominal plant and on the first
  plants of the Monte-Carlo, both schemes (a correction pulse in one event against the same
  event without it).

Every run is on the FMUs' cores through their FMI adapters (:mod:`camless_fmu.studies.cycles`):
the speed change needs a host that changes the lift profile's speed between two cycles, which an
FMU's fixed ``rpm`` does not allow, and the Monte-Carlo's 9600 cycles run in one process.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from camless_fmu.analysis.learning_stats import (HARD, REPEAT, SCATTER_ERROR, SCATTER_LANDING,  # noqa: E402
                                                 clean, from_cycle_10, landing_or_inf, learning_summary, settle_cycles)
from camless_fmu.analysis.report_common import raw_dir  # noqa: E402
from camless_fmu.analysis.robustness import draw_plants  # noqa: E402
from camless_fmu.physics.params import ControllerParams  # noqa: E402
from camless_fmu.studies.cycles import run_cycles  # noqa: E402

__all__ = ["report_learning", "convergence_bound", "measured_transfer", "SCHEMES"]

SCHEMES = (("Gauss-Seidel, controller first", "gauss-seidel"), ("Jacobi", "jacobi"))
ON, OFF = {"learning": True}, {"learning": False}
GAS = {"gas_variation": 0.3, "gas_seed": 1}
SPEEDS = [8000.0] * 10 + [6000.0] * 10 + [8000.0] * 10
#: (scheme, controller settings beside ``learning = true``) measured beside the defaults
VARIANTS = (("gauss-seidel", {"learning_settle": 0.0, "learning_charge": 0.0}),
            ("gauss-seidel", {"learning_settle": 0.0}),
            ("gauss-seidel", {"learning_charge": 0.0}),
            ("gauss-seidel", {"learning_charge": 0.2}),
            ("gauss-seidel", {"learning_settle": 0.25e-3}),
            ("gauss-seidel", {"learning_settle": 1e-3}),
            ("jacobi", {"learning_settle": 0.0, "learning_lead": 12}),
            ("jacobi", {"learning_settle": 0.0}),
            ("jacobi", {"learning_lead": 12}),
            ("jacobi", {"learning_settle": 0.25e-3}),
            ("jacobi", {"learning_settle": 1e-3}),
            ("jacobi", {"learning_gain": 0.5}),
            ("jacobi", {"learning_landing_margin": 20e-6}),
            ("jacobi", {"learning_landing_margin": 45e-6}))


def _sets(controller: dict, plant: dict | None = None, hydraulic: dict | None = None) -> dict:
    s = {"controller": dict(controller)}
    for k, v in (plant or {}).items():
        comp, name = k.split(".", 1)
        s.setdefault(comp, {})[name] = v
    s.setdefault("hydraulic", {}).update(hydraulic or {})
    return s


def _figures(cycles) -> dict:
    return dict(error=[c["error"] for c in cycles], landing=[c["landing"] for c in cycles],
                learned=[c["learned"] for c in cycles], rpm=[c["rpm"] for c in cycles],
                limited=[c.get("drive_limited") for c in cycles])


def _run(n, scheme, controller, **kw) -> dict:
    try:
        return _figures(run_cycles(n, scheme, params=_sets(controller, kw.pop("plant", None),
                                                          kw.pop("hydraulic", None)), **kw)["cycles"])
    except Exception as e:  # noqa: BLE001 - a plant that fails is a row, not the end of the report
        return dict(error=[math.nan] * n, landing=[None] * n, learned=[None] * n, limited=[None] * n,
                    failed=f"{type(e).__name__}: {e}")


# -- convergence ------------------------------------------------------------------------------------
def convergence_bound(f_hz, T, p: ControllerParams | None = None) -> np.ndarray:
    """|Q| |(1 - f) - gamma e^(j w m) T| (L5) at the frequencies ``f_hz`` for the transfer ``T``."""
    p = p or ControllerParams()
    w = 2.0 * np.pi * np.asarray(f_hz) * p.Ts
    a = math.exp(-2.0 * math.pi * p.learning_cutoff * p.Ts)
    Q = (1.0 - a) ** 2 / np.abs(1.0 - a * np.exp(-1j * w)) ** 2
    return Q * np.abs((1.0 - p.learning_forgetting) - p.learning_gain * np.exp(1j * w * p.learning_lead) * T)


def model_transfer(f_hz, p: ControllerParams | None = None, delay: float = 0.0) -> np.ndarray:
    """The outer loop from a position correction to the valve as designed (docs/model.md 5.11),
    eta lambda^2 / ((s + eta)(s + lambda)^2) with eta as discretised, ``delay`` samples more."""
    p = p or ControllerParams()
    eta = p.eta_outer / (1.0 + p.eta_outer * p.Ts) if p.method == 0 else p.eta_outer
    lam = p.lambda_outer
    s = 2j * np.pi * np.asarray(f_hz)
    return eta * lam ** 2 / ((s + eta) * (s + lam) ** 2) * np.exp(-s * delay * p.Ts)


def measured_transfer(scheme: str, plant: dict | None = None, at: int = 135, width: float = 2.0,
                      amplitude: float = 2e-6):
    """The transfer from a correction of the reference to the valve position, measured: a
    Gaussian pulse of the correction around sample ``at`` of the third event (nothing learned
    before it: gain 0) against the same event without it. Returns (frequencies [Hz], T)."""
    def go(amp):
        def each(host, k):
            L = host.controller.learner
            if k == 1:
                L.u = [amp * math.exp(-0.5 * ((i - at) / width) ** 2) for i in range(len(L.X))]
            elif k == 2:
                each.X0 = L.X[0]        # the reference of the third event's first sample
        r = run_cycles(3, scheme, params=_sets(dict(ON, learning_gain=0.0), plant), traces=True, each=each)
        c = r["cycles"][2]
        return np.array(c["x_v"]), np.array(c["x_ref"]), each.X0
    x0, ref, X0 = go(0.0)
    x1, _, _ = go(amplitude)
    j0 = int(np.flatnonzero(ref == X0)[0]) + 1          # the host step in which the controller saw X[0]
    n = 256
    dx = (x1 - x0)[j0:j0 + n] / amplitude
    u = np.exp(-0.5 * ((np.arange(n) - at) / width) ** 2)
    f = np.fft.rfftfreq(1024, ControllerParams().Ts)
    return f, np.fft.rfft(dx, 1024) / np.fft.rfft(u, 1024)


def _convergence(n_plants: int) -> dict:
    out = {}
    fm = np.linspace(10.0, 25e3, 2500)
    out["model"] = {str(d): float(convergence_bound(fm, model_transfer(fm, delay=d)).max()) for d in (0, 3, 6)}
    plants = [("nominal", None)] + [(f"plant {i}", p) for i, p in enumerate(draw_plants(200)[:n_plants])]
    for label, scheme in SCHEMES:
        rows = []
        for name, plant in plants:
            f, T = measured_transfer(scheme, plant)
            sel = (f > 0) & (f <= 5000.0)
            b = convergence_bound(f[sel], T[sel])
            f0, T0 = f[sel][0], T[sel][0]
            rows.append(dict(plant=name, bound=float(b.max()), at=float(f[sel][int(b.argmax())]),
                             dc=float(abs(T0)), lag=float(-np.angle(T0) / (2 * np.pi * f0 * ControllerParams().Ts))))
        out[scheme] = rows
    return out


# -- the runs -----------------------------------------------------------------------------------
def _monte_carlo(n: int, cycles: int) -> dict:
    plants = draw_plants(200)[:n]
    out = {}
    for _, scheme in SCHEMES:
        out[scheme] = {w: [_run(cycles, scheme, c, plant=p) for p in plants] for w, c in (("on", ON), ("off", OFF))}
    return out


def _variants(n_plants: int) -> list:
    """Nominal (20 cycles) and Monte-Carlo (12 cycles) for each of :data:`VARIANTS`."""
    plants = draw_plants(200)[:n_plants]
    out = []
    for scheme, settings in VARIANTS:
        c = dict(ON, **settings)
        out.append(dict(scheme=scheme, settings=settings, nominal=_run(20, scheme, c),
                        monte_carlo=[_run(12, scheme, c, plant=p) for p in plants]))
    return out


def _collect(n_plants, soak, ident) -> dict:
    d = {"nominal": {}, "gas": {}, "speed": {}, "soak": {}}
    for _, scheme in SCHEMES:
        d["nominal"][scheme] = {w: _run(20, scheme, c) for w, c in (("on", ON), ("off", OFF))}
        d["gas"][scheme] = {w: _run(50, scheme, c, hydraulic=GAS) for w, c in (("on", ON), ("off", OFF))}
        d["speed"][scheme] = {w: _run(len(SPEEDS), scheme, c, rpm=SPEEDS) for w, c in (("on", ON), ("off", OFF))}
        d["soak"][scheme] = _run(soak, scheme, ON)
    d["monte_carlo"] = _monte_carlo(n_plants, 12)
    d["variants"] = _variants(n_plants)
    d["convergence"] = _convergence(ident)
    return d


# -- the text -----------------------------------------------------------------------------------
def _harder(h) -> str:
    n, w = h
    if w is None:
        return "0"
    fmt = lambda v: "not landed" if v is None or math.isinf(v) else f"{v:.2f}"  # noqa: E731
    return f"{n} (plant {w[0]}: {fmt(w[1])} -> {fmt(w[2])})"


def _cell(e, land) -> str:
    return f"{100 * e:.3f} / " + ("not landed" if land is None else f"{land:.3f}")


def _table(head, rows) -> str:
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
                     + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]) + "\n"


def _m(x) -> float:
    """A landing from the summary (None: not landed, infinitely hard)."""
    return math.inf if x is None else x


def learning_text(d: dict, n_plants: int, soak: int) -> str:
    """The report's text from its summary (:func:`learning_summary`)."""
    S = [s for _, s in SCHEMES]
    nom = d["nominal"]
    rows = [[k + 1] + [_cell(nom[s][w]["error"][k], nom[s][w]["landing"][k]) for s in S for w in ("on", "off")]
            for k in range(20)]
    t = ("Nominal plant, 20 cycles; cells: max error [% of the lift, while the reference is above 2 % of it] / "
         "landing speed [m/s].\n\n" + _table(["cycle", "GS, learning", "GS, without", "Jacobi, learning",
                                              "Jacobi, without"], rows))
    acc = []
    for label, s in SCHEMES:
        on, off = nom[s]["on"], nom[s]["off"]
        acc.append([label, f"{100 * max(on['error'][9:]):.3f}", f"{max(map(landing_or_inf, on['landing'][9:])):.3f}",
                    "yes" if on["error"][0] == off["error"][0] else "no", f"{100 * max(off['error'][9:]):.3f}"])
    t += "\n" + _table(["scheme", "error from cycle 10 [%]", "landing from cycle 10 [m/s]",
                        "cycle 1 as without learning", "without learning, from cycle 10 [%]"], acc)
    mc = d["monte_carlo"]
    rows = []
    for label, s in SCHEMES:
        for w in ("on", "off"):
            r = mc[s][w]
            c1, c12 = r["cycles"][0], r["cycles"][-1]
            rows.append([label, "learning" if w == "on" else "without", f"{100 * c1['p95']:.2f}",
                         f"{100 * c12['p50']:.2f}", f"{100 * c12['p95']:.2f}", f"{100 * c12['max']:.2f}",
                         f"{_m(c12['landing_p95']):.3f}", c12["hard"], c12["not_landed"], r["worse"],
                         _harder(r["harder"]) if w == "on" else ""])
    t += (f"\n### Monte-Carlo: the robustness report's first {n_plants} plants, 12 cycles each\n\n"
          + _table(["scheme", "", "cycle 1 error p95 [%]", "cycle 12 error p50 [%]", "p95 [%]", "max [%]",
                    "cycle 12 landing p95 [m/s]", f"cycle 12: plants landing above {HARD:g} m/s or not at all",
                    "cycle 12 not landed", "plants whose cycle 12 is worse than their cycle 1",
                    "plants whose cycle-12 landing is harder than without learning (the worst: "
                    "plant, without -> with [m/s])"], rows))
    rows = []
    for label, s in SCHEMES:
        r = mc[s]["on"]
        lim, free = r["limited"], r["free"]
        rows.append([label, r["above"], f"{len(lim)} ({', '.join(map(str, lim)) or '-'})",
                     f"{len(free)}: " + (", ".join(f"{i} ({100 * e:.2f} %)" for i, e in free[:5])
                                          + (", ..." if len(free) > 5 else "") if free else "-")])
    t += ("\nWhere the drive is the limit (learning on, cycle 12): the plants above 0.5 %, and those of them "
          "whose drive voltage stood at its limit in at least half of the 30 samples (0.6 ms) up to their "
          "largest error: there the actuator gives all it has, and a larger correction of the reference does not "
          "drive the valve harder. A p95 within 0.5 % allows "
          f"{n_plants // 20} plants above it.\n\n"
          + _table(["scheme", "plants above 0.5 %", "of them drive-limited (plants)",
                    "the others, the worst first (cycle-12 error)"], rows))
    rows = []
    for label, s in SCHEMES:
        for w in ("on", "off"):
            r = mc[s][w]["repeat"]
            rows.append([label, "learning" if w == "on" else "without", r["scattered"], r["error_scattered"],
                         f"{100 * r['error_range_p95']:.2f}", r["landing_scattered"],
                         f"{_m(r['landing_range_p95']):.3f}"])
    t += (f"\nDoes the loop repeat? Learning removes the part of the error that repeats from cycle to cycle. Over "
          f"cycles {REPEAT[0] + 1}-{REPEAT[1]} of each plant: the range of its error and of its landing (a cycle "
          f"not landed counts as infinitely hard), and the plants whose range exceeds {100 * SCATTER_ERROR:g} % of the "
          f"lift or {SCATTER_LANDING:g} m/s.\n\n"
          + _table(["scheme", "", "plants that scatter (either)",
                    f"plants whose error scatters by more than {100 * SCATTER_ERROR:g} %", "p95 of the error range [%]",
                    f"plants whose landing scatters by more than {SCATTER_LANDING:g} m/s",
                    "p95 of the landing range [m/s]"], rows))
    rows = []
    label = dict((s, lab) for lab, s in SCHEMES)
    base = [dict(scheme=s, settings=None, nominal=from_cycle_10(nom[s]["on"]), monte_carlo=mc[s]["on"]) for s in S]
    for g in base + d["variants"]:
        r, n, s = g["monte_carlo"], g["nominal"], g["scheme"]
        c12 = r["cycles"][-1]
        what = "defaults" if g["settings"] is None else ", ".join(f"{k} = {v:g}" for k, v in g["settings"].items())
        rows.append([label[s], what, f"{100 * n['error']:.3f} / {_m(n['landing']):.3f}",
                     f"{100 * c12['p95']:.2f}", f"{_m(c12['landing_p95']):.3f}", f"{_m(r['hardest_p95']):.3f}",
                     r["worse"], _harder(r["harder"]), r["unlanded_cycles"]])
    t += (f"\n### Other settings of the learning and of the hold (the same {n_plants} plants, 12 cycles)\n\n"
          "With `learning = true` and the settings named; the rows \"defaults\" are the Monte-Carlo above. "
          "docs/model.md 5.11 discusses the trade-off.\n\n"
          + _table(["scheme", "settings", "nominal from cycle 10: error [%] / landing [m/s]",
                    "Monte-Carlo cycle 12 error p95 [%]", "landing p95 [m/s]",
                    "p95 of each plant's hardest landing in cycles 2-12 [m/s]",
                    "plants whose cycle 12 is worse than their cycle 1",
                    "plants whose cycle-12 landing is harder than without learning (the worst)",
                    f"cycles not landed (of {12 * n_plants})"], rows))
    rows = []
    for k in range(12):
        rows.append([k + 1] + [f"{100 * mc[s][w]['cycles'][k]['p95']:.2f} / {_m(mc[s][w]['cycles'][k]['landing_p95']):.3f}"
                               for s in S for w in ("on", "off")])
    t += ("\nThe learning curve on these plants: p95 of the error [%] / p95 of the landing [m/s] per cycle.\n\n"
          + _table(["cycle", "GS, learning", "GS, without", "Jacobi, learning", "Jacobi, without"], rows))
    rows = []
    for label_, s in SCHEMES:
        for w in ("on", "off"):
            g = d["gas"][s][w]
            e = np.array(g["error"])
            rows.append([label_, "learning" if w == "on" else "without", f"{100 * e.mean():.3f}",
                         f"{100 * e.max():.3f} (cycle {int(e.argmax()) + 1})", f"{max(map(landing_or_inf, g['landing'])):.3f}"])
    t += ("\n### Gas-force peak drawn per cycle within +-30 %, 50 cycles\n\n"
          + _table(["scheme", "", "mean error [%]", "worst cycle [%]", "worst landing [m/s]"], rows))
    rows, settle = [], []
    for k in range(len(SPEEDS)):
        rows.append([k + 1, f"{SPEEDS[k]:.0f}"] + [_cell(d["speed"][s][w]["error"][k], d["speed"][s][w]["landing"][k])
                                                   for s in S for w in ("on", "off")])
    for label_, s in SCHEMES:
        on, off = d["speed"][s]["on"], d["speed"][s]["off"]
        worse_e = [k + 1 for k in range(len(SPEEDS)) if on["error"][k] > off["error"][k]]
        worse_l = [k + 1 for k in range(len(SPEEDS)) if landing_or_inf(on["landing"][k]) > landing_or_inf(off["landing"][k])]
        settle.append([label_, settle_cycles(on["error"], 10, 20), settle_cycles(on["error"], 20, 30),
                       ", ".join(map(str, worse_e)) or "none", ", ".join(map(str, worse_l)) or "none"])
    t += ("\n### Engine speed 8000 -> 6000 -> 8000 rpm within the run (the lift profile's speed changed at the "
          "cycle boundary)\n\n" + _table(["cycle", "rpm", "GS, learning", "GS, without", "Jacobi, learning",
                                          "Jacobi, without"], rows)
          + "\n" + _table(["scheme", "cycles to settle after 8000 -> 6000", "after 6000 -> 8000",
                           "cycles with a larger error than without learning",
                           "cycles with a harder landing than without learning"], settle))
    rows = []
    for label_, s in SCHEMES:
        k = d["soak"][s]
        rows.append([label_, soak, f"{100 * k['error_from_10']:.3f}", f"{100 * k['error_11_110']:.3f}",
                     f"{100 * k['error_last_100']:.3f}", f"{_m(k['landing_from_10']):.3f}",
                     f"{1e6 * k['learned_max']:.1f}", f"{1e6 * k['learned_11_110']:.1f}",
                     f"{1e6 * k['learned_last_100']:.1f}"])
    t += (f"\n### {soak} cycles\n\n" + _table(["scheme", "cycles", "max error from cycle 10 [%]",
                                              "mean error, cycles 11-110 [%]", "mean error, last 100 [%]",
                                              "max landing from cycle 10 [m/s]", "max RMS correction [um]",
                                              "mean RMS correction, cycles 11-110 [um]",
                                              "mean RMS correction, last 100 [um]"], rows))
    cv = d["convergence"]
    rows = [[f"designed loop, {k} samples more delay", "", f"{v:.3f}", "", ""] for k, v in cv["model"].items()]
    for label_, s in SCHEMES:
        rows += [[label_, r["plant"], f"{r['bound']:.3f}", f"{r['at']:.0f}", f"{r['dc']:.2f} / {r['lag']:.1f}"]
                 for r in cv[s]]
    t += ("\n### Convergence condition (L5), max over frequency of |Q| |(1 - f) - gamma e^(jwm) T| (< 1: "
          "converges)\n\n" + _table(["loop", "plant", "bound", "at [Hz]", "T: magnitude / lag [samples] at 49 Hz"], rows))
    return t + "\n![learning](learning.png)\n"


def _plot(d: dict, out: Path):
    """The learning curves from the summary: the nominal plant, the Monte-Carlo's p95, the soak."""
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    for label, s in SCHEMES:
        for w, ls in (("on", "-"), ("off", "--")):
            e = 100 * np.array(d["nominal"][s][w]["error"])
            ax[0].plot(np.arange(1, len(e) + 1), e, ls, marker="o", ms=3, label=f"{label}, {w}")
            p95 = [100 * c["p95"] for c in d["monte_carlo"][s][w]["cycles"]]
            ax[1].plot(np.arange(1, len(p95) + 1), p95, ls, marker="o", ms=3, label=f"{label}, {w}")
        ax[2].plot(1e6 * np.array(d["soak"][s]["learned"]), label=label)
    ax[0].set_title("nominal plant")
    ax[0].set_ylabel("max error [% of the lift]")
    ax[1].set_title("Monte-Carlo, p95")
    ax[2].set_title("soak: RMS of the learned correction")
    ax[2].set_ylabel("[µm]")
    for a in ax:
        a.set_xlabel("cycle")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "learning.png", dpi=100)
    plt.close(fig)


def write_learning(out: Path, d: dict) -> dict:
    """The report's files from its runs ``d``: ``raw/learning.json`` (every run), ``learning.json``
    (:func:`learning_summary`, what the text and the documents quote) and ``learning.png``;
    returns the summary."""
    out = Path(out)
    (raw_dir(out) / "learning.json").write_text(json.dumps(clean(d), indent=1))
    summary = learning_summary(d)
    (out / "learning.json").write_text(json.dumps(summary, indent=1))
    _plot(summary, out)
    return summary


def report_learning(out: Path, fmu_dir=None, n_plants: int = 200, soak: int = 1000, ident: int = 10) -> str:
    summary = write_learning(out, _collect(n_plants, soak, ident))
    p = ControllerParams()
    return (f"`learning = true` against the same controller without it, the twelve physical connections, 8000 rpm, "
            f"700 N, 20 us, on the FMUs' cores (camless_fmu.studies.cycles); gain {p.learning_gain:g}, lead "
            f"{p.learning_lead} samples, Q-filter corner {p.learning_cutoff:g} Hz, forgetting "
            f"{p.learning_forgetting:g} (docs/model.md 5.11).\n\n" + learning_text(summary, n_plants, soak))
