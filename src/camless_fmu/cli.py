"""Command line: ``camless-fmu <command>``; each command is a thin layer over a library function.

Every value a command takes is checked before anything runs (:mod:`camless_fmu.studies.checks`);
a refusal is one line on stderr and exit status 1.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from camless_fmu import __version__
from camless_fmu.analysis import REPORT_NAMES
from camless_fmu.cosim.result import SCHEMES

__all__ = ["main", "build_parser"]

DEFAULT_SCENARIO = "exhaust-8000rpm"


def _fmus(a) -> Path:
    """The FMU folder a command uses: ``--fmus``, or the package's own (and where it is)."""
    from camless_fmu.studies.paths import default_fmu_dir

    return Path(a.fmus) if getattr(a, "fmus", None) else default_fmu_dir()


def _ensure(fmu_dir: Path, names=None) -> Path:
    """Build the FMUs missing or stale in ``fmu_dir`` and say so."""
    from camless_fmu.fmi.build import ensure_fmus

    if built := ensure_fmus(fmu_dir, names):
        print(f"fmus       built {len(built)} FMUs into {fmu_dir}")
    return fmu_dir


def _overrides(items) -> dict:
    """``--set COMPONENT.PARAM=VALUE`` items as ``{key: text}`` (the text is checked against the
    parameter's declaration, :func:`camless_fmu.studies.runner.prepare_run`)."""
    from camless_fmu.studies.checks import InputError

    out = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set {item!r}: expected COMPONENT.PARAMETER=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def cmd_build(a):
    from camless_fmu.api import build_fmus

    paths = build_fmus(a.dest, fmi=a.fmi, rebuild=True)
    print("\n".join(map(str, paths)) + f"\n{len(paths)} FMUs built into {paths[0].parent}")
    return 0


def cmd_build_container(a):
    from camless_fmu.studies.container import build_container
    from camless_fmu.cosim.system import default_system

    fmus = _ensure(_fmus(a))
    print(build_container(default_system(fmus, controller=a.controller), a.output or fmus / "CamlessActuator.fmu"))
    return 0


def _settings(a) -> dict:
    return dict(scheme=a.scheme, step_size=a.step, cycles=a.cycles)


def cmd_run(a):
    from camless_fmu.api import simulate_scenario

    r = simulate_scenario(a.scenario, _overrides(a.set), output_dir=a.out, fmu_dir=a.fmus,
                          progress=not a.no_progress, engine=a.engine, **_settings(a))
    print(r.summary())
    return 0 if r.status == "complete" else 130


def _validate_scenario(path, a) -> str:
    from camless_fmu.api import validate_scenario

    v = validate_scenario(path, _overrides(a.set), fmu_dir=a.fmus, **_settings(a))
    return (f"valid scenario {v['name']}: {v['steps']} steps of {v['step_size']:g} s, {v['scheme']}, "
            f"{len(v['components'])} components")


def cmd_validate(a):
    from fmpy.validation import validate_fmu

    from camless_fmu.cosim.system import read_ssp, validate_system
    from camless_fmu.studies.checks import check_parameters
    from camless_fmu.studies.scenario import find_scenario

    bad = 0
    for p in a.paths:
        path = Path(p)
        try:
            if path.suffix not in (".fmu", ".ssp", ".toml") and not path.exists():
                path = find_scenario(p)              # a scenario by its name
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
                system = read_ssp(path)
                check_parameters({f"{c.name}.{n}": v for c in system.components for n, v in c.parameters.items()},
                                 validate_system(system))
                print(f"{path}: valid system")
            elif path.suffix == ".toml":
                print(f"{path}: {_validate_scenario(path, a)}")
            else:
                raise ValueError("expected an .fmu, .ssp or .toml file, or a scenario's name")
        except Exception as e:  # noqa: BLE001 - one line per bad file, then a non-zero exit
            bad += 1
            print(str(e) if str(e).startswith(str(path)) else f"{path}: {e}")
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
    from camless_fmu.studies.checks import declarations

    if not a.fmu:
        raise ValueError("list ports needs an FMU path or model name")
    path = Path(a.fmu)
    if not path.exists() and path.suffix != ".fmu":
        from camless_fmu.fmi.registry import SPECS

        if a.fmu not in SPECS:
            raise ValueError(f"{a.fmu!r} is neither an FMU file nor a model name ({', '.join(SPECS)})")
        path = _ensure(_fmus(a), [a.fmu]) / f"{a.fmu}.fmu"
    ports = fmu_ports(path)
    md = ports["md"]
    ranges = declarations("", ports)
    print(f"{md.modelName}: {md.description}")
    for v in md.modelVariables:
        if v.causality in ("input", "output", "parameter"):
            unit = ranges[v.name].range_text() if v.name in ranges else f"[{v.unit or ''}]"
            print(f"  {v.causality:9s} {v.name:24s} {unit:24s} {v.description or ''}")
    return 0


