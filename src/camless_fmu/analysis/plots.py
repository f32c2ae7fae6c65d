"""PNG plots of a run: positions and velocities as in the paper's Figs. 10-12, voltages, servo
position, forces and the tracking error; of a sweep: the error against each swept quantity; of a
check of an import: each signal against its reference band.

Engineering units on the axes (mm, ms, µm), each axis labelled with its unit, tick labels as
plain numbers. Each ``plot_*`` function writes PNGs from the figures a ``*_figure(s)`` function
draws (which the tests and the Python API read).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter, NullFormatter  # noqa: E402

__all__ = ["plot_result", "plot_sweep", "plot_import_check", "PLOT_SPECS", "result_figure", "sweep_figures",
           "import_check_figure"]

# name -> (title, y label, [(signal, scale, label)])
PLOT_SPECS = {
    "position": ("Valve position", "lift [mm]", [("lift.x_v_ref", 1e3, "desired"), ("hydraulic.x_v", 1e3, "obtained")]),
    "velocity": ("Valve velocity", "velocity [m/s]", [("lift.v_v_ref", 1.0, "desired"), ("hydraulic.v_v", 1.0, "obtained")]),
    "voltage": ("Piezo voltages", "voltage [V]", [("controller.V_in", 1.0, "V_in (drive)"), ("piezo.V_z", 1.0, "V_z (P-layer)")]),
    "servo": ("Servo piston", "position [mm]", [("controller.x_sk_ref", 1e3, "demanded"), ("servo.x_sk", 1e3, "obtained")]),
    "forces": ("Gas force on the valve and force reaching the piezo", "force [N]",
               [("hydraulic.F_gas", 1.0, "gas force on the valve"), ("servo.F_load", 1.0, "hydraulic force at the piezo (W F_sk)")]),
    "error": ("Tracking error", "desired - obtained [µm]", [("__error__", 1e6, "position error")]),
}


def _series(res, name):
    s = res.signals
    if name == "__error__":
        if "lift.x_v_ref" in s and "hydraulic.x_v" in s:
            return s["lift.x_v_ref"] - s["hydraulic.x_v"]
        return None
    return s.get(name)


def _draw(ax, res, name: str):
    """Plot ``name`` of :data:`PLOT_SPECS` of ``res`` into ``ax`` (time in ms)."""
    _, ylabel, lines = PLOT_SPECS[name]
    t = res.time * 1e3
    drawn = False
    for sig, scale, label in lines:
        y = _series(res, sig)
        if y is not None:
            ax.plot(t, y * scale, label=label, lw=1.2)
            drawn = True
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if drawn:
        ax.legend(loc="best", fontsize=8)


def result_figure(res, plots=None, title=""):
    """The overview of a run: the plots ``plots`` (names of :data:`PLOT_SPECS`, default all)
    one above the other over the time [ms]."""
    chosen = [p for p in (plots or PLOT_SPECS) if p in PLOT_SPECS]
    fig, axes = plt.subplots(len(chosen), 1, figsize=(9, 2.4 * len(chosen) + 0.6), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], chosen):
        _draw(ax, res, name)
        ax.set_title(PLOT_SPECS[name][0], fontsize=9)
    axes[-1, 0].set_xlabel("time [ms]")
    fig.suptitle(title + ("" if res.status == "complete" else f" (INCOMPLETE: {res.status})"))
    fig.tight_layout()
    return fig


def plot_result(folder, res, plots, title=""):
    """Write one PNG per plot and ``overview.png`` (:func:`result_figure`) with all of them;
    returns the paths."""
    folder = Path(folder)
    paths = []
    chosen = [p for p in plots if p in PLOT_SPECS]
    for name in chosen:
        fig, ax = plt.subplots(figsize=(8, 3.6))
        _draw(ax, res, name)
        ptitle = PLOT_SPECS[name][0]
        ax.set_title(f"{title}: {ptitle}" if title else ptitle)
        ax.set_xlabel("time [ms]")
        if res.status != "complete":
            ax.text(0.01, 0.02, f"INCOMPLETE ({res.status})", transform=ax.transAxes, color="red")
        fig.tight_layout()
        p = folder / f"{name}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    fig = result_figure(res, chosen, title)
    p = folder / "overview.png"
    fig.savefig(p, dpi=90)
    plt.close(fig)
    paths.append(p)
    return paths


def _plain_ticks(ax, axis: str, log: bool):
    """Tick labels of ``axis`` ('x' or 'y') as plain numbers (a log axis over less than a decade
    otherwise labels its minor ticks ``2.4×10¹``), without an offset."""
    a = ax.xaxis if axis == "x" else ax.yaxis
    if log:
        a.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        a.set_minor_formatter(NullFormatter())
    else:
        ax.ticklabel_format(axis=axis, style="plain", useOffset=False)


def _spans_decades(values) -> bool:
    """Whether positive ``values`` span more than a factor of 20 (a log axis then)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    return len(v) > 1 and v.min() > 0 and v.max() / v.min() > 20


