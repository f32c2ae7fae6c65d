"""What the reports share: the lift, the paper's law, the raw folder, the landing cell, a markdown
table, the default system with parameters set by ``component__name``."""

from __future__ import annotations

from pathlib import Path

from camless_fmu.cosim.system import default_system

__all__ = ["LIFT", "PAPER_LAW", "RAW", "raw_dir", "landing_text", "md_table", "system_with"]

LIFT = 8e-3

#: the controller as the paper prints it: every addition of this project off (docs/model.md)
PAPER_LAW = dict(paper_law=True)

#: the folder, inside a report's output folder, of the raw points its tables and plots are made
#: from (the sweeps' ``points.jsonl``, every run of a grid or a Monte-Carlo): written by every run
#: of the report, not kept with the documents (``docs/results/raw`` is ignored by git)
RAW = "raw"


def raw_dir(out, *parts) -> Path:
    """The folder ``out/raw/parts...`` (made if missing)."""
    d = Path(out, RAW, *parts)
    d.mkdir(parents=True, exist_ok=True)
    return d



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
