"""The FMU tables of the documentation, generated from the FMU specs.

``python -m camless_fmu.analysis.docgen [ROOT]`` rewrites ``docs/fmus.md`` (ports and parameters
of every FMU) and the table of the FMUs in ``README.md`` (between its markers) below ``ROOT``
(default: the current folder); a test checks that the committed files are what it writes, so
the tables cannot drift from the model descriptions.

Generated text goes between two markers that name the command writing it,
``<!-- begin: COMMAND -->`` and ``<!-- end: COMMAND -->`` (:func:`between_markers`; the reports
and the benchmark write their tables the same way).
"""

from __future__ import annotations

import sys
from pathlib import Path

from camless_fmu.fmi.registry import SPECS

__all__ = ["fmu_tables", "readme_table", "between_markers", "write_docs", "COMMAND"]

#: the command that writes these tables (it names their markers)
COMMAND = "python -m camless_fmu.analysis.docgen"


def between_markers(body: str, command: str, text: str) -> str | None:
    """``body`` with ``text`` between the markers of ``command``, or None when ``body`` does
    not carry both markers."""
    begin, end = f"<!-- begin: {command} -->", f"<!-- end: {command} -->"
    if begin not in body or end not in body:
        return None
    head, rest = body.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{text.strip()}\n{end}{tail}"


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


def _ports(ports) -> str:
    return ", ".join(f"`{p.name}` [{p.unit}]" if p.unit else f"`{p.name}`" for p in ports)


def readme_table() -> str:
    """The table of the FMUs in the README: each FMU's inputs, the outputs that feed an input of
    the same name of another FMU (the coupling), and its other outputs."""
    fed = {name: {p.name for other, s in SPECS.items() if other != name for p in s.inputs} for name in SPECS}
    out = ["| FMU | inputs | outputs to other FMUs | other outputs |", "|---|---|---|---|"]
    seen = {}
    for name, spec in SPECS.items():
        ports = (tuple(spec.inputs), tuple(spec.outputs))
        if ports in seen:
            out.append(f"| `{name}` | same as `{seen[ports]}` | same | same |")
            continue
        seen[ports] = name
        inputs = _ports(spec.inputs) or "none (parameters " + ", ".join(
            f"`{v['name']}`" for v in spec.variables() if v["causality"] == "parameter") + ")"
        coupling = [p for p in spec.outputs if p.name in fed[name]]
        other = [p for p in spec.outputs if p.name not in fed[name]]
        out.append(f"| `{name}` | {inputs} | {_ports(coupling) or 'none'} | {_ports(other) or 'none'} |")
    return "\n".join(out)


def write_docs(root=".") -> list[Path]:
    """Write ``docs/fmus.md`` and the README's table of the FMUs below ``root``; returns the files."""
    root = Path(root)
    fmus, readme = root / "docs" / "fmus.md", root / "README.md"
    fmus.write_text(fmu_tables())
    body = between_markers(readme.read_text(), COMMAND, readme_table())
    if body is None:
        raise ValueError(f"{readme}: no markers <!-- begin: {COMMAND} --> ... <!-- end: {COMMAND} -->")
    readme.write_text(body)
    return [fmus, readme]


if __name__ == "__main__":
    for path in write_docs(sys.argv[1] if len(sys.argv) > 1 else "."):
        print(path)
