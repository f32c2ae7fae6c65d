"""Robustness: the controller at its defaults, the plant changed (``camless-fmu report robustness``).

The controller keeps its nominal model (its own parameters, never the plant's) while the plant
FMUs' own parameters move as an engine moves them: oil temperature (bulk modulus, leakage,
viscosity), supply pressure, wear (discharge coefficient), the valve's mass, the gas load and
how fast it falls, the piezo's temperature (stroke per volt, hysteresis, capacitance).

* one parameter at a time over its range, every point in two schemes (Gauss-Seidel and Jacobi);
* the acceptance cases in four hosts (this master in both schemes, libcosim, Renault's FMU
  Container);
* a Monte-Carlo run: plants with every parameter drawn at once from its range, on Dask through
  the sweep (:func:`camless_fmu.studies.sweep.run_points`), in both schemes;
* cycle to cycle: 20 cycles with the gas force peak drawn per cycle (``scenarios/
  gas-variation-8000rpm.toml``), the worst cycle reported.
"""

from __future__ import annotations

import dataclasses
import json
import random
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from camless_fmu.analysis.report_common import raw_dir  # noqa: E402
from camless_fmu.studies.metrics import cycle_metrics, metrics  # noqa: E402
from camless_fmu.studies.runner import run_scenario  # noqa: E402
from camless_fmu.studies.scenario import SCENARIO_DIR, load_scenario  # noqa: E402
from camless_fmu.physics.params import (HydraulicParams, PiezoElectricalParams,  # noqa: E402
                                        ServoValveParams)

__all__ = ["PARAMETERS", "ACCEPTANCE", "report_robustness", "nominal_value", "draw_plants", "plant_statistics",
           "run_monte_carlo", "plants_figure"]

#: (parameter, what moves it in an engine, lowest and highest factor on the nominal value that
#: an engine gives it: the Monte-Carlo draws every factor uniformly from that range). The sweep
#: takes every parameter to -30 %, -15 %, +15 %, +30 % (where physical: see SWEEP_LIMITS) and the
#: ends of its engine range.
PARAMETERS = [
    ("hydraulic.p_S", "supply pressure (regulated rail; sags under load)", 0.8, 1.1),
    ("hydraulic.C_d", "discharge coefficient (temperature, wear)", 0.8, 1.2),
    ("hydraulic.bulk_modulus", "oil bulk modulus (temperature, entrained air)", 0.7, 1.1),
    ("hydraulic.G_p", "leakage conductance (temperature, wear)", 0.7, 1.3),
    ("hydraulic.m_v", "moving mass (valve variant)", 0.7, 1.3),
    ("hydraulic.T_M", "mechanical time constant (viscous damping)", 0.7, 1.3),
    ("hydraulic.F_gas_peak", "gas force peak (load, cycle to cycle)", 0.7, 1000.0 / 700.0),
    ("hydraulic.x_gas", "gas force decay length (blowdown)", 0.7, 2.0),
    ("hydraulic.flow_force_compensation", "flow force compensation (spool wear; at most 1)", 0.7, 1.0 / 0.9),
    ("piezo.D_x", "piezo stroke per volt (temperature)", 0.85, 1.3),
    ("piezo.V_h", "piezo hysteresis width (temperature)", 0.7, 1.3),
    ("piezo.C_z", "piezo capacitance (temperature)", 0.7, 1.3),
    ("servo.D_oil", "oil damping on the servo piston (viscosity)", 0.7, 1.3),
    ("servo.K_SK", "servo return spring", 0.7, 1.3),
]
#: physical bounds of the sweep's factors where +-30 % is not physical
SWEEP_LIMITS = {"hydraulic.flow_force_compensation": (0.7, 1.0 / 0.9)}
STEPS = (-0.3, -0.15, 0.15, 0.3)

