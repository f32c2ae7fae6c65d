"""Command line: ``camless-fmu <command>``; each command is a thin layer over a library function."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from camless_fmu.analysis import REPORT_NAMES
from camless_fmu.cosim.result import SCHEMES

__all__ = ["main"]

DEFAULT_SCENARIO = "exhaust-8000rpm"


def _value(text: str):
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(text)
    except ValueError:
        return float(text)


def cmd_build(a):
    if a.fmi == 3:
        from camless_fmu.fmi.build import build_fmus

        for path in build_fmus(a.dest or "fmus/fmi3", fmi=3):
            print(path)
        return 0
    from camless_fmu.fmi.build import ensure_fmus

    dest = a.dest or "fmus"
    built = ensure_fmus(dest, rebuild=True)
    for n in built:
        print(Path(dest) / f"{n}.fmu")
    return 0


def cmd_build_container(a):
    from camless_fmu.studies.container import build_container
    from camless_fmu.fmi.build import ensure_fmus
    from camless_fmu.cosim.system import default_system

    ensure_fmus(a.fmus)
    out = build_container(default_system(a.fmus, controller=a.controller), a.output)
    print(out)
    return 0


def cmd_run(a):
    from camless_fmu.studies.runner import run_scenario
    from camless_fmu.studies.scenario import find_scenario, load_scenario

    sc = load_scenario(find_scenario(a.scenario))
    if a.scheme:
        sc.scheme = a.scheme
    if a.step:
        sc.step = a.step
    if a.cycles:
        sc.cycles, sc.stop_time = a.cycles, None
    overrides = {}
    for item in a.set or []:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise ValueError(f"--set {item!r}: expected component.parameter=value")
        k, v = item.split("=", 1)
        overrides[k] = _value(v)
    from camless_fmu.analysis.plots import plot_result
    from camless_fmu.cosim.master import CoSimulationError

    try:
        out = run_scenario(sc, out_dir=a.out, fmu_dir=a.fmus, progress=not a.no_progress, overrides=overrides,
                           engine=a.engine)
    except CoSimulationError as e:
        if getattr(e, "folder", None) is not None and e.result is not None and len(e.result.time) > 1:
            plot_result(e.folder, e.result, sc.plots, title=sc.name)
        raise
    if len(out.result.time) > 1:
        plot_result(out.folder, out.result, sc.plots, title=sc.name)
    m = out.metrics
    scheme = sc.scheme if a.engine == "master" else a.engine
    print(f"scenario   {sc.name} ({out.result.status}, {out.result.steps_done} steps of {sc.step * 1e6:g} us, "
          f"{scheme}, {out.result.wall_time:.2f} s wall)")
    if "max_position_error" in m:
        landing = (f"seating velocity {m['seating_velocity']:.3f} m/s" if m.get("landed", True)
                   else f"not landed (residual lift {m['residual_lift'] * 1e6:.1f} um)")
        print(f"position   max error {m['max_position_error'] * 1e6:.1f} um = "
              f"{100 * m['max_position_error_rel']:.2f} % of the lift "
              f"({100 * m['max_position_error_in_flight_rel']:.2f} % while the reference is above 2 % of it); "
              f"{landing}")
    if "V_in_max" in m:
        print(f"drive      V_in {m['V_in_min']:.1f} .. {m['V_in_max']:.1f} V; force at the piezo up to "
              f"{m.get('F_load_peak', float('nan')):.1f} N with {m.get('F_gas_peak', float('nan')):.0f} N gas force")
    print(f"results    {out.folder}")
    if (out.folder / "overview.png").exists():
        print(f"plot       {out.folder / 'overview.png'}")
    return 0 if out.result.status == "complete" else 130


def cmd_validate(a):
    from fmpy.validation import validate_fmu

    from camless_fmu.studies.scenario import load_scenario
    from camless_fmu.cosim.system import read_ssp, validate_system
    from camless_fmu.studies.runner import system_for

    bad = 0
    for p in a.paths:
        path = Path(p)
        try:
            if path.suffix == ".fmu":
                problems = validate_fmu(str(path))
                if problems:
                    bad += 1
                    print(f"{path}: {len(problems)} problem(s)")
                    for pr in problems:
                        print(f"  {pr}")
                else:
                    print(f"{path}: no problems found")
            elif path.suffix == ".ssp":
                validate_system(read_ssp(path))
                print(f"{path}: valid system")
            elif path.suffix == ".toml":
                validate_system(system_for(load_scenario(path), a.fmus))
                print(f"{path}: valid scenario")
            else:
                raise ValueError(f"{path}: expected an .fmu, .ssp or .toml file")
        except Exception as e:  # noqa: BLE001 - one line per bad file, then a non-zero exit
            bad += 1
            print(f"{path}: {e}")
    return 1 if bad else 0


def cmd_list(a):
    if a.what == "scenarios":
        from camless_fmu.studies.scenario import list_scenarios, load_scenario

        for p in list_scenarios():
            try:
                sc = load_scenario(p)
                print(f"{p.stem:28s} {sc.description}")
            except Exception as e:  # noqa: BLE001
                print(f"{p.stem:28s} INVALID: {e}")
        return 0
    from camless_fmu.cosim.system import fmu_ports

    if not a.fmu:
        raise ValueError("list ports needs an FMU path or model name")
    path = Path(a.fmu)
    if not path.exists() and path.suffix != ".fmu":
        from camless_fmu.fmi.registry import SPECS

        if a.fmu not in SPECS:
            raise ValueError(f"{a.fmu!r} is neither an FMU file nor a model name ({', '.join(SPECS)})")
        from camless_fmu.fmi.build import ensure_fmus

        ensure_fmus(a.fmus, [a.fmu])
        path = Path(a.fmus) / f"{a.fmu}.fmu"
    ports = fmu_ports(path)
    md = ports["md"]
    print(f"{md.modelName}: {md.description}")
    for v in md.modelVariables:
        if v.causality in ("input", "output", "parameter"):
            unit = v.unit or ""
            print(f"  {v.causality:9s} {v.name:24s} [{unit}] {v.description or ''}")
    return 0


def cmd_plot(a):
    from camless_fmu.analysis.plots import plot_result
    from camless_fmu.cosim.result import read_result
    from camless_fmu.studies.scenario import PLOTS

    res, meta = read_result(a.result)
    paths = plot_result(a.result, res, PLOTS, title=meta.get("scenario", {}).get("name", ""))
    for p in paths:
        print(p)
    return 0


def cmd_export_ssp(a):
    from camless_fmu.studies.runner import system_for
    from camless_fmu.studies.scenario import find_scenario, load_scenario
    from camless_fmu.cosim.system import write_ssp

    sc = load_scenario(find_scenario(a.scenario))
    system = system_for(sc, a.fmus)
    out = write_ssp(system, a.output or f"{sc.name}.ssp")
    print(out)
    return 0


def _interrupted(out) -> int:
    print(f"interrupted: the points finished so far are in {Path(out) / 'points.jsonl'}; "
          "the same command with --resume computes the others", file=sys.stderr)
    return 130


def cmd_sweep(a):
    from camless_fmu.analysis.plots import plot_sweep
    from camless_fmu.studies.sweep import parse_grid, run_sweep, throughput_line

    grid = parse_grid(a.grid)
    try:
        rows = run_sweep(grid, a.out, fmu_dir=a.fmus, workers=a.workers, scheduler=a.scheduler,
                         progress=not a.no_progress, verbose=a.verbose, resume=a.resume, batch=a.batch,
                         cycles=a.cycles, scheme=a.scheme, controller=a.controller)
    except KeyboardInterrupt:
        return _interrupted(a.out)
    plot_sweep(rows, list(grid), a.out)
    failed = [r for r in rows if r.get("status") != "complete"]
    tp = getattr(run_sweep, "last_throughput", None) or {}
    print(f"{len(rows)} points, {len(failed)} failed; table {Path(a.out) / 'sweep.csv'}")
    line = throughput_line(tp)
    if line:
        print(line)
    for r in failed:
        print(f"  failed: {', '.join(f'{k}={r[k]}' for k in grid)}: {r.get('error')}")
    return 0


def cmd_montecarlo(a):
    from camless_fmu.analysis.robustness import run_monte_carlo
    from camless_fmu.studies.sweep import throughput_line

    try:
        summary = run_monte_carlo(a.plants, a.out, fmu_dir=a.fmus, workers=a.workers, scheduler=a.scheduler,
                                  scheme=a.scheme, seed=a.seed, resume=a.resume, progress=not a.no_progress,
                                  verbose=a.verbose, batch=a.batch)
    except KeyboardInterrupt:
        return _interrupted(a.out)
    print(summary["table"], end="")
    print(f"table {Path(a.out) / 'sweep.csv'}, statistics {Path(a.out) / 'montecarlo.json'}, "
          f"plot {Path(a.out) / 'montecarlo.png'}")
    line = throughput_line(summary["throughput"])
    if line:
        print(line)
    return 0


def cmd_report(a):
    from camless_fmu.analysis.reports import run_report

    run_report(a.name, out=a.out, fmu_dir=a.fmus)
    return 0


def cmd_kit(a):
    from camless_fmu.analysis.kits import build_kits

    for folder in build_kits(a.dest, a.fmus, a.names or None):
        print(folder)
    return 0


def cmd_check_import(a):
    from camless_fmu.analysis.kits import check_import

    checks = check_import(a.model, a.result, kits=a.kits, rel_tol=a.tolerance)
    width = max(len(c.name) for c in checks)
    for c in checks:
        verdict = "pass" if c.passed else "FAIL"
        what = "missing from the result" if c.missing else (
            f"max deviation {c.max_deviation:.6g}, {c.outliers} of {c.samples} samples outside the band")
        print(f"{verdict}  {c.name:{width}s}  {what}")
    failed = [c.name for c in checks if not c.passed]
    print(f"{a.model}: {'FAILED: ' + ', '.join(failed) if failed else 'all signals within the band'} "
          f"({a.tolerance:g} of each signal's range)")
    if a.plot:
        from camless_fmu.analysis.plots import plot_import_check

        print(f"plot       {plot_import_check(a.model, a.result, checks, a.plot, kits=a.kits, rel_tol=a.tolerance)}")
    return 1 if failed else 0


def build_parser():
    p = argparse.ArgumentParser(prog="camless-fmu", description="FMI co-simulation of a piezo-hydraulic camless valve actuator")
    p.add_argument("-v", "--verbose", action="store_true", help="log FMU messages and master decisions")
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build the FMUs (every component FMU of the project)")
    b.add_argument("--dest", help="folder (default: fmus, or fmus/fmi3 with --fmi 3)")
    b.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="FMI version (3: pythonfmu3)")
    b.set_defaults(func=cmd_build)
    bc = sub.add_parser("build-container", help="the whole actuator as one FMU (fmpy's container FMU)")
    bc.add_argument("-o", "--output", default="fmus/CamlessActuator.fmu")
    bc.add_argument("--fmus", default="fmus")
    bc.add_argument("--controller", default="CascadeController")
    bc.set_defaults(func=cmd_build_container)
    r = sub.add_parser("run", help="run a scenario (default: exhaust valve at 8000 rpm)")
    r.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="scenario name or .toml path")
    r.add_argument("--out", default="results", help="folder for the result folders")
    r.add_argument("--fmus", default="fmus", help="folder of the FMUs (built when missing or stale)")
    r.add_argument("--scheme", choices=SCHEMES)
    r.add_argument("--step", type=float, help="communication step [s]")
    r.add_argument("--cycles", type=float, help="engine cycles to simulate")
    r.add_argument("--set", action="append", metavar="COMPONENT.PARAM=VALUE", help="override a parameter")
    r.add_argument("--no-progress", action="store_true")
    r.add_argument("--engine", choices=["master", "libcosim", "fmu-container", "ssp", "ecos"], default="master",
                   help="co-simulation engine: this project's master, OSP libcosim (libcosimpy), Renault's "
                        "FMU Container (fmu-manipulation-toolbox, parallel mode), fmpy.ssp.simulate_ssp, or "
                        "Vico/ecos (ecospy)")
    r.set_defaults(func=cmd_run)
    v = sub.add_parser("validate", help="validate FMUs (fmpy), systems (.ssp) and scenarios (.toml)")
    v.add_argument("paths", nargs="+")
    v.add_argument("--fmus", default="fmus")
    v.set_defaults(func=cmd_validate)
    ls = sub.add_parser("list", help="list scenarios, or the ports of an FMU")
    ls.add_argument("what", choices=["scenarios", "ports"])
    ls.add_argument("fmu", nargs="?", help="an .fmu file, or a model name (built into --fmus if needed)")
    ls.add_argument("--fmus", default="fmus", help="FMU folder for a model name (default fmus)")
    ls.set_defaults(func=cmd_list)
    pl = sub.add_parser("plot", help="(re)draw the plots of a result folder")
    pl.add_argument("result")
    pl.set_defaults(func=cmd_plot)
    e = sub.add_parser("export-ssp", help="write the system of a scenario as an .ssp")
    e.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO)
    e.add_argument("-o", "--output")
    e.add_argument("--fmus", default="fmus")
    e.set_defaults(func=cmd_export_ssp)
    sw = sub.add_parser("sweep", help="run a parameter grid on Dask (worker processes)")
    sw.add_argument("grid", nargs="+", metavar="COMPONENT.PARAM=V1,V2,...|A:B:Nlog",
                    help="e.g. lift.rpm=6000,7000,8000 controller.eta_outer=1e3:1e5:5log")
    sw.add_argument("--out", default="results/sweep")
    sw.add_argument("--cycles", type=float, default=1.0)
    sw.add_argument("--controller", default="CascadeController")
    mc = sub.add_parser("montecarlo", help="plants drawn at random from the robustness report's ranges, on Dask")
    mc.add_argument("--plants", type=int, default=10000)
    mc.add_argument("--seed", type=int, default=2026)
    mc.add_argument("--out", default="results/montecarlo")
    for q, func in ((sw, cmd_sweep), (mc, cmd_montecarlo)):
        q.add_argument("--scheme", choices=SCHEMES, default="gauss-seidel")
        q.add_argument("--fmus", default="fmus")
        q.add_argument("--workers", type=int, default=2)
        q.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a local cluster)")
        q.add_argument("--no-progress", action="store_true")
        q.add_argument("--resume", action="store_true",
                       help="go on with a stopped run in --out: only the points it did not finish are computed")
        q.add_argument("--batch", type=int, help="points per task (default: from the points and workers)")
        q.set_defaults(func=func)
    rp = sub.add_parser("report", help="measure the paper's figures and claims (writes docs/results/)")
    rp.add_argument("name", choices=[*REPORT_NAMES, "all"])
    rp.add_argument("--out", default="docs/results")
    rp.add_argument("--fmus", default="fmus")
    rp.set_defaults(func=cmd_report)
    kt = sub.add_parser("kit", help="import test kits per FMU in the FMI cross-check layout")
    kt.add_argument("names", nargs="*", help="FMUs (default: all)")
    kt.add_argument("--dest", default="kits")
    kt.add_argument("--fmus", default="fmus")
    kt.set_defaults(func=cmd_kit)
    ci = sub.add_parser("check-import", help="compare a result exported from any tool with a kit's reference")
    ci.add_argument("model")
    ci.add_argument("result", help="CSV, time first, a column per output (cross-check convention)")
    ci.add_argument("--kits", default="kits")
    ci.add_argument("--tolerance", type=float, default=1e-3, help="band half-width, share of each signal's range")
    ci.add_argument("--plot", help="write a PNG of reference, band and result")
    ci.set_defaults(func=cmd_check_import)
    return p


def main(argv=None) -> int:
    """Entry point of ``camless-fmu``; returns the exit code (see :func:`console`)."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not args.verbose:
        logging.getLogger("distributed").setLevel(logging.WARNING)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - the CLI turns every error into a message and exit 1
        folder = getattr(e, "folder", None)
        print(f"camless-fmu {args.command}: error: {e}", file=sys.stderr)
        if folder:
            print(f"partial results kept in {folder} (marked INCOMPLETE)", file=sys.stderr)
        if args.verbose:
            raise
        return 1


def console():
    """The console script: :func:`main`'s exit code, through a normal interpreter exit (the
    unpacked FMUs are removed at exit, ``camless_fmu.cosim.slaves``; pythonfmu's library is
    corrected to leave cleanly, ``camless_fmu.fmi.binary``)."""
    sys.exit(main())


if __name__ == "__main__":
    console()
