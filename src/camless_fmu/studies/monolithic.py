"""Monolithic reference: the physics cores and the controller stepped in one Python loop.

No FMI is involved. The controller samples every Ts; between samples the plant cores exchange
their coupling signals every ``step`` seconds in the order piezo -> servo -> hydraulic (the
newest value of each signal is used, the piezo sees the stack force of the previous exchange).
With ``step = Ts`` this is the data flow of the Gauss-Seidel co-simulation with the controller
first; with a ``step`` much smaller than Ts it is the tightly coupled reference against which the
co-simulation's coupling error is measured.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.pid import PIDCascadeController
from camless_fmu.physics.params import ControllerModel
from camless_fmu.physics.hydraulic import HydraulicPlant
from camless_fmu.physics.lift import LiftProfile
from camless_fmu.physics.params import (ControllerParams, HydraulicParams, LiftProfileParams, PIDParams,
                     PiezoElectricalParams, ServoValveParams)
from camless_fmu.physics.piezo import PiezoElectrical
from camless_fmu.physics.servo import ServoValve

__all__ = ["ActuatorConfig", "SIGNALS", "initial_plant", "simulate_monolithic"]

#: Recorded signals (name -> unit), the same names the FMU outputs carry.
SIGNALS = {
    "x_v_ref": "m", "v_v_ref": "m/s", "x_v": "m", "v_v": "m/s", "V_in": "V", "V_z": "V",
    "i": "A", "dx_p": "m", "x_p": "m", "v_p": "m/s", "x_sk": "m", "F_z": "N", "F_load": "N",
    "F_gas": "N", "F_sk": "N", "Q_th": "m3/s", "p": "Pa", "x_sk_ref": "m", "v_seat": "m/s",
}


@dataclass
class ActuatorConfig:
    """The nominal actuator and its controller; every record can be replaced."""

    piezo: PiezoElectricalParams = field(default_factory=PiezoElectricalParams)
    servo: ServoValveParams = field(default_factory=ServoValveParams)
    hydraulic: HydraulicParams = field(default_factory=HydraulicParams)
    lift: LiftProfileParams = field(default_factory=LiftProfileParams)
    controller: ControllerParams | PIDParams = field(default_factory=ControllerParams)
    model: ControllerModel | None = None   # None: the controller's model equals the plant

    def controller_model(self) -> ControllerModel:
        return self.model or ControllerModel.from_plant(self.piezo, self.servo, self.hydraulic)

    def make_controller(self):
        cls = PIDCascadeController if isinstance(self.controller, PIDParams) else CascadeController
        return cls(self.controller, self.controller_model())


def initial_plant(cfg: ActuatorConfig, ctrl):
    """The three plant cores initialized as the master propagates it: the controller's start
    voltage (the hold equilibrium by default) -> piezo -> servo -> valve, then the stack force
    back to the piezo. Returns (piezo, servo, hydraulic)."""
    pz, sv, hy = PiezoElectrical(cfg.piezo), ServoValve(cfg.servo), HydraulicPlant(cfg.hydraulic)
    pz.reset(V_in=ctrl.V_in, F_z=0.0)
    sv.reset(dx_p=pz.dx_p, F_sk=0.0)
    hy.reset(x_sk=sv.x_sk)
    sv.F_sk = hy.F_sk
    pz.reset(V_in=ctrl.V_in, F_z=sv.F_z)
    return pz, sv, hy


def simulate_monolithic(cfg: ActuatorConfig | None = None, stop_time: float | None = None,
                        step: float | None = None, record_every: int | None = None,
                        F_ext=None) -> dict:
    """Run the closed loop; returns arrays of :data:`SIGNALS` sampled at every Ts (every
    ``record_every`` Ts, and the last sample), plus ``time``.

    ``step`` is the plant exchange step (default Ts; it must divide Ts). ``F_ext(t)`` is an
    optional external force on the valve.
    """
    cfg = cfg or ActuatorConfig()
    ctrl = cfg.make_controller()
    Ts = ctrl.Ts
    step = Ts if step is None else step
    n_sub = int(round(Ts / step))
    if n_sub < 1 or abs(n_sub * step - Ts) > 1e-9 * Ts:
        raise ValueError(f"step {step} s must divide Ts = {Ts} s")
    lift = LiftProfile(cfg.lift)
    if stop_time is None:
        stop_time = lift.cycle_time
    n = int(round(stop_time / Ts))
    every = 1 if record_every is None else int(record_every)
    if every < 1:
        raise ValueError(f"record_every = {record_every!r} must be a positive number of samples")
    samples = list(range(0, n, every)) + [n]
    pz, sv, hy = initial_plant(cfg, ctrl)
    rec = {k: np.empty(len(samples)) for k in SIGNALS}
    rec["time"] = np.array(samples, dtype=float) * Ts
    wall = _time.perf_counter()

    def record(j, ref):
        r = rec
        r["x_v_ref"][j], r["v_v_ref"][j] = ref[0], ref[1]
        r["x_v"][j], r["v_v"][j] = hy.x_v, hy.v
        r["V_in"][j], r["V_z"][j], r["i"][j], r["dx_p"][j] = ctrl.V_in, pz.V_z, pz.i, pz.dx_p
        r["x_p"][j], r["v_p"][j], r["x_sk"][j], r["F_z"][j] = sv.x, sv.v, sv.x_sk, sv.F_z
        r["F_load"][j] = sv.F_load
        r["F_gas"][j], r["F_sk"][j], r["Q_th"][j], r["p"][j] = hy.F_gas, hy.F_sk, hy.Q_th, hy.pressure
        r["x_sk_ref"][j], r["v_seat"][j] = ctrl.x_sk_ref, hy.v_seat

    ref = lift.evaluate(0.0)
    i_rec = 0
    for k in range(n):
        t = k * Ts
        ref = lift.evaluate(t)
        if k % every == 0:
            record(i_rec, ref)
            i_rec += 1
        V = ctrl.sample(ref[0], ref[1], ref[2], hy.x_v, hy.v, sv.x, sv.v)
        if n_sub == 1 and F_ext is None:
            pz.step(V, sv.F_z, step)
            sv.step(pz.dx_p, hy.F_sk, step)
            hy.step(sv.x_sk, 0.0, step)
        else:
            for j in range(n_sub):
                pz.step(V, sv.F_z, step)
                sv.step(pz.dx_p, hy.F_sk, step)
                hy.step(sv.x_sk, 0.0 if F_ext is None else F_ext(t + j * step), step)
        if not math.isfinite(hy.x_v + sv.x + pz.V_z):
            rec = {k2: v[:i_rec] for k2, v in rec.items()}
            rec["diverged_at"] = (k + 1) * Ts
            break
    else:
        record(i_rec, lift.evaluate(n * Ts))
    rec["wall_time"] = _time.perf_counter() - wall
    return rec