#: the issue's acceptance cases (factor on the nominal value, or an absolute value)
ACCEPTANCE = [
    ("nominal", {}),
    ("supply pressure -20 %", {"hydraulic.p_S": ("x", 0.8)}),
    ("discharge coefficient -20 %", {"hydraulic.C_d": ("x", 0.8)}),
    ("discharge coefficient +20 %", {"hydraulic.C_d": ("x", 1.2)}),
    ("bulk modulus -30 %", {"hydraulic.bulk_modulus": ("x", 0.7)}),
    ("valve mass +30 %", {"hydraulic.m_v": ("x", 1.3)}),
    ("gas force peak 1000 N", {"hydraulic.F_gas_peak": ("=", 1000.0)}),
    ("gas force decaying twice as slowly", {"hydraulic.x_gas": ("x", 2.0)}),
]
HOSTS = [("this master, Gauss-Seidel", "gauss-seidel", "master"), ("this master, Jacobi", "jacobi", "master"),
         ("libcosim (Jacobi)", "jacobi", "libcosim"), ("FMU Container (parallel)", "jacobi", "fmu-container")]
LIFT = 8e-3
_RECORDS = {"hydraulic": HydraulicParams(), "piezo": PiezoElectricalParams(), "servo": ServoValveParams()}


def nominal_value(key: str) -> float:
    comp, name = key.split(".", 1)
    return float(getattr(_RECORDS[comp], name))


def _values(changes: dict) -> dict:
    return {k: (v if op == "=" else v * nominal_value(k)) for k, (op, v) in changes.items()}


def draw_plants(n: int, seed: int = 2026) -> list:
    """``n`` plants, every parameter of :data:`PARAMETERS` uniform in its range at once."""
    rng = random.Random(seed)
    return [{k: nominal_value(k) * rng.uniform(lo, hi) for k, _, lo, hi in PARAMETERS} for _ in range(n)]


def _scenario(scheme: str):
    return dataclasses.replace(load_scenario(SCENARIO_DIR / "exhaust-8000rpm.toml"), name=f"robustness-{scheme}",
                               scheme=scheme)


def _run(overrides: dict, scheme="gauss-seidel", engine="master", fmu_dir="fmus") -> dict:
    try:
        out = run_scenario(_scenario(scheme), fmu_dir=fmu_dir, write=False, overrides=overrides, engine=engine)
        m = out.metrics
    except Exception as e:  # noqa: BLE001 - a diverging plant is a row, not the end of the report
        res = getattr(e, "result", None)
        m = metrics(res) if res is not None else {}
        m["failed"] = f"{type(e).__name__}: {e}"
    return m


def _fmt(m: dict) -> str:
    if "failed" in m and "max_position_error_rel" not in m:
        return "failed"
    land = f"{m['seating_velocity']:.3f}" if m.get("landed") else "not landed"
    return f"{100 * m['max_position_error_rel']:.2f} / {land}"


def _ok(m: dict, err=0.01, land=0.15) -> bool:
    return bool(m.get("landed")) and m.get("max_position_error_rel", 1) <= err and (m.get("seating_velocity") or 1) <= land


def _acceptance(fmu_dir) -> tuple[str, dict]:
    data, rows = {}, []
    for name, changes in ACCEPTANCE:
        ov = _values(changes)
        cells = []
        for host, scheme, engine in HOSTS:
            m = _run(ov, scheme, engine, fmu_dir)
            data.setdefault(name, {})[host] = m
            cells.append(_fmt(m))
        rows.append([name] + cells + ["yes" if _ok(data[name][HOSTS[0][0]]) else "NO"])
    text = _table(["plant change", *[h for h, _, _ in HOSTS], "GS within 1.0 % / 0.15 m/s"], rows)
    return text, data


