"""PNG plots of a run: positions and velocities as in the paper's Figs. 10-12, voltages, servo
position, forces and the tracking error; and of a sweep: the error against each swept quantity.
Engineering units on the axes (mm, ms, um)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plot_result", "plot_sweep", "PLOT_SPECS"]

# name -> (title, y label, [(signal, scale, label)])
PLOT_SPECS = {
    "position": ("Valve position", "lift [mm]", [("lift.x_v_ref", 1e3, "desired"), ("hydraulic.x_v", 1e3, "obtained")]),
    "velocity": ("Valve velocity", "velocity [m/s]", [("lift.v_v_ref", 1.0, "desired"), ("hydraulic.v_v", 1.0, "obtained")]),
    "voltage": ("Piezo voltages", "voltage [V]", [("controller.V_in", 1.0, "V_in (drive)"), ("piezo.V_z", 1.0, "V_z (P-layer)")]),
    "servo": ("Servo piston", "position [mm]", [("controller.x_sk_ref", 1e3, "demanded"), ("servo.x_sk", 1e3, "obtained")]),
    "forces": ("Gas force on the valve and force reaching the piezo", "force [N]",
               [("hydraulic.F_gas", 1.0, "gas force on the valve"), ("servo.F_load", 1.0, "hydraulic force at the piezo (W F_sk)")]),
    "error": ("Tracking error", "desired - obtained [um]", [("__error__", 1e6, "position error")]),
}


def _series(res, name):
    s = res.signals
    if name == "__error__":
        if "lift.x_v_ref" in s and "hydraulic.x_v" in s:
            return s["lift.x_v_ref"] - s["hydraulic.x_v"]
        return None
    return s.get(name)


def plot_result(folder, res, plots, title=""):
    """Write one PNG per plot and ``overview.png`` with all of them; returns the paths."""
    folder = Path(folder)
    t = res.time * 1e3
    paths = []
    chosen = [p for p in plots if p in PLOT_SPECS]
    fig_all, axes = plt.subplots(len(chosen), 1, figsize=(9, 2.4 * len(chosen) + 0.6), sharex=True, squeeze=False)
    for ax_all, name in zip(axes[:, 0], chosen):
        ptitle, ylabel, lines = PLOT_SPECS[name]
        fig, ax = plt.subplots(figsize=(8, 3.6))
        for target in (ax, ax_all):
            drawn = False
            for sig, scale, label in lines:
                y = _series(res, sig)
                if y is not None:
                    target.plot(t, y * scale, label=label, lw=1.2)
                    drawn = True
            target.set_ylabel(ylabel)
            target.grid(True, alpha=0.3)
            if drawn:
                target.legend(loc="best", fontsize=8)
        ax.set_title(f"{title}: {ptitle}" if title else ptitle)
        ax.set_xlabel("time [ms]")
        if res.status != "complete":
            ax.text(0.01, 0.02, f"INCOMPLETE ({res.status})", transform=ax.transAxes, color="red")
        fig.tight_layout()
        p = folder / f"{name}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
        ax_all.set_title(ptitle, fontsize=9)
    axes[-1, 0].set_xlabel("time [ms]")
    fig_all.suptitle(title + ("" if res.status == "complete" else f" (INCOMPLETE: {res.status})"))
    fig_all.tight_layout()
    p = folder / "overview.png"
    fig_all.savefig(p, dpi=90)
    plt.close(fig_all)
    paths.append(p)
    return paths


def plot_sweep(rows, keys, out) -> list:
    """One PNG per swept key (``error_vs_<key>.png`` in ``out``): the maximum position error
    against that key, a line per combination of the other keys, failed points as red crosses
    (``rows`` of :func:`camless_fmu.studies.sweep.run_sweep`); returns the paths."""
    out = Path(out)
    paths = []
    for key in keys:
        others = [k for k in keys if k != key]
        fig, ax = plt.subplots(figsize=(7, 4.2))
        groups = {}
        for r in rows:
            if key not in r:
                continue
            groups.setdefault(tuple(r.get(k) for k in others), []).append(r)
        for g, rs in groups.items():
            rs = sorted(rs, key=lambda r: r[key])
            x = np.array([r[key] for r in rs], dtype=float)
            y = np.array([np.nan if r.get("max_position_error") is None else r["max_position_error"] for r in rs])
            label = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in zip(others, g))
            ax.plot(x, y * 1e6, "o-", label=label or None)
            bad = ~np.isfinite(y)
            if bad.any():
                ax.plot(x[bad], np.full(bad.sum(), np.nanmax(y[~bad]) * 1e6 if (~bad).any() else 1.0), "rx")
        if len(set(r[key] for r in rows if key in r)) > 2 and min(r[key] for r in rows if key in r) > 0:
            vals = [r[key] for r in rows if key in r]
            if max(vals) / min(vals) > 20:
                ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(key)
        ax.set_ylabel("max position error [um]")
        ax.grid(True, which="both", alpha=0.3)
        if len(groups) > 1:
            ax.legend(fontsize=7)
        fig.tight_layout()
        p = out / f"error_vs_{key.replace('.', '_')}.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        paths.append(p)
    return paths


def plot_import_check(model, result, checks, path, kits="kits", rel_tol=1e-3) -> Path:
    """A PNG of each checked signal of a kit (:func:`camless_fmu.analysis.kits.check_import`):
    the reference, its band of ``rel_tol`` of the signal's range and the result; returns ``path``."""
    from camless_fmu.analysis.kits import kit_dir, read_csv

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
        ax.set_ylabel(c.name)
        ax.set_title(f"{c.name}: {'pass' if c.passed else 'FAIL'}", fontsize=9)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
