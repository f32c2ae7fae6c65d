"""Sweep scaling: the same grid (8 points or more) with one and with two Dask worker processes.

    python benchmarks/sweep_scaling.py [--points 8]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

from camless_fmu.studies.sweep import run_sweep


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=8)
    ap.add_argument("--fmus", default="fmus")
    a = ap.parse_args()
    grid = {"lift.rpm": [6000.0 + 2000.0 * i / max(a.points - 1, 1) for i in range(a.points)]}
    out = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        rows = run_sweep(grid, tempfile.mkdtemp(), fmu_dir=a.fmus, workers=workers, progress=False)
        out[workers] = time.perf_counter() - t0
        assert all(r["status"] == "complete" for r in rows)
    print(json.dumps(dict(points=a.points, wall_1_worker=out[1], wall_2_workers=out[2],
                          speedup=out[1] / out[2]), indent=2))


if __name__ == "__main__":
    main()
