"""Import test kits in the FMI cross-check layout, and the check of a foreign tool's result.

A kit per FMU (``fmus/2.0/cs/<platform>/camless-fmu/<release>/<Model>/`` below ``--dest``, the
layout of modelica/fmi-cross-check that ``fmpy.cross_check.validate_vendor_repo`` reads; the
release without the build's source hash, so the path a guide quotes stays valid; the ReadMe and
the FMU name the build):

* ``<Model>.fmu``;
* ``<Model>_in.csv``: input signals that exercise what matters for the component, sampled at
  every communication point (a change of an input is a ramp over one step, so a tool that
  interpolates linearly and one that holds the last sample set the same values);
* ``<Model>_ref.csv``: the reference outputs of fmpy's co-simulation of the FMU with those
  inputs, at every communication point;
* ``<Model>_ref.opt``: StartTime, StopTime, StepSize, RelTol of the reference run;
* ``ReadMe.md``: what the inputs do and how to check a result.

:func:`check_import` compares a result exported from any tool against the kit's reference,
signal by signal, with fmpy's band check (``fmpy.cross_check.validate_signal``): at every
sample of the reference the result must lie within a band of ``rel_tol`` of the signal's range
(no horizontal tolerance by default, ``dx = 1`` sample: the tools step on the same grid).
"""

from __future__ import annotations

import math
import platform
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camless_fmu import __version__
from camless_fmu._version import RELEASE

__all__ = ["KITS", "REPLAYS", "build_kits", "kit_dir", "check_import", "SignalCheck", "read_csv", "write_result_csv"]

STEP = 20e-6


def _ramp(t, t0, v0, v1, h=STEP):
    """v0 before t0, v1 one step later, linear in between (a step that every tool sets alike)."""
    return np.clip((t - t0) / h, 0.0, 1.0) * (v1 - v0) + v0


def _chirp(t, t0, f0, f1, T, amp):
    s = np.clip((t - t0) / T, 0.0, 1.0)
    phase = 2 * math.pi * (f0 * s * T + 0.5 * (f1 - f0) * s * s * T)
    return np.where((t >= t0) & (t <= t0 + T), amp * np.sin(phase), 0.0)


def _piezo(t):
    V = _ramp(t, 0.5e-3, 0.0, 100.0) + _chirp(t, 3e-3, 200.0, 3000.0, 4e-3, 30.0)
    return dict(V_in=V, F_z=np.zeros_like(t))


def _servo(t):
    dx = _ramp(t, 0.5e-3, 0.0, 35e-6) + _chirp(t, 2.5e-3, 500.0, 5000.0, 3e-3, 8e-6)
    return dict(dx_p=dx, F_sk=np.zeros_like(t))


def _hydraulic(t):
    # seated (a closing hold), an opening, a closing back onto the seat
    x = _ramp(t, 1e-3, 0.3225e-3, 0.42e-3) + _ramp(t, 3e-3, 0.0, -0.16e-3)
    return dict(x_sk=x, F_ext=np.zeros_like(t))


def _sensor(t):
    return dict(x_v_true=np.interp(t, [0, 2e-3, 6e-3, 8e-3], [0, 0, 8e-3, 8e-3]))


def _controller_inputs(t, fmu_dir):
    """A full 8000 rpm cycle of the references and measurements the controller saw in the
    closed loop (Gauss-Seidel, controller first)."""
    from camless_fmu.studies.runner import simulate_system
    from camless_fmu.cosim.system import default_system

    names = ["x_v_ref", "v_v_ref", "a_v_ref", "x_v", "v_v", "x_p", "v_p"]
    src = {"x_v_ref": "lift", "v_v_ref": "lift", "a_v_ref": "lift", "x_v": "hydraulic",
           "v_v": "hydraulic", "x_p": "servo", "v_p": "servo"}
    res = simulate_system(default_system(fmu_dir), record=[f"{src[n]}.{n}" for n in names])
    return {n: np.interp(t, res.time, res[f"{src[n]}.{n}"]) for n in names}


@dataclass(frozen=True)
class Kit:
    model: str
    stop: float
    inputs: object          # t -> dict of input arrays (or None: no inputs)
    outputs: tuple
    text: str


