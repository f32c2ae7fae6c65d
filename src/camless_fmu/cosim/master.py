"""Fixed-step co-simulation master on fmpy's FMU2Slave: Jacobi and Gauss-Seidel.

Algorithm, per communication step ``k`` (time ``t_k = t_0 + k h`` from an integer counter):

* **Jacobi**: every input is set from the outputs at ``t_k``, then every FMU steps ``[t_k, t_k+h]``.
  A signal crossing a connection is one step late.
* **Gauss-Seidel**: the FMUs step one after the other in ``order``; each sets its inputs from
  the newest outputs (``t_{k+1}`` for FMUs already stepped, ``t_k`` for the others).

The Gauss-Seidel order is derived from the output dependencies the FMUs declare: an FMU whose
output depends directly on an input (``ModelStructure/Outputs`` ``dependencies``) must come after
the FMU feeding that input. Among FMUs without such a constraint the order of the system file
is kept. A cycle of direct dependencies is an algebraic loop: it is reported with the FMUs and
variables on it. The order can be given explicitly. Initialization propagates start values and
initial outputs through the connections in the order of the ``InitialUnknowns`` dependencies.

FMU status (FMI 2.0, 2.1.3): ``fmi2Warning`` is logged and the run goes on; ``fmi2Discard``,
``fmi2Error`` and ``fmi2Fatal`` stop the run with a :class:`CoSimulationError` that names the
FMU, the time, the status and the FMU's log messages, and carries the results computed so far.
Each slave receives its own FMU's messages (:mod:`camless_fmu.cosim.callbacks`); nothing keeps a
master alive after its run.

The stepping loop calls fmpy's ctypes functions directly on preallocated value-reference and
value arrays.
"""

from __future__ import annotations

import logging
import time as _time

import numpy as np

from camless_fmu.cosim.result import (SCHEMES, STATUS, AlgebraicLoopError, Checkpoint, CoSimulationError,
                                      MasterError, Result)
from camless_fmu.cosim.slaves import FmuSlave, SlaveBase
from camless_fmu.cosim.ordering import gauss_seidel_order, topological_order
from camless_fmu.cosim.units import check_connections

__all__ = ["Master", "FmuSlave", "SlaveBase", "Result", "Checkpoint", "CoSimulationError",
           "AlgebraicLoopError", "MasterError", "STATUS"]

log = logging.getLogger("camless_fmu.cosim.master")