def cmd_plot(a):
    from camless_fmu.analysis.plots import plot_result
    from camless_fmu.cosim.result import read_result
    from camless_fmu.studies.scenario import PLOTS

    res, meta = read_result(a.result)
    paths = plot_result(a.result, res, PLOTS, title=meta.get("scenario", {}).get("name", ""))
    print("\n".join(map(str, paths)))
    return 0


def cmd_export_ssp(a):
    from camless_fmu.cosim.system import write_ssp
    from camless_fmu.studies.runner import prepare_run

    run = prepare_run(a.scenario, _overrides(a.set), _fmus(a))
    print(write_ssp(run.system, a.output or f"{run.scenario.name}.ssp", run.ports))
    return 0


def _interrupted(out) -> int:
    print(f"interrupted: the points finished so far are in {Path(out) / 'points.jsonl'}; "
          "the same command with --resume computes the others", file=sys.stderr)
    return 130


def _points_status(n: int, failed: list, what: str, allow: bool) -> int:
    """Print :func:`~camless_fmu.studies.sweep.failures` on stderr; its exit status."""
    from camless_fmu.studies.sweep import failures

    text, status = failures(n, failed, what, allow)
    print(text, file=sys.stderr, end="")
    return status


def cmd_sweep(a):
    from camless_fmu.analysis.plots import plot_sweep
    from camless_fmu.studies.checks import check_value
    from camless_fmu.studies.scenario import SETTINGS
    from camless_fmu.studies.sweep import claim_out_dir, parse_grid, run_sweep, throughput_line

    grid, cycles = parse_grid(a.grid), check_value(SETTINGS["cycles"], a.cycles)
    out = claim_out_dir(a.out, resume=a.resume, force=a.force)
    try:
        rows = run_sweep(grid, out, fmu_dir=_fmus(a), workers=a.workers, scheduler=a.scheduler,
                         progress=not a.no_progress, verbose=a.verbose, resume=a.resume, batch=a.batch,
                         cycles=cycles, scheme=a.scheme, controller=a.controller, replace=a.force)
    except KeyboardInterrupt:
        return _interrupted(out)
    plots = plot_sweep(rows, list(grid), out)
    failed = [r for r in rows if r.get("status") != "complete"]
    print(f"{len(rows)} points, {len(failed)} failed; table {out / 'sweep.csv'}; plots "
          f"{', '.join(str(p) for p in plots)}")
    if line := throughput_line(getattr(run_sweep, "last_throughput", None) or {}):
        print(line)
    return _points_status(len(rows), [f"{', '.join(f'{k}={r[k]}' for k in grid)}: {r.get('error')}" for r in failed],
                          "points", a.allow_failures)


def cmd_montecarlo(a):
    from camless_fmu.analysis.robustness import run_monte_carlo
    from camless_fmu.studies.sweep import claim_out_dir, throughput_line

    out = claim_out_dir(a.out, resume=a.resume, force=a.force)
    try:
        summary = run_monte_carlo(a.plants, out, fmu_dir=_fmus(a), workers=a.workers, scheduler=a.scheduler,
                                  scheme=a.scheme, seed=a.seed, resume=a.resume, progress=not a.no_progress,
                                  verbose=a.verbose, batch=a.batch, replace=a.force)
    except KeyboardInterrupt:
        return _interrupted(out)
    print(summary.get("table", ""), end="")
    plot = f", plot {out / 'montecarlo.png'}" if (out / "montecarlo.png").exists() else ""
    print(f"table {out / 'sweep.csv'}, statistics {out / 'montecarlo.json'}{plot}")
    if line := throughput_line(summary["throughput"]):
        print(line)
    failed = [f"plant {r['plant']}: {r.get('error')}" for r in summary["failed_rows"]]
    return _points_status(a.plants, failed, "plants", a.allow_failures)