KITS = {
    "PiezoElectrical": Kit("PiezoElectrical", 8e-3, _piezo, ("V_z", "i", "dx_p", "V_a"),
                           "a 0 -> 100 V step at 0.5 ms (charging along the rising branch, then creep), "
                           "a 200 Hz - 3 kHz chirp of 30 V from 3 ms (hysteresis loops)"),
    "MechanicalServoValve": Kit("MechanicalServoValve", 6e-3, _servo, ("x_p", "v_p", "x_sk", "F_z"),
                                "a 35 um free-stroke step at 0.5 ms (the 2.6 kHz mode), a 0.5 - 5 kHz "
                                "chirp of 8 um from 2.5 ms"),
    "HydraulicValvePlant": Kit("HydraulicValvePlant", 6e-3, _hydraulic, ("x_v", "v_v", "p", "F_gas", "F_sk"),
                               "seated with the closing hold (servo 7.5 um below its null), the servo "
                               "opened to 0.42 mm at 1 ms (lift-off against 700 N, flight), closed to "
                               "0.26 mm at 3 ms (landing on the seat)"),
    "ValveLiftProfile": Kit("ValveLiftProfile", 15e-3, None, ("x_v_ref", "v_v_ref", "a_v_ref", "crank_angle"),
                            "no inputs: one 8000 rpm cycle of the profile"),
    "CascadeController": Kit("CascadeController", 15e-3, "closed-loop", ("V_in", "x_sk_ref", "Q_th_ref"),
                             "one 8000 rpm cycle of the references and measurements the "
                             "controller saw in the closed loop"),
    "PIDCascadeController": Kit("PIDCascadeController", 15e-3, "closed-loop", ("V_in", "x_sk_ref", "Q_th_ref"),
                                "the same inputs as the CascadeController kit"),
    "PositionSensor": Kit("PositionSensor", 10e-3, _sensor, ("x_v",),
                          "a lift ramp 0 -> 8 mm over 2-6 ms (no noise by default)"),
}


def kit_dir(dest, model: str) -> Path:
    plat = {"Linux": "linux64", "Windows": "win64", "Darwin": "darwin64"}.get(platform.system(), "linux64")
    return Path(dest) / "fmus" / "2.0" / "cs" / plat / "camless-fmu" / RELEASE / model


def _write_csv(path: Path, t, columns: dict):
    names = ["time"] + list(columns)
    data = np.column_stack([t] + [np.asarray(columns[n], dtype=float) for n in columns])
    header = ",".join(f'"{n}"' for n in names)
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")


def read_csv(path) -> np.ndarray:
    """A cross-check CSV as a structured array (first column: time)."""
    return np.genfromtxt(path, delimiter=",", names=True, deletechars="", dtype=float)


def _reference(fmu: Path, t, inputs: dict | None, outputs, stop):
    from fmpy import simulate_fmu

    sig = None
    if inputs:
        sig = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in inputs])
        sig["time"] = t
        for n, v in inputs.items():
            sig[n] = v
    r = simulate_fmu(str(fmu), start_time=0.0, stop_time=stop, step_size=STEP, output_interval=STEP,
                     input=sig, output=list(outputs))
    return r


