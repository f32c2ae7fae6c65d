"""Hydraulic valve plant: servo-valve flow, the linear model of Fig. 7, valve seat, gas force.

Servo valve (four-way, closed centre, Fig. 3). The servo piston opens P->A (and B->T) above
its middle position x_null and A->T (P->B) below it. Linearised about zero load pressure
(Merritt), the theoretical flow is::

    Q_th = K_q (x_SK - x_null),     K_q = C_d w sqrt(p_S / rho)

and the flow-pressure coefficient of the valve is lumped with the leakage into the pressure
conductance G_p of the chamber (it is the "hydraulic part" of Fig. 7).

Linear model of Fig. 7, eqs. (43)-(48), written with its two first-order blocks as states:
the load pressure p of the hydraulic block and the valve velocity V_V = v of the mechanical
block, plus the valve position x_v as the integral of the velocity::

    b_m   = Q_th - (A_AK + K2Lidx) v                                     (43), (46), (47)
    T_H p' = V_H b_m - p                          V_H = 1/G_p, T_H = V_0/(beta G_p)
    T_M v' = V_M (A_AK p + F_ext - F_gas) - v     V_M = 1/d_v, T_M = m_v/d_v
    x_v'  = v

With F_ext = F_gas = 0 this is exactly V_V(s)/Q_th(s) = d_m/(a_m s^2 + b_m s + c_m), eqs.
(49)-(53); the gas force enters where Fig. 7 has the force on the piston, at the input of the
mechanical block. The load pressure is limited to [-p_S, p_S]: beyond supply the linear model
does not hold (it happens with the valve held on its seat and the servo fully open).

Valve seat. The valve cannot go below x_v = 0. Free flight ends when x_v reaches 0 (located
on the exact solution inside the step); the velocity there is the seating velocity. Seated,
v = x_v = 0 and only p evolves; the valve lifts off when A_AK p + F_ext exceeds the gas force.

Gas force (combustion back pressure on the exhaust valve, closing direction)::

    F_gas = F_peak exp(-x_v / x_gas)     while the valve opens

It is armed while the valve is seated and disarmed as soon as the lifted valve moves back
(v < 0), so it does not act again when the valve closes. Inside a step it is held at its value
at the predicted mid-step position (second order in the step).

Outputs also include the steady flow force on the servo piston along +x_SK, which is how the
gas load reaches the servo valve and the piezo::

    F_sk = -K_ff (x_SK - x_null) (p_S - sign(x_SK - x_null) p),  K_ff = 2 C_d cos 69deg w (1 - c)

with c the flow-force compensation of the spool.

Numerics: the free and seated dynamics are linear with held inputs and integrated exactly
(matrix exponentials precomputed per step size); seat impact and lift-off are located inside
the step. Stable for any step.
"""

from __future__ import annotations

import math
import random

import numpy as np

from camless_fmu.physics.gas import gas_force
from camless_fmu.physics.linear import AffineFlow, bisect_event
from camless_fmu.physics.params import HydraulicParams
from camless_fmu.physics.params.views import HydraulicView

__all__ = ["HydraulicPlant"]


def _landing(flow, x0, w, dt: float) -> float:
    """When in ``[0, dt]`` the valve position (the flow's third state, from ``x0`` with forcing
    ``w``) reaches the seat (the event location of :meth:`HydraulicPlant.step`)."""
    return bisect_event(lambda t: (flow.step_uncached(x0, w, t)[2] if t > 0 else x0[2]), 0.0, dt, tol=1e-11)