def _sweep(fmu_dir) -> tuple[str, dict]:
    data, rows = {}, []
    for key, what, lo, hi in PARAMETERS:
        nom = nominal_value(key)
        s_lo, s_hi = SWEEP_LIMITS.get(key, (0.7, 1.3))
        factors = sorted({round(min(max(1.0 + st, s_lo), s_hi), 9) for st in STEPS} | {round(lo, 9), round(hi, 9)})
        for f in factors:
            gs = _run({key: nom * f}, "gauss-seidel", "master", fmu_dir)
            ja = _run({key: nom * f}, "jacobi", "master", fmu_dir)
            data.setdefault(key, []).append(dict(factor=f, value=nom * f, gs=gs, jacobi=ja))
            lock = max(gs.get("drive_at_extreme_time") or 0.0, ja.get("drive_at_extreme_time") or 0.0)
            rows.append([key, what, f"{100 * (f - 1):+.0f} %", f"{nom * f:.4g}",
                         "yes" if lo - 1e-9 <= f <= hi + 1e-9 else "no", _fmt(gs),
                         "yes" if _ok(gs) else "NO", _fmt(ja), f"{lock * 1e6:.0f}"])
    text = _table(["parameter", "moved by", "change", "value", "in the engine range", "GS error [%] / landing [m/s]",
                   "GS within 1 % / 0.15 m/s", "Jacobi error [%] / landing [m/s]",
                   "longest time at a drive limit [us]"], rows)
    return text, data


def plant_statistics(plants: list, rows: list) -> dict:
    """The distribution of the figures over plants (rows of :func:`~camless_fmu.studies.sweep.run_points`,
    in the order of ``plants``): error and landing percentiles (order statistics), failed and not
    landed plants, plants whose drive sat at a voltage limit for more than 0.1 ms, the worst plant."""
    n = len(plants)
    err = np.array([np.nan if r.get("max_position_error_rel") is None else r["max_position_error_rel"]
                    for r in rows]) * 100
    land = np.array([np.nan if not r.get("landed") or r.get("seating_velocity") is None
                     else r["seating_velocity"] for r in rows])
    failed = int(sum(r.get("status") != "complete" for r in rows))
    # plants whose drive sat at a voltage limit for more than 0.1 ms: the event asks more
    # stroke (or flow) than the stack's 150 V give, whatever the law
    sat = np.array([(r.get("drive_at_extreme_time") or 0.0) > 1e-4 for r in rows])
    not_landed = int(sum(not r.get("landed") for r in rows))
    # a valve not landed counts as the worst landing, not as a missing one
    land = np.where(np.array([bool(r.get("landed")) for r in rows]), land, np.inf)
    e_ok, l_ok = err[np.isfinite(err)], land[~np.isnan(land)]
    e_free = err[np.isfinite(err) & ~sat]
    pct = lambda a, q: float(np.percentile(a, q, method="inverted_cdf"))  # noqa: E731 - an order statistic
    stats = dict(n=n, failed=failed, not_landed=not_landed,
                 error_p50=pct(e_ok, 50), error_p95=pct(e_ok, 95), error_max=float(e_ok.max()),
                 landing_p50=pct(l_ok, 50), landing_p95=pct(l_ok, 95), landing_max=float(l_ok.max()),
                 saturated=int(sat.sum()), error_p95_unsaturated=pct(e_free, 95),
                 errors=[x if np.isfinite(x) else None for x in err.tolist()],
                 landings=[x if np.isfinite(x) else None for x in land.tolist()])
    worst = int(np.nanargmax(err))
    stats["worst_plant"] = plants[worst]
    return stats


def _plant_row(scheme: str, stats: dict) -> list:
    return [scheme, stats["n"], f"{stats['error_p50']:.2f}", f"{stats['error_p95']:.2f}", f"{stats['error_max']:.2f}",
            *(f"{v:.3f}" if np.isfinite(v) else "not landed"
              for v in (stats["landing_p50"], stats["landing_p95"], stats["landing_max"])),
            stats["failed"], stats["not_landed"], stats["saturated"], f"{stats['error_p95_unsaturated']:.2f}"]


#: the per-plant lists of :func:`plant_statistics` (for the plots; sweep.csv has them too)
PER_PLANT = ("errors", "landings")
PLANT_HEADER = ["scheme", "plants", "error p50 [%]", "p95 [%]", "max [%]", "landing p50 [m/s]", "p95",
                "max", "failed", "not landed", "drive at a limit > 0.1 ms", "error p95 of the others [%]"]


