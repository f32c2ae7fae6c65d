"""Discrete cascade controller: the paper's two sampled Lyapunov laws, and what this project adds.

Structure (Fig. 8): the outer law computes the oil flow Q_th that makes the valve follow the
lift profile; the inversion block turns Q_th into the servo position it needs through the
plant's flow law, x_SK,ref = x_null + Q_th / K_q, hence x_p,ref = x_SK,ref / W; the inner law
computes the drive voltage that makes the piezo/servo mechanics follow x_p,ref.

**The paper's law** (``paper_law = true``: every addition below off). Both laws have the form
of eq. (35) with the signs corrected (docs/model.md 5.1): for a model x' = A x + B (u + c) and
the sliding variable ``s = G (x_d - x)``, V = s^2/2 decreases as V' = -eta s^2 when
s' = -eta s (eqs. 26-31), which gives::

    u = (G B)^-1 G (x_d' - A x + eta (x_d - x)) - c                        (35)

sampled at Ts with x_d' the backward difference (x_d(k) - x_d(k-1))/Ts (eq. 42) and eta
discretised by Forward Euler, s(k+1) = (1 - eta Ts) s(k) (stable for eta < 2/Ts, eq. 39), or
Backward Euler, s(k+1) = s(k) / (1 + eta Ts): the law with eta_BE = eta / (1 + eta Ts)
(contracting for every eta > 0, eq. 41).

* inner law (42) on x = [x_p, v_p], G = [lambda_i, 1]:
  A_n = [[0, 1], [-c_n/a_n, -b_n/a_n]], B_n = [0, K_x b / a_n], c = a (-1)^q / b
  (the printed a(-1)^q / (3 K_x b) carries a stray 3 and a K_x that belongs to B_n);
* outer law (62) on x = [V_V, V_V'] = [v_v, a_v], G = [lambda_o, 1], with (A_m, B_m) of
  eq. (60) from (a_m, b_m, c_m, d_m) of eqs. (50)-(53).

**Additions**, each a named part below, each switchable by a parameter (docs/model.md):

==========================  ========================================  ==================
addition                    what it does                              parameter, model.md
==========================  ========================================  ==================
position surface            s = lambda^2 e_x + 2 lambda e_v + e_a:    ``outer_surface``, 5.4
                            tracks the position (Fig. 10), (62)
                            tracks the velocity
inner integral              + kappa int(e) in the inner surface       ``integral_inner``, 5.3
feed-forward reference      the smooth part differenced (inner law)   ``inner_ff_reference``, 5.4
branch from the play        q from the demand against a play          ``branch_from_play``, 5.3
                            operator with a deadband
disturbance observer        lumped flow disturbance, cancelled        ``disturbance_observer``, 5.8
lift-off charge             pressure charge while the valve sits      ``liftoff_lift`` (0: off), 5.9
load capture                the load found at lift-off               ``load_capture``, 5.9
load model                  fed forward with the gas model's decay   ``load_model``, 5.9
hold                        a closing servo opening holds the seated  ``hold``, 5.7, 5.10
                            valve, with its own gain and integral
set-down                    a valve still open after the event        ``set_down``, 5.7
                            follows a virtual landing reference
landing margin              the closing stroke aims above the seat    ``landing_margin``, 5.7
delay compensation          the host's loop delay found from the      ``delay_compensation``, 5.7
                            signals, the state predicted over it
gas feed-forward            the modelled gas force fed forward        ``gas_feedforward``, 5.4
learning                    a correction learned from past events     ``learning``, 5.11
==========================  ========================================  ==================

A sample (:meth:`CascadeController.sample`) runs: the estimates, the reference and the state
re-timed over the loop delay, the learned correction (``learning``), the phase of the valve event
(:mod:`camless_fmu.physics.phases`: each with its entry condition and its flow), the inversion
block and the inner law.
"""

from __future__ import annotations

