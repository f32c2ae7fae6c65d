"""The figures of ``camless-fmu report learning`` (:mod:`camless_fmu.analysis.learning_report`)
from its runs: percentiles, the Monte-Carlo's statistics per cycle, the plants that land harder
with learning, whether each plant's cycles repeat, how many cycles an error takes to settle, and
the summary of them all that the report records (:func:`learning_summary`).

A run is a dict of per-cycle lists: ``error`` (fraction of the lift) and ``landing`` (m/s, None:
not landed, which counts as infinitely hard).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["landing_or_inf", "percentile", "settle_cycles", "cycle_stats", "harder_landings", "repeatability", "HARD",
           "REPEAT", "SCATTER_ERROR", "SCATTER_LANDING", "from_cycle_10", "learning_summary", "clean"]

#: the landing speed the acceptance's p95 bounds [m/s]
HARD = 0.1
#: the cycles (0-based, end excluded) over which a plant's repeatability is measured, and the
#: ranges of its error [fraction of the lift] and landing [m/s] beyond which it scatters
REPEAT, SCATTER_ERROR, SCATTER_LANDING = (5, 12), 0.005, 0.1


def landing_or_inf(x) -> float:
    """A landing speed [m/s], not landed (None) as infinitely hard."""
    return math.inf if x is None else x


def percentile(a, q) -> float:
    """The ``q``-th percentile of ``a`` without its NaNs (failed runs), a value of ``a`` itself
    (inverted CDF); NaN if nothing is left."""
    a = np.asarray(a, dtype=float)
    a = a[~np.isnan(a)]
    return float(np.percentile(a, q, method="inverted_cdf")) if len(a) else math.nan


def settle_cycles(err, start, stop, band=1.2) -> int:
    """Cycles after ``start`` until every later cycle of [start, stop) is within ``band`` times
    the largest of the segment's last five (or 0.02 points of the lift above it)."""
    ref = float(np.max(err[stop - 5:stop]))
    lim = max(band * ref, ref + 2e-4)
    for k in range(start, stop):
        if all(e <= lim for e in err[k:stop]):
            return k - start
    return stop - start


def cycle_stats(rows, k) -> dict:
    """Cycle ``k`` of the runs ``rows``: error p50, p95 and max, landing p95, the plants not
    landed and those landing harder than :data:`HARD` (not landed included)."""
    e = [r["error"][k] for r in rows]
    land = [landing_or_inf(r["landing"][k]) for r in rows]
    return dict(p50=percentile(e, 50), p95=percentile(e, 95), max=float(np.nanmax(e)), landing_p95=percentile(land, 95),
                not_landed=int(sum(math.isinf(x) for x in land)), hard=int(sum(x > HARD for x in land)))


def repeatability(rows, cycles=None) -> dict:
    """How far each plant's cycles ``REPEAT`` (0-based, end excluded) scatter: the plants whose
    error or landing scatters (``scattered``), those whose error range exceeds
    :data:`SCATTER_ERROR`, those whose landing range exceeds :data:`SCATTER_LANDING` (a cycle
    not landed counts as infinitely hard, so a plant that lands in some of them and not in
    others scatters), and the p95 of each range."""
    a, b = cycles or REPEAT
    er, lr = [], []
    for r in rows:
        e = r["error"][a:b]
        land = [landing_or_inf(x) for x in r["landing"][a:b]]
        er.append(max(e) - min(e))
        gone = [math.isinf(x) for x in land]
        lr.append(0.0 if all(gone) else math.inf if any(gone) else max(land) - min(land))
    return dict(scattered=int(sum(x > SCATTER_ERROR or y > SCATTER_LANDING for x, y in zip(er, lr))),
                error_scattered=int(sum(x > SCATTER_ERROR for x in er)), error_range_p95=percentile(er, 95),
                landing_scattered=int(sum(x > SCATTER_LANDING for x in lr)), landing_range_p95=percentile(lr, 95))


def harder_landings(on: list, off: list, k: int = -1):
    """The plants whose landing in cycle ``k`` is harder with learning (``on``) than without it
    (``off``, the same plants in the same order; not landed counts as infinitely hard): their
    number, and the worst as (plant index, landing without, landing with) or None."""
    if len(on) != len(off):
        raise ValueError(f"{len(on)} plants with learning, {len(off)} without")
    worst, n = None, 0
    for i, (a, b) in enumerate(zip(on, off)):
        with_, without = landing_or_inf(a["landing"][k]), landing_or_inf(b["landing"][k])
        if with_ > without:
            n += 1
            if worst is None or with_ - without > worst[2] - worst[1]:
                worst = (i, without, with_)
    return n, worst


def clean(x):
    """``x`` with every non-finite float as None (JSON has no NaN or infinity)."""
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _finite(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def _mc_summary(r: list, off: list | None) -> dict:
    """One Monte-Carlo (a run per plant): the statistics of every cycle, the plants worse in the
    last cycle than in the first, those landing harder than without learning (``off``), whether
    they repeat, and the plants above 0.5 % in the last cycle with their drive limits."""
    above = [i for i, x in enumerate(r) if x["error"][-1] > 0.005]
    lim = [i for i in above if ((r[i].get("limited") or [None])[-1] or 0.0) >= 0.5]
    free = sorted((i for i in above if i not in lim), key=lambda i: -r[i]["error"][-1])
    out = dict(cycles=[cycle_stats(r, k) for k in range(len(r[0]["error"]))],
               worse=int(sum(x["error"][-1] > x["error"][0] for x in r)), repeat=repeatability(r),
               above=len(above), limited=lim, free=[[i, r[i]["error"][-1]] for i in free],
               hardest_p95=percentile([max(map(landing_or_inf, x["landing"][1:])) for x in r], 95),
               unlanded_cycles=int(sum(v is None for x in r for v in x["landing"])))
    if off is not None:
        n, w = harder_landings(r, off)
        out["harder"] = [n, None if w is None else list(w)]
    return out


def from_cycle_10(run: dict) -> dict:
    return dict(error=max(run["error"][9:]), landing=max(map(landing_or_inf, run["landing"][9:])))


def learning_summary(d: dict) -> dict:
    """The figures of the report's text from its runs (``d``, the report's ``_collect``): what
    ``learning.json`` keeps (the runs themselves, every plant's every cycle, go to
    ``raw/learning.json``)."""
    mc = d["monte_carlo"]
    out = {k: d[k] for k in ("nominal", "gas", "speed", "convergence")}
    out["monte_carlo"] = {s: {w: _mc_summary(mc[s][w], mc[s]["off"] if w == "on" else None) for w in ("on", "off")}
                          for s in mc}
    soak = {}
    for s, run in d["soak"].items():
        e, u = np.array(run["error"]), np.array(run["learned"])
        soak[s] = dict(cycles=len(e), error_from_10=float(e[9:].max()), error_11_110=float(e[10:110].mean()),
                       error_last_100=float(e[-100:].mean()),
                       landing_from_10=max(map(landing_or_inf, run["landing"][9:])),
                       learned_max=float(u.max()), learned_11_110=float(u[10:110].mean()),
                       learned_last_100=float(u[-100:].mean()), learned=run["learned"])
    out["soak"] = soak
    out["variants"] = [dict(scheme=g["scheme"], settings=g["settings"], nominal=from_cycle_10(g["nominal"]),
                            monte_carlo=_mc_summary(g["monte_carlo"], mc[g["scheme"]]["off"]))
                       for g in d["variants"]]
    return clean(out)
