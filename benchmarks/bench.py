"""Cost of the co-simulation: the same system, three engine cycles at 8000 rpm, 20 us.

    python benchmarks/bench.py [--cycles 3] [--repeat 7] [--per-fmu] [--json benchmarks/bench.json] [--docs]
                               [--only NAME,...]

Each case runs in its own process (so that its peak memory is its own) and reports wall time,
microseconds per communication step, real-time factor (simulated / wall time) and peak resident
memory; the last column is the loop time relative to this project's master (Gauss-Seidel), so the
table holds on a noisy machine. Cases:

* ``master-gs``, ``master-jacobi``: camless_fmu.cosim.master.Master on fmpy's FMU2Slave;
* ``monolithic``: the same physics cores in one Python loop, no FMI
  (``camless_fmu.studies.monolithic.simulate_monolithic``, recording every signal at every step);
* ``physics``: the same loop recording nothing but the first and the last sample: the physics
  cores alone, the figure the step-cost issue sets against the floor;
* ``bare-fmi``: the same FMUs stepped by the tightest loop of raw fmi2SetReal/fmi2DoStep/
  fmi2GetReal calls on preallocated arrays, no master logic (what the FMUs themselves cost);
* ``fmpy-ssp``: fmpy.ssp.simulate_ssp on the exported .ssp (Jacobi);
* ``libcosim``: OSP libcosim (libcosimpy) on the same FMUs (fixed-step, Jacobi-like);
* ``floor``: the loop of ``bare-fmi`` over five trivial pythonfmu FMUs with exactly the same
  ports (a flat list of values, a ``do_step`` that does nothing): the cost of the pythonfmu
  boundary itself. The last column reports every case against it, the figure of merit of the
  FMUs' own work (``bare-fmi / floor``).

* ``pure:physics``, ``pure:bare-fmi``: those cases with ``CAMLESS_FMU_PURE=1``, every
  camless_fmu module from its ``.py`` (the compiled step path, ``camless_fmu._compiled``, unused),
  in the host and in the FMUs. Each row records whether its process ran compiled.

``--per-fmu`` adds, for each FMU alone in the same loop (its connected inputs held at their
start values), its cost against its trivial twin.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = ["master-gs", "master-jacobi", "monolithic", "physics", "bare-fmi", "floor", "fmpy-ssp", "libcosim",
         "pure:physics", "pure:bare-fmi"]
#: a case ``pure:<case>`` runs ``<case>`` with ``CAMLESS_FMU_PURE=1``: every camless_fmu module
#: from its .py, the compiled step path (camless_fmu._compiled) unused, in the host and the FMUs
PURE = "pure:"

TRIVIAL = '''from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class {model}(Fmi2Slave):
    """Trivial twin of {model}: the same ports, values in a flat list, a step that does nothing."""

    PORTS = {ports!r}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._v = [0.0] * len(self.PORTS)
        for i, (name, causality) in enumerate(self.PORTS):
            self.register_variable(Real(name, causality=getattr(Fmi2Causality, causality),
                                        getter=lambda i=i: self._v[i], setter=lambda x, i=i: None))

    def get_real(self, vrs):
        v = self._v
        return [v[i] for i in vrs]

    def set_real(self, vrs, values):
        v = self._v
        for i, x in zip(vrs, values):
            v[i] = x

    def do_step(self, current_time, step_size):
        return True
'''


def trivial_fmus(fmu_dir) -> Path:
    """Build (once, into ``<fmu_dir>/floor``) the trivial twins of the five default FMUs."""
    from pythonfmu import FmuBuilder

    from camless_fmu.cosim.system import DEFAULT_COMPONENTS
    from camless_fmu.fmi.registry import SPECS

    dest = Path(fmu_dir) / "floor"
    dest.mkdir(parents=True, exist_ok=True)
    for model in DEFAULT_COMPONENTS.values():
        if (dest / f"{model}.fmu").exists():
            continue
        spec = SPECS[model]
        ports = [(p.name, "input") for p in spec.inputs] + [(p.name, "output") for p in spec.outputs]
        with tempfile.TemporaryDirectory() as tmp:
            script = Path(tmp) / f"{model}.py"
            script.write_text(TRIVIAL.format(model=model, ports=ports))
            FmuBuilder.build_FMU(script, dest=dest)
    return dest
H = 20e-6


def _case(name, cycles, fmu_dir):
    from camless_fmu.cosim.system import default_system, write_ssp

    stop = round(cycles * 0.015 / H) * H
    n = int(round(stop / H))
    system = default_system(fmu_dir)
    conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections]
    if name.startswith("master"):
        from camless_fmu.cosim.master import Master

        m = Master.from_system(system, scheme="gauss-seidel" if name == "master-gs" else "jacobi")
        t0 = time.perf_counter()
        r = m.run(stop, record=["hydraulic.x_v"])
        return time.perf_counter() - t0, n, r.loop_time
    if name in ("monolithic", "physics"):
        from camless_fmu.studies.monolithic import simulate_monolithic

        t0 = time.perf_counter()
        simulate_monolithic(stop_time=stop, record_every=None if name == "monolithic" else n)
        w = time.perf_counter() - t0
        return w, n, w
    if name == "bare-fmi":
        return _bare(system, conns, n)
    if name == "floor":
        floor = default_system(trivial_fmus(fmu_dir))
        return _bare(floor, conns, n)
    if name.startswith("one:") or name.startswith("floor:"):
        kind, comp = name.split(":")
        src = default_system(trivial_fmus(fmu_dir) if kind == "floor" else fmu_dir)
        alone = type(src)(src.name, [c for c in src.components if c.name == comp], [])
        return _bare(alone, [], n)
    if name == "fmpy-ssp":
        from fmpy.ssp.simulation import simulate_ssp

        ssp = write_ssp(system, Path(tempfile.mkdtemp()) / "a.ssp")
        t0 = time.perf_counter()
        simulate_ssp(str(ssp), stop_time=stop - 0.5 * H, step_size=H)
        return time.perf_counter() - t0, n, None
    if name == "libcosim":
        from camless_fmu.studies.hosts import run_libcosim

        t0 = time.perf_counter()
        r = run_libcosim(system, stop, record=["hydraulic.x_v"])
        return time.perf_counter() - t0, n, r.wall_time
    raise ValueError(name)


def _bare(system, conns, n):
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

    from camless_fmu.cosim.slaves import extracted

    t_setup = time.perf_counter()
    order = [c.name for c in system.components]
    fmus, md = {}, {}
    for c in system.components:
        md[c.name] = read_model_description(c.source)
        f = FMU2Slave(guid=md[c.name].guid, unzipDirectory=extracted(c.source),
                      modelIdentifier=md[c.name].coSimulation.modelIdentifier, instanceName=c.name)
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        fmus[c.name] = f
    vr = {c: {v.name: v.valueReference for v in md[c].modelVariables} for c in order}
    outs = {c: [src_o for (src, src_o, dst, dst_i) in conns if src == c] for c in order}
    outs = {c: list(dict.fromkeys(v)) for c, v in outs.items()}
    ins = {c: [(src, outs[src].index(o), i) for (src, o, dst, i) in conns if dst == c] for c in order}
    arr = {}
    for c in order:
        f = fmus[c]._functions
        ni, no = len(ins[c]), len(outs[c])
        arr[c] = (f["fmi2SetReal"], f["fmi2DoStep"], f["fmi2GetReal"], fmus[c].component,
                  (fmi2ValueReference * ni)(*[vr[c][i] for _, _, i in ins[c]]), (fmi2Real * ni)(), ni,
                  (fmi2ValueReference * no)(*[vr[c][o] for o in outs[c]]), (fmi2Real * no)(), no,
                  [(s, j) for s, j, _ in ins[c]])
    t0 = time.perf_counter()
    for k in range(n):
        t = k * H
        for c in order:
            set_, step, get, comp, ivr, ival, ni, ovr, oval, no, src = arr[c]
            if ni:
                for j, (s, m) in enumerate(src):
                    ival[j] = arr[s][8][m]
                set_(comp, ivr, ni, ival)
            step(comp, t, H, 1)
            if no:
                get(comp, ovr, no, oval)
    loop = time.perf_counter() - t0
    for f in fmus.values():
        f.terminate()
        f.freeInstance()
    return time.perf_counter() - t_setup, n, loop


def _child(name, cycles, fmu_dir):
    wall, n, loop = _case(name, cycles, fmu_dir)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    from camless_fmu._compiled import compiled_modules

    compiled = all(compiled_modules().values())   # the step path of this process (and its FMUs)
    print(json.dumps(dict(case=name, wall=wall, loop=loop, steps=n, peak_rss=peak, compiled=compiled)), flush=True)


def _run_once(c, a):
    # a temporary folder of the child's own, removed after it (fmpy.ssp.simulate_ssp leaves the
    # FMUs it unpacks behind)
    with tempfile.TemporaryDirectory(prefix="camless-bench-") as tmp:
        env = dict(os.environ, TMPDIR=tmp)
        env.pop("CAMLESS_FMU_PURE", None)
        if c.startswith(PURE):
            env["CAMLESS_FMU_PURE"] = "1"
        p = subprocess.run([sys.executable, __file__, "--child", c.removeprefix(PURE), "--cycles", str(a.cycles),
                            "--fmus", a.fmus], capture_output=True, text=True, env=env)
    line = [x for x in p.stdout.splitlines() if x.startswith("{")]
    if p.returncode != 0 or not line:
        return dict(case=c, error=(p.stderr.strip().splitlines() or ["failed"])[-1])
    r = json.loads(line[-1])
    r["case"] = c
    t = r["loop"] if r.get("loop") else r["wall"]
    r.update(us_per_step=1e6 * t / r["steps"], rtf=r["steps"] * H / t)
    return r


def _run_cases(cases, a):
    """Each case ``--repeat`` times, the cases interleaved (a slow spell of a shared machine
    then falls on all of them); the fastest run of each is kept (the least disturbed), with
    the spread of the runs."""
    runs = {c: [] for c in cases}
    for _ in range(max(a.repeat, 1)):
        for c in cases:
            runs[c].append(_run_once(c, a))
    rows = []
    for c in cases:
        good = [r for r in runs[c] if "error" not in r]
        if not good:
            rows.append(runs[c][0])
            continue
        best = min(good, key=lambda r: r["us_per_step"])
        best["runs"] = len(good)
        best["us_per_step_median"] = sorted(r["us_per_step"] for r in good)[len(good) // 2]
        rows.append(best)
    return rows


README_LABELS = [("master-gs", "this master, Gauss-Seidel"), ("master-jacobi", "this master, Jacobi"),
                 ("monolithic", "monolithic (same cores, no FMI, every signal recorded)"),
                 ("physics", "the physics cores alone (same loop, nothing recorded)"),
                 ("bare-fmi", "bare FMI loop (raw fmi2 calls)"),
                 ("floor", "five trivial pythonfmu FMUs (the pythonfmu floor)"),
                 ("fmpy-ssp", "`fmpy.ssp.simulate_ssp`"), ("libcosim", "libcosim"),
                 ("pure:physics", "the physics cores alone, Python modules (`CAMLESS_FMU_PURE=1`)"),
                 ("pure:bare-fmi", "bare FMI loop, Python modules (`CAMLESS_FMU_PURE=1`)")]


def _tables(rows) -> tuple[str, str]:
    """(docs/development.md's table, docs/performance.md's tables) of a run's rows."""
    by = {r["case"]: r for r in rows if "us_per_step" in r}
    ref, floor = by["master-gs"]["us_per_step"], by["floor"]["us_per_step"]
    readme = ["| case | µs per step | real-time factor | peak memory [MB] | time / this master | time / floor |",
              "|---|---|---|---|---|---|"]
    perf = ["| case | total [s] | loop [s] | µs/step (loop) | real-time factor (loop) | peak memory [MB] | "
            "loop / master-gs | loop / floor |", "|---|---|---|---|---|---|---|---|"]
    for case, label in README_LABELS:
        r = by.get(case)
        if r is None:
            continue
        us = r["us_per_step"]
        readme.append(f"| {label} | {us:.1f} | {r['rtf']:.3f} | {r['peak_rss'] / 1e6:.0f} | {us / ref:.2f} | "
                      f"{us / floor:.2f} |")
        loop = f"{r['loop']:.2f}" if r.get("loop") else "(total)"
        perf.append(f"| {case} | {r['wall']:.2f} | {loop} | {us:.1f} | {r['rtf']:.3f} | {r['peak_rss'] / 1e6:.0f} | "
                    f"{us / ref:.2f} | {us / floor:.2f} |")
    from camless_fmu.cosim.system import DEFAULT_COMPONENTS

    per = [f"| {model} | {by[f'one:{c}']['us_per_step']:.1f} | {by[f'floor:{c}']['us_per_step']:.1f} | "
           f"{by[f'one:{c}']['us_per_step'] / by[f'floor:{c}']['us_per_step']:.2f} |"
           for c, model in DEFAULT_COMPONENTS.items() if f"one:{c}" in by and f"floor:{c}" in by]
    if per:
        perf += ["", "| FMU alone (inputs at their start values) | us/step | trivial twin us/step | ratio |",
                 "|---|---|---|---|", *per]
    summary = (f"The five FMUs cost {by['bare-fmi']['us_per_step'] / floor:.2f}× the floor, the physics alone "
               f"{by['physics']['us_per_step'] / floor:.2f}× (the monolithic loop with every signal recorded "
               f"{by['monolithic']['us_per_step'] / floor:.2f}×), the master "
               f"{ref / by['bare-fmi']['us_per_step']:.2f}× the bare FMI loop.") if "physics" in by else ""
    if summary and "pure:bare-fmi" in by and "pure:physics" in by:
        summary += (f" With the Python modules alone (`CAMLESS_FMU_PURE=1`): the five FMUs "
                    f"{by['pure:bare-fmi']['us_per_step'] / floor:.2f}× the floor, the physics "
                    f"{by['pure:physics']['us_per_step'] / floor:.2f}×.")
    if summary and not all(r.get("compiled", False) for c, r in by.items() if not c.startswith(PURE)):
        summary += " (This run did not have the compiled step path: see camless_fmu._compiled.)"
    return "\n".join(readme) + "\n\n" + summary, "\n".join(perf) + "\n\n" + summary


