"""The sentences of the documents that quote a report's figures, made from the JSON it records.

A report's tables go between ``<!-- begin: camless-fmu report NAME -->`` and its end marker
(:func:`camless_fmu.analysis.reports.splice`); a sentence of the README or the import guide that
quotes its figures goes between ``<!-- begin: camless-fmu report NAME: PART -->`` and the
matching end marker. :data:`QUOTES` says, per report, the JSON it records in ``docs/results/``
and the function that makes its sentences from it; :func:`splice_quotes` writes them (each
report run does), and ``tests/test_documents.py`` checks that the documents hold the sentences
of the recorded runs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from camless_fmu.analysis.docgen import between_markers

__all__ = ["QUOTES", "controllers_quotes", "host_quotes", "robustness_quotes", "orders_quotes", "learning_quotes",
           "force_quotes", "ablation_quotes", "eta_quotes", "splice_quotes"]

#: the hosts a sentence quotes, by the short name it gives them (labels of ``hosts.json``)
_HOSTS = [("Gauss-Seidel controller first", "this master, Gauss-Seidel, controller first"),
          ("lift profile first", "this master, Gauss-Seidel, lift profile first (a generic host's order)"),
          ("Jacobi", "this master, Jacobi"), ("OSP libcosim", "OSP libcosim (fixed step, Jacobi)"),
          ("Renault's FMU Container", "Renault's FMU Container, parallel mode (a compiled C host)")]


def _error(m: dict) -> str:
    return f"{100 * m['max_position_error_rel']:.2f} %"


def _landing(m: dict) -> str:
    return f"{m['seating_velocity']:.3f}" if m.get("landed") else "not landed"


def host_quotes(data: dict) -> dict:
    """The events at 8000 and 7000 rpm in every host (``camless-fmu report hosts``)."""
    parts = []
    for rpm in ("8000.0", "7000.0"):
        rows = [(short, data[label][rpm]) for short, label in _HOSTS]
        errors = ", ".join(f"{short} {_error(m)}" for short, m in rows)
        parts.append(f"{float(rpm):.0f} rpm: {errors} of the lift, landing at "
                     f"{', '.join(_landing(m) for _, m in rows)} m/s")
    return {"schedules": "; ".join(parts) + " (`camless-fmu report hosts`)."}


def controllers_quotes(data: dict) -> dict:
    """The events at 8000 and 7000 rpm (``camless-fmu report controllers``): the default
    controller's; the paper's law's; Backward and Forward Euler each at its best on one grid; and
    the table of what the paper's law gives with each choice the printed law leaves open undone."""
    runs = data["runs"]
    a, b = (runs[f"{rpm} default controller, BE, the defaults"] for rpm in (8000, 7000))
    pa, pb = (runs[f"{rpm} the paper's law, BE, the defaults"] for rpm in (8000, 7000))
    out = {"events": f"The default controller at 8000 and 7000 rpm: {_error(a)} and {_error(b)} of the lift, landing at "
                     f"{_landing(a)} and {_landing(b)} m/s (`camless-fmu report controllers`).",
           "paper": f"The paper's law as printed (`paper_law = true`, Backward Euler, the defaults) at 8000 and "
                    f"7000 rpm: {_bounded(pa)} and {_bounded(pb)} of the lift, {_landed(pa)} and {_landed(pb)} "
                    f"(`camless-fmu report controllers`)."}
    parts = []
    for law, by in data["best"].items():
        for rpm, cell in by.items():
            be, fe = cell["BE"], cell["FE"]
            parts.append(f"{law} at {rpm} rpm: Backward Euler {_best(be)}, Forward Euler {_best(fe)}")
    out["euler"] = ("Each at its best on the one grid of applied gains: " + "; ".join(parts)
                    + " (`camless-fmu report controllers`).")
    rows = ["| choice of the paper's law as run | undone by | 8000 rpm: error, landing | 7000 rpm: error, landing |",
            "|---|---|---|---|",
            f"| (as run) | | {_cells(pa)} | {_cells(pb)} |"]
    seen = {}
    for key, r in data["paper_choices"].items():
        rpm, label = key.split(" ", 1)
        seen.setdefault(label, {"what": r["what"], "undone": r["undone"]})[rpm] = r
    for label, r in seen.items():
        undo = ", ".join(f"`{k} = {_value(v)}`" for k, v in r["undone"].items())
        rows.append(f"| {r['what']} | {undo} | {_cells(r['8000'])} | {_cells(r['7000'])} |")
    out["deviations"] = "\n".join(rows)
    return out


