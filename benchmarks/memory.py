"""Memory over one long co-simulation run: peak resident memory after N cycles, for growing N.

    python benchmarks/memory.py [--cycles 10,50,200]

Each N runs in its own process with the recording decimated to one sample per cycle; a flat
peak means no growth per step (beyond the recorded signals).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys


def child(cycles, fmus):
    from camless_fmu.cosim.master import Master
    from camless_fmu.cosim.system import default_system

    s = default_system(fmus)
    m = Master.from_system(s)
    m.run(cycles * 750 * 20e-6, record=["hydraulic.x_v"], record_every=750)
    print(json.dumps(dict(cycles=cycles, peak_rss=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)), flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", default="10,50,200")
    ap.add_argument("--fmus", default="fmus")
    ap.add_argument("--child", type=int)
    a = ap.parse_args()
    if a.child:
        return child(a.child, a.fmus)
    from camless_fmu.fmi.build import ensure_fmus

    ensure_fmus(a.fmus)      # FMUs of another build refuse to step in this process
    rows = []
    for n in map(int, a.cycles.split(",")):
        p = subprocess.run([sys.executable, __file__, "--child", str(n), "--fmus", a.fmus], capture_output=True, text=True)
        rows.append(json.loads([x for x in p.stdout.splitlines() if x.startswith("{")][-1]))
    for r in rows:
        print(f"{r['cycles']:5d} cycles ({r['cycles'] * 750} steps): peak resident memory {r['peak_rss'] / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
