"""PID-PID cascade with feed-forward: the alternative to the Lyapunov cascade, same ports."""

from __future__ import annotations

from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.sampling import Sampled
from camless_fmu.physics.params import ControllerModel, PIDParams
from camless_fmu.physics.params.views import PIDParamsView

__all__ = ["PIDCascadeController"]


class PIDCascadeController(Sampled):
    """PID-PID cascade with feed-forward (the structure named in the paper's introduction).

    Outer PID on the valve position gives a velocity correction; with the velocity feed-forward
    and the model's flow gain it gives the flow; the same inversion block gives x_p,ref; the
    inner PID on the piezo position plus the static model inverse (c_n x_p,ref / (K_x b)) and the
    hysteresis switching feed-forward gives the voltage. Integrators are clamped when the voltage
    saturates (anti-windup by conditional integration).
    """

    INPUTS = CascadeController.INPUTS
    PARAMS_VIEW = PIDParamsView

    def __init__(self, params: PIDParams | None = None, model: ControllerModel | None = None):
        self.p = params or PIDParams()
        self.m = model or ControllerModel()
        self._init_sampling(self.p.Ts)
        self.reset()

    _STATE = ("k", "V_in", "q", "i_outer", "i_inner", "x_p_ref_prev", "gas_armed", "Q_th_ref",
              "x_sk_ref", "x_p_ref", "s_outer", "s_inner", "F_gas_model", "saturated", "y_play",
              "holding", "a_ref_prev", "v_prev", "y_hist", "_dir_prev", "timing_state")

    def reset(self):
        self._reset_common()
        self.i_outer = 0.0
        self.i_inner = 0.0
        self.p_hat = 0.0       # no pressure estimate (the output reads 0)
        self._start()
        self.holding = False

    def sample(self, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, x_p, v_p) -> float:
        """One sample (the same inputs as :meth:`CascadeController.sample`)."""
        m, p, Ts = self.m, self.p, self.Ts
        F_gas = self.gas_model(x_v, v_v_ref)
        self.F_gas_model = F_gas
        a_hat = 0.0 if self.v_prev is None or x_v <= p.seat_band else (v_v - self.v_prev) / Ts
        self.v_prev = v_v
        if p.delay_compensation:
            self.timing.update(x_p, v_p, self.y_hist)
        rest, x_meas, _, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, a_hat, x_p, v_p = self._timed_inputs(
            p.delay_compensation, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, x_p, v_p, a_hat, F_gas)
        e_x, e_v = x_v_ref - x_v, v_v_ref - v_v
        if not self.saturated:
            self.i_outer += Ts * e_x
        v_cmd = v_v_ref + p.kp_outer * e_x + p.ki_outer * self.i_outer + p.kd_outer * e_v
        resting = rest
        if resting and x_meas > p.seat_band:
            # landing: set the valve down at the landing speed
            v_cmd = -p.landing_speed + p.kd_outer * (-p.landing_speed - v_v)
            self.i_outer = 0.0
        # Flow feed-forward from the steady state of (49) plus the acceleration and gas terms.
        Q = (m.c_m * v_cmd + m.T_M * a_v_ref + m.V_M * F_gas) / m.d_m
        if resting and x_meas <= p.seat_band:
            Q = -m.K_q * p.hold_opening
            self.i_outer = 0.0
        self.s_outer = e_x
        self.Q_th_ref = Q
        self.x_sk_ref = m.x_sk_null + Q / m.K_q
        x_ref = self.x_sk_ref / m.W
        self.x_p_ref = x_ref
        v_ref = 0.0 if self.x_p_ref_prev is None else (x_ref - self.x_p_ref_prev) / Ts
        self.x_p_ref_prev = x_ref
        e_p = x_ref - x_p
        if not self.saturated:
            self.i_inner += Ts * e_p
        # PID correction as an extra free-stroke command, through the static model inverse
        # c_n x + b_n x' = K_x (b V + (-1)^q a).
        dx_cmd = p.kp_inner * e_p + p.ki_inner * self.i_inner + p.kd_inner * (v_ref - v_p)
        V = (m.c_n * (x_ref + dx_cmd) + m.b_n * v_ref) / (m.K_x * m.b_hyst)
        self.s_inner = e_p
        return self._drive(V)
