"""What the reports share: the lift, the landing cell, a markdown table, the default system with
parameters set by ``component__name``, the figure of one event."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from camless_fmu.cosim.system import default_system  # noqa: E402

__all__ = ["LIFT", "PAPER_LAW", "landing_text", "md_table", "system_with", "fig_event"]

LIFT = 8e-3

#: the controller as the paper prints it: every addition of this project off (docs/model.md)
PAPER_LAW = dict(paper_law=True)



def landing_text(m: dict) -> str:
    """The seating velocity [m/s], or 'not landed (x um)' for a valve left open."""
    if not m.get("landed", True):
        return f"not landed ({m.get('residual_lift', float('nan')) * 1e6:.0f} um)"
    return f"{m['seating_velocity']:.3f}"


def md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def system_with(fmu_dir, controller="CascadeController", **params):
    s = default_system(fmu_dir, controller=controller)
    for key, value in params.items():
        comp, name = key.split("__", 1)
        s.component(comp).parameters[name.replace("__", ".")] = value
    return s


def fig_event(res, title, path):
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
    ax[2].set_ylabel("position error [µm]")
    ax[2].set_xlabel("time [ms]")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend()
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
