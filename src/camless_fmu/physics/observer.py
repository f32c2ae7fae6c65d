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

__all__ = ["FlowDisturbanceObserver", "eso_gains"]


def eso_gains(m, omega: float):
    """(L1, L2, L3) for the model ``m`` (a ``ControllerModel``) and the pole ``-omega`` [rad/s]."""
    a1, a2 = 1.0 / m.T_M, 1.0 / m.T_H
    alpha, beta = m.V_M * m.A_AK / m.T_M, m.V_H / m.T_H
    L1 = 3.0 * omega - a1 - a2
    L2 = (3.0 * omega * omega - (a1 + L1) * a2) / alpha
    L3 = omega ** 3 / (alpha * beta)
    return L1, L2, L3


class FlowDisturbanceObserver:
    """The observer above; ``d`` in m3/s, bounded by ``d_max`` (a share of the full flow)."""

    def __init__(self, m, omega: float, Ts: float, d_max: float):
        self.m, self.Ts, self.d_max = m, Ts, d_max
        self.L1, self.L2, self.L3 = eso_gains(m, omega)
        self.A_e = m.A_AK + m.K2Lidx
        self.reset()

    def reset(self, p: float = 0.0):
        self.v, self.p, self.d = 0.0, p, 0.0

    def get_state(self):
        return (self.v, self.p, self.d)

    def set_state(self, s):
        self.v, self.p, self.d = (float(x) for x in s)

    def update(self, Q_m: float, v_meas: float, F_m: float, seated: bool):
        """One sample: predict over the last sample with the flow ``Q_m`` the valve saw in it,
        then correct with the velocity measured at its end."""
        m, Ts = self.m, self.Ts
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