def cmd_report(a):
    from camless_fmu.analysis.reports import run_report

    run_report(a.name, out=a.out, fmu_dir=_fmus(a))
    return 0


def cmd_loop(a):
    from camless_fmu.studies.cycles import cycles_table, run_loop

    r = run_loop(a.cycles, a.scheme, a.order, a.rpm, _overrides(a.set), a.json)
    print(cycles_table(r["cycles"], a.scheme, r["order"]) + (f"\nfigures    {a.json}" if a.json else ""))
    return 0


def cmd_kit(a):
    from camless_fmu.analysis.kits import build_kits

    print("\n".join(map(str, build_kits(a.dest, _fmus(a), a.names or None))))
    return 0


def cmd_check_import(a):
    from camless_fmu.analysis.kits import check_import, check_lines

    checks = check_import(a.model, a.result, kits=a.kits, rel_tol=a.tolerance)
    print("\n".join(check_lines(a.model, checks, a.tolerance)))
    failed = [c for c in checks if not c.passed]
    if a.plot:
        from camless_fmu.analysis.plots import plot_import_check

        print(f"plot       {plot_import_check(a.model, a.result, checks, a.plot, kits=a.kits, rel_tol=a.tolerance)}")
    return 1 if failed else 0


class _Parser(argparse.ArgumentParser):
    """A usage error is one line and exit status 1, as every other refusal."""

    def error(self, message):
        self.exit(1, f"{self.prog}: error: {message} (--help: the usage)\n")


_FMUS_HELP = "folder of the FMUs, built when missing or stale (default: the package's own, camless-fmu build says where)"


