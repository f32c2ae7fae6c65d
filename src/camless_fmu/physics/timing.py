"""Host-independent timing of the sampled loop: time stamps, re-timed reference, predicted state.

A host decides in which order the FMUs step. With Gauss-Seidel, controller first, the drive
voltage V(k) computed from the measurements at t_k acts over [t_k, t_k+1] and the servo and the
valve see its effect in the same step; under Jacobi every connection adds one communication
step (V -> piezo -> servo -> valve: the piezo position reflects V(k) two steps later, the valve
three); a Gauss-Seidel order that steps the lift profile first hands the controller the
reference of t_k+1 with the measurements of t_k. The controller cannot see the order, but it can
see how old its data are, from time stamps carried along the loop:

* the controller outputs ``t_V_in``, the sample time t_k of the voltage it outputs;
* each plant FMU outputs the stamp of the input it consumed in its last step (piezo
  ``t_dx_p`` from ``t_V_in``, servo ``t_x_sk`` from ``t_dx_p``, valve ``t_x_v`` from ``t_x_sk``);
* the lift profile outputs ``t_ref``, the time at which its reference values hold.

At the sample t_k the measured piezo position reflects the voltages up to the stamp ``t_x_sk``;
the lag in samples is ``L_p = round((t_k - t_x_sk) / Ts)``, 1 in the nominal schedule. The
``n_p = L_p - 1`` voltages sent since are committed and will act before V(k) does, so the
inner law works on the state predicted over them (a Smith predictor on the controller's own
model of the piezo/servo mechanics, driven by the modelled P-layer voltages it applied)::

    x(j+1) = Phi x(j) + Gamma (0, K_x b y(j) / a_n),   j = k - n_p .. k - 1

The valve's lag ``n_v = round((t_k - t_x_v) / Ts) - 1`` is bridged by a Taylor prediction of the
measured position and velocity with the estimated acceleration, ``x + v tau + a tau^2 / 2`` with
``tau = n_v Ts`` (the pressure is not measured, so no model prediction), and the reference is
taken at the same instant: ``t_k + n_v Ts``, re-timed from the instant ``t_ref`` at which it holds
by the Taylor series of the profile (x, v, a and the differenced jerk).

With the nominal schedule every correction is zero and the laws are exactly the paper's. An
input that is not connected keeps its start value (far in the past) and is read as "no stamp":
the nominal schedule is assumed. A host that steps the plant before the controller gives the
controller measurements of t_k+1 while stamping them as t_k data: the lags are then read as
nominal and the reference is one step late (see docs/model.md).
"""

from __future__ import annotations

from camless_fmu.physics.linear import AffineFlow
from camless_fmu.physics.params.views import ModelView

__all__ = ["LoopTiming", "InnerPredictor", "OuterPredictor", "advance_reference", "NO_STAMP"]

#: start value of an unconnected stamp input: "no stamp"
NO_STAMP = -1.0e9


class LoopTiming:
    """Extra loop delays (in samples) and the reference's lead (in seconds) from the stamps."""

    #: lags beyond this many samples are not believed (an unconnected or broken stamp)
    MAX_LAG = 8

    def __init__(self, Ts: float):
        self.Ts = Ts
        self.reset()

    def reset(self):
        self.n_p = 0          # committed voltages not yet seen in the piezo position
        self.n_v = 0          # steps the valve measurement lags behind the nominal schedule
        self.lead_ref = 0.0   # t_ref - t_k [s]

    def _extra(self, t: float, stamp: float) -> int:
        lag = round((t - stamp) / self.Ts)
        return lag - 1 if 1 <= lag <= self.MAX_LAG + 1 else 0

    def update(self, t: float, t_ref: float, t_x_sk: float, t_x_v: float):
        self.n_p = self._extra(t, t_x_sk)
        self.n_v = self._extra(t, t_x_v)
        lead = t_ref - t
        self.lead_ref = lead if abs(lead) <= self.MAX_LAG * self.Ts else 0.0


def advance_reference(x: float, v: float, a: float, j: float, tau: float):
    """The reference ``tau`` seconds later (or earlier) by its Taylor series to the jerk."""
    if tau == 0.0:
        return x, v, a
    return (x + tau * (v + tau * (0.5 * a + tau * j / 6.0)),
            v + tau * (a + 0.5 * tau * j),
            a + tau * j)


class InnerPredictor:
    """The controller's model of the piezo/servo mechanics, stepped over committed inputs.

    ``a_n x'' + b_n x' + c_n x = K_x b y``, y the P-layer voltage (the free stroke b y), with y
    held over each sample: exact discretisation at Ts.
    """

    def __init__(self, a_n: float, b_n: float, c_n: float, K_x: float, b: float, Ts: float):
        self.flow = AffineFlow([[0.0, 1.0], [-c_n / a_n, -b_n / a_n]])
        self.gain = K_x * b / a_n
        self.Ts = Ts

    def predict(self, x: float, v: float, y_newest_first, n: int):
        """States after each of the ``n`` most recent inputs (``y_newest_first[0]`` the last
        one), oldest first: ``[(x, v) after one, ..., after all n]``; ``[]`` for n = 0."""
        out = []
        for i in range(min(n, len(y_newest_first)) - 1, -1, -1):
            x, v = self.flow.step((x, v), (0.0, self.gain * y_newest_first[i]), self.Ts)
            out.append((x, v))
        return out


class OuterPredictor:
    """The controller's model of the valve (Fig. 7), stepped over the servo positions to come.

    States (x_v, v_v, a_v): with the pressure eliminated through the mechanical block,
    ``V_M A_AK p = T_M a + v + V_M F``, the hydraulic block gives::

        T_M a' = V_M A_AK V_H (Q - A_e v) / T_H - (T_M a + v + V_M F) / T_H - a,
        Q = K_q (x_sk - x_null)

    integrated with four Euler sub-steps per sample (Ts / T_H = 0.1), from the measured
    position and velocity and the estimated acceleration. On the seat the position and velocity
    stay 0 while ``a`` (the acceleration of the free valve, from the pressure) is negative;
    the prediction lifts off when it turns positive.
    """

    SUBSTEPS = 4

    def __init__(self, m, Ts: float):
        self.m, self.Ts = m, Ts
        self._m = ModelView(m)   # what predict reads
        self.A_e = m.A_AK + m.K2Lidx

    def predict(self, x: float, v: float, a: float, F: float, x_sk_seq, d: float = 0.0):
        """``d`` [m3/s] is the estimated flow disturbance, added to the modelled flow."""
        m, h = self._m, self.Ts / self.SUBSTEPS
        g = m.V_M * m.A_AK * m.V_H / m.T_H
        for x_sk in x_sk_seq:
            Q = m.K_q * (x_sk - m.x_sk_null) + d
            for _ in range(self.SUBSTEPS):
                da = (g * (Q - self.A_e * v) - (m.T_M * a + v + m.V_M * F) / m.T_H - a) / m.T_M
                x, v, a = x + h * v, v + h * a, a + h * da
                if x <= 0.0 and v <= 0.0:
                    x, v = 0.0, 0.0    # on the seat: a is the acceleration it would have if free
        return x, v, a