def _label(key: str, unit: str | None) -> str:
    return f"{key} [{unit}]" if unit else key


def sweep_figures(rows, keys, units: dict | None = None) -> dict:
    """``{key: Figure}``: the maximum position error [µm] against each swept key (its unit from
    ``units``), a line per combination of the other keys, failed points as red crosses."""
    units = units or {}
    figures = {}
    for key in keys:
        others = [k for k in keys if k != key]
        fig, ax = plt.subplots(figsize=(7, 4.2))
        groups = {}
        for r in rows:
            if key not in r:
                continue
            groups.setdefault(tuple(r.get(k) for k in others), []).append(r)
        errors = []
        for g, rs in groups.items():
            rs = sorted(rs, key=lambda r: r[key])
            x = np.array([r[key] for r in rs], dtype=float)
            y = np.array([np.nan if r.get("max_position_error") is None else r["max_position_error"] for r in rs])
            errors += list(y[np.isfinite(y)] * 1e6)
            label = ", ".join((f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}")
                              + (f" {units[k]}" if units.get(k) else "") for k, v in zip(others, g))
            ax.plot(x, y * 1e6, "o-", label=label or None)
            bad = ~np.isfinite(y)
            if bad.any():
                ax.plot(x[bad], np.full(bad.sum(), np.nanmax(y[~bad]) * 1e6 if (~bad).any() else 1.0), "rx",
                        label="failed")
        xs = [float(r[key]) for r in rows if key in r]
        xlog = len(set(xs)) > 2 and _spans_decades(xs)
        ylog = _spans_decades(errors)
        if xlog:
            ax.set_xscale("log")
        if ylog:
            ax.set_yscale("log")
        _plain_ticks(ax, "x", xlog)
        _plain_ticks(ax, "y", ylog)
        ax.set_xlabel(_label(key, units.get(key)))
        ax.set_ylabel("max position error [µm]")
        ax.grid(True, which="both", alpha=0.3)
        if len(groups) > 1 or any(line.get_label() == "failed" for line in ax.get_lines()):
            ax.legend(fontsize=7)
        fig.tight_layout()
        figures[key] = fig
    return figures


def plot_sweep(rows, keys, out, units: dict | None = None) -> list:
    """One PNG per swept key (``error_vs_<key>.png`` in ``out``) of :func:`sweep_figures`
    (``rows`` of :func:`camless_fmu.studies.sweep.run_sweep`; ``units``: the unit of each key,
    by default those ``sweep.json`` in ``out`` records); returns the paths."""
    out = Path(out)
    if units is None and (out / "sweep.json").exists():
        import json

        units = json.loads((out / "sweep.json").read_text()).get("units")
    paths = []
    for key, fig in sweep_figures(rows, keys, units).items():
        p = out / f"error_vs_{key.replace('.', '_')}.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        paths.append(p)
    return paths


def import_check_figure(model, result, checks, kits="kits", rel_tol=1e-3):
    """The figure of :func:`plot_import_check`: each checked signal of a kit, its unit on the
    y axis (from the FMU's spec)."""
    from camless_fmu.analysis.kits import kit_dir, read_csv
    from camless_fmu.fmi.registry import SPECS

    units = {p.name: p.unit for p in SPECS[model].outputs} if model in SPECS else {}
    ref = read_csv(kit_dir(kits, model) / f"{model}_ref.csv")
    res = read_csv(result)
    t = ref.dtype.names[0]
    fig, axes = plt.subplots(len(checks), 1, figsize=(8, 2.2 * len(checks)), sharex=True, squeeze=False)
    for ax, c in zip(axes[:, 0], checks):
        y = ref[c.name]
        w = rel_tol * (np.ptp(y) or abs(y[0]) or 1.0)
        ax.fill_between(ref[t], y - w, y + w, color="0.85", label="band")
        ax.plot(ref[t], y, "k-", lw=1, label="reference")
        if not c.missing:
            ax.plot(res[res.dtype.names[0]], res[c.name], "r--", lw=1, label="result")
        ax.set_ylabel(f"{c.name} [{units[c.name]}]" if units.get(c.name) else f"{c.name} (no unit)")
        ax.set_title(f"{c.name}: {'pass' if c.passed else 'FAIL'}", fontsize=9)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def plot_import_check(model, result, checks, path, kits="kits", rel_tol=1e-3) -> Path:
    """A PNG of each checked signal of a kit (:func:`camless_fmu.analysis.kits.check_import`):
    the reference, its band of ``rel_tol`` of the signal's range and the result; returns ``path``."""
    fig = import_check_figure(model, result, checks, kits, rel_tol)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
