"""Run a system in a third-party co-simulation engine instead of this project's master.

``run_libcosim`` loads every FMU into OSP libcosim (``libcosimpy``, a C++ engine), wires them as
the system says, sets the parameter values as initial values and steps libcosim's fixed-step
algorithm (every FMU from the values of the previous communication point: Jacobi), recording
through a last-value observer.

``run_fmu_container`` builds the system into one FMU with Renault's FMU Container
(``fmu-manipulation-toolbox``: a compiled C host inside an FMU, configured by a CSV of links),
in its default parallel mode (every embedded FMU from the values of the previous step: Jacobi),
and simulates that FMU with fmpy. The container starts the embedded FMUs of a loop from their
input start values (it does not propagate initial outputs around a loop).

``run_ssp`` writes the system as an SSP and runs it in ``fmpy.ssp.simulate_ssp``; ``run_ecos``
runs it in Vico's ecos (``ecospy``). All of them step every FMU from the values of the previous
communication point (Jacobi) and wire only what the system connects: the physical ports.

Each returns a :class:`camless_fmu.cosim.master.Result`, the same as the master's, so every plot
and metric works on it.
"""

from __future__ import annotations

import shutil
import tempfile
import time as _time
from pathlib import Path

import numpy as np

from camless_fmu.cosim.master import MasterError, Result
from camless_fmu.cosim.system import System, fmu_ports

__all__ = ["run_libcosim", "build_fmu_container", "make_container", "run_fmu_container", "run_ssp", "run_ecos",
           "ENGINES"]


def run_libcosim(system: System, stop_time: float, step: float = 20e-6, record=None) -> Result:
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except ImportError as e:
        raise MasterError(f"libcosim is not installed ({e}); pip install libcosimpy") from None
    log_output_level(CosimLogLevel.ERROR)
    step_ns = int(round(step * 1e9))
    if abs(step_ns * 1e-9 - step) > 1e-15:
        raise MasterError(f"libcosim keeps time in integer nanoseconds; {step} s is not a whole number of them")
    n = int(round(stop_time / step))
    ex = CosimExecution.from_step_size(step_size=step_ns)
    idx, vr = {}, {}
    for c in system.components:
        ports = fmu_ports(c.source)
        i = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(c.source), instance_name=c.name))
        if i < 0:
            raise MasterError(f"libcosim could not load {c.name} from {c.source}")
        idx[c.name] = i
        for v in ex.slave_variables(i):
            vr[(c.name, v.name.decode())] = v.reference
        for pname, value in c.parameters.items():
            t = ports["parameters"][pname][0]
            ref = vr[(c.name, pname)]
            ok = (ex.real_initial_value(i, ref, float(value)) if t == "Real" else
                  ex.integer_initial_value(i, ref, int(value)) if t == "Integer" else
                  ex.boolean_initial_value(i, ref, bool(value)))
            if ok not in (0, True):
                raise MasterError(f"libcosim refused {c.name}.{pname} = {value}")
    for con in system.connections:
        ok = ex.connect_real_variables(idx[con.start_element], vr[(con.start_element, con.start_connector)],
                                       idx[con.end_element], vr[(con.end_element, con.end_connector)])
        if ok not in (0, True):
            raise MasterError(f"libcosim refused the connection {con}")
    record = [tuple(r.split(".", 1)) for r in (record or [])]
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    data = np.full((n + 1, len(record)), np.nan)
    plan = [(idx[c], [vr[(c, v)]]) for c, v in record]
    wall = _time.perf_counter()
    status = "complete"
    message = ""
    done = 0
    for k in range(n + 1):
        if k > 0:
            if not ex.step():
                status, message = "failed", f"libcosim step {k} failed at t = {(k - 1) * step:.9g} s"
                break
            done = k
        for j, (i, refs) in enumerate(plan):
            data[k, j] = obs.last_real_values(i, refs)[0]
    rows = done + 1
    times = np.arange(rows) * step
    sig = {f"{c}.{v}": data[:rows, j].copy() for j, (c, v) in enumerate(record)}
    return Result(times, sig, {}, status=status, message=message, scheme="libcosim (fixed step)", step=step,
                  wall_time=_time.perf_counter() - wall, steps_done=done)


def _container_name(name: str) -> str:
    # the container names its internal links "fmu.port" itself: outputs need other names
    return name.replace(".", "__")