class HydraulicPlant:
    """Steppable hydraulic valve plant.

    Inputs per step: ``x_sk`` [m] servo piston position, ``F_ext`` [N] external force on the
    valve along +x_v. Outputs: ``x_v`` [m], ``v_v`` [m/s], ``Q_th`` [m3/s], ``F_gas`` [N],
    ``F_sk`` [N], ``p`` [Pa], ``seated``, ``v_seat`` [m/s] (speed of the last landing).
    """

    def __init__(self, params: HydraulicParams | None = None):
        self.p = p = params or HydraulicParams()
        self._p = HydraulicView(p)   # what the step and the outputs read
        A_e = p.A_AK + p.K2Lidx
        self.A_e = A_e
        self.free = AffineFlow([[-1.0 / p.T_H, -p.V_H * A_e / p.T_H, 0.0],
                                [p.V_M * p.A_AK / p.T_M, -1.0 / p.T_M, 0.0],
                                [0.0, 1.0, 0.0]])
        self.K_q = p.K_q
        self.K_ff = p.K_flow_force
        self._decay = {}          # dt -> exp(-dt / T_H), the seated pressure's decay over a step
        self._peak = (None, 0.0)  # (cycle, gas force peak of that cycle)
        self.reset()

    def reset(self, x_sk: float | None = None, F_ext: float = 0.0):
        """Start seated, at rest, with the steady seated pressure for the given servo position."""
        p = self.p
        self.x_sk = p.x_sk_null if x_sk is None else float(x_sk)
        self.F_ext = float(F_ext)
        self.x_v = 0.0
        self.v = 0.0
        self.pressure = max(-p.p_S, min(p.p_S, p.V_H * self.Q_th))
        self.seated = True
        self.gas_armed = True
        self.v_seat = 0.0
        self.landings = 0
        self.F_gas_applied = self.gas_force(0.0)

    def get_state(self) -> dict:
        return dict(x_sk=self.x_sk, F_ext=self.F_ext, x_v=self.x_v, v=self.v, pressure=self.pressure,
                    seated=self.seated, gas_armed=self.gas_armed, v_seat=self.v_seat,
                    landings=self.landings, F_gas_applied=self.F_gas_applied)

    def set_state(self, s: dict):
        for k in ("x_sk", "F_ext", "x_v", "v", "pressure", "v_seat", "F_gas_applied"):
            setattr(self, k, float(s[k]))
        self.seated, self.gas_armed = bool(s["seated"]), bool(s["gas_armed"])
        self.landings = int(s["landings"])

    # -- algebraic outputs ------------------------------------------------------------------
    @property
    def Q_th(self) -> float:
        """Theoretical flow of the servo valve [m3/s] for the held servo position."""
        return self.K_q * (self.x_sk - self._p.x_sk_null)

    @property
    def F_sk(self) -> float:
        """Steady flow force on the servo piston along +x_SK [N]."""
        x_o = self.x_sk - self._p.x_sk_null
        dp = self._p.p_S - math.copysign(1.0, x_o) * self.pressure
        return -self.K_ff * x_o * max(dp, 0.0)

    @property
    def F_gas(self) -> float:
        return self.gas_force(self.x_v)

    def gas_force(self, x_v: float) -> float:
        if not self.gas_armed:
            return 0.0
        cycle, peak = self._peak
        if cycle != self.landings:
            peak = self._p.F_gas_peak * self.gas_scale(self.landings)
            self._peak = (self.landings, peak)
        return gas_force(peak, self._p.x_gas, x_v)

    def gas_scale(self, cycle: int) -> float:
        """Cycle-to-cycle factor of the gas force peak, ``1 + gas_variation u``: u uniform in
        [-1, 1], a function of ``gas_seed`` and the cycle (the number of landings so far), so a
        run, a restart from a saved state and every host draw the same sequence."""
        a = self._p.gas_variation
        if a == 0.0:
            return 1.0
        return 1.0 + a * random.Random(self._p.gas_seed * 1_000_003 + cycle).uniform(-1.0, 1.0)

    # -- stepping ---------------------------------------------------------------------------
    def _w_free(self, Q: float, F: float):
        p = self._p
        return (p.V_H * Q / p.T_H, p.V_M * F / p.T_M, 0.0)

    def step(self, x_sk: float, F_ext: float, h: float):
        """Advance ``h`` seconds with ``x_sk`` and ``F_ext`` held."""
        p = self._p
        self.x_sk, self.F_ext = x_sk, F_ext
        Q = self.K_q * (x_sk - p.x_sk_null)
        remaining = h
        for _ in range(6):
            if remaining <= 1e-15:
                break
            if self.seated:
                remaining = self._step_seated(Q, F_ext, remaining, h)
            else:
                remaining = self._step_free(Q, F_ext, remaining, h)
        # max(-p_S, min(p_S, p)), a NaN pressure included
        pr = self.pressure
        pr = pr if pr < p.p_S else p.p_S
        self.pressure = pr if pr > -p.p_S else -p.p_S
        if self.gas_armed and not self.seated and self.v < 0.0:
            self.gas_armed = False

    def _step_seated(self, Q, F_ext, dt, h):
        p = self._p
        F_gas0 = self.gas_force(0.0)
        p_inf = p.V_H * Q
        p_lift = (F_gas0 - F_ext) / p.A_AK
        p0 = self.pressure
        if p0 > p_lift:  # net force already opens
            self.seated = False
            self.F_gas_applied = F_gas0
            return dt
        decay = self._decay.get(dt)
        if decay is None:
            decay = math.exp(-dt / p.T_H)
            if dt == h:
                self._decay[dt] = decay
        p_end = p_inf + (p0 - p_inf) * decay
        if p_end <= p_lift or p_inf <= p_lift:
            self.pressure = p_end
            self.F_gas_applied = F_gas0
            return 0.0
        ratio = (p_lift - p_inf) / (p0 - p_inf)
        t_c = -p.T_H * math.log(ratio) if 0.0 < ratio < 1.0 else 0.0
        self.pressure = p_lift
        self.seated = False
        return dt - t_c

    def _step_free(self, Q, F_ext, dt, h):
        x0 = (self.pressure, self.v, self.x_v)
        x_mid = max(self.x_v + 0.5 * dt * self.v, 0.0)
        F_gas = self.gas_force(x_mid)
        self.F_gas_applied = F_gas
        w = self._w_free(Q, F_ext - F_gas)
        if dt == h:
            x1 = self.free.step(x0, w, dt)
        else:
            x1 = self.free.step_uncached(x0, w, dt)
        if x1[2] >= 0.0:
            self.pressure, self.v, self.x_v = x1
            return 0.0
        # Landing inside the step: locate x_v = 0 on the exact solution.
        t_c = _landing(self.free, x0, w, dt)
        xc = self.free.step_uncached(x0, w, t_c) if t_c > 0 else x0
        self.pressure = xc[0]
        self.v_seat = abs(min(xc[1], 0.0))
        self.v = 0.0
        self.x_v = 0.0
        self.seated = True
        self.gas_armed = True
        self.landings += 1
        return dt - t_c

    # -- reference --------------------------------------------------------------------------
    def rhs(self, pressure, v, x_v, x_sk, F_ext, F_gas):
        """Free-flight derivatives (p', v', x_v') for solve_ivp checks."""
        p = self.p
        Q = self.K_q * (x_sk - p.x_sk_null)
        dp = (p.V_H * (Q - self.A_e * v) - pressure) / p.T_H
        dv = (p.V_M * (p.A_AK * pressure + F_ext - F_gas) - v) / p.T_M
        return dp, dv, v

    def eigenvalues(self):
        return np.linalg.eigvals(self.free.A)