def build_parser():
    p = _Parser(prog="camless-fmu", description="FMI co-simulation of a piezo-hydraulic camless valve actuator")
    p.add_argument("--version", action="version", version=f"camless-fmu {__version__}",
                   help="print the build's name (camless_fmu.__version__: the release and a hash of the sources)")
    p.add_argument("-v", "--verbose", action="store_true", help="log FMU messages and master decisions")
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build the FMUs (every component FMU of the project)")
    b.add_argument("--dest", help="folder (default: the package's own, printed; with --fmi 3 its fmi3/)")
    b.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="FMI version (3: pythonfmu3)")
    b.set_defaults(func=cmd_build)
    bc = sub.add_parser("build-container", help="the whole actuator as one FMU (fmpy's container FMU)")
    bc.add_argument("-o", "--output", help="the FMU to write (default: CamlessActuator.fmu beside the FMUs)")
    bc.add_argument("--fmus", help=_FMUS_HELP)
    bc.add_argument("--controller", default="CascadeController")
    bc.set_defaults(func=cmd_build_container)
    r = sub.add_parser("run", help="run a scenario (default: exhaust valve at 8000 rpm)")
    r.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="scenario name or .toml path")
    r.add_argument("--out", default="results", help="folder for the result folders")
    r.add_argument("--engine", choices=["master", "libcosim", "fmu-container", "ssp", "ecos"], default="master",
                   help="co-simulation engine: this project's master, OSP libcosim (libcosimpy), Renault's "
                        "FMU Container (fmu-manipulation-toolbox, parallel mode), fmpy.ssp.simulate_ssp, or "
                        "Vico/ecos (ecospy)")
    r.add_argument("--no-progress", action="store_true")
    r.set_defaults(func=cmd_run)
    v = sub.add_parser("validate", help="validate FMUs (fmpy), systems (.ssp) and scenarios (.toml or a name: "
                                        "what run would refuse, with the same --set, --step, --cycles)")
    v.add_argument("paths", nargs="+")
    v.set_defaults(func=cmd_validate)
    e = sub.add_parser("export-ssp", help="write the system of a scenario as an .ssp")
    e.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO)
    e.add_argument("-o", "--output")
    e.set_defaults(func=cmd_export_ssp)
    for q in (r, v, e):
        q.add_argument("--fmus", help=_FMUS_HELP)
        q.add_argument("--set", action="append", metavar="COMPONENT.PARAM=VALUE",
                       help="set a parameter (checked against its declared range), e.g. lift.rpm=7000")
    for q in (r, v):
        q.add_argument("--scheme", help=f"co-simulation scheme: {' or '.join(SCHEMES)}")
        q.add_argument("--step", help="communication step [s]")
        q.add_argument("--cycles", help="engine cycles to simulate")
    ls = sub.add_parser("list", help="list scenarios, or the ports and parameters of an FMU")
    ls.add_argument("what", choices=["scenarios", "ports"])
    ls.add_argument("fmu", nargs="?", help="an .fmu file, or a model name (built into --fmus if needed)")
    ls.add_argument("--fmus", help=_FMUS_HELP)
    ls.set_defaults(func=cmd_list)
    pl = sub.add_parser("plot", help="(re)draw the plots of a result folder")
    pl.add_argument("result")
    pl.set_defaults(func=cmd_plot)
    sw = sub.add_parser("sweep", help="run a parameter grid on Dask (worker processes)")
    sw.add_argument("grid", nargs="+", metavar="COMPONENT.PARAM=V1,V2,...|A:B:Nlog",
                    help="e.g. lift.rpm=6000,7000,8000 hydraulic.p_S=1.6e7:2.2e7:4lin")
    sw.add_argument("--out", default="results/sweep")
    sw.add_argument("--cycles", default="1", help="engine cycles per point")
    sw.add_argument("--controller", default="CascadeController")
    mc = sub.add_parser("montecarlo", help="plants drawn at random from the robustness report's ranges, on Dask")
    mc.add_argument("--plants", type=int, default=10000)
    mc.add_argument("--seed", type=int, default=2026)
    mc.add_argument("--out", default="results/montecarlo")
    for q, func in ((sw, cmd_sweep), (mc, cmd_montecarlo)):
        q.add_argument("--scheme", choices=SCHEMES, default="gauss-seidel")
        q.add_argument("--fmus", help=_FMUS_HELP)
        q.add_argument("--workers", type=int, default=2)
        q.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a local cluster)")
        q.add_argument("--no-progress", action="store_true")
        q.add_argument("--resume", action="store_true",
                       help="go on with a stopped run in --out: only the points it did not finish are computed")
        q.add_argument("--force", action="store_true", help="replace the run in --out (refused without)")
        q.add_argument("--allow-failures", action="store_true",
                       help="exit 0 when some points fail (not all); without it any failure exits 1")
        q.add_argument("--batch", type=int, help="points per task (default: from the points and workers)")
        q.set_defaults(func=func)
    rp = sub.add_parser("report", help="measure the paper's figures and claims (writes docs/results/)")
    rp.add_argument("name", choices=[*REPORT_NAMES, "all"])
    rp.add_argument("--out", default="docs/results")
    rp.add_argument("--fmus", help=_FMUS_HELP)
    rp.set_defaults(func=cmd_report)
    lp = sub.add_parser("loop", help="engine cycles on the FMUs' cores wired as a plain host wires the FMUs: "
                                     "the figures of each cycle (camless_fmu.studies.cycles)")
    lp.add_argument("--cycles", default="2")
    lp.add_argument("--scheme", choices=SCHEMES, default="gauss-seidel")
    lp.add_argument("--order", default="controller first", help="'controller first', 'lift first', 'plant first' "
                    "or the five components separated by commas, e.g. hydraulic,servo,piezo,controller,lift")
    lp.add_argument("--rpm", help="engine speed [1/min], or one a cycle separated by commas (default 8000)")
    lp.add_argument("--set", action="append", metavar="COMPONENT.PARAM=VALUE", help="e.g. controller.learning=1")
    lp.add_argument("--json", help="write the figures of each cycle to this file")
    lp.set_defaults(func=cmd_loop)
    kt = sub.add_parser("kit", help="import test kits per FMU in the FMI cross-check layout")
    kt.add_argument("names", nargs="*", help="FMUs (default: all)")
    kt.add_argument("--dest", default="kits")
    kt.add_argument("--fmus", help=_FMUS_HELP)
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
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:           # --help, --version, or a usage error (one line, 1)
        return e.code if isinstance(e.code, int) else 1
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
