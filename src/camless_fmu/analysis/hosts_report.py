"""The closed-loop figures in every host (``camless-fmu report hosts``), wired as a user wires
them: the twelve physical connections (the system has no others).

Each row is what ``camless-fmu run SCENARIO [--engine E] --cycles 2 [--set ...]`` gives (the worst
of two cycles): the default controller in this master (Gauss-Seidel controller first, lift
first with and without ``reference_lead``, plant first, Jacobi), in OSP libcosim, in Renault's
FMU Container, in ``fmpy.ssp.simulate_ssp`` and in Vico/ecos; the paper's law as printed in
every one of them; the PID-PID cascade; three cycles at each speed from 5000 to 8000 rpm.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from camless_fmu.studies.metrics import cycle_metrics
from camless_fmu.studies.runner import run_scenario
from camless_fmu.studies.scenario import SCENARIO_DIR, load_scenario

__all__ = ["report_hosts", "HOST_ROWS"]

#: (label, scenario, engine, parameter overrides)
_HOSTS = [
    ("this master, Gauss-Seidel, controller first", "exhaust-8000rpm", "master", {}),
    ("this master, Gauss-Seidel, lift profile first (a generic host's order)", "gs-source-first-8000rpm", "master", {}),
    ("this master, Gauss-Seidel, lift profile first, reference_lead = 1", "gs-source-first-8000rpm", "master",
     {"controller.reference_lead": 1.0}),
    ("this master, Gauss-Seidel, plant first", "gs-plant-first-8000rpm", "master", {}),
    ("this master, Jacobi", "jacobi-8000rpm", "master", {}),
    ("OSP libcosim (fixed step, Jacobi)", "exhaust-8000rpm", "libcosim", {}),
    ("Renault's FMU Container, parallel mode (a compiled C host)", "exhaust-8000rpm", "fmu-container", {}),
    ("fmpy.ssp.simulate_ssp (Jacobi, connections at 0 in the first step)", "exhaust-8000rpm", "ssp", {}),
    ("Vico/ecos (fixed step, Jacobi)", "exhaust-8000rpm", "ecos", {}),
]
HOST_ROWS = ([(label, sc, eng, over) for label, sc, eng, over in _HOSTS]
             + [(f"the paper's law: {label}", sc, eng, dict(over, **{"controller.paper_law": True}))
                for label, sc, eng, over in _HOSTS if "reference_lead" not in label]
             + [("PID-PID cascade, this master, Gauss-Seidel", "pid-8000rpm", "master", {}),
                ("PID-PID cascade, this master, Jacobi", "pid-8000rpm", "master:jacobi", {})])


def _cell(m: dict) -> str:
    if m.get("max_position_error_rel") is None:
        return m.get("failed", "failed")
    land = f"{m['seating_velocity']:.3f} m/s" if m.get("landed") else "not landed"
    return f"{100 * m['max_position_error_rel']:.2f} %, {land}"


def _worst(res, rpm: float) -> dict:
    """The worst of the run's cycles (error, landing; a cycle not landed makes it not landed)."""
    cyc = cycle_metrics(res, 120.0 / rpm)
    landed = bool(cyc) and all(c["landed"] for c in cyc)
    return dict(max_position_error_rel=max(c["max_position_error_rel"] for c in cyc), landed=landed,
                seating_velocity=max(c["seating_velocity"] for c in cyc) if landed else None,
                cycles=[dict(error=c["max_position_error_rel"], landing=c["seating_velocity"]) for c in cyc])


def _command(scenario: str, engine: str, overrides: dict) -> str:
    cmd = f"camless-fmu run {scenario} --cycles 2"
    if engine.startswith("master:"):
        cmd += f" --scheme {engine.split(':')[1]}"
    elif engine != "master":
        cmd += f" --engine {engine}"
    return cmd + "".join(f" --set {k}={v:g}" if isinstance(v, float) else f" --set {k}={int(v)}"
                         for k, v in overrides.items())


def report_hosts(out: Path, fmu_dir) -> str:
    rows, data = [], {}
    for label, scenario, engine, over in HOST_ROWS:
        sc = dataclasses.replace(load_scenario(SCENARIO_DIR / f"{scenario}.toml"), cycles=2.0)
        eng = engine
        if engine.startswith("master:"):
            sc, eng = dataclasses.replace(sc, scheme=engine.split(":")[1]), "master"
        cells = []
        for rpm in (8000.0, 7000.0):
            try:
                res = run_scenario(sc, fmu_dir=fmu_dir, write=False, overrides=dict(over, **{"lift.rpm": rpm}),
                                   engine=eng).result
                m = _worst(res, rpm) if res.status == "complete" else dict(failed=res.status)
            except Exception as e:  # noqa: BLE001 - a host that cannot run is a row, not the end
                m = dict(failed=f"{type(e).__name__}: {e}"[:80])
            data.setdefault(label, {})[str(rpm)] = m
            cells.append(_cell(m))
        rows.append([label, f"`{_command(scenario, engine, over)}`"] + cells)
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
    return ("The twelve physical connections, default parameters, two engine cycles (the worse one), "
            "20 us, 700 N; the error is the largest distance to the profile during the event, in % of "
            "the 8 mm lift.\n\n" + "\n".join(table) +
            "\n\nThree cycles at each of 5000, 6000, 7000 and 8000 rpm (`camless-fmu run three-cycles-8000rpm "
            "--set lift.rpm=...`), every cycle:\n\n" + "\n".join(cyc) + "\n")