def plants_figure(data: dict, n: int):
    """Histograms of the error and the landing over ``n`` plants (``data``: scheme ->
    :func:`plant_statistics`), the counts of plants on whole-number ticks."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for scheme, st in data.items():
        e = np.array([x for x in st["errors"] if x is not None])
        v = np.array([x for x in st["landings"] if x is not None])
        axes[0].hist(np.minimum(e, 10.0), bins=30, alpha=0.6, label=scheme)
        axes[1].hist(np.minimum(v, 1.0), bins=30, alpha=0.6, label=scheme)
    axes[0].set_xlabel("max position error [% of the lift] (beyond 10: at 10)")
    axes[1].set_xlabel("seating velocity [m/s] (beyond 1: at 1)")
    for ax in axes:
        ax.set_ylabel("plants")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))     # a count of plants is whole
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{n} plants, every parameter drawn from its range at once; controller at its defaults")
    fig.tight_layout()
    return fig


def _plot_plants(data: dict, n: int, path: Path) -> Path:
    fig = plants_figure(data, n)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _monte_carlo(fmu_dir, out: Path, n: int, workers: int) -> tuple[str, dict]:
    from camless_fmu.studies.sweep import run_points

    plants = draw_plants(n)
    data, rows = {}, []
    for scheme in ("gauss-seidel", "jacobi"):
        res = run_points(plants, raw_dir(out, f"montecarlo-{scheme}"), fmu_dir, workers=workers, progress=False,
                         scheme=scheme)
        data[scheme] = plant_statistics(plants, res)
        rows.append(_plant_row(scheme, data[scheme]))
    _plot_plants(data, n, out / "robustness_montecarlo.png")
    return _table(PLANT_HEADER, rows), data


def run_monte_carlo(n: int, out, fmu_dir=None, workers: int = 2, scheduler: str | None = None,
                    scheme: str = "gauss-seidel", seed: int = 2026, resume: bool = False,
                    progress: bool = True, **kw) -> dict:
    """``n`` plants of :func:`draw_plants` (the robustness report's distribution) in one scheme on
    Dask (``camless-fmu montecarlo``): the table and ``points.jsonl`` of the sweep in ``out``
    (``resume``: go on with a stopped run), ``montecarlo.json`` (:func:`plant_statistics`, the
    throughput) and ``montecarlo.png``; returns the statistics, the throughput and the rows of
    the plants that failed (``failed_rows``, each with its index ``plant``). When every plant failed there are no statistics
    (and no plot): the summary holds the failures only."""
    from camless_fmu.studies.checks import Declaration, check_value
    from camless_fmu.studies.sweep import run_points

    n = check_value(Declaration("plants", "Integer", "", 1, None), n)
    out = Path(out)
    plants = draw_plants(n, seed=seed)
    rows = run_points(plants, out, fmu_dir, workers=workers, scheduler=scheduler, progress=progress,
                      resume=resume, scheme=scheme, **kw)
    failed_rows = [dict(r, plant=i) for i, r in enumerate(rows) if r.get("status") != "complete"]
    summary = dict(plants=n, seed=seed, scheme=scheme, throughput=run_points.last_throughput, failed=len(failed_rows),
                   failed_rows=failed_rows)
    if len(failed_rows) < n:
        stats = plant_statistics(plants, rows)
        summary.update(table=_table(PLANT_HEADER, [_plant_row(scheme, stats)]), **stats)
        _plot_plants({scheme: stats}, n, out / "montecarlo.png")
    # the statistics; the figures of each plant are the rows of sweep.csv
    (out / "montecarlo.json").write_text(json.dumps({k: v for k, v in summary.items() if k not in PER_PLANT},
                                                    indent=2, default=str))
    return summary


def _cycle_to_cycle(fmu_dir) -> tuple[str, dict]:
    sc0 = load_scenario(SCENARIO_DIR / "gas-variation-8000rpm.toml")
    data, rows = {}, []
    for host, scheme, engine in HOSTS[:2] + HOSTS[3:]:
        out = run_scenario(dataclasses.replace(sc0, scheme=scheme), fmu_dir=fmu_dir, write=False, engine=engine)
        per = cycle_metrics(out.result, 120.0 / 8000.0)
        worst = max(range(len(per)), key=lambda i: per[i]["max_position_error_rel"])
        worst_land = max(p["seating_velocity"] or 0.0 for p in per)
        data[host] = dict(cycles=per, worst_cycle=worst)
        rows.append([host, len(per), f"{100 * per[worst]['max_position_error_rel']:.2f} (cycle {worst + 1})",
                     f"{worst_land:.3f}", "yes" if all(p["landed"] for p in per) else "NO"])
    text = _table(["host", "cycles", "worst cycle error [%]", "worst landing [m/s]", "every cycle landed"], rows)
    return text, data


def _table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _plot_sweep(data: dict, out: Path):
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for key, pts in data.items():
        f = [100 * (p["factor"] - 1) for p in pts] + [0.0]
        for j, scheme in enumerate(("gs", "jacobi")):
            e = [100 * p[scheme].get("max_position_error_rel", np.nan) for p in pts]
            v = [p[scheme].get("seating_velocity") or np.nan for p in pts]
            order = np.argsort(f[:-1])
            axes[0, j].plot(np.array(f[:-1])[order], np.array(e)[order], "o-", ms=3, label=key)
            axes[1, j].plot(np.array(f[:-1])[order], np.array(v)[order], "o-", ms=3, label=key)
    for j, title in enumerate(("Gauss-Seidel", "Jacobi")):
        axes[0, j].set_title(title)
        axes[0, j].axhline(1.0, color="k", lw=0.8, ls="--")
        axes[1, j].axhline(0.15, color="k", lw=0.8, ls="--")
        axes[1, j].set_xlabel("plant parameter change [%]")
        for i in range(2):
            axes[i, j].grid(alpha=0.3)
    axes[0, 0].set_ylabel("max position error [% of the lift]")
    axes[1, 0].set_ylabel("seating velocity [m/s]")
    axes[0, 1].legend(fontsize=6, ncol=2)
    fig.suptitle("One plant parameter at a time, controller at its defaults (8000 rpm, 20 µs)")
    fig.tight_layout()
    fig.savefig(out / "robustness_sweep.png", dpi=100)
    plt.close(fig)


def report_robustness(out: Path, fmu_dir, n_plants: int = 200, workers: int = 2) -> str:
    out = Path(out)
    acc_text, acc = _acceptance(fmu_dir)
    sweep_text, sweep = _sweep(fmu_dir)
    _plot_sweep(sweep, out)
    mc_text, mc = _monte_carlo(fmu_dir, out, n_plants, workers)
    c2c_text, c2c = _cycle_to_cycle(fmu_dir)
    (out / "robustness.json").write_text(json.dumps(dict(acceptance=acc, sweep=sweep, monte_carlo=mc,
                                                         cycle_to_cycle=c2c), indent=2, default=float))
    return ("8000 rpm, 20 us, controller at its defaults (gas-force model off, disturbance observer "
            "on), one plant FMU parameter changed at a time through the plant's own parameters. "
            "Cells: max position error [% of the lift] / seating velocity [m/s].\n\n"
            "### Acceptance cases in four hosts\n\n" + acc_text +
            "\n### Every parameter over its range\n\n" + sweep_text +
            "\n![sweep](robustness_sweep.png)\n\n"
            f"### Monte-Carlo: {n_plants} plants, every parameter drawn at once (Dask, {workers} workers)\n\n"
            + mc_text + "\n![Monte-Carlo](robustness_montecarlo.png)\n\n"
            "### Cycle to cycle: 20 cycles, gas force peak drawn per cycle within +-30 %\n\n" + c2c_text)