def build_kits(dest="kits", fmu_dir="fmus", names=None) -> list[Path]:
    """Build the kits named (default: all) under ``dest``; returns their folders."""
    from camless_fmu.fmi.build import ensure_fmus
    from camless_fmu.fmi.registry import select

    ensure_fmus(fmu_dir)
    names = select(names, KITS, "kit")
    out = []
    for name in names:
        kit = KITS[name]
        folder = kit_dir(dest, name)
        folder.mkdir(parents=True, exist_ok=True)
        fmu = folder / f"{name}.fmu"
        shutil.copy(Path(fmu_dir) / f"{name}.fmu", fmu)
        n = int(round(kit.stop / STEP))
        t = np.arange(n + 1) * STEP
        inputs = (_controller_inputs(t, fmu_dir) if kit.inputs == "closed-loop"
                  else kit.inputs(t) if kit.inputs else None)
        if inputs:
            _write_csv(folder / f"{name}_in.csv", t, inputs)
        r = _reference(fmu, t, inputs, kit.outputs, kit.stop)
        _write_csv(folder / f"{name}_ref.csv", r["time"], {o: r[o] for o in kit.outputs})
        (folder / f"{name}_ref.opt").write_text(
            f"StartTime,0.0\nStopTime,{kit.stop!r}\nStepSize,{STEP!r}\nRelTol,1e-06\n")
        (folder / "ReadMe.md").write_text(
            f"# {name}: import test kit\n\n"
            f"Inputs (`{name}_in.csv`): {kit.text}. Every input changes as a ramp over one "
            f"communication step, so a tool that interpolates its inputs linearly and one that "
            f"holds the last sample set the same values at the communication points.\n\n"
            f"Run the FMU as a co-simulation FMU from 0 to {kit.stop:g} s with a fixed communication "
            f"step of {STEP:g} s (`{name}_ref.opt`), the inputs of `{name}_in.csv` at every "
            f"communication point, and export the outputs {', '.join(kit.outputs)} at every "
            f"communication point as CSV (time first). Then:\n\n"
            f"    camless-fmu check-import {name} your_result.csv --kits <this kit's root>\n\n"
            f"The reference (`{name}_ref.csv`) is fmpy's run of this FMU (camless-fmu {__version__}).\n")
        out.append(folder)
    return out


@dataclass
class SignalCheck:
    name: str
    passed: bool
    max_deviation: float
    outliers: int
    samples: int
    missing: bool = False


def check_import(model: str, result, kits="kits", rel_tol: float = 1e-3, dx: int = 1) -> list[SignalCheck]:
    """Compare a result (a CSV path or a structured array, time first) with the kit's reference,
    within a band of ``rel_tol`` of each signal's range (in (0, 1])."""
    import warnings

    from camless_fmu.studies.checks import Declaration, check_value

    rel_tol = check_value(Declaration("tolerance", "Real", "", 0.0, 1.0, lo_open=True), rel_tol)

    with warnings.catch_warnings():     # fmpy imports its filters from a deprecated scipy namespace
        warnings.simplefilter("ignore", DeprecationWarning)
        from fmpy.cross_check import validate_signal

    folder = kit_dir(kits, model)
    ref_file = folder / f"{model}_ref.csv"
    if not ref_file.exists():
        raise ValueError(f"no kit for {model!r} under {kits} (expected {ref_file}); build it with "
                         f"camless-fmu kit")
    ref = read_csv(ref_file)
    res = read_csv(result) if not isinstance(result, np.ndarray) else result
    if res.dtype.names is None or len(res) < 2:
        raise ValueError(f"{result}: not a CSV with a header and at least two rows")
    t_ref, t_res = ref[ref.dtype.names[0]], res[res.dtype.names[0]]
    t0, t1 = float(t_ref[0]), float(t_ref[-1])
    checks = []
    for name in ref.dtype.names[1:]:
        if name not in res.dtype.names:
            checks.append(SignalCheck(name, False, math.inf, len(t_ref), len(t_ref), missing=True))
            continue
        _, _, _, outliers = validate_signal(t=t_res, y=res[name], t_ref=t_ref, y_ref=ref[name], t_start=t0,
                                            t_stop=t1, num=len(t_ref), dx=dx, dy=rel_tol)
        dev = float(np.max(np.abs(np.interp(t_ref, t_res, res[name]) - ref[name])))
        n_out = int(np.sum(outliers))
        checks.append(SignalCheck(name, n_out == 0, dev, n_out, len(t_ref)))
    return checks


# -- replaying a kit in a host ---------------------------------------------------------------------
def _kit_files(kits, model):
    folder = kit_dir(kits, model)
    opts = dict(line.split(",") for line in (folder / f"{model}_ref.opt").read_text().split())
    inp = folder / f"{model}_in.csv"
    return folder, float(opts["StopTime"]), float(opts["StepSize"]), (read_csv(inp) if inp.exists() else None)


def replay_fmpy(model: str, kits="kits") -> np.ndarray:
    """The kit run by fmpy's ``simulate_fmu`` (inputs at the communication points)."""
    from fmpy import simulate_fmu

    folder, stop, step, inputs = _kit_files(kits, model)
    return simulate_fmu(str(folder / f"{model}.fmu"), start_time=0.0, stop_time=stop, step_size=step,
                        output_interval=step, input=inputs, output=list(KITS[model].outputs))


