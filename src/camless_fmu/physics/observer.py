"""Extended-state observer of the valve: velocity, load pressure and a lumped flow disturbance.

The controller's model of Fig. 7 (section 3 of docs/model.md) with the flow of the measured
servo position, ``Q_m = K_q,model (W x_p - x_null)``, and an unknown flow ``d`` added at the
hydraulic block::

    T_H p' = V_H (Q_m + d - A_e v) - p
    T_M v' = V_M (A_AK p - F_m) - v          F_m: the modelled gas force (0 without the model)
    d'     = 0

``d`` collects every difference between the plant and the model that acts like a flow: a wrong
flow gain (oil temperature, supply pressure, discharge coefficient, wear: ``d = (K_q/K_q,model - 1)
Q_m``), leakage, and the gas force the model does not know (``-A_AK F / (V_H V_M A_AK^2)``
in steady flight). The measured valve velocity corrects the three states through the innovation
``v - v_hat`` with the gains that put all three poles of the error dynamics at ``-omega``::

    e' = [[-(a1 + L1), alpha, 0], [-L2, -a2, beta], [-L3, 0, 0]] e,
    a1 = 1/T_M, a2 = 1/T_H, alpha = V_M A_AK / T_M, beta = V_H / T_H
    det(s I - M) = s^3 + (a1 + a2 + L1) s^2 + ((a1 + L1) a2 + alpha L2) s + alpha beta L3
               = (s + omega)^3

so ``L1 = 3 omega - a1 - a2``, ``L2 = (3 omega^2 - (a1 + L1) a2) / alpha``,
``L3 = omega^3 / (alpha beta)``. Integrated by forward Euler at Ts (omega Ts <= 0.2). On the
seat the valve does not move whatever the pressure: the velocity is held at 0 and ``d`` is not
corrected; the pressure follows the model. The flow of a sample is that of the servo position the
valve saw during it, which depends on the host's schedule (Gauss-Seidel: the one measured with
the valve's velocity; Jacobi: the one measured a sample before; see ``timing``).

The outer law subtracts ``d_hat`` from the flow it commands, so the flow that reaches the valve is
the flow the law designed for.
"""

from __future__ import annotations

import math

import numpy as np

from camless_fmu.physics.linear import expm
from camless_fmu.physics.params.views import ModelView

__all__ = ["FlowDisturbanceObserver", "discrete_eso", "eso_gains"]


def eso_gains(m, omega: float):
    """(L1, L2, L3) for the model ``m`` (a ``ControllerModel``) and the pole ``-omega`` [rad/s]."""
    a1, a2 = 1.0 / m.T_M, 1.0 / m.T_H
    alpha, beta = m.V_M * m.A_AK / m.T_M, m.V_H / m.T_H
    L1 = 3.0 * omega - a1 - a2
    L2 = (3.0 * omega * omega - (a1 + L1) * a2) / alpha
    L3 = omega ** 3 / (alpha * beta)
    return L1, L2, L3


def discrete_eso(m, omega: float, Ts: float):
    """The sampled observer of a ramping disturbance: (Phi, Gamma, L).

    States [v, p, d, r] (r = d'), inputs [Q_m, F_m] held over the sample; the model above with
    ``d' = r, r' = 0``, discretised exactly (``expm`` of the augmented matrix), so the observer
    carries no Euler error of its own (Ts / T_H = 0.1 would cost a few per cent of the flow).
    It predicts ``x1 = Phi x + Gamma u`` and corrects with the velocity measured at the end of
    the sample, ``x+ = x1 + L (v - v1)``: the error obeys e(k+1) = (I - L C) Phi e(k), the
    observer of the pair (Phi, C Phi), and Ackermann's formula for that pair,
    ``L = P(Phi) [C Phi; C Phi^2; C Phi^3; C Phi^4]^-1 e_4``, puts all four poles at
    z = exp(-omega Ts) (``P(z) = (z - exp(-omega Ts))^4``).
    """
    a1, a2 = 1.0 / m.T_M, 1.0 / m.T_H
    beta = m.V_H / m.T_H
    A = np.zeros((6, 6))
    A[0, 0], A[0, 1], A[0, 5] = -a1, m.V_M * m.A_AK / m.T_M, -m.V_M / m.T_M
    A[1, 0], A[1, 1], A[1, 2], A[1, 4] = -(m.A_AK + m.K2Lidx) * beta, -a2, beta, beta
    A[2, 3] = 1.0
    E = expm(A * Ts)
    Phi, Gamma = E[:4, :4], E[:4, 4:]
    C = np.array([1.0, 0.0, 0.0, 0.0])
    O = np.array([C @ np.linalg.matrix_power(Phi, i + 1) for i in range(4)])
    P = np.linalg.matrix_power(Phi - math.exp(-omega * Ts) * np.eye(4), 4)
    L = P @ np.linalg.solve(O, np.array([0.0, 0.0, 0.0, 1.0]))
    return Phi, Gamma, L