def _start_text(kind: str | None, value) -> str:
    """A start value as the FMU Container reads it: a Boolean as ``true``/``false`` (it refuses
    ``1``), an Integer without a fraction, a Real as it is (``kind``: the variable's type)."""
    if kind == "Boolean":
        return "true" if float(value) else "false"
    if kind in ("Integer", "Enumeration"):
        return str(int(round(float(value))))
    return str(value)


def build_fmu_container(system: System, out, step: float = 20e-6, record=(), sequential: bool = False) -> Path:
    """The system as one FMU of Renault's FMU Container; ``record`` names (``comp.var``) become its
    outputs ``comp__var``. Parameter values of the system are set as start values of the embedded FMUs."""
    import importlib.util

    from fmpy import read_model_description

    if importlib.util.find_spec("fmu_manipulation_toolbox") is None:
        raise MasterError("the FMU Container is not installed; pip install fmu-manipulation-toolbox")
    out = Path(out)
    files = {}
    with tempfile.TemporaryDirectory(prefix="camless_container_") as tmp:
        tmp = Path(tmp)
        for c in system.components:
            files[c.name] = f"{c.name}.fmu"          # one file per instance: the container names them so
            shutil.copy(c.source, tmp / files[c.name])
        rows = ["rule;from_fmu;from_port;to_fmu;to_port"]
        rows += [f"FMU;{f};;;" for f in files.values()]
        rows += [f"LINK;{files[c.start_element]};{c.start_connector};{files[c.end_element]};{c.end_connector}"
                 for c in system.connections]
        for name in dict.fromkeys(record):
            comp, var = name.split(".", 1)
            rows.append(f"OUTPUT;{files[comp]};{var};;{_container_name(name)}")
        for c in system.components:
            kinds = {v.name: v.type for v in read_model_description(str(c.source), validate=False).modelVariables}
            rows += [f"START;{files[c.name]};{k};{_start_text(kinds.get(k), v)};" for k, v in c.parameters.items()]
        built = make_container(rows, tmp, "system", step, sequential)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(built, out)
    return out


def make_container(rows, folder: Path, name: str, step: float, sequential: bool = False) -> Path:
    """Build ``folder/name.fmu`` with the FMU Container from the CSV ``rows`` (links, inputs,
    outputs, start values) over the FMUs in ``folder``; only explicit inputs and outputs."""
    import logging

    from fmu_manipulation_toolbox.assembly import Assembly

    (folder / f"{name}.csv").write_text("\n".join(rows) + "\n")
    tool_log = logging.getLogger("fmu_manipulation_toolbox")
    level = tool_log.level
    tool_log.setLevel(logging.CRITICAL)      # its warnings name every unconnected diagnostic output
    try:
        Assembly(f"{name}.csv", fmu_directory=folder, default_step_size=step, default_auto_input=False,
                 default_auto_output=False, default_sequential=sequential).make_fmu()
    finally:
        tool_log.setLevel(level)
    built = folder / f"{name}.fmu"
    if not built.exists():
        raise MasterError(f"the FMU Container did not build {built.name}")
    return built


def run_fmu_container(system: System, stop_time: float, step: float = 20e-6, record=None) -> Result:
    """Build the FMU Container of the system and simulate it with fmpy (parallel mode)."""
    import fmpy

    record = list(dict.fromkeys(record or []))
    with tempfile.TemporaryDirectory(prefix="camless_container_run_") as tmp:
        fmu = build_fmu_container(system, Path(tmp) / "system.fmu", step=step, record=record)
        wall = _time.perf_counter()
        n = int(round(stop_time / step))
        try:
            r = fmpy.simulate_fmu(str(fmu), stop_time=n * step, step_size=step, output_interval=step,
                                  output=[_container_name(x) for x in record])
        except Exception as e:  # noqa: BLE001 - fmpy raises plain exceptions
            raise MasterError(f"the FMU Container failed: {e}") from None
    sig = {name: np.asarray(r[_container_name(name)], dtype=float) for name in record}
    times = np.asarray(r["time"], dtype=float)
    return Result(times, sig, {}, status="complete", scheme="FMU Container (parallel)", step=step,
                  wall_time=_time.perf_counter() - wall, steps_done=len(times) - 1)


def _parameter_set(system: System):
    """The system's parameters as an fmpy ``ParameterSet``: ``simulate_ssp`` does not read the
    SSD's parameter bindings, it takes the values as an argument."""
    from fmpy.ssp.ssd import Parameter, ParameterSet

    ps = ParameterSet(name="system")
    for c in system.components:
        for k, v in c.parameters.items():
            ps.parameters.append(Parameter(name=f"{c.name}.{k}", type="Real", value=v))
    return ps


