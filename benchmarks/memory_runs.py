"""Memory over many runs in one process, and over a sweep worker's points.

    python benchmarks/memory_runs.py [--runs 1000] [--points 2000] [--fresh N] [--json FILE]

* ``runs``: ``run_scenario(exhaust-8000rpm, write=False)`` N times in one process (its own, so
  that nothing before counts), on the process's kept FMU instances (the default of
  ``run_scenario``); ``--fresh N`` also runs it N times with new instances every run
  (``reuse=False``), which shows what pythonfmu 0.7 keeps per instantiation.
* ``points``: a sweep of N plants (``analysis.robustness.draw_plants``, one engine cycle each)
  on one local Dask worker; the worker's resident memory after each point comes back in the
  point's row.

Resident memory is read from ``/proc/self/statm``. The figure of merit is the growth after the
first 20 runs or points (the first ones load the FMUs, import numpy's linear algebra, fill the
allocator's arenas). Prints the figures; asserts nothing.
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

MARKS = (1, 20, 100, 200, 500, 1000, 2000, 5000, 10000)


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize()


def _summary(rss: list, what: str) -> dict:
    base = rss[min(19, len(rss) - 1)]
    out = dict(what=what, n=len(rss), at={n: rss[n - 1] for n in MARKS if n <= len(rss)},
               growth_after_20=rss[-1] - base, max_after_20=max(rss[19:] or rss) - base)
    marks = ", ".join(f"{n}: {v / 1e6:.1f}" for n, v in out["at"].items())
    print(f"{what}: resident memory [MB] after {marks}; growth after the first 20: "
          f"{out['growth_after_20'] / 1e6:+.2f} MB (highest {out['max_after_20'] / 1e6:+.2f} MB)", flush=True)
    return out


def child_runs(n: int, fmus: str, reuse: bool):
    from camless_fmu.studies.runner import run_scenario
    from camless_fmu.studies.scenario import SCENARIO_DIR

    sc = SCENARIO_DIR / "exhaust-8000rpm.toml"
    rss, t0 = [], time.perf_counter()
    for _ in range(n):
        run_scenario(sc, fmu_dir=fmus, write=False, reuse=reuse)
        rss.append(_rss())
    out = _summary(rss, f"{n} runs of run_scenario in one process, {'kept' if reuse else 'new'} FMU instances")
    out["wall_time"] = time.perf_counter() - t0
    print("JSON " + json.dumps(out), flush=True)


def sweep_points(n: int, fmus: str) -> dict:
    from camless_fmu.analysis.robustness import draw_plants
    from camless_fmu.studies.sweep import run_points

    out_dir = tempfile.mkdtemp(prefix="camless-memory-")
    run_points(draw_plants(n), out_dir, fmus, workers=1, progress=False)
    with open(os.path.join(out_dir, "points.jsonl")) as f:
        rows = [json.loads(line)["row"] for line in f.readlines()[1:]]     # in the order they ran
    rss = [r["worker_rss"] for r in rows if r.get("worker_rss")]
    out = _summary(rss, f"a sweep worker's {n} points (one worker, {sum(r['status'] != 'complete' for r in rows)} failed)")
    out["throughput"] = run_points.last_throughput
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--fresh", type=int, default=0, help="also this many runs on new instances every run")
    ap.add_argument("--fmus", default="fmus")
    ap.add_argument("--json")
    ap.add_argument("--child", choices=["kept", "new"])
    a = ap.parse_args()
    if a.child:
        return child_runs(a.runs, a.fmus, a.child == "kept")
    from camless_fmu.fmi.build import ensure_fmus

    ensure_fmus(a.fmus)
    results = []
    for mode, n in (("kept", a.runs), ("new", a.fresh)):
        if not n:
            continue
        p = subprocess.run([sys.executable, __file__, "--child", mode, "--runs", str(n), "--fmus", a.fmus],
                           capture_output=True, text=True)
        lines = p.stdout.splitlines()
        print("\n".join(x for x in lines if not x.startswith("JSON ")), flush=True)
        results += [json.loads(x[5:]) for x in lines if x.startswith("JSON ")]
    if a.points:
        results.append(sweep_points(a.points, a.fmus))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=2, default=str)


if __name__ == "__main__":
    main()
