"""Full trajectories of the pinned closed-loop cases, to compare two versions of the code.

    python tools/trajectories.py dump OUT.npz [--src SRC]
    python tools/trajectories.py compare A.npz B.npz [--rtol 1e-12]

``dump`` runs every case of ``tests/golden.py`` (the monolithic loop in configurations that take
every branch of the controllers and the plants, and the master with the FMUs' cores as stand-ins
under Jacobi and a source-first order) and saves every recorded signal at every sample; with
``--src`` it imports ``camless_fmu`` from another source tree (a checkout of an older commit:
``git worktree add /tmp/old <commit>``, then ``--src /tmp/old/src``). ``compare`` prints how many
of the arrays differ and the largest relative difference (against each array's largest
magnitude); it exits with 1 if one differs by more than ``--rtol``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def dump(out: str, src: str | None = None) -> int:
    if src:
        sys.path.insert(0, str(Path(src).resolve()))
    sys.path.insert(0, str(ROOT / "tests"))
    import camless_fmu
    import golden

    from camless_fmu.studies.monolithic import simulate_monolithic
    from camless_fmu.fmi.registry import SPECS

    print(f"camless_fmu from {Path(camless_fmu.__file__).parent}")
    arrays = {}
    for name, (cfg, cycles) in golden.CASES.items():
        stop = round(cycles * 120.0 / cfg.lift.rpm / 20e-6) * 20e-6
        r = simulate_monolithic(cfg, stop_time=stop)
        arrays.update({f"{name}/{k}": v for k, v in r.items() if isinstance(v, np.ndarray)})
    for name, case in golden.HOSTED.items():
        master, models = golden.hosted_master(*case)
        rec = [f"{n}.{p.name}" for n, m in models.items() for p in SPECS[m].outputs]
        r = master.run(0.03, record=rec)
        arrays.update({f"hosted-{name}/{k}": np.asarray(r.signals[k], dtype=float) for k in rec})
    np.savez(out, **arrays)
    print(f"{out}: {len(arrays)} arrays")
    return 0


def compare(a_path: str, b_path: str, rtol: float) -> int:
    a, b = np.load(a_path), np.load(b_path)
    missing = sorted(set(a.files) ^ set(b.files))
    worst, differ = 0.0, 0
    for k in sorted(set(a.files) & set(b.files)):
        x, y = a[k], b[k]
        if x.shape != y.shape:
            print(f"{k}: shapes {x.shape} and {y.shape}")
            differ += 1
            worst = np.inf
            continue
        if np.array_equal(x, y, equal_nan=True):
            continue
        differ += 1
        d = float(np.nanmax(np.abs(x - y)) / max(float(np.nanmax(np.abs(x))), 1e-300))
        worst = max(worst, d)
        if d > rtol:
            print(f"{k}: relative difference {d:.3g}")
    print(f"{len(a.files)} arrays, {differ} differ (largest relative difference {worst:.3g})"
          + (f"; only in one file: {missing}" if missing else ""))
    return 1 if (worst > rtol or missing) else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("dump")
    d.add_argument("out")
    d.add_argument("--src")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    c.add_argument("--rtol", type=float, default=1e-12)
    args = ap.parse_args(argv)
    return dump(args.out, args.src) if args.cmd == "dump" else compare(args.a, args.b, args.rtol)


if __name__ == "__main__":
    sys.exit(main())
