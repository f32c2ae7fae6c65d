"""Generate docs/fmus.md (ports and parameters of every FMU) from the FMU specs.

``python -m camless_fmu.analysis.docgen`` rewrites the file; a test checks the committed file is current,
so the tables cannot drift from the model descriptions.
"""

from __future__ import annotations

import sys
from pathlib import Path

from camless_fmu.fmi.registry import SPECS

__all__ = ["fmu_tables"]


def _num(x):
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    return f"{x:.4g}"


def fmu_tables() -> str:
    out = ["# The FMUs: ports and parameters", "",
           "Generated from the FMU specifications (`python -m camless_fmu.analysis.docgen`); the same tables drive",
           "the model descriptions. Units are SI; dimensionless quantities have none. Outputs after",
           "`fmi2DoStep(t, h)` are the values at `t + h`; no output depends directly on an input while stepping.", ""]
    for name, spec in SPECS.items():
        out += [f"## {name}", "", spec.description + ".", ""]
        ports = [v for v in spec.variables() if v["causality"] in ("input", "output")]
        if ports:
            out += ["| port | causality | unit | description |", "|---|---|---|---|"]
            for v in ports:
                out.append(f"| `{v['name']}` | {v['causality']} | {v['unit']} | {v['description']} |")
            out.append("")
        out += ["| parameter | start | unit | range | description [source] |", "|---|---|---|---|---|"]
        for v in spec.variables():
            if v["causality"] == "parameter":
                rng = f"{_num(v['min'])} .. {_num(v['max'])}"
                desc = v["description"].replace("|", "\\|")
                out.append(f"| `{v['name']}` | {_num(v['start'])} | {v['unit']} | {rng} | {desc} |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/fmus.md")
    target.write_text(fmu_tables())
    print(target)