def _bounded(m: dict) -> str:
    return _error(m) if m.get("bounded", True) else "diverged"


def _landed(m: dict) -> str:
    return f"landing at {m['seating_velocity']:.3f} m/s" if m.get("landed") else "not landed"


def _cells(m: dict) -> str:
    return f"{_bounded(m)}, " + (f"{m['seating_velocity']:.3f} m/s" if m.get("landed") else "not landed")


def _value(v) -> str:
    return ("true" if v else "false") if isinstance(v, bool) else f"{v:g}"


def _best(b: dict) -> str:
    if b.get("error") is None:
        return "none bounded"
    return (f"{1e6 * b['error']:.1f} µm at {b['g_outer']:.3g} / {b['g_inner']:.3g} 1/s"
            + ("" if not b["edges"] else f" ({'; '.join(b['edges'])})"))


def _pct(x: float, digits: int = 2) -> str:
    """A fraction of the lift as a percentage."""
    return f"{100 * x:.{digits}f} %"


def robustness_quotes(data: dict) -> dict:
    """The plants that differ from the controller's model (``camless-fmu report robustness``):
    every single change within its engine range, and the Monte-Carlo, in both schemes."""
    from camless_fmu.analysis.robustness import PARAMETERS

    ranges = {key: (lo, hi) for key, _, lo, hi in PARAMETERS}

    def worst(scheme_label):
        e, land = 0.0, 0.0
        for key, cells in data["sweep"].items():
            lo, hi = ranges[key]
            for c in cells:
                if not lo - 1e-9 <= c["factor"] <= hi + 1e-9:
                    continue
                m = c[scheme_label]
                e = max(e, m["max_position_error_rel"])
                land = max(land, m["seating_velocity"] if m.get("landed") else float("inf"))
        return e, land

    out = {}
    parts = []
    for label, key in (("Gauss-Seidel", "gs"), ("Jacobi", "jacobi")):
        e, land = worst(key)
        parts.append(f"{label} at most {_pct(e)} and " + (f"{land:.3f} m/s" if land != float("inf") else "a valve not landed"))
    out["single"] = ("Every single plant change within its engine range: " + "; ".join(parts)
                     + " (`camless-fmu report robustness`).")
    mc = data["monte_carlo"]
    parts = []
    for label, key in (("Gauss-Seidel", "gauss-seidel"), ("Jacobi", "jacobi")):
        m = mc[key]
        parts.append(f"{label} {m['error_p95']:.2f} % and {m['landing_p95']:.3f} m/s at the 95th percentile, "
                     f"{m['not_landed']} of {m['n']} not landed, {m['saturated']} with the drive at a voltage limit "
                     f"for more than 0.1 ms (the others' error p95 {m['error_p95_unsaturated']:.2f} %)")
    out["plants"] = (f"The {mc['gauss-seidel']['n']} plants drawn with every parameter at once: " + "; ".join(parts)
                     + " (`camless-fmu report robustness`).")
    return out