def replay_master(model: str, kits="kits") -> np.ndarray:
    """The kit run by this project's master: the FMU fed by a table source of ``_in.csv``."""
    from camless_fmu.cosim.master import FmuSlave, Master
    from camless_fmu.cosim.sources import TableSource

    folder, stop, step, inputs = _kit_files(kits, model)
    fmu = FmuSlave("fmu", folder / f"{model}.fmu")
    slaves, conns = [fmu], []
    if inputs is not None:
        names = inputs.dtype.names[1:]
        src = TableSource("inputs", inputs[inputs.dtype.names[0]], {n: inputs[n] for n in names},
                          units={n: fmu.inputs.get(n, "") for n in names})
        slaves.append(src)
        conns = [("inputs", n, "fmu", n) for n in names]
    res = Master(slaves, conns, step=step, order=[s.name for s in slaves]).run(
        round(stop / step) * step, record=[f"fmu.{o}" for o in KITS[model].outputs])
    return _structured(res.time, {o: res[f"fmu.{o}"] for o in KITS[model].outputs})


def replay_fmu_container(model: str, kits="kits") -> np.ndarray:
    """The kit run by Renault's FMU Container (a compiled C host) around the FMU, simulated by
    fmpy with the inputs exposed by the container."""
    import tempfile

    from fmpy import simulate_fmu

    from camless_fmu.studies.hosts import make_container

    folder, stop, step, inputs = _kit_files(kits, model)
    with tempfile.TemporaryDirectory(prefix="camless_kit_") as tmp:
        tmp = Path(tmp)
        shutil.copy(folder / f"{model}.fmu", tmp / "fmu.fmu")
        rows = ["rule;from_fmu;from_port;to_fmu;to_port", "FMU;fmu.fmu;;;"]
        if inputs is not None:
            rows += [f"INPUT;;in_{n};fmu.fmu;{n}" for n in inputs.dtype.names[1:]]
        rows += [f"OUTPUT;fmu.fmu;{o};;out_{o}" for o in KITS[model].outputs]
        make_container(rows, tmp, "kit", step)
        sig = None
        if inputs is not None:
            sig = np.zeros(len(inputs), dtype=[("time", float)] + [(f"in_{n}", float) for n in inputs.dtype.names[1:]])
            sig["time"] = inputs[inputs.dtype.names[0]]
            for n in inputs.dtype.names[1:]:
                sig[f"in_{n}"] = inputs[n]
        r = simulate_fmu(str(tmp / "kit.fmu"), start_time=0.0, stop_time=stop, step_size=step,
                         output_interval=step, input=sig, output=[f"out_{o}" for o in KITS[model].outputs])
    return _structured(r["time"], {o: r[f"out_{o}"] for o in KITS[model].outputs})


REPLAYS = {"fmpy": replay_fmpy, "master": replay_master, "fmu-container": replay_fmu_container}


def _structured(t, columns: dict) -> np.ndarray:
    out = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in columns])
    out["time"] = t
    for n, v in columns.items():
        out[n] = v
    return out


def write_result_csv(path, result: np.ndarray) -> Path:
    """A structured result as a cross-check CSV (quoted header, time first)."""
    names = result.dtype.names
    _write_csv(Path(path), result[names[0]], {n: result[n] for n in names[1:]})
    return Path(path)


def check_lines(model: str, checks: list, rel_tol: float) -> list[str]:
    """``camless-fmu check-import``'s report of :func:`check_import`: a line a signal, then the
    verdict."""
    width = max(len(c.name) for c in checks)
    lines = []
    for c in checks:
        what = "missing from the result" if c.missing else (
            f"max deviation {c.max_deviation:.6g}, {c.outliers} of {c.samples} samples outside the band")
        lines.append(f"{'pass' if c.passed else 'FAIL'}  {c.name:{width}s}  {what}")
    failed = [c.name for c in checks if not c.passed]
    lines.append(f"{model}: {'FAILED: ' + ', '.join(failed) if failed else 'all signals within the band'} "
                 f"({rel_tol:g} of each signal's range)")
    return lines
