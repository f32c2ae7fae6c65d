"""Where a communication step's time goes: the physics cores, and each FMU's wrapper.

    python benchmarks/profile_step.py [--cycles 3] [--repeat 5] [--cprofile]

Two tables, both from loops in this interpreter (no pythonfmu C++ boundary, no ctypes), three
engine cycles at 8000 rpm, 20 us, the fastest of ``--repeat`` runs:

* the physics cores in the closed loop of ``simulate_monolithic`` (controller first), timed
  per core (each pair of timer calls adds about 0.1 us to its row);
* the five FMUs' slave classes (``camless_fmu.fmi.slave.CamlessSlave`` on the specs), stepped
  in the Gauss-Seidel order of the bare FMI loop with the Python calls pythonfmu makes
  (``set_real``, ``do_step``, ``get_real``), timed per FMU and call, with the time spent in
  the spec's step (the core and its adapter) inside ``do_step``; the same loop over the
  trivial twins of ``bench.py`` (the floor's Python side).

``--cprofile`` adds the cProfile of the FMU loop (internal time, top 25).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

H = 20e-6
pc = time.perf_counter


def cores(cycles: float):
    """us per step of each core in the monolithic closed loop."""
    from camless_fmu.studies import monolithic
    from camless_fmu.physics.lift import LiftProfile

    cfg = monolithic.ActuatorConfig()
    ctrl = cfg.make_controller()
    Ts = ctrl.Ts
    lift = LiftProfile(cfg.lift)
    n = int(round(cycles * lift.cycle_time / Ts))
    if hasattr(monolithic, "initial_plant"):
        pz, sv, hy = monolithic.initial_plant(cfg, ctrl)
    else:   # a release before initial_plant (the profile's "before")
        from camless_fmu.physics.hydraulic import HydraulicPlant
        from camless_fmu.physics.piezo import PiezoElectrical
        from camless_fmu.physics.servo import ServoValve

        pz, sv, hy = PiezoElectrical(cfg.piezo), ServoValve(cfg.servo), HydraulicPlant(cfg.hydraulic)
        pz.reset(V_in=ctrl.V_in, F_z=0.0)
        sv.reset(dx_p=pz.dx_p, F_sk=0.0)
        hy.reset(x_sk=sv.x_sk)
        sv.F_sk = hy.F_sk
        pz.reset(V_in=ctrl.V_in, F_z=sv.F_z)
    T = [0.0] * 5
    for k in range(n):
        t = k * Ts
        a = pc()
        ref = lift.evaluate(t)
        b = pc()
        V = ctrl.sample(ref[0], ref[1], ref[2], hy.x_v, hy.v, sv.x, sv.v)
        c = pc()
        pz.step(V, sv.F_z, Ts)
        d = pc()
        sv.step(pz.dx_p, hy.F_sk, Ts)
        e = pc()
        hy.step(sv.x_sk, 0.0, Ts)
        f = pc()
        T[0] += b - a
        T[1] += c - b
        T[2] += d - c
        T[3] += e - d
        T[4] += f - e
    return {name: 1e6 * x / n for name, x in zip(("lift", "controller", "piezo", "servo", "hydraulic"), T)}


def _loop_parts(trivial: bool):
    from camless_fmu.cosim.system import DEFAULT_COMPONENTS, default_system
    from camless_fmu.fmi.registry import SPECS
    from camless_fmu.fmi.slave import CamlessSlave

    system = default_system(Path(__file__).resolve().parents[1] / "fmus")
    conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections]
    order = [c.name for c in system.components]
    inst, vr = {}, {}
    for c in order:
        model = DEFAULT_COMPONENTS[c]
        if trivial:
            sys.path.insert(0, str(Path(__file__).resolve().parent))
            from bench import TRIVIAL

            spec = SPECS[model]
            ports = [(p.name, "input") for p in spec.inputs] + [(p.name, "output") for p in spec.outputs]
            ns = {}
            exec(TRIVIAL.format(model=model, ports=ports), ns)  # noqa: S102 - the benchmark's own template
            s = ns[model](instance_name=c)
            vr[c] = {v.name: v.value_reference for v in s.vars.values()}
        else:
            s = type(model, (CamlessSlave,), dict(spec=SPECS[model]))(instance_name=c)
            s.setup_experiment(0.0)
            s.enter_initialization_mode()
            s.exit_initialization_mode()
            vr[c] = {v["name"]: i for i, v in enumerate(s._vars)}
        inst[c] = s
    outs = {c: list(dict.fromkeys(o for (s_, o, d, i) in conns if s_ == c)) for c in order}
    ins = {c: [(s_, outs[s_].index(o), i) for (s_, o, d, i) in conns if d == c] for c in order}
    res = {c: [0.0] * len(outs[c]) for c in order}
    return [(inst[c], [vr[c][i] for _, _, i in ins[c]], [vr[c][o] for o in outs[c]],
             [(s_, j) for s_, j, _ in ins[c]], c) for c in order], res


def fmu_loop(cycles: float, trivial=False, timed=True, profile=None):
    """us per step of each FMU's set / do_step (spec.step inside) / get, or the whole loop."""
    arr, res = _loop_parts(trivial)
    n = int(round(cycles * 0.015 / H))
    T = {c: [0.0, 0.0, 0.0, 0.0] for *_, c in arr}
    if timed and not trivial:
        for s, *_, c in arr:
            spec = type(s).spec
            acc = T[c]

            def wrapped(core, u, t, h, orig=spec.step, acc=acc):
                a = pc()
                y = orig(core, u, t, h)
                acc[3] += pc() - a
                return y
            if hasattr(s, "_step"):   # the slave's own reference to the adapter's step
                s._step = wrapped
            else:                     # a release before it
                type(s).spec = type(spec)(**{**spec.__dict__, "step": wrapped})
    if profile is not None:
        profile.enable()
    t_all = pc()
    for k in range(n):
        t = k * H
        for s, ivr, ovr, src, c in arr:
            acc = T[c]
            a = pc() if timed else 0.0
            if ivr:
                s.set_real(ivr, [res[x][j] for x, j in src])
            b = pc() if timed else 0.0
            s.do_step(t, H)
            d = pc() if timed else 0.0
            if ovr:
                res[c] = s.get_real(ovr)
            if timed:
                e = pc()
                acc[0] += b - a
                acc[1] += d - b
                acc[2] += e - d
    total = pc() - t_all
    if profile is not None:
        profile.disable()
    return {c: [1e6 * x / n for x in v] for c, v in T.items()}, 1e6 * total / n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=float, default=3.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cprofile", action="store_true")
    a = ap.parse_args()
    best = None
    for _ in range(a.repeat):
        r = cores(a.cycles)
        best = r if best is None else {k: min(best[k], r[k]) for k in r}
    print(f"Physics cores in the closed loop ({a.cycles:g} cycles, 8000 rpm, fastest of {a.repeat}):\n")
    print("| core | us per step |\n|---|---|")
    for k, v in best.items():
        print(f"| {k} | {v:.2f} |")
    print(f"| all five | {sum(best.values()):.2f} |")

    runs = [fmu_loop(a.cycles) for _ in range(a.repeat)]
    parts = {c: [min(r[0][c][i] for r in runs) for i in range(4)] for c in runs[0][0]}
    untimed = min(fmu_loop(a.cycles, timed=False)[1] for _ in range(a.repeat))
    floor = min(fmu_loop(a.cycles, trivial=True, timed=False)[1] for _ in range(a.repeat))
    print("\nThe five slave classes in the bare Gauss-Seidel loop, Python side (pythonfmu's calls, "
          "no C++ boundary):\n")
    print("| FMU | set_real | do_step | of which the spec's step | get_real |\n|---|---|---|---|---|")
    for c, (s_, d, g, st) in parts.items():
        print(f"| {c} | {s_:.2f} | {d:.2f} | {st:.2f} | {g:.2f} |")
    print(f"\nWhole loop without timers: {untimed:.1f} us per step; the trivial twins: {floor:.1f} us per step.")
    if a.cprofile:
        pr = cProfile.Profile()
        fmu_loop(a.cycles, timed=False, profile=pr)
        pstats.Stats(pr).sort_stats("tottime").print_stats(25)


if __name__ == "__main__":
    main()