class FlowDisturbanceObserver:
    """The observer above; ``d`` in m3/s, bounded by ``d_max`` (a share of the full flow).

    ``order`` 1: a constant disturbance, the continuous gains of :func:`eso_gains` on a
    forward-Euler prediction; ``order`` 2: a ramping one, the exact sampled design of
    :func:`discrete_eso`.
    """

    def __init__(self, m, omega: float, Ts: float, d_max: float, order: int = 1):
        self.m, self.Ts, self.d_max, self.order = m, Ts, d_max, order
        self._m = ModelView(m)   # what the updates read
        self.A_e = m.A_AK + m.K2Lidx
        self._gains = {}
        self.omega = None
        self.set_omega(omega)
        self._seat_decay = math.exp(-Ts / m.T_H)
        self.reset()

    def set_omega(self, omega: float):
        """Place the poles at ``-omega`` (the gains of each omega are computed once)."""
        if omega == self.omega:
            return
        if omega not in self._gains:
            if self.order == 1:
                self._gains[omega] = eso_gains(self.m, omega)
            else:
                Phi, Gamma, L = discrete_eso(self.m, omega, self.Ts)
                self._gains[omega] = ([[float(x) for x in row] for row in Phi],
                                      [[float(x) for x in row] for row in Gamma], [float(x) for x in L])
        if self.order == 1:
            self.L1, self.L2, self.L3 = self._gains[omega]
        else:
            self._Phi, self._Gamma, self._L = self._gains[omega]
            # flat, for the unrolled update
            self._flat = (*(x for row in self._Phi for x in row), *(x for row in self._Gamma for x in row),
                          *self._L)
        self.omega = omega

    def reset(self, p: float = 0.0):
        self.v, self.p, self.d, self.r = 0.0, p, 0.0, 0.0

    def get_state(self):
        return (self.v, self.p, self.d, self.r)

    def set_state(self, s):
        self.v, self.p, self.d, self.r = (float(x) for x in s)

    def update(self, Q_m: float, v_meas: float, F_m: float, seated: bool):
        """One sample: predict over the last sample with the flow ``Q_m`` the valve saw in it,
        then correct with the velocity measured at its end."""
        if self.order == 2:
            return self._update_sampled(Q_m, v_meas, F_m, seated)
        m, Ts = self._m, self.Ts
        v, p, d = self.v, self.p, self.d
        v1 = v + Ts * (m.V_M * (m.A_AK * p - F_m) - v) / m.T_M
        p1 = p + Ts * (m.V_H * (Q_m + d - self.A_e * v) - p) / m.T_H
        if seated:
            self.v, self.p = 0.0, min(max(p1, -m.p_S), m.p_S)
            return self.d
        innov = v_meas - v1
        self.v = v1 + Ts * self.L1 * innov
        self.p = min(max(p1 + Ts * self.L2 * innov, -m.p_S), m.p_S)
        self.d = min(max(d + Ts * self.L3 * innov, -self.d_max), self.d_max)
        return self.d

    def _update_sampled(self, Q_m: float, v_meas: float, F_m: float, seated: bool):
        """``x1 = Phi x + Gamma u``, then ``x+ = x1 + L (v - v1)`` (:func:`discrete_eso`),
        unrolled; each row summed left to right as ``sum(Phi_ij x_j) + G_0 Q_m + G_1 F_m``."""
        m = self._m
        if seated:
            # the valve does not move: only the chamber pressure evolves (exactly, v = 0)
            g = self._seat_decay
            self.v, self.r = 0.0, 0.0
            p = g * self.p + (1.0 - g) * m.V_H * (Q_m + self.d)
            self.p = -m.p_S if p < -m.p_S else (m.p_S if p > m.p_S else p)
            return self.d
        (P00, P01, P02, P03, P10, P11, P12, P13, P20, P21, P22, P23, P30, P31, P32, P33,
         G00, G01, G10, G11, G20, G21, G30, G31, L0, L1, L2, L3) = self._flat
        v, p, d, r = self.v, self.p, self.d, self.r
        v1 = P00 * v + P01 * p + P02 * d + P03 * r + G00 * Q_m + G01 * F_m
        p1 = P10 * v + P11 * p + P12 * d + P13 * r + G10 * Q_m + G11 * F_m
        d1 = P20 * v + P21 * p + P22 * d + P23 * r + G20 * Q_m + G21 * F_m
        r1 = P30 * v + P31 * p + P32 * d + P33 * r + G30 * Q_m + G31 * F_m
        innov = v_meas - v1
        self.v = v1 + L0 * innov
        p = p1 + L1 * innov
        self.p = -m.p_S if p < -m.p_S else (m.p_S if p > m.p_S else p)
        d = d1 + L2 * innov
        self.d = -self.d_max if d < -self.d_max else (self.d_max if d > self.d_max else d)
        self.r = r1 + L3 * innov
        return self.d
