"""Discrete cascade controller: two Lyapunov (sliding-surface) laws, and a PID-PID cascade.

Structure (Fig. 8): the outer law computes the oil flow Q_th that makes the valve follow the
lift profile; the inversion block turns Q_th into the servo position it needs through the
plant's flow law, x_SK,ref = x_null + Q_th / K_q, hence x_p,ref = x_SK,ref / W; the inner law
computes the drive voltage that makes the piezo/servo mechanics follow x_p,ref.

Both laws have the same form. For a model x' = A x + B (u + c) with the sliding variable
``s = G (x_d - x)``, ``G = [lambda, 1]`` (eqs. 23-25), the Lyapunov function V = s^2/2 decreases
as V' = -eta s^2 when s' = -eta s (eqs. 26-31), which gives (eqs. 32-35 with the signs
corrected)::

    u = (G B)^-1 G (x_d' - A x + eta (x_d - x)) - c

Sampled at Ts, the sliding dynamics s' = -eta s are discretised:

* Forward Euler, s(k+1) = (1 - eta Ts) s(k): the law above with eta; stable only for
  eta < 2/Ts (eq. 39);
* Backward Euler, s(k+1) = s(k) / (1 + eta Ts): the law above with
  eta_BE = eta / (1 + eta Ts) < 1/Ts; contracting for every eta > 0 (eq. 41).

The reference derivative x_d' is a backward difference (x_d(k) - x_d(k-1))/Ts where it is not
given analytically, as in eq. (42).

Inner loop (piezo/servo mechanics, eqs. 16-22 corrected): x = [x_p, v_p]::

    A_n = [[0, 1], [-c_n/a_n, -b_n/a_n]],  B_n = [0, K_x b / a_n],  u = V_in,  c = a (-1)^q / b

with the hysteresis bounds of eqs. (11)-(13), dx_p = -a + b V_in while the voltage rises (lower
branch, q = 1) and dx_p = a + b V_in while it falls (upper branch, q = 2). The law gives the
P-layer voltage u it needs and V_in = u - (-1)^q a/b; the branch is decided from u against a play
operator of width 2 a/b run on the applied voltages (the band's actual state), with a deadband.
An integral term kappa int(e) is added to the inner surface. (The paper's a(-1)^q / (3 K_x b)
carries a stray factor 3 and a K_x that belongs to B_n.)

Outer loop (valve): x = [x_v, v_v, a_v], tracking the position (Fig. 10), with the third-order
surface s = lambda^2 e_x + 2 lambda e_v + e_a, relative degree one to the flow through the model
of Fig. 7 with the force terms (eq. 55 extended)::

    a_m a_v' + b_m a_v + c_m v_v = d_m Q_th - V_M (F_gas + T_H dF_gas/dt)

so A and B of the law come from (a_m, b_m, c_m, d_m) of eqs. (50)-(53); a modelled gas force is
fed forward only with ``gas_feedforward`` (off by default). What the plant has that the model
has not (a wrong flow gain, leakage, the gas load) is one lumped flow d, estimated by the
disturbance observer and subtracted from the commanded flow; the load that holds the seated valve
is found at lift-off, after a charge of the chamber that follows the reference (docs/model.md
5.8-5.10). The acceleration a_v is the backward difference of the measured velocity (or,
optionally, from an observer of (v, p) on the same model). The inversion block gives the servo
and piezo references; only the feed-forward part of the flow (the law along the reference) is
differenced for the inner reference's velocity and acceleration. Dwell (reference at rest, valve
seated): a small closing opening holds the valve; landing: a valve still open is set down at a
set speed. Every model mismatch and the neglected dynamics are the cancellation error Delta of
eq. (37). See docs/model.md, section 5, for the derivation and the deviations from the paper.
"""

from __future__ import annotations

from typing import NamedTuple

from camless_fmu.physics.observer import FlowDisturbanceObserver
from camless_fmu.physics.params import ControllerModel, ControllerParams
from camless_fmu.physics.params.views import ControllerParamsView
from camless_fmu.physics.sampling import Sampled
from camless_fmu.physics.timing import NO_STAMP, LoopTiming

__all__ = ["CascadeController", "Sampled"]


