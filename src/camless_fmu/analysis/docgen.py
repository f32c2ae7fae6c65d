"""The FMU tables of the documentation, generated from the FMU specs.

``python -m camless_fmu.analysis.docgen [ROOT]`` rewrites ``docs/fmus.md`` (ports and parameters
of every FMU), the table of the FMUs in ``README.md`` and the table of the model's nominal
quantities in ``docs/model.md`` (each between its markers) below ``ROOT`` (default: the current
folder); a test checks that the committed files are what it writes, so the tables cannot drift
from the model descriptions and the parameter records.

Generated text goes between two markers that name the command writing it,
``<!-- begin: COMMAND -->`` and ``<!-- end: COMMAND -->`` (:func:`between_markers`; the reports
and the benchmark write their tables the same way).
"""

from __future__ import annotations

import sys
from pathlib import Path

from camless_fmu.fmi.registry import SPECS

__all__ = ["fmu_tables", "readme_table", "model_quantities", "between_markers", "write_docs", "COMMAND",
           "QUANTITIES"]

#: the command that writes these tables (it names their markers)
COMMAND = "python -m camless_fmu.analysis.docgen"
#: the marker of the table of nominal quantities in docs/model.md
QUANTITIES = f"{COMMAND}: quantities"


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


def model_quantities() -> str:
    """The nominal quantities the model's documentation names, from the parameter records: the
    derived ones with the expression they come from, the others with their source (the records'
    ``P(...)`` metadata; ``docs/fmus.md`` has every parameter)."""
    import math

    from camless_fmu.physics.lift import LiftProfile
    from camless_fmu.physics.params import (ControllerParams, HydraulicParams, LiftProfileParams,
                                            PiezoElectricalParams, ServoValveParams)

    pz, sv, hy, lp, cp = (PiezoElectricalParams(), ServoValveParams(), HydraulicParams(), LiftProfileParams(),
                          ControllerParams())

    def src(rec, name):
        return type(rec).__dataclass_fields__[name].metadata["source"]

    wn = math.sqrt(sv.c_n / sv.a_n)
    T = lp.duration / (6.0 * lp.rpm)
    prof = LiftProfile(lp)
    ts = [lp.opening_angle / (6.0 * lp.rpm) + T * k / 2000 for k in range(2001)]
    ev = [prof.evaluate(t) for t in ts]
    rows = [
        ("free stroke at 150 V, D_x 150 V", pz.D_x * 150.0 * 1e6, "um", src(pz, "D_x")),
        ("hysteresis band, 2 D_x V_h", 2 * pz.D_x * pz.V_h * 1e6, "um", f"V_h: {src(pz, 'V_h')}"),
        ("coupling factor k^2 = D_x D_y K_x / C_z", pz.coupling_k2, "", f"D_y: {src(pz, 'D_y')}"),
        ("creep time constant R_a_high C_a", pz.R_a_high * pz.C_a, "s", f"R_a_high: {src(pz, 'R_a_high')}"),
        ("mechanics natural frequency sqrt(c_n / a_n)", wn / (2 * math.pi), "Hz", "derived"),
        ("mechanics damping ratio b_n / (2 sqrt(a_n c_n))", sv.b_n / (2 * math.sqrt(sv.a_n * sv.c_n)), "", "derived"),
        ("flow gain K_q = C_d w sqrt(p_S / rho)", hy.K_q, "m2/s", f"C_d: {src(hy, 'C_d')}"),
        ("time constants T_H = V_0 / (beta G_p), T_M", f"{hy.T_H:.3g}, {hy.T_M:.3g}", "s",
         f"T_M: {src(hy, 'T_M')}"),
        ("supply pressure p_S", hy.p_S / 1e5, "bar", src(hy, "p_S")),
        ("gas force peak F_gas_peak", hy.F_gas_peak, "N", src(hy, "F_gas_peak")),
        ("valve lift", lp.lift * 1e3, "mm", src(lp, "lift")),
        ("event duration at 8000 rpm, duration / (6 rpm)", T * 1e3, "ms", "derived"),
        ("peak reference velocity", max(abs(e[1]) for e in ev), "m/s", "derived"),
        ("peak reference acceleration, deceleration", f"{max(e[2] for e in ev) / 1e3:.3g}, "
         f"{-min(e[2] for e in ev) / 1e3:.3g}", "km/s2", "derived"),
        ("sampling time Ts", cp.Ts * 1e6, "us", src(cp, "Ts")),
        ("eta, lambda of the outer law; of the inner law", f"{cp.eta_outer:.3g}, {cp.lambda_outer:.3g}; "
         f"{cp.eta_inner:.3g}, {cp.lambda_inner:.3g}", "1/s", "estimate"),
        ("gains applied by Backward Euler, eta / (1 + eta Ts): outer, inner",
         f"{cp.eta_outer / (1 + cp.eta_outer * cp.Ts):.3g}, {cp.eta_inner / (1 + cp.eta_inner * cp.Ts):.3g}", "1/s",
         "derived"),
    ]
    out = ["| quantity | nominal | unit | from |", "|---|---|---|---|"]
    for name, value, unit, where in rows:
        v = value if isinstance(value, str) else f"{value:.3g}"
        out.append(f"| {name} | {v} | {unit} | {where} |")
    return "\n".join(out)


def write_docs(root=".") -> list[Path]:
    """Write ``docs/fmus.md``, the README's table of the FMUs and the model documentation's table
    of nominal quantities below ``root``; returns the files."""
    root = Path(root)
    fmus, readme, model = root / "docs" / "fmus.md", root / "README.md", root / "docs" / "model.md"
    fmus.write_text(fmu_tables())
    for doc, command, text in ((readme, COMMAND, readme_table()), (model, QUANTITIES, model_quantities())):
        body = between_markers(doc.read_text(), command, text)
        if body is None:
            raise ValueError(f"{doc}: no markers <!-- begin: {command} --> ... <!-- end: {command} -->")
        doc.write_text(body)
    return [fmus, readme, model]


if __name__ == "__main__":
    for path in write_docs(sys.argv[1] if len(sys.argv) > 1 else "."):
        print(path)
