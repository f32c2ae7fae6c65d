"""Soak: many engine cycles at 8000 rpm in one co-simulation; per-cycle error and memory.

    python benchmarks/soak.py [--cycles 1000] [--json soak.json] [--chunks]

Prints the maximum position error every 50 cycles, the spread of the per-cycle error over
the run (drift) and the resident memory at intervals (flat memory: no growth per step beyond
the recorded signals, kept per chunk of ten cycles here).
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np

from camless_fmu.cosim.master import FmuSlave, Master
from camless_fmu.fmi.build import ensure_fmus
from camless_fmu.cosim.system import default_system


def _rss() -> int:
    """Resident set size of this process [bytes] (Linux /proc)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--fmus", default="fmus")
    ap.add_argument("--json")
    ap.add_argument("--chunks", action="store_true",
                    help="run in chunks of ten cycles resumed from checkpoints (default: one run)")
    a = ap.parse_args()
    ensure_fmus(a.fmus)
    system = default_system(a.fmus)
    cycle = 720.0 / (6 * 8000.0)
    steps = int(round(cycle / 20e-6))
    per_cycle, mem = [], []
    wall = time.perf_counter()
    slaves = [FmuSlave(c.name, c.source) for c in system.components]
    conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections]
    ck = None
    if not a.chunks:
        rss0 = _rss()
        res = Master(slaves, conns).run(a.cycles * steps * 20e-6, record=["hydraulic.x_v", "lift.x_v_ref"])
        e = np.abs(res["hydraulic.x_v"] - res["lift.x_v_ref"])[1:]
        pc = e.reshape(a.cycles, steps).max(axis=1)
        rss1 = _rss()
        signals = 2 * (a.cycles * steps + 1) * 8
        out = dict(cycles=a.cycles, mode="one run", wall_time=time.perf_counter() - wall,
                   error_first=float(pc[0]), error_max=float(pc.max()),
                   error_min_after_first=float(pc[1:].min()) if len(pc) > 1 else None,
                   drift=float(np.ptp(pc[1:])) if len(pc) > 1 else 0.0,
                   memory_before=rss0, memory_after=rss1, recorded_signals_bytes=signals,
                   growth_beyond_signals=rss1 - rss0 - signals)
        for c in range(0, a.cycles, max(a.cycles // 10, 1)):
            print(f"cycle {c + 1:5d}: max error {pc[c] * 1e6:7.2f} um")
        print(json.dumps(out, indent=2))
        if a.json:
            with open(a.json, "w") as f:
                json.dump(out, f, indent=2)
        return
    # chunks of 10 cycles, each resumed from the checkpoint of the last
    chunk = 10
    for start in range(0, a.cycles, chunk):
        n = min(chunk, a.cycles - start)
        m = Master(slaves, conns)
        stop = (start + n) * steps * 20e-6
        res = m.run(stop, record=["hydraulic.x_v", "lift.x_v_ref"], checkpoint_at=stop, resume=ck)
        ck = res.checkpoint
        e = np.abs(res["hydraulic.x_v"] - res["lift.x_v_ref"])[1:]
        per_cycle += list(e.reshape(n, steps).max(axis=1))
        rss = _rss()
        mem.append((start + n, rss, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024))
        if (start // chunk) % 5 == 0:
            print(f"cycle {start + n:5d}: max error {per_cycle[-1] * 1e6:7.2f} um, resident memory "
                  f"{rss / 1e6:7.1f} MB, {time.perf_counter() - wall:7.1f} s", flush=True)
    pc = np.array(per_cycle)
    out = dict(cycles=a.cycles, wall_time=time.perf_counter() - wall,
               error_first=float(pc[0]), error_max=float(pc.max()), error_min_after_first=float(pc[1:].min()) if len(pc) > 1 else None,
               drift=float(np.ptp(pc[1:])) if len(pc) > 1 else 0.0,
               memory_first=mem[0][1], memory_last=mem[-1][1], memory_peak=max(m_[2] for m_ in mem))
    print(json.dumps(out, indent=2))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