class Master:
    """Fixed-step master over slaves and connections ``(src, output, dst, input)``."""

    SCHEMES = SCHEMES

    def __init__(self, slaves, connections, step: float = 20e-6, scheme: str = "gauss-seidel",
                 order=None, parameters=None, propagate_init: bool = True, exchange_init: bool = True):
        """``propagate_init=False`` starts every connection at 0 in the first step, as
        ``fmpy.ssp.simulate_ssp`` does, instead of at the initial outputs (for comparisons).
        ``exchange_init=False`` exchanges nothing during initialization, as simple hosts do:
        each FMU initializes from the start values of its inputs, and the first step hands it
        the initial outputs of its sources."""
        self.slaves = list(slaves)
        self.by_name = {s.name: s for s in self.slaves}
        if len(self.by_name) != len(self.slaves):
            raise MasterError("duplicate component names")
        if scheme not in self.SCHEMES:
            raise MasterError(f"scheme {scheme!r} is not one of {', '.join(self.SCHEMES)}")
        if not (step > 0.0 and np.isfinite(step)):
            raise MasterError(f"communication step {step!r} s must be positive and finite")
        self.step, self.scheme = float(step), scheme
        self.connections = [tuple(c) for c in connections]
        self.parameters = parameters or {}
        self.propagate_init = propagate_init
        self.exchange_init = exchange_init
        self._check_connections()
        self.order = gauss_seidel_order(self.slaves, self.connections, order)
        self.init_order = topological_order(self.slaves, self.connections, "init")

    @classmethod
    def from_system(cls, system, step: float = 20e-6, scheme: str = "gauss-seidel", order=None,
                    parameters=None, slaves=None, **kwargs) -> "Master":
        """A master over a :class:`~camless_fmu.cosim.system.System`: one :class:`FmuSlave` per
        component (``slaves`` may replace some by name), its connections, and its parameter
        values unless ``parameters`` is given."""
        given = {s.name: s for s in (slaves or ())}
        built = [given.get(c.name) or FmuSlave(c.name, c.source) for c in system.components]
        conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections]
        if parameters is None:
            parameters = {c.name: dict(c.parameters) for c in system.components if c.parameters}
        return cls(built, conns, step=step, scheme=scheme, order=order, parameters=parameters, **kwargs)

    # -- checks and graphs -------------------------------------------------------------------
    def _check_connections(self):
        self.feeds = check_connections(self.connections, {s.name: s.outputs for s in self.slaves},
                                       {s.name: s.inputs for s in self.slaves}, MasterError)

    # -- run ---------------------------------------------------------------------------------
    def _bind(self, record):
        """Bind connected inputs and the outputs needed (connections and recording)."""
        self._in = {s.name: [] for s in self.slaves}
        self._src = {s.name: [] for s in self.slaves}
        needed = {s.name: [] for s in self.slaves}
        for (dst, inp), (src, out) in self.feeds.items():
            if out not in needed[src]:
                needed[src].append(out)
        for comp, var in record:
            s = self.by_name[comp]
            if var in s.outputs and var not in needed[comp] and getattr(s, "types", {}).get(var, "Real") == "Real":
                needed[comp].append(var)
        for s in self.slaves:
            ins = sorted((inp for (dst, inp) in self.feeds if dst == s.name), key=list(s.inputs).index)
            self._in[s.name] = ins
            s.bind(ins, needed[s.name])
        self._needed = needed
        self._out_index = {(n, v): i for n, vs in needed.items() for i, v in enumerate(vs)}
        for s in self.slaves:
            self._src[s.name] = [(self.feeds[(s.name, inp)][0], self._out_index[self.feeds[(s.name, inp)]])
                                 for inp in self._in[s.name]]

    def _inputs_for(self, name, buf):
        return [buf[src][i] for src, i in self._src[name]]

    def _status_after_step(self, s, t, st, finish, rows):
        """fmi2Warning: log and go on (returns None); discard, error, fatal: raise with the results."""
        if st > 1:
            self._failed_slave = s
            self._fail(s, t, st, finish(rows, "failed"))
        log.warning("%s: warning in fmi2DoStep at t = %.9g s: %s", s.name, t, s.messages()[-1:])
        return None

    def _fail(self, s, t, status, result):
        if hasattr(s, "_status"):
            s._status(status)
        msgs = s.messages()
        text = "; ".join(dict.fromkeys(m for _, m in msgs[-5:])) or "no message"
        raise CoSimulationError(f"{s.name} returned {STATUS[status]} in fmi2DoStep at t = {t:.9g} s: {text}",
                                component=s.name, time=t, status=STATUS[status], messages=msgs, result=result)

    def _record_plan(self, record):
        """Checked (component, variable) pairs, their units, and where each value is read."""
        record = [tuple(r.split(".", 1)) if isinstance(r, str) else tuple(r) for r in (record or [])]
        for comp, var in record:
            if comp not in self.by_name or (var not in self.by_name[comp].outputs
                                             and var not in self.by_name[comp].inputs):
                raise MasterError(f"cannot record {comp}.{var}: no such output or input")
        self._bind(record)
        units = {f"{c}.{v}": (self.by_name[c].outputs.get(v) if v in self.by_name[c].outputs
                              else self.by_name[c].inputs[v]) for c, v in record}
        plan = []
        for c, v in record:
            if (c, v) in self._out_index:
                plan.append(("buf", c, self._out_index[(c, v)]))
            elif v in self.by_name[c].inputs and (c, v) in self.feeds:
                src = self.feeds[(c, v)]
                plan.append(("buf", src[0], self._out_index[src]))
            else:
                plan.append(("get", c, v))
        return record, units, plan

    def _initialise(self, start_time, stop_time, started, resume):
        """Instantiate, set parameters, propagate the initial outputs through the connections
        (until they settle), leave initialization; returns the exchanged values."""
        for s in self.slaves:
            s.instantiate(start_time, stop_time)
            started.append(s)
            if s.name in self.parameters:
                s.set_parameters(self.parameters[s.name])
            s.enter_init()
        buf = {name: list(self.by_name[name].get_outputs()) for name in self.init_order}
        last = {}       # the inputs each FMU was last given: values it already has are not set again
        for _ in range(len(self.slaves) + 1 if self.propagate_init and self.exchange_init else 0):
            changed = False
            for name in self.init_order:
                s = self.by_name[name]
                if self._in[name]:
                    u = self._inputs_for(name, buf)
                    if u != last.get(name):
                        s.set_inputs(u)
                        last[name] = u
                new = list(s.get_outputs())
                changed = changed or new != buf[name]
                buf[name] = new
            if not changed:
                break
        for name in self.init_order:
            s = self.by_name[name]
            s.exit_init()
            buf[name] = list(s.get_outputs())
        if not self.propagate_init:
            buf = {name: [0.0] * len(v) for name, v in buf.items()}
        if resume is not None:
            for sl in self.slaves:
                sl.restore_state(resume.states[sl.name])
            buf = {name: list(v) for name, v in resume.buffers.items()}
        return buf

    def _teardown(self, started):
        """Terminate and free every instance; an FMU that failed is freed without terminating."""
        failed, self._failed_slave = getattr(self, "_failed_slave", None), None
        for s in started:
            try:
                if s is not failed:
                    s.terminate()
            except Exception:  # noqa: BLE001 - terminating after a failure must not mask it
                pass
            try:
                s.free()
            except Exception:  # noqa: BLE001
                pass

    def run(self, stop_time: float, start_time: float = 0.0, record=None, record_every: int = 1,
            progress: bool = False, checkpoint_at: float | None = None, resume: Checkpoint | None = None) -> Result:
        """Simulate from ``start_time`` to ``stop_time``; ``record`` is a list of 'component.variable'.

        ``checkpoint_at``: save the whole co-simulation at that time into ``result.checkpoint``;
        ``resume``: continue from such a checkpoint (fresh instances, states restored) instead of
        from the start; the recording then begins at the checkpoint's time.
        """
        h = self.step
        n = int(round((stop_time - start_time) / h))
        k0 = resume.k if resume is not None else 0
        k_ck = None if checkpoint_at is None else int(round((checkpoint_at - start_time) / h))
        if n < 1 or abs(n * h - (stop_time - start_time)) > 1e-6 * h:
            raise MasterError(f"stop time {stop_time} s is not a whole number of {h} s steps after "
                              f"{start_time} s")
        record, units, rec_plan = self._record_plan(record)
        record_every = max(int(record_every), 1)
        n_rec = (n - k0) // record_every + 1
        data = np.full((n_rec, len(record)), np.nan)
        times = start_time + (k0 + np.arange(n_rec) * record_every) * h
        names = [f"{c}.{v}" for c, v in record]
        result = Result(times, {}, units, scheme=self.scheme, step=h, order=list(self.order))

        def finish(rows, status, message=""):
            result.time = times[:rows]
            result.signals = {nm: data[:rows, j].copy() for j, nm in enumerate(names)}
            result.status, result.message = status, message
            result.steps_done = steps_done
            result.wall_time = _time.perf_counter() - wall
            return result

        wall = _time.perf_counter()
        steps_done = 0
        rows = 0
        started = []
        try:
            buf = self._initialise(start_time, stop_time, started, resume)

            def record_row(j):
                for col, (kind, c, x) in enumerate(rec_plan):
                    data[j, col] = buf[c][x] if kind == "buf" else self.by_name[c].get_output_values([x])[0]

            record_row(0)
            rows = 1
            bar = None
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=n, unit="step", delay=1.0, mininterval=0.5, leave=False)
            order = [self.by_name[x] for x in self.order]
            slaves = self.slaves
            jacobi = self.scheme == "jacobi"
            loop_start = _time.perf_counter()
            # per slave, in stepping order: its name, where its inputs come from (None without
            # inputs) and its bound calls
            plan = [(s, s.name, self._src[s.name] if self._in[s.name] else None, s.set_inputs, s.do_step,
                     s.get_outputs) for s in (slaves if jacobi else order)]
            for k in range(k0, n):
                t = start_time + k * h
                if jacobi:
                    new_in = [None if src is None else [buf[a][i] for a, i in src] for _, _, src, *_ in plan]
                    for (s, _, src, set_inputs, do_step, _), u in zip(plan, new_in):
                        if src is not None:
                            set_inputs(u)
                        st = do_step(t, h)
                        if st:
                            self._status_after_step(s, t, st, finish, rows)
                    for _, name, _, _, _, get_outputs in plan:
                        buf[name] = get_outputs()
                else:
                    for s, name, src, set_inputs, do_step, get_outputs in plan:
                        if src is not None:
                            set_inputs([buf[a][i] for a, i in src])
                        st = do_step(t, h)
                        if st:
                            self._status_after_step(s, t, st, finish, rows)
                        buf[name] = get_outputs()
                steps_done = k + 1
                if (steps_done - k0) % record_every == 0:
                    record_row(rows)
                    rows += 1
                if steps_done == k_ck:
                    result.checkpoint = Checkpoint(k=steps_done, time=start_time + steps_done * h,
                                                   states={sl.name: sl.serialize_state() for sl in slaves},
                                                   buffers={nm: list(v) for nm, v in buf.items()})
                if bar is not None:
                    bar.update(1)
            if bar is not None:
                bar.close()
            result.loop_time = _time.perf_counter() - loop_start
            return finish(rows, "complete")
        except KeyboardInterrupt:
            return finish(rows, "interrupted", f"interrupted after {steps_done} of {n} steps")
        except CoSimulationError as e:
            if e.result is None:
                e.result = finish(rows, "failed", str(e))
            else:
                e.result.message = str(e)
            raise
        finally:
            self._teardown(started)