from camless_fmu.physics.learning import CycleLearning, LandingTarget
from camless_fmu.physics.observer import FlowDisturbanceObserver
from camless_fmu.physics.params import ControllerModel, ControllerParams
from camless_fmu.physics.params.views import ControllerParamsView
from camless_fmu.physics.phases import (Additions, ChargePhase, EventPhase, HoldPhase, LawGains, SampleData,
                                        SetDownPhase)
from camless_fmu.physics.sampling import Sampled
from camless_fmu.physics.timing import LoopTiming

__all__ = ["CascadeController", "Sampled"]


class CascadeController(Sampled):
    """The paper's cascade of two sampled Lyapunov laws (Backward or Forward Euler), and the
    additions of this project, each switchable (module docstring)."""

    INPUTS = ("x_v_ref", "v_v_ref", "a_v_ref", "x_v", "v_v", "x_p", "v_p")
    PARAMS_VIEW = ControllerParamsView

    def __init__(self, params: ControllerParams | None = None, model: ControllerModel | None = None):
        self.p = params or ControllerParams()
        self.m = model or ControllerModel()
        self._init_sampling(self.p.Ts)
        self.s = SampleData()
        self.phases = (HoldPhase(), SetDownPhase(), ChargePhase(), EventPhase())
        self.reset()

    def reset(self):
        self.on = Additions(self.p)
        self.g = LawGains(self.m, self.p, self._eta)
        self._reset_common()
        self._gas_ff, self._branch_play = self.on.gas_feedforward, self.on.branch_from_play
        self.v_p_ref_prev = 0.0
        self.p_hat = self.v_hat = 0.0
        self.x_land = self.meas_prev = None
        self.e_int = self.e_hold = self.ex_int = 0.0
        self.held, self.settle_now = 0, self.g.settle_after     # settle_now: the hold's (learning_settle)
        self._L1, self._L2 = self._observer_gains(self.p.omega_observer)
        m, p = self.m, self.p
        self.dob = FlowDisturbanceObserver(m, p.omega_dob, self.Ts, p.dob_limit * m.K_q, p.dob_order)
        self.dob.reset(min(max(-m.V_H * m.K_q * p.hold_opening, -m.p_S), m.p_S))
        self._dob_nv = None
        self.d_hat = 0.0
        self.xp_hist = []
        self.charging, self.F_liftoff, self.p_charge = False, 0.0, None
        self.v_ref_prev = None
        self.phase = None
        self.learner = CycleLearning(p.Ts, p.learning_gain, p.learning_lead, p.learning_cutoff, p.learning_forgetting,
                                     p.learning_limit, LandingTarget.of(p), p.learning_charge)
        self._start()

    _STATE = ("k", "V_in", "q", "x_p_ref_prev", "v_p_ref_prev", "gas_armed", "Q_th_ref", "x_sk_ref",
              "x_p_ref", "s_outer", "s_inner", "F_gas_model", "saturated", "a_ref_prev", "p_hat",
              "v_hat", "y_play", "holding", "e_int", "e_hold", "held", "ex_int", "v_prev", "meas_prev", "y_hist", "x_land",
              "dob_state", "d_hat", "xp_hist", "charging", "F_liftoff", "p_charge", "pred_d", "v_ref_prev", "_dir_prev", "timing_state", "_gas_ff",
              "_gas_peak", "comp", "rested", "_hb", "settle_now", "_ramp_now")
    _PARTS = ("learner",)

    @property
    def hold_rule(self) -> tuple:
        """The rule of the hold under way (or the last): the branch rule (``hold_branch``'s values),
        the samples after which it settles (-1: never), the switching term's ramp [V a sample]."""
        return self._hb, self.settle_now, self._ramp_now

    @property
    def dob_state(self):
        return self.dob.get_state()

    @dob_state.setter
    def dob_state(self, s):
        self.dob.set_state(s)

    def _eta(self, eta: float) -> float:
        """The gain of the law as discretised: eta / (1 + eta Ts) (Backward Euler) or eta."""
        return eta / (1.0 + eta * self.Ts) if self.p.method == 0 else eta

    # -- one sample ----------------------------------------------------------------------------
    def sample(self, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, x_p, v_p) -> float:
        """One sample: measurements and reference at t_k in, drive voltage V_in(k) out.

        The loop delay of the host's schedule is found from the measured piezo state and the
        voltages applied (:mod:`camless_fmu.physics.timing`).
        """
        s = self.s
        F_gas = self._estimate(x_v_ref, v_v_ref, x_v, v_v, x_p)
        if self.on.delay_compensation:
            self.timing.update(x_p, v_p, self.y_hist)
        if self.on.disturbance_observer:
            self._observe_disturbance(v_v, x_v <= self._p.seat_band and abs(v_v) < 1e-4, F_gas)
        self.pred_d = self.d_hat if self.on.disturbance_observer else 0.0
        s.x_ref_host, s.F_gas, s.dF_gas = x_v_ref, F_gas, -F_gas * v_v / self._m.x_gas
        (s.rest, s.x_meas, s.j_ref, s.x_ref, s.v_ref, s.a_ref, s.x_v, s.v_v, s.a_v, s.x_p,
         s.v_p) = self._timed_inputs(self.on.delay_compensation, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, x_p, v_p,
                                     self._a_hat, F_gas)
        if self.on.learning:
            s.x_ref += self.learner.sample(s.rest, self.charging, x_v_ref, v_v_ref, x_v, self._learn_delay())
        phase = self._phase(s)
        Q, Q_ff, s_o = phase.flow(self, s)
        self.phase, self.s_outer, self.Q_th_ref = phase, s_o, Q
        return self._invert_and_drive(Q, Q_ff, s)

    def _phase(self, s):
        """The first phase whose entry condition holds (:attr:`phases`, in their order)."""
        for phase in self.phases:
            if phase.active(self, s):
                return phase
        return self.phases[-1]

    def _invert_and_drive(self, Q: float, Q_ff: float, s) -> float:
        """Inversion block (flow -> servo position -> piezo position), then the inner law."""
        m = self._m
        self.x_sk_ref = m.x_sk_null + Q / m.K_q
        x_ref = self.x_sk_ref / m.W
        self.x_p_ref = x_ref
        if not self.on.ff_reference:
            return self.inner(x_ref, s.x_p, s.v_p)       # (42): the differences of the whole reference
        return self.inner(x_ref, s.x_p, s.v_p, (m.x_sk_null + Q_ff / m.K_q) / m.W)

    # -- estimates -----------------------------------------------------------------------------
    def _estimate(self, x_v_ref, v_v_ref, x_v, v_v, x_p) -> float:
        """The sample's estimates from the measurements; returns the modelled gas force.

        The gas model (0 unless fed forward), the (v, p) observer, the valve acceleration
        :attr:`_a_hat` (the backward difference of the measured velocity off the seat, or the
        observer's), the servo position history and the lift-off of a charging valve.
        """
        m, p = self._m, self._p
        F_gas = self.gas_model(x_v, v_v_ref)
        self._update_pressure(x_p, v_v, x_v, F_gas)
        self.F_gas_model = F_gas
        if not self.on.pressure_observer and self.v_prev is not None and (p.paper_law or not (x_v <= p.seat_band)):
            # backward difference of the measured velocity (model-free, half a sample late;
            # the paper's law uses it on the seat too)
            self._a_hat = (v_v - self.v_prev) / self.Ts
        else:
            self._a_hat = (m.V_M * (m.A_AK * self.p_hat - F_gas) - v_v) / m.T_M
        self.v_prev = v_v
        hist = self.xp_hist
        hist.insert(0, x_p)
        if len(hist) > LoopTiming.MAX_LAG:
            hist.pop()
        on_seat = x_v <= p.seat_band and abs(v_v) < 1e-4
        if self.charging and not on_seat and not self.at_rest(x_v_ref, v_v_ref):
            # lift-off: the pressure that moved the valve is the load that held it
            self.charging = False
            self.F_liftoff = self._load_at_liftoff(v_v)
        return F_gas

    def _update_pressure(self, x_p: float, v_v: float, x_v: float, F_gas: float):
        """Observer of (v_v, p) on the model of Fig. 7 with the measured velocity as output.

        Prediction over the last sample (Euler, Ts << T_H) with the flow from the measured servo
        position W x_p, corrected by the velocity innovation with gains that place both observer
        poles at -omega_obs. Seated (x_v < 1 um) the innovation is off: the seat, not the
        pressure, holds the valve.
        """
        m, Ts, g = self._m, self.Ts, self.g
        if self.meas_prev is not None:
            xp0, vv0, F0, seated = self.meas_prev
            Q = self.Q_th_ref if self._p.observer_flow == 0 else m.K_q * (g.W_half * (xp0 + x_p) - m.x_sk_null)
            v_mean = 0.5 * (vv0 + v_v)
            innov = 0.0 if seated else vv0 - self.v_hat
            dv = (m.V_M * (m.A_AK * self.p_hat - F0) - self.v_hat) / m.T_M + self._L1 * innov
            dp = (m.V_H * (Q - g.A_e * v_mean) - self.p_hat) / m.T_H + self._L2 * innov
            self.v_hat = 0.0 if seated else self.v_hat + Ts * dv
            p_new = self.p_hat + Ts * dp
            self.p_hat = -m.p_S if p_new < -m.p_S else (m.p_S if p_new > m.p_S else p_new)
        self.meas_prev = (x_p, v_v, F_gas, x_v < 1e-6)

    def _observer_gains(self, omega: float):
        m = self.m
        L1 = 2.0 * omega - 1.0 / m.T_M - 1.0 / m.T_H
        L2 = (omega * omega - (1.0 / m.T_M + L1) / m.T_H) * m.T_M / (m.V_M * m.A_AK)
        return L1, L2

    def _observe_disturbance(self, v_v: float, on_seat: bool, F_gas: float):
        """The disturbance observer (docs/model.md 5.8): the lumped flow disturbance ``d_hat``
        from the servo position the valve saw over the last sample and the velocity measured at
        its end; its poles slow as (1 + n_v)^-dob_lag_exponent with the valve's extra lag."""
        m, p, tm, hist = self._m, self._p, self.timing, self.xp_hist
        n_v = tm.n_v
        lag = n_v - tm.n_p                  # 0, 1/2 or 1 sample (timing): between two positions
        i = int(lag)
        f = lag - i
        if i + 1 >= len(hist):
            x_seen = hist[-1]
        else:
            x_seen = hist[i] if f == 0.0 else hist[i] + f * (hist[i + 1] - hist[i])
        Q_m = m.K_q * (m.W * x_seen - m.x_sk_null)
        if n_v != self._dob_nv:
            # a host that shows the valve n_v samples late leaves the loop less phase: slower poles
            self.dob.set_omega(p.omega_dob * (1 + n_v) ** -p.dob_lag_exponent)
            self._dob_nv = n_v
        self.d_hat = self.dob.update(Q_m, v_v, F_gas, on_seat)

    def _load_at_liftoff(self, v_v: float) -> float:
        """The closing load found at lift-off, handed to the disturbance observer (docs/model.md
        5.9).

        At the first sample in which the valve moves, the pressure that has just lifted it
        balances the load that held it: F = A_AK p (eq. 44 with a = v = 0; the error is the
        pressure rise of one sample). In the observer's model, which has no
        load, the load is the effective pressure p - F / A_AK and the equivalent flow
        d = -(F + T_H F') / (A_AK V_H), F' = 0 at lift-off; the observer then follows it as the
        gas leaves (its ramp state). Returns F [N] (0 without the observer or the capture).
        """
        m = self._m
        if not (self.on.disturbance_observer and self.on.load_capture):
            return 0.0
        ob = self.dob
        F = max(m.A_AK * ob.p, 0.0)
        if self.on.load_model:
            # this cycle's load, with the gas model's decay (Sampled.gas_model)
            self._gas_peak = F
            self._gas_ff = True
            return F
        ob.p -= F / m.A_AK
        ob.v, ob.r = v_v, 0.0
        ob.d = min(max(ob.d - F / (m.A_AK * m.V_H), -ob.d_max), ob.d_max)
        self.d_hat = ob.d
        return F

    # -- the outer law and its parts -----------------------------------------------------------
    def outer_law(self, e_x: float, e_v: float, e_a: float, s):
        """The outer Lyapunov law (35) for the valve; returns (Q_th, s_o).

        Position surface (default): x = [x_v, v_v, a_v], G = [lambda^2, 2 lambda, 1], relative
        degree one to the flow through (55) with the force terms::

            s_o = lambda^2 e_x + 2 lambda e_v + e_a + kappa int(e_x)
            Q = (a_m (j_ref + lambda^2 e_v + 2 lambda e_a + kappa e_x + eta s_o)
                 + c_m v + b_m a + V_M (F_gas + T_H F_gas')) / d_m

        Velocity surface of (62): :meth:`_velocity_law`.
        """
        if not self.on.position_surface:
            return self._velocity_law(e_v, e_a, s)
        g, m = self.g, self._m
        if not self.saturated and not self.holding:
            self.ex_int += self.Ts * e_x
        s_o = g.lam2 * e_x + g.lam_2 * e_v + e_a + g.kappa_o * self.ex_int
        Q = (g.a_m * (s.j_ref + g.lam2 * e_v + g.lam_2 * e_a + g.kappa_o * e_x + g.eta_o * s_o)
             + g.c_m * s.v_v + g.b_m * s.a_v + m.V_M * (s.F_gas + m.T_H * s.dF_gas)) / g.d_m
        return Q, s_o

    def _velocity_law(self, e_v: float, e_a: float, s):
        """Eq. (62) with the signs corrected: x = [v_v, a_v], G = [lambda, 1], the reference
        derivative the backward difference of [v_ref, a_ref]::

            s_o = lambda e_v + e_a
            Q = (a_m ((a_ref(k) - a_ref(k-1)) / Ts + lambda ((v_ref(k) - v_ref(k-1)) / Ts - a)
                 + eta s_o) + c_m v + b_m a) / d_m
        """
        g, p, Ts = self.g, self._p, self.Ts
        lam = p.lambda_outer
        dv_ref = 0.0 if self.v_ref_prev is None else (s.v_ref - self.v_ref_prev) / Ts
        self.v_ref_prev = s.v_ref
        s_o = lam * e_v + e_a
        Q = (g.a_m * (s.j_ref + lam * (dv_ref - s.a_v) + g.eta_o * s_o) + g.c_m * s.v_v + g.b_m * s.a_v) / g.d_m
        return Q, s_o

    def feedforward(self, s) -> float:
        """The outer law along the reference (s_o = 0): the smooth part of the demand, whose
        derivatives the inner law may take (docs/model.md 5.4)."""
        g, m = self.g, self._m
        F_ff = self._gas_force(s.x_ref) if s.v_ref > 0.0 else 0.0
        return (g.a_m * s.j_ref + g.b_m * s.a_ref + g.c_m * s.v_ref
                + m.V_M * (F_ff - m.T_H * F_ff * s.v_ref / m.x_gas)) / g.d_m

    def landing_errors(self, s):
        """The set-down's virtual reference (docs/model.md 5.7): from the measured lift down at
        the landing speed to just below the seat; returns its errors (e_x, e_v, e_a), with the
        full surface (dropping e_x would leave the velocity error a gain 2 lambda eta a_m that
        the law's own c_m v term cancels)."""
        p = self._p
        if self.x_land is None:
            self.x_land = s.x_meas
        self.x_land = max(self.x_land - p.landing_speed * self.Ts, -p.seat_band)
        v_land = -p.landing_speed if self.x_land > -p.seat_band else 0.0
        return self.x_land - s.x_v, v_land - s.v_v, -s.a_v

    def aim_above_seat(self, s):
        """The end of the closing stroke aimed ``landing_margin`` above the seat (docs/model.md
        5.7): below ``landing_height`` the reference is raised by ``m (1 - x_ref / h)``, so the
        valve arrives after the reference has ended and is set down at ``landing_speed``: a
        tracking error of a few micrometres at the end of the stroke would otherwise land it at
        the reference's speed some samples before its end (0.3 m/s for 10 um). Its derivatives
        scale by ``1 - m / h``; it costs at most ``m`` of tracking error below ``h``."""
        p = self._p
        f = p.landing_margin / p.landing_height
        s.x_ref += p.landing_margin - f * s.x_ref
        s.v_ref *= 1.0 - f
        s.a_ref *= 1.0 - f
        s.j_ref *= 1.0 - f

    def charge(self, Q: float, x_ref: float) -> float:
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
        p_est = self.dob.p if self.on.disturbance_observer else self.p_hat
        scale = (1 + self.timing.n_v) ** -p.liftoff_lag_exponent
        target = scale * m.p_S * (max(x_ref, 0.0) / p.liftoff_lift) ** (1.0 / 3.0)
        rate = 0.0 if self.p_charge is None else max(target - self.p_charge, 0.0) / Ts
        self.p_charge = target
        dp = rate + max(target - p_est, 0.0) / (p.liftoff_pull * Ts)
        return max(Q, (p_est + m.T_H * dp) / m.V_H - self.d_hat)

    # -- the inner law and its parts -----------------------------------------------------------
    def inner(self, x_ref: float, x_p: float, v_p: float, x_ff: float | None = None) -> float:
        """Inner law (35) on x = [x_p, v_p]: piezo position reference and state -> V_in(k)::

            s_i = lambda e + (v_ref - v_p) + kappa int(e)
            u = (lambda v_ref + a_ref + kappa e - G A_n x + eta s_i) / (G B_n)

        then the switching term and the voltage limits (:meth:`_drive`). The reference velocity
        and acceleration are backward differences of ``x_ff``: ``x_ref`` itself, as (42) prints it,
        or (``inner_ff_reference``) its feed-forward part, the smooth inversion of the outer law
        along the profile.
        """
        g, m, p, Ts = self.g, self._m, self._p, self.Ts
        x_ff = x_ref if x_ff is None else x_ff
        if self.x_p_ref_prev is None:
            v_ref = a_ref = 0.0
        else:
            v_ref = (x_ff - self.x_p_ref_prev) / Ts
            a_ref = p.inner_accel_ff * (v_ref - self.v_p_ref_prev) / Ts
        self.x_p_ref_prev, self.v_p_ref_prev = x_ff, v_ref
        lam = p.lambda_inner
        e = x_ref - x_p
        kappa = g.kappa_i if self.on.inner_integral else 0.0
        self._integrate_inner(e, kappa != 0.0)
        s_i = lam * e + (v_ref - v_p) + kappa * (self.e_int + self.e_hold)
        GAx = lam * v_p + (g.neg_c_n * x_p - m.b_n * v_p) / m.a_n
        V = (lam * v_ref + a_ref + kappa * e - GAx + (g.eta_h if self.holding else g.eta_i) * s_i) / g.gb_i
        self.s_inner = s_i
        return self._drive(V)

    def _integrate_inner(self, e: float, on: bool = True):
        """The inner integral (docs/model.md 5.3, 5.10): in flight at the rate of the surface;
        while holding, the hold integral, at ``hold_integral`` of that rate, only while the servo
        has drifted more than half the hold opening towards opening or more than the hold opening
        towards closing (between the two an integral would hunt through the play; with
        ``hold_settle``, once ``held`` that long, there too: 5.11). Dropped when the hold ends,
        frozen at a voltage limit; with ``on`` false (no inner integral) only ``held`` counts."""
        g = self.g
        self.held = self.held + 1 if self.holding else 0     # counted with the integral off too (hold_branch 3)
        if self.saturated or not on:
            return
        if not self.holding:
            self.e_int, self.e_hold = self.e_int + self.Ts * e, 0.0
        elif g.neg_W * e > g.half_hold or g.neg_W * e < g.neg_hold or 0 <= self.settle_now < self.held:
            self.e_hold += g.hold_rate * e
