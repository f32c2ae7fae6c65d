"""Run a system in a third-party co-simulation engine instead of this project's master.

``run_libcosim`` loads every FMU into OSP libcosim (``libcosimpy``, a C++ engine), wires them as
the system says, sets the parameter values as initial values and steps libcosim's fixed-step
algorithm (every FMU from the values of the previous communication point: Jacobi), recording
through a last-value observer. The result is a :class:`camless_fmu.cosim.master.Result`, the same as
the master's, so every plot and metric works on it.
"""

from __future__ import annotations

import time as _time

import numpy as np

from camless_fmu.cosim.master import MasterError, Result
from camless_fmu.cosim.system import System, fmu_ports

__all__ = ["run_libcosim"]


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
    idx, vr, types = {}, {}, {}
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
