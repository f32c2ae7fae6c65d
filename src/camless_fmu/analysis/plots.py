"""PNG plots of a run: positions and velocities as in the paper's Figs. 10-12, voltages, servo
position, forces and the tracking error. Engineering units on the axes (mm, ms, um)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plot_result", "PLOT_SPECS"]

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