class _LawConstants(NamedTuple):
    """Products of parameters the laws use (see :meth:`CascadeController._law_constants`)."""

    a_m: float          # T_H T_M
    b_m: float          # T_H + T_M
    c_m: float
    d_m: float
    lam2: float         # lambda_outer^2
    lam_2: float        # 2 lambda_outer
    kappa_o: float      # integral_outer lambda_outer^3 / 8
    eta_o: float        # the outer gain as discretised (Backward or Forward Euler)
    eta_i: float        # the inner gain in flight
    eta_h: float        # the inner gain while holding
    kappa_i: float      # integral_inner lambda_inner^2 / 4
    gb_i: float         # G B of the inner law, K_x b / a_n
    neg_c_n: float
    neg_W: float
    half_hold: float    # hold_opening / 2
    hold_rate: float    # hold_integral Ts
    Q_hold: float       # -K_q hold_opening
    two_band: float     # 2 seat_band
    W_half: float       # W / 2
    A_e: float          # A_AK + K2Lidx

class CascadeController(Sampled):
    """The paper's cascade of two sampled Lyapunov laws (Backward or Forward Euler)."""

    INPUTS = ("x_v_ref", "v_v_ref", "a_v_ref", "x_v", "v_v", "x_p", "v_p")
    PARAMS_VIEW = ControllerParamsView

    def __init__(self, params: ControllerParams | None = None, model: ControllerModel | None = None):
        self.p = params or ControllerParams()
        self.m = model or ControllerModel()
        self._init_sampling(self.p.Ts)
        self.reset()

    def _law_constants(self):
        """The products of parameters that the laws use, computed once (each is the same
        floating-point operation as written in the law: the results are the same bits)."""
        m, p, Ts = self.m, self.p, self.Ts
        lam, lam_i = p.lambda_outer, p.lambda_inner
        self._k = _LawConstants(
            a_m=m.T_H * m.T_M, b_m=m.T_H + m.T_M, c_m=m.c_m, d_m=m.d_m,
            lam2=lam * lam, lam_2=2.0 * lam, kappa_o=p.integral_outer * lam ** 3 / 8.0,
            eta_o=self._eta(p.eta_outer), eta_i=self._eta(p.eta_inner),
            eta_h=self._eta(min(p.eta_inner, p.eta_hold)),
            kappa_i=p.integral_inner * lam_i * lam_i / 4.0, gb_i=m.K_x * m.b_hyst / m.a_n,
            neg_c_n=-m.c_n, neg_W=-m.W, half_hold=0.5 * p.hold_opening, hold_rate=p.hold_integral * Ts,
            Q_hold=-m.K_q * p.hold_opening, two_band=2.0 * p.seat_band, W_half=m.W * 0.5,
            A_e=m.A_AK + m.K2Lidx)
        self._dob_nv = None

    def reset(self):
        self._law_constants()
        self._reset_common()
        self.v_p_ref_prev = 0.0
        self.p_hat = 0.0
        self.v_hat = 0.0
        self.x_land = None
        self.e_int = 0.0
        self.e_hold = 0.0
        self.ex_int = 0.0
        self.meas_prev = None
        self._L1, self._L2 = self._observer_gains(self.p.omega_observer)
        m = self.m
        self.dob = FlowDisturbanceObserver(m, self.p.omega_dob, self.Ts, self.p.dob_limit * m.K_q, self.p.dob_order)
        self.dob.reset(min(max(-m.V_H * m.K_q * self.p.hold_opening, -m.p_S), m.p_S))
        self.d_hat = 0.0
        self.xp_hist = []
        self.charging = False
        self.F_liftoff = 0.0
        self.p_charge = None
        self._start()

    def _update_pressure(self, x_p: float, v_v: float, x_v: float, F_gas: float):
        """Observer of (v_v, p) on the model of Fig. 7 with the measured velocity as output.

        Prediction over the last sample (Euler, Ts << T_H) with the flow from the measured servo
        position W x_p, corrected by the velocity innovation with gains that place both observer
        poles at -omega_obs. Seated (x_v < 1 um) the innovation is off: the seat, not the
        pressure, holds the valve.
        """
        m, Ts = self._m, self.Ts
        if self.meas_prev is not None:
            xp0, vv0, F0, seated = self.meas_prev
            Q = self.Q_th_ref if self._p.observer_flow == 0 else m.K_q * (self._k.W_half * (xp0 + x_p) - m.x_sk_null)
            v_mean = 0.5 * (vv0 + v_v)
            innov = 0.0 if seated else vv0 - self.v_hat
            dv = (m.V_M * (m.A_AK * self.p_hat - F0) - self.v_hat) / m.T_M + self._L1 * innov
            dp = (m.V_H * (Q - self._k.A_e * v_mean) - self.p_hat) / m.T_H + self._L2 * innov
            self.v_hat = 0.0 if seated else self.v_hat + Ts * dv
            p_new = self.p_hat + Ts * dp
            self.p_hat = -m.p_S if p_new < -m.p_S else (m.p_S if p_new > m.p_S else p_new)
        self.meas_prev = (x_p, v_v, F_gas, x_v < 1e-6)

    def _observer_gains(self, omega: float):
        m = self.m
        L1 = 2.0 * omega - 1.0 / m.T_M - 1.0 / m.T_H
        L2 = (omega * omega - (1.0 / m.T_M + L1) / m.T_H) * m.T_M / (m.V_M * m.A_AK)
        return L1, L2

    _STATE = ("k", "V_in", "q", "x_p_ref_prev", "v_p_ref_prev", "gas_armed", "Q_th_ref", "x_sk_ref",
              "x_p_ref", "s_outer", "s_inner", "F_gas_model", "saturated", "a_ref_prev", "p_hat",
              "v_hat", "y_play", "holding", "e_int", "e_hold", "ex_int", "v_prev", "meas_prev", "y_hist", "x_land",
              "dob_state", "d_hat", "xp_hist", "charging", "F_liftoff", "p_charge", "pred_d")

    @property
    def dob_state(self):
        return self.dob.get_state()

    @dob_state.setter
    def dob_state(self, s):
        self.dob.set_state(s)

    def _eta(self, eta: float) -> float:
        Ts = self.Ts
        return eta / (1.0 + eta * Ts) if self.p.method == 0 else eta

    def sample(self, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, x_p, v_p,
               t_ref=NO_STAMP, t_x_sk=NO_STAMP, t_x_v=NO_STAMP, t=None) -> float:
        """One sample: measurements and reference at t_k in, drive voltage V_in(k) out.

        ``t`` is the sample time and ``t_ref``, ``t_x_sk``, ``t_x_v`` the stamps of the reference
        and the measurements (:mod:`camless_fmu.physics.timing`); without ``t`` the data are taken
        as those of the nominal schedule.
        """
        m, p, Ts = self._m, self._p, self.Ts
        (a_m, b_m, c_m, d_m, lam2, lam_2, kappa, eta_o, _, _, _, _, _, _, _, _, Q_hold, two_band,
         _, _) = self._k
        # Pressure estimate: the model's pressure block driven by the measured servo position
        # (W x_p) and valve velocity of the last sample, forward Euler over Ts.
        F_gas = self.gas_model(x_v, v_v_ref)
        self._update_pressure(x_p, v_v, x_v, F_gas)
        # Outer law on x = [x_v, v_v, a_v], a_v from the mechanical block and the pressure estimate.
        self.F_gas_model = F_gas
        dF_gas = -F_gas * v_v / m.x_gas
        if p.accel_estimate == 1 and self.v_prev is not None and not (x_v <= p.seat_band):
            # Backward difference of the measured velocity (model-free, half a sample late).
            a_hat = (v_v - self.v_prev) / Ts
        else:
            a_hat = (m.V_M * (m.A_AK * self.p_hat - F_gas) - v_v) / m.T_M
        self.v_prev = v_v
        xp_meas, vv_meas, x_meas, x_ref_host = x_p, v_v, x_v, x_v_ref
        tm = self.timing
        if t is not None:
            tm.update(t, t_ref, t_x_sk, t_x_v)
        hist = self.xp_hist
        hist.insert(0, xp_meas)
        if len(hist) > LoopTiming.MAX_LAG:
            hist.pop()
        on_seat = x_meas <= p.seat_band and abs(vv_meas) < 1e-4
        if self.charging and not on_seat and not self.at_rest(x_v_ref, v_v_ref):
            # lift-off: the pressure that moved the valve is the load that held it
            self.charging = False
            self.F_liftoff = self._load_at_liftoff(vv_meas)
        if p.disturbance_observer:
            # lumped flow disturbance from the servo position the valve saw over the last sample
            # and the velocity measured at its end
            n_v = tm.n_v
            lag = n_v - tm.n_p
            lag = 0 if lag < 0 else (len(hist) - 1 if lag > len(hist) - 1 else lag)
            Q_m = m.K_q * (m.W * hist[lag] - m.x_sk_null)
            if n_v != self._dob_nv:
                # a host that shows the valve n_v samples late leaves the loop less phase: slower poles
                self.dob.set_omega(p.omega_dob * (1 + n_v) ** -p.dob_lag_exponent)
                self._dob_nv = n_v
            self.d_hat = self.dob.update(Q_m, vv_meas, F_gas, on_seat)
        # the valve prediction over the loop delay with the estimated flow disturbance
        self.pred_d = self.d_hat if p.disturbance_observer else 0.0
        # The reference and the valve state at the instant the command acts (host schedule).
        rest, x_meas, j_ref, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, a_hat, x_p, v_p = self._timed_inputs(
            t, t_ref, t_x_sk, t_x_v, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, x_p, v_p, a_hat, F_gas)
        e_x, e_v, e_a = x_v_ref - x_v, v_v_ref - v_v, a_v_ref - a_hat
        if rest and x_meas > 0.0:
            # Landing: the reference is back on the seat but the valve is not. It follows a
            # virtual reference that starts at the measured lift and descends at the landing
            # speed to just below the seat, with the full surface (dropping e_x would leave the
            # velocity error a gain 2 lambda eta a_m that the law's own c_m v term cancels).
            if self.x_land is None:
                self.x_land = x_meas
            self.x_land = max(self.x_land - p.landing_speed * Ts, -p.seat_band)
            v_land = -p.landing_speed if self.x_land > -p.seat_band else 0.0
            e_x, e_v, e_a = self.x_land - x_v, v_land - v_v, -a_hat
        elif not rest:
            self.x_land = None
        if not self.saturated and not self.holding:
            self.ex_int += Ts * e_x
        s_o = lam2 * e_x + lam_2 * e_v + e_a + kappa * self.ex_int
        Q = (a_m * (j_ref + lam2 * e_v + lam_2 * e_a + kappa * e_x + eta_o * s_o)
             + c_m * v_v + b_m * a_hat + m.V_M * (F_gas + m.T_H * dF_gas)) / d_m
        # The feed-forward part alone (the same law along the reference, s = 0): the smooth
        # part of the demand, whose derivatives the inner law may take.
        F_ff = self._gas_force(x_v_ref) if v_v_ref > 0.0 else 0.0
        Q_ff = (a_m * j_ref + b_m * a_v_ref + c_m * v_v_ref
                + m.V_M * (F_ff - m.T_H * F_ff * v_v_ref / m.x_gas)) / d_m
        if not rest or p.dob_in_landing:
            Q -= self.d_hat   # the flow that reaches the valve is the flow the law designed
        if self.charging and not rest and p.liftoff_lift > 0.0:
            Q = self._charge(Q, x_ref_host)
        else:
            self.p_charge = None
        # seated: within the seat band; once holding, within twice the band (a noisy reading
        # must not toggle hold and landing, each hold start being a branch flip)
        if rest and (x_meas <= p.seat_band or (self.holding and x_meas <= two_band)):
            # Dwell with the valve on its seat: hold it there with a small closing flow (the law
            # itself would read the seat reaction as a missing acceleration and lift the valve).
            Q = Q_ff = Q_hold
            s_o = 0.0
            self.ex_int = 0.0
            self.holding = True
            self.charging = True
        else:
            self.holding = False
        self.s_outer = s_o
        self.Q_th_ref = Q
        # Inversion block: flow -> servo position -> piezo position.
        self.x_sk_ref = m.x_sk_null + Q / m.K_q
        x_ref = self.x_sk_ref / m.W
        self.x_p_ref = x_ref
        return self.inner(x_ref, x_p, v_p, (m.x_sk_null + Q_ff / m.K_q) / m.W)

    def _charge(self, Q: float, x_ref: float) -> float:
        """The flow of the lift-off charge (docs/model.md 5.9), ``Q`` the law's.

        The reference opens, the valve still sits, and what holds it is unknown until it moves.
        Raise the estimated chamber pressure with the reference's progress until the valve
        moves (or as the law demands if that is more): target
        p* = p_S (x_ref / liftoff_lift)^(1/3) (1 + n_v)^-liftoff_lag_exponent, linear in time on
        a jerk-limited opening and as fast as the profile (so, as the engine speed), lower when
        the host shows the lift-off n_v samples late; pulled to over liftoff_pull samples
        through the seated chamber model T_H p' = V_H (Q + d) - p.
        """
        m, p, Ts = self._m, self._p, self.Ts
        p_est = self.dob.p if p.disturbance_observer else self.p_hat
        scale = (1 + self.timing.n_v) ** -p.liftoff_lag_exponent
        target = scale * m.p_S * (max(x_ref, 0.0) / p.liftoff_lift) ** (1.0 / 3.0)
        rate = 0.0 if self.p_charge is None else max(target - self.p_charge, 0.0) / Ts
        self.p_charge = target
        dp = rate + max(target - p_est, 0.0) / (p.liftoff_pull * Ts)
        return max(Q, (p_est + m.T_H * dp) / m.V_H - self.d_hat)

    def _load_at_liftoff(self, v_v: float) -> float:
        """The closing load found at lift-off, handed to the disturbance observer.

        At the first sample in which the valve moves, the pressure that has just lifted it
        balances the load that held it: F = A_AK p (eq. 44 with a = v = 0; the error is the
        pressure rise of one sample). In the observer's model, which has no
        load, the load is the effective pressure p - F / A_AK and the equivalent flow
        d = -(F + T_H F') / (A_AK V_H), F' = 0 at lift-off; the observer then follows it as the
        gas leaves (its ramp state). Returns F [N] (0 without the observer).
        """
        m = self._m
        if not self._p.disturbance_observer:
            return 0.0
        ob = self.dob
        F = max(m.A_AK * ob.p, 0.0)
        ob.p -= F / m.A_AK
        ob.v, ob.r = v_v, 0.0
        ob.d = min(max(ob.d - F / (m.A_AK * m.V_H), -ob.d_max), ob.d_max)
        self.d_hat = ob.d
        return F

    def inner(self, x_ref: float, x_p: float, v_p: float, x_ff: float | None = None) -> float:
        """Inner law: piezo position reference and measurement -> drive voltage V_in(k).

        ``x_ff`` is the feed-forward part of the reference: its backward differences give the
        reference velocity and acceleration (differencing the feedback part would amplify the
        measurement content of the outer loop). Default: ``x_ref`` itself.
        """
        m, p, Ts = self._m, self._p, self.Ts
        (_, _, _, _, _, _, _, _, eta_i, eta_h, kappa, gb_i, neg_c_n, neg_W, half_hold, hold_rate,
         _, _, _, _) = self._k
        x_ff = x_ref if x_ff is None else x_ff
        if self.x_p_ref_prev is None:
            v_ref = a_ref = 0.0
        else:
            v_ref = (x_ff - self.x_p_ref_prev) / Ts
            a_ref = p.inner_accel_ff * (v_ref - self.v_p_ref_prev) / Ts
        self.x_p_ref_prev, self.v_p_ref_prev = x_ff, v_ref
        lam = p.lambda_inner
        e = x_ref - x_p
        if not self.saturated:
            if not self.holding:
                self.e_int += Ts * e
                self.e_hold = 0.0
            elif neg_W * e > half_hold:
                # Holding the seated valve, a separate integral runs while the servo has drifted
                # more than half the hold opening towards opening (a stroke-gain error that would
                # open the held servo and lift the valve), at hold_integral of the rate in flight;
                # it stands still otherwise (through the hysteresis play it would hunt) and is
                # dropped when the hold ends (the error it corrects is that of the hold)
                self.e_hold += hold_rate * e
        s_i = lam * e + (v_ref - v_p) + kappa * (self.e_int + self.e_hold)
        GAx = lam * v_p + (neg_c_n * x_p - m.b_n * v_p) / m.a_n
        V = (lam * v_ref + a_ref + kappa * e - GAx + (eta_h if self.holding else eta_i) * s_i) / gb_i
        self.s_inner = s_i
        return self._drive(V)