def run_ssp(system: System, stop_time: float, step: float = 20e-6, record=None) -> Result:
    """Write the system as an SSP (its connections: the physical wiring) and run it in
    ``fmpy.ssp.simulate_ssp`` (Jacobi; every connection starts at 0 in the first step)."""
    from fmpy.ssp.simulation import simulate_ssp

    from camless_fmu.cosim.system import write_ssp

    record = list(dict.fromkeys(record or []))
    n = int(round(stop_time / step))
    with tempfile.TemporaryDirectory(prefix="camless_ssp_run_") as tmp:
        ssp = write_ssp(system, Path(tmp) / "system.ssp")
        wall = _time.perf_counter()
        try:
            r = simulate_ssp(str(ssp), stop_time=n * step, step_size=step, parameter_set=_parameter_set(system))
        except Exception as e:  # noqa: BLE001 - fmpy raises plain exceptions
            raise MasterError(f"fmpy.ssp.simulate_ssp failed: {e}") from None
    names = r.dtype.names
    sig = {}
    for name in record:
        comp, var = name.split(".", 1)
        for key in (name, f"{comp}/{var}", f"{comp}.{var}"):
            if key in names:
                sig[name] = np.asarray(r[key], dtype=float)
                break
        else:
            raise MasterError(f"fmpy.ssp.simulate_ssp did not record {name} (it has: {', '.join(names[:8])}, ...)")
    return Result(np.asarray(r["time"], dtype=float), sig, {}, status="complete", scheme="fmpy.ssp (Jacobi)",
                  step=step, wall_time=_time.perf_counter() - wall, steps_done=n)


def _load_ecos():
    """``ecospy``, with the oneTBB library it links loaded from the environment first (the ``tbb``
    wheel puts ``libtbb.so.12`` under the environment's ``lib/``, off the loader's path)."""
    import ctypes
    import glob
    import os
    import sys

    for lib in glob.glob(os.path.join(sys.prefix, "lib", "libtbb.so.12")):
        ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
    try:
        import ecospy
    except (ImportError, OSError) as e:
        raise MasterError(f"Vico/ecos is not usable here ({e}); pip install ecospy tbb") from None
    return ecospy


def run_ecos(system: System, stop_time: float, step: float = 20e-6, record=None) -> Result:
    """Run the system in Vico's ecos engine (``ecospy``, C++, fixed step: Jacobi): the FMUs and
    the connections as the system says, the parameter values as an initial parameter set."""
    ecospy = _load_ecos()
    record = list(dict.fromkeys(record or []))
    n = int(round(stop_time / step))
    ident = lambda comp, var: f"{comp}::{var}"  # noqa: E731 - ecos names a variable instance::name
    structure = ecospy.EcosSimulationStructure()
    try:
        for c in system.components:
            structure.add_model(c.name, str(Path(c.source).resolve()))
        for c in system.connections:
            structure.make_real_connection(ident(c.start_element, c.start_connector),
                                           ident(c.end_element, c.end_connector))
        params = {ident(c.name, k): v for c in system.components for k, v in c.parameters.items()}
        if params:
            structure.add_parameter_set("initial", params)
        sim = ecospy.EcosSimulation(structure=structure, step_size=step)
    except Exception as e:  # noqa: BLE001 - ecospy raises plain exceptions
        raise MasterError(f"ecos could not build the system: {e}") from None
    wall = _time.perf_counter()
    data = np.full((n + 1, len(record)), np.nan)
    try:
        sim.init(parameter_set="initial" if params else None)
        for k in range(n + 1):
            if k:
                sim.step(1)
            for j, name in enumerate(record):
                comp, var = name.split(".", 1)
                data[k, j] = sim.get_real(ident(comp, var))
        sim.terminate()
    except Exception as e:  # noqa: BLE001
        raise MasterError(f"ecos failed: {e}") from None
    finally:
        sim.free()
    return Result(np.arange(n + 1) * step, {name: data[:, j] for j, name in enumerate(record)}, {},
                  status="complete", scheme="ecos (Jacobi)", step=step, wall_time=_time.perf_counter() - wall,
                  steps_done=n)


#: engine name -> (run function, what its schedule is)
ENGINES = {"libcosim": (run_libcosim, "libcosim fixed step (Jacobi)"),
           "fmu-container": (run_fmu_container, "FMU Container, parallel (Jacobi)"),
           "ssp": (run_ssp, "fmpy.ssp.simulate_ssp (Jacobi)"),
           "ecos": (run_ecos, "Vico/ecos fixed step (Jacobi)")}