def orders_quotes(data: dict) -> dict:
    """The schedules a host can give (``camless-fmu report orders``): the orders whose reference
    is a sample off the measurement, and the communication steps off the design's."""
    parts = []
    for rpm in ("8000", "7000"):
        rows = [v for k, v in data["orders"][rpm].items() if k != "jacobi"]
        off = [v["error"] for v in rows if v["offset"] != 0 and v["error"] is not None]
        on = [v["error"] for v in rows if v["offset"] == 0 and v["error"] is not None]
        parts.append(f"{rpm} rpm: {len(off)} orders with the reference a sample off the measurement, "
                     f"{100 * min(off):.2f}-{_pct(max(off))} of the lift; the other {len(on)} at most {_pct(max(on))}")
    out = {"offsets": "; ".join(parts) + " (`camless-fmu report orders`)."}
    parts = []
    for h in ("30", "40", "100"):
        cells = []
        for label, scheme in (("Gauss-Seidel", "gauss-seidel"), ("Jacobi", "jacobi")):
            r = data["steps"][scheme][h]
            if r["error"] >= 0.999:             # the valve stays shut: the error is the whole lift
                cells.append(f"{label}: the valve does not open")
                continue
            cells.append(f"{label} {_pct(r['error'])}, " + (f"landing at {r['landing']:.3f} m/s" if r["landed"]
                                                              else "not landed"))
        parts.append(f"{h} us: " + "; ".join(cells))
    out["steps"] = ("Communication steps off the design's, one cycle at 8000 rpm: " + "; ".join(parts)
                    + " (`camless-fmu report orders`).")
    return out


def learning_quotes(data: dict) -> dict:
    """Learning from the cycles (``camless-fmu report learning``): the nominal plant from cycle
    10 and the Monte-Carlo's twelfth cycle, in both schemes."""
    parts = []
    for label, s in (("Gauss-Seidel", "gauss-seidel"), ("Jacobi", "jacobi")):
        on, off = data["nominal"][s]["on"], data["nominal"][s]["off"]
        land = max(float("inf") if v is None else v for v in on["landing"][9:])
        mc, mc_off = data["monte_carlo"][s]["on"], data["monte_carlo"][s]["off"]
        c12, c12_off = mc["cycles"][-1], mc_off["cycles"][-1]
        parts.append(f"{label}: the nominal plant within {_pct(max(on['error'][9:]), 3)} and {land:.3f} m/s from "
                     f"cycle 10 ({_pct(max(off['error'][9:]), 3)} without learning); the Monte-Carlo's cycle 12 at "
                     f"{_pct(c12['p95'])} and {c12['landing_p95']:.3f} m/s at the 95th percentile ({_pct(c12_off['p95'])} "
                     f"and {c12_off['landing_p95']:.3f} m/s without), {mc['worse']} of its plants worse than in their "
                     f"first cycle, {mc['harder'][0]} landing harder than without learning, {mc['unlanded_cycles']} "
                     f"cycles not landed")
    return {"summary": "; ".join(parts) + " (`camless-fmu report learning`)."}


def _ablation_cell(r: dict) -> str:
    if r.get("error") is None:
        return "failed"
    return f"{_pct(r['error'])}, " + (f"landing at {r['landing']:.3f} m/s" if r.get("landed") else "not landed")


def _ablation_mc(mc: dict) -> str:
    if mc.get("error_p95") is None or not math.isfinite(mc["error_p95"]):
        return f"diverged ({mc.get('diverged', 0)} plants)"
    land = mc.get("landing_p95")
    landed = land is not None and math.isfinite(land)
    return (f"p95 {_pct(mc['error_p95'])} and " + (f"{land:.3f} m/s" if landed else "a valve not landed")
            + f", {mc['not_landed']} not landed")


#: the rows of the ablation the documents quote (the decision records)
ABLATION_ROWS = ("no feed-forward reference of the inner law", "gas model fed forward")