def quotes(rows) -> dict:
    """The sentences of the documents that quote the run (between ``<!-- begin: python
    benchmarks/bench.py --docs: NAME -->`` and the matching end marker), by name."""
    by = {r["case"]: r for r in rows if "us_per_step" in r}
    gs, bare = by["master-gs"], by["bare-fmi"]
    return {"step": (f"* a communication step of the five-FMU actuator costs {gs['us_per_step']:.1f} µs in this "
                     f"master (Gauss-Seidel) and {bare['us_per_step']:.1f} µs in a bare loop of raw FMI calls "
                     f"([performance.md](performance.md), `benchmarks/bench.json`): the co-simulation runs at "
                     f"{gs['rtf']:.2f} of real time;")}


def _splice_docs(rows):
    """Write the run's tables into docs/development.md and docs/performance.md between their
    markers, and the sentences quoting it into docs/import-guide.md."""
    from camless_fmu.analysis.docgen import between_markers

    root = Path(__file__).resolve().parents[1]
    readme, perf = _tables(rows)
    command = "python benchmarks/bench.py --docs"
    parts = [(root / "docs" / "development.md", command, readme), (root / "docs" / "performance.md", command, perf)]
    parts += [(root / "docs" / "import-guide.md", f"{command}: {name}", text) for name, text in quotes(rows).items()]
    for doc, marker, text in parts:
        body = between_markers(doc.read_text(), marker, text)
        if body is None:
            raise SystemExit(f"{doc}: no markers <!-- begin: {marker} --> ... <!-- end: {marker} -->")
        doc.write_text(body)
        print(f"wrote the tables into {doc}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=float, default=3.0)
    ap.add_argument("--fmus", default="fmus")
    ap.add_argument("--json")
    ap.add_argument("--only")
    ap.add_argument("--per-fmu", action="store_true")
    ap.add_argument("--repeat", type=int, default=7, help="runs per case (the fastest is reported)")
    ap.add_argument("--docs", action="store_true", help="write the tables into docs/development.md and docs/performance.md")
    ap.add_argument("--child")
    a = ap.parse_args()
    if a.child:
        return _child(a.child, a.cycles, a.fmus)
    from camless_fmu.fmi.build import ensure_fmus

    ensure_fmus(a.fmus)
    trivial_fmus(a.fmus)
    rows = _run_cases(a.only.split(",") if a.only else CASES, a)
    by = {r["case"]: r for r in rows if "error" not in r}
    ref, floor = by.get("master-gs", {}).get("us_per_step"), by.get("floor", {}).get("us_per_step")
    print(f"{a.cycles:g} engine cycles at 8000 rpm, communication step 20 us, one core; 'loop' is the stepping "
          f"loop alone, 'total' includes loading and initializing the FMUs; fastest of {a.repeat} runs per case "
          "(the cases interleaved)")
    print("| case | total [s] | loop [s] | us/step (loop) | real-time factor (loop) | peak memory [MB] | "
          "loop / master-gs | loop / floor |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| {r['case']} | failed: {r['error']} | | | | | | |")
            continue
        r.update(ratio=r["us_per_step"] / ref if ref else None, ratio_floor=r["us_per_step"] / floor if floor else None)
        loop = f"{r['loop']:.2f}" if r.get("loop") else "(total)"
        f = lambda x: f"{x:.2f}" if x else ""  # noqa: E731
        print(f"| {r['case']} | {r['wall']:.2f} | {loop} | {r['us_per_step']:.1f} | {r['rtf']:.3f} | "
              f"{r['peak_rss'] / 1e6:.0f} | {f(r['ratio'])} | {f(r['ratio_floor'])} |")
    if a.per_fmu:
        from camless_fmu.cosim.system import DEFAULT_COMPONENTS

        print("\n| FMU alone (inputs at their start values) | us/step | trivial twin us/step | ratio |")
        print("|---|---|---|---|")
        for comp, model in DEFAULT_COMPONENTS.items():
            one, tw = _run_cases([f"one:{comp}", f"floor:{comp}"], a)
            if "error" in one or "error" in tw:
                print(f"| {model} | failed | | |")
                continue
            rows += [one, tw]
            print(f"| {model} | {one['us_per_step']:.1f} | {tw['us_per_step']:.1f} | "
                  f"{one['us_per_step'] / tw['us_per_step']:.2f} |")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=2))
    if a.docs:
        _splice_docs(rows)


if __name__ == "__main__":
    main()
