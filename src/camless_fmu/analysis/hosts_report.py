"""The closed-loop figures in every host (``camless-fmu report hosts``).

Each row is what ``camless-fmu run SCENARIO [--engine E] [--set lift.rpm=7000]`` prints: the
nominal events at 8000 and 7000 rpm with the default controller in this master (both
Gauss-Seidel orders and Jacobi), in OSP libcosim and in Renault's FMU Container, then the PID-PID
cascade, and three cycles at each speed from 5000 to 8000 rpm.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from camless_fmu.studies.metrics import cycle_metrics
from camless_fmu.studies.runner import run_scenario
from camless_fmu.studies.scenario import SCENARIO_DIR, load_scenario

__all__ = ["report_hosts", "HOST_ROWS"]

#: (label, scenario, engine)
HOST_ROWS = [
    ("this master, Gauss-Seidel, controller first", "exhaust-8000rpm", "master"),
    ("this master, Gauss-Seidel, lift profile first (a generic host's order)", "gs-source-first-8000rpm", "master"),
    ("this master, Jacobi", "jacobi-8000rpm", "master"),
    ("OSP libcosim (fixed step, Jacobi)", "exhaust-8000rpm", "libcosim"),
    ("Renault's FMU Container, parallel mode (a compiled C host)", "exhaust-8000rpm", "fmu-container"),
    ("PID-PID cascade, this master, Gauss-Seidel", "pid-8000rpm", "master"),
    ("PID-PID cascade, this master, Jacobi", "pid-8000rpm", "master:jacobi"),
]


def _cell(m: dict) -> str:
    land = f"{m['seating_velocity']:.3f} m/s" if m.get("landed") else "not landed"
    return f"{100 * m['max_position_error_rel']:.2f} %, {land}"


def _command(scenario: str, engine: str, rpm: float) -> str:
    cmd = f"camless-fmu run {scenario}"
    if engine.startswith("master:"):
        cmd += f" --scheme {engine.split(':')[1]}"
    elif engine != "master":
        cmd += f" --engine {engine}"
    return cmd + (f" --set lift.rpm={rpm:g}" if rpm != 8000.0 else "")


def report_hosts(out: Path, fmu_dir) -> str:
    rows, data = [], {}
    for label, scenario, engine in HOST_ROWS:
        sc = load_scenario(SCENARIO_DIR / f"{scenario}.toml")
        eng = engine
        if engine.startswith("master:"):
            sc, eng = dataclasses.replace(sc, scheme=engine.split(":")[1]), "master"
        cells = []
        for rpm in (8000.0, 7000.0):
            m = run_scenario(sc, fmu_dir=fmu_dir, write=False, overrides={"lift.rpm": rpm}, engine=eng).metrics
            data.setdefault(label, {})[str(rpm)] = m
            cells.append(_cell(m))
        rows.append([label, f"`{_command(scenario, engine, 8000.0)}`"] + cells)
    cyc_rows = []
    three = load_scenario(SCENARIO_DIR / "three-cycles-8000rpm.toml")
    for label, scheme, order in (("Gauss-Seidel, controller first", "gauss-seidel", None),
                                 ("Gauss-Seidel, lift profile first", "gauss-seidel",
                                  ["lift", "controller", "piezo", "servo", "hydraulic"]),
                                 ("Jacobi", "jacobi", None)):
        worst_e, worst_v, landed = 0.0, 0.0, True
        for rpm in (5000.0, 6000.0, 7000.0, 8000.0):
            sc = dataclasses.replace(three, scheme=scheme, order=order)
            res = run_scenario(sc, fmu_dir=fmu_dir, write=False, overrides={"lift.rpm": rpm}).result
            for p in cycle_metrics(res, 120.0 / rpm):
                landed &= bool(p["landed"])
                worst_e = max(worst_e, p["max_position_error_rel"])
                worst_v = max(worst_v, p["seating_velocity"] or 0.0)
        data[f"three cycles, {label}"] = dict(worst_error_rel=worst_e, worst_landing=worst_v, landed=landed)
        cyc_rows.append([label, f"{100 * worst_e:.2f} %", f"{worst_v:.3f} m/s", "yes" if landed else "NO"])
    (out / "hosts.json").write_text(json.dumps(data, indent=2, default=float))
    table = ["| host, scheduling | command | 8000 rpm: error, landing | 7000 rpm: error, landing |",
             "|---|---|---|---|"] + ["| " + " | ".join(r) + " |" for r in rows]
    cyc = ["| scheduling | worst cycle error | worst landing | every cycle landed |", "|---|---|---|---|"]
    cyc += ["| " + " | ".join(r) + " |" for r in cyc_rows]
    return ("Default parameters, one engine cycle, 20 us, 700 N; the error is the largest distance to the "
            "profile during the event, in % of the 8 mm lift.\n\n" + "\n".join(table) +
            "\n\nThree cycles at each of 5000, 6000, 7000 and 8000 rpm (`camless-fmu run three-cycles-8000rpm "
            "--set lift.rpm=...`), every cycle:\n\n" + "\n".join(cyc) + "\n")
