"""What both controllers share: the sampling grid, the loop timing, the hold start, and the
output stage (hysteresis switching compensation, voltage limits).

See :mod:`camless_fmu.physics.controller` for the laws and :mod:`camless_fmu.physics.timing`
for the time stamps.
"""

from __future__ import annotations


from camless_fmu.physics.gas import gas_force
from camless_fmu.physics.params.views import ModelView, StageView
from camless_fmu.physics.timing import InnerPredictor, LoopTiming, OuterPredictor, advance_reference

__all__ = ["Sampled", "REST_SPEED", "REST_SAMPLES", "REST_LIMIT"]

#: with ``hold_branch = 3`` the seated valve is at rest within half the seat band and below this
#: speed (the valve velocity as the controller re-times it over the loop delay) [m/s]
REST_SPEED = 2e-3
#: ... for this many samples in a row; then the hold flips to the rising branch
REST_SAMPLES = 3
#: ... or once this many samples have been held (the controller's count ``held``): a reading too
#: noisy to show the valve at rest must not leave the hold's branch to the play for the whole dwell
REST_LIMIT = 25


class Sampled:
    """Sampling-grid bookkeeping shared by both controllers."""

    #: the view of the law's parameter record (:mod:`camless_fmu.physics.params.views`)
    PARAMS_VIEW = StageView

    def _init_sampling(self, Ts: float):
        """Views of the records for the step path, the grid, the timing and the predictors."""
        self._m = ModelView(self.m)
        self._p = type(self).PARAMS_VIEW(self.p)
        #: what the valve prediction over the loop delay adds to the model's flow: an
        #: estimated flow disturbance [m3/s]
        self.pred_d = 0.0
        self.Ts = Ts
        self.k = 0            # samples taken
        self.V_in = 0.0
        m, p = self.m, self.p
        self.predictor = InnerPredictor(m.a_n, m.b_n, m.c_n, m.K_x, m.b_hyst, Ts)
        self.timing = LoopTiming(Ts, self.predictor, p.reference_lead, p.delay_compensation and not self._paper())
        self.outer_predictor = OuterPredictor(m, Ts)

    def _learn_delay(self) -> int:
        """The samples by which the loop is later than designed, where the inner loop is two
        samples late or more (the valve's measured delay; 0 otherwise): the learning's lead grows
        by them (docs/model.md 5.11)."""
        t = self.timing
        return int(t.n_v + 0.5) if t.n_p >= 2 else 0

    def _paper(self) -> bool:
        """The paper's law as printed (every addition off): a parameter of the Lyapunov cascade."""
        return bool(getattr(self.p, "paper_law", False))

    def _stage_constants(self):
        """What the output stage needs of the parameters, computed once (the same arithmetic
        as written in :meth:`_drive`)."""
        m, p = self.m, self.p
        self._Vh = m.a_hyst / m.b_hyst
        self._deadband = p.branch_deadband * self._Vh
        self._half_band = 0.5 * p.seat_band
        self._gas_ff = p.gas_feedforward
        self._gas_peak = -1.0           # the peak of the modelled gas force (< 0: the model's own)
        self._branch_play = p.branch_from_play
        self._dir_prev = None
        self._x_rest = (m.x_sk_null - p.hold_opening) / m.W   # the piezo position held at rest
        ramp = getattr(p, "hold_ramp", 0.0)
        #: the most the switching term moves per sample while holding [V] (0: at once)
        self._ramp_step = 2.0 * self._Vh * p.Ts / ramp if ramp > 0.0 else 0.0

    def _reset_common(self):
        """The state both laws start from (before :meth:`_start` puts it at the hold)."""
        self._stage_constants()
        self.k = 0
        self.V_in = 0.0
        self.q = 1
        self.comp = self._Vh    # the switching term applied last, (-1)^(q+1) a/b, or on its ramp
        self.x_p_ref_prev = None
        self.gas_armed = True
        self.Q_th_ref = self.x_sk_ref = self.x_p_ref = 0.0
        self.s_outer = self.s_inner = 0.0
        self.F_gas_model = 0.0
        self.saturated = False
        self.y_play = None
        self.holding = False
        self.rested = 0         # samples of the hold with the valve at rest on its seat (hold_branch 3)
        self._hb = self.p.hold_branch   # the hold's branch rule and its ramp (the learning's hold sets them)
        self._ramp_now = self._ramp_step
        self.a_ref_prev = None
        self.v_prev = None

    @property
    def timing_state(self):
        return self.timing.get_state()

    @timing_state.setter
    def timing_state(self, s):
        self.timing.set_state(s)

    #: the named parts whose own get_state/set_state the state carries (the learning)
    _PARTS = ()

    def get_state(self) -> dict:
        """A snapshot: the histories are copied, so the state saved does not move on with the
        controller."""
        s = {k: (list(v) if isinstance(v, list) else v) for k in self._STATE for v in [getattr(self, k)]}
        for k in self._PARTS:
            s[k] = getattr(self, k).get_state()
        return s

    def set_state(self, s: dict):
        for k in self._STATE:
            setattr(self, k, list(s[k]) if k in ("y_hist", "xp_hist") else s[k])
        for k in self._PARTS:
            getattr(self, k).set_state(s[k])

    def gas_model(self, x_v: float, v_ref: float) -> float:
        """Modelled gas force: armed while seated, applied while the reference opens the valve,
        dropped once the reference closes it."""
        m = self._m
        if x_v <= 1e-6 and v_ref >= 0.0:
            self.gas_armed = True
        elif v_ref < 0.0:
            self.gas_armed = False
        # only while the reference opens the valve: in the dwell and the landing a noisy reading
        # near the seat would otherwise re-arm 600 N of feed-forward that holds the valve open
        if not (self.gas_armed and self._gas_ff) or v_ref <= 0.0:
            return 0.0
        return gas_force(m.F_gas_peak if self._gas_peak < 0.0 else self._gas_peak, m.x_gas, x_v)

    def _gas_force(self, x: float) -> float:
        m = self._m
        if not (self.gas_armed and self._gas_ff):
            return 0.0
        return gas_force(m.F_gas_peak if self._gas_peak < 0.0 else self._gas_peak, m.x_gas, x)

    def hold_voltage(self) -> float:
        """Drive voltage that holds the seated valve: the servo at x_null - hold_opening.

        Static inner model c_n x_p = K_x b y with the piezo charged along its rising branch
        (y = V_in - a/b): V_hold = c_n x_p,hold / (K_x b) + a/b.
        """
        m, p = self.m, self.p
        x_p = (m.x_sk_null - p.hold_opening) / m.W
        V = m.c_n * x_p / (m.K_x * m.b_hyst) + m.a_hyst / m.b_hyst
        return min(max(V, p.V_min), p.V_max)

    def _start(self):
        """Initial state: at the hold equilibrium (default) or powered off (``power_on_start``)."""
        p = self.p
        self.timing.reset()
        self.y_hist = []
        if p.power_on_start:
            self.V_in = min(max(0.0, p.V_min), p.V_max)
            self.y_play = None
            return
        self.V_in = self.hold_voltage()
        self.y_play = self.V_in - self.m.a_hyst / self.m.b_hyst
        self.q = 1
        self.holding = True
        self.rested = REST_SAMPLES
        self.x_p_ref = self.x_p_ref_prev = (self.m.x_sk_null - p.hold_opening) / self.m.W
        self.x_sk_ref = self.x_p_ref * self.m.W
        self.Q_th_ref = -self.m.K_q * p.hold_opening

    def _timed_inputs(self, retime, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, x_p, v_p, a_hat, F_gas):
        """The sample's data at the instants the command acts, and what decides the modes.

        Returns (rest, x_meas, j_ref, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, a_hat, x_p, v_p):
        ``rest`` and the measured ``x_meas`` decide dwell and landing, ``j_ref`` is the
        differenced reference jerk, the rest are re-timed over the loop delay when ``retime``
        (:meth:`_retime`).
        """
        j_ref = 0.0 if self.a_ref_prev is None else (a_v_ref - self.a_ref_prev) / self.Ts
        self.a_ref_prev = a_v_ref
        rest = self.at_rest(x_v_ref, v_v_ref)
        if not retime:
            return rest, x_v, j_ref, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, a_hat, x_p, v_p
        return (rest, x_v, j_ref) + self._retime(x_v_ref, v_v_ref, a_v_ref, j_ref, x_v, v_v, a_hat, rest,
                                                  x_p, v_p, F_gas)

    def at_rest(self, x_ref: float, v_ref: float) -> bool:
        """The reference rests on the seat: within half the seat band and slower than 1 mm/s
        (a profile from another tool need not return exactly 0 in the dwell)."""
        return x_ref <= self._half_band and abs(v_ref) < 1e-3

    def _retime(self, x_ref, v_ref, a_ref, j_ref, x_v, v_v, a_v, rest, x_p, v_p, F_gas):
        """Reference, valve and piezo states at the instants the new command acts (``timing``,
        updated by the caller for this sample): the piezo over the ``n_p`` committed voltages
        (:meth:`LoopTiming.piezo_path`), the valve over ``n_v`` samples driven by the servo
        positions it will see (measured, then predicted), the reference ``n_v`` samples on,
        less its lead.

        Returns (x_ref, v_ref, a_ref, x_v, v_v, a_v, x_p, v_p).
        """
        tm = self.timing
        if tm.n_p == 0 and tm.n_v == 0.0 and tm.lead_ref == 0.0:
            # the ideal sampled loop: nothing to bridge
            return (x_ref if rest or x_ref >= 0.0 else 0.0), v_ref, a_ref, x_v, v_v, a_v, x_p, v_p
        if not rest:
            x_ref, v_ref, a_ref = advance_reference(x_ref, v_ref, a_ref, j_ref, tm.n_v * self.Ts - tm.lead_ref)
            x_ref = max(x_ref, 0.0)
        path = tm.piezo_path(x_p, v_p)
        if tm.n_v > 0.0:
            W = self._m.W
            x_sk = [W * x_p] + [W * xp for xp, _ in path]
            x_v, v_v, a_v = self.outer_predictor.predict(x_v, v_v, a_v, F_gas, x_sk, self.pred_d, tm.n_v)
        if path:
            x_p, v_p = path[-1]
        return x_ref, v_ref, a_ref, x_v, v_v, a_v, x_p, v_p

    def _compensate(self, u: float) -> float:
        """Drive voltage that gives the P-layer voltage ``u`` through the hysteresis bounds.

        Eqs. (11)-(13): on the lower bound (q = 1, rising) the stroke is b (V_in - a/b), on the
        upper one (q = 2, falling) b (V_in + a/b), so V_in = u - (-1)^q a/b. The branch follows
        the desired motion relative to where the band stands now: ``y`` is the P-layer voltage
        the bounds give for the voltages applied so far (a play of width 2 a/b, the same the
        sandwich model produces). The branch changes only when ``u`` leaves ``y`` by more than
        ``branch_deadband`` a/b, so small wiggles of a demand that carries feedback do not flip
        the switching term (a 2 a/b voltage step).

        Holding the seated valve the drive stays on the rising branch: one flip when the hold
        begins (the closing ends on the falling one), none after it, since a flip is a 2 a/b
        voltage step that the play turns into a limit cycle of the high-gain inner law; and the
        next event starts from the branch it rises on, as the first one does. With
        ``hold_branch = 3`` that flip waits until the valve rests on its seat (:data:`REST_SAMPLES`
        samples below half the seat band and :data:`REST_SPEED`, or :data:`REST_LIMIT` samples
        held); until then the branch follows
        the play as in flight (a hold that begins with the valve still descending corrects its
        servo towards closing, and a flip then would open it: docs/model.md 5.11). With ``hold_ramp``
        that flip is a ramp: while holding, the switching term moves by at most
        2 (a/b) Ts / hold_ramp per sample (docs/model.md 5.11).
        """
        if self.y_play is None:
            self.y_play = 0.0
        hb = self._hb
        if not self.holding:
            self._branch(u)
        elif hb == 1 or (hb >= 2 and self.timing.n_p < 2):
            if hb == 3 and self.rested < REST_SAMPLES:
                self._branch(u)
            else:
                self.q = 1
        if not self._p.hysteresis_compensation:
            return u
        c = self._Vh if self.q == 1 else -self._Vh
        r = self._ramp_now
        if self.holding and r > 0.0:
            c = min(max(c, self.comp - r), self.comp + r)
        self.comp = c
        return u + c

    def _branch(self, u: float):
        """The branch in flight: from the play (``branch_deadband``) or the paper's rule."""
        if not self._branch_play:
            self._branch_from_motion()
        elif u > self.y_play + self._deadband:
            self.q = 1
        elif u < self.y_play - self._deadband:
            self.q = 2

    def _branch_from_motion(self):
        """The paper's rule (eqs. 11-13): the branch from the direction of the commanded piezo
        motion, q = 1 while the position reference rises, q = 2 while it falls."""
        x = self.x_p_ref
        if self._dir_prev is not None:
            if x > self._dir_prev:
                self.q = 1
            elif x < self._dir_prev:
                self.q = 2
        self._dir_prev = x

    def _drive(self, u: float) -> float:
        """The output stage of both laws: hysteresis switching (:meth:`_compensate`), voltage
        limits, the modelled band (:meth:`_track_play`), the sample count."""
        p = self._p
        V = self._compensate(u)
        V_sat = p.V_min if V < p.V_min else (p.V_max if V > p.V_max else V)
        y = self._track_play(V_sat)
        self.saturated = V_sat != V
        self.V_in = V_sat
        h = self.y_hist
        h.insert(0, y)
        if len(h) > LoopTiming.MAX_LAG:
            h.pop()
        self.timing.commit(y, self._x_rest)
        self.k += 1
        return V_sat

    def _track_play(self, V: float) -> float:
        """Move the modelled band with the voltage actually applied (after saturation): a play
        of width 2 a/b. Returns the new P-layer voltage ``y``."""
        Vh = self._Vh
        y = 0.0 if self.y_play is None else self.y_play
        if V - y > Vh:
            y = V - Vh
        elif y - V > Vh:
            y = V + Vh
        self.y_play = y
        return y

    def sample(self, x_v_ref, v_v_ref, a_v_ref, x_v, v_v, x_p, v_p) -> float:
        """One sample: measurements and reference at t_k in, drive voltage V_in(k) out (each
        law's own; see :meth:`CascadeController.sample`)."""
        raise NotImplementedError(f"{type(self).__name__} has no law")