def ablation_quotes(data: dict) -> dict:
    """A row of the ablation (``camless-fmu report ablation``) against the default controller, a
    sentence for each of :data:`ABLATION_ROWS`, named by the row (``gas-model-fed-forward``)."""
    d = data["default controller"]
    out = {}
    for label, r in data.items():
        if label not in ABLATION_ROWS:
            continue
        part = label.split(",")[0].replace(" ", "-").replace("'", "")
        out[part] = (f"{label[0].upper() + label[1:]}: Gauss-Seidel {_ablation_cell(r['gauss-seidel'])}, Jacobi "
                     f"{_ablation_cell(r['jacobi'])}, the Monte-Carlo's {_ablation_mc(r['mc'])}; the default controller "
                     f"{_ablation_cell(d['gauss-seidel'])}, {_ablation_cell(d['jacobi'])}, {_ablation_mc(d['mc'])} "
                     f"(`camless-fmu report ablation`).")
    return out


def eta_quotes(data: dict) -> dict:
    """The eta sweep on the paper's law (``camless-fmu report eta``): per loop, model and method,
    the least error over the sweep and its eta; for Forward Euler the least beyond 2/Ts."""
    Ts = 20e-6
    parts = []
    for loop in ("outer", "inner"):
        etas = data[loop]["eta"]
        cells = []
        for model in ("nominal model", "-20 % mismatch"):
            says = []
            for method in ("Backward Euler", "Forward Euler"):
                errs = data[loop][f"{method}, {model}"]
                ok = [(e, eta) for e, eta in zip(errs, etas) if e is not None]
                if not ok:
                    says.append(f"{method} diverged at every eta")
                    continue
                e, eta = min(ok)
                text = f"{method} at least {1e6 * e:.0f} um (eta {eta:.3g})"
                if method == "Forward Euler":
                    beyond = [x for x, eta_ in zip(errs, etas) if eta_ > 1.01 * 2.0 / Ts]
                    text += (f", beyond 2/Ts {1e6 * min(x for x in beyond if x is not None):.0f} um or more"
                             if any(x is not None for x in beyond) else ", beyond 2/Ts diverged")
                says.append(text)
            cells.append(f"{model}: " + "; ".join(says))
        parts.append(f"{loop} loop swept, " + "; ".join(cells))
    return {"claims": "The paper's law, " + ". The ".join(parts) + " (`camless-fmu report eta`)."}


def force_quotes(data: dict) -> dict:
    """Claim (c) (``camless-fmu report force``)."""
    return {"piezo": f"The {data['F_gas_peak']:.0f} N on the valve reach the piezo as {data['dF_load_peak']:.1f} N "
                     f"({100 * data['dF_load_peak'] / data['F_gas_peak']:.1f} % of it; `camless-fmu report force`)."}


#: report -> (the JSON it records, its sentences: ``make(data) -> {part: text}``)
def _margins_quotes(data: dict) -> dict:
    from camless_fmu.analysis.margins_report import margins_quotes
    return margins_quotes(data)


QUOTES = {"controllers": ("controllers.json", controllers_quotes), "hosts": ("hosts.json", host_quotes),
          "robustness": ("robustness.json", robustness_quotes), "orders": ("orders.json", orders_quotes),
          "learning": ("learning.json", learning_quotes), "force": ("force.json", force_quotes),
          "ablation": ("ablation.json", ablation_quotes), "eta": ("eta_sweep.json", eta_quotes),
          "margins": ("margins.json", _margins_quotes)}


def splice_quotes(name: str, out, docs) -> list:
    """Put the sentences quoting report ``name``, made from the JSON it recorded in ``out``,
    between their markers in ``docs``; returns the documents written."""
    if name not in QUOTES:
        return []
    file, make = QUOTES[name]
    texts = make(json.loads((Path(out) / file).read_text()))
    written = []
    for doc in map(Path, docs):
        if not doc.exists():
            continue
        body = original = doc.read_text()
        for part, text in texts.items():
            body = between_markers(body, f"camless-fmu report {name}: {part}", text) or body
        if body != original:
            doc.write_text(body)
            written.append(str(doc))
    return written
