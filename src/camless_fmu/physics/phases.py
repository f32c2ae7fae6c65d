"""The named parts of the cascade controller (:mod:`camless_fmu.physics.controller`): its gains,
its switches, what a sample knows, and the phases of a valve event.

A valve event has four phases, each a class with its entry condition (``active``) and its law
(``flow``, returning the commanded flow, its feed-forward part and the outer sliding variable):
:class:`HoldPhase` (the dwell, the valve held on its seat), :class:`SetDownPhase` (the reference
back on the seat, the valve not yet), :class:`ChargePhase` (the reference opening, the valve
still seated) and :class:`EventPhase` (the valve following its profile). The controller takes
the first phase whose entry condition holds, in that order. A phase reads and sets the
controller's state only through the controller it is given (``c``): the law's parts are the
controller's methods.
"""

from __future__ import annotations

from camless_fmu.physics.sampling import REST_LIMIT, REST_SAMPLES, REST_SPEED

#: with learning where the inner loop is two samples late or more, the hold's flip to the rising
#: branch is a ramp over this time [s] (as ``hold_ramp``; docs/model.md 5.11)
LEARN_RAMP = 0.4e-3

__all__ = ["LawGains", "Additions", "SampleData", "HoldPhase", "SetDownPhase", "EventPhase", "ChargePhase"]


class LawGains:
    """The products of parameters the laws use, computed once per parameter set.

    Each is the same floating-point operation as written in the law, so the results are the
    same bits as evaluating the products at every sample.
    """

    def __init__(self, m, p, eta):
        lam, lam_i = p.lambda_outer, p.lambda_inner
        self.a_m, self.b_m, self.c_m, self.d_m = m.T_H * m.T_M, m.T_H + m.T_M, m.c_m, m.d_m
        self.lam2, self.lam_2 = lam * lam, 2.0 * lam                  # lambda^2, 2 lambda
        self.kappa_o = p.integral_outer * lam ** 3 / 8.0
        self.eta_o = eta(p.eta_outer)                                 # as discretised (BE/FE)
        self.eta_i = eta(p.eta_inner)                                 # inner, in flight
        self.eta_h = eta(min(p.eta_inner, p.eta_hold))                # inner, holding
        self.kappa_i = p.integral_inner * lam_i * lam_i / 4.0
        self.gb_i = m.K_x * m.b_hyst / m.a_n                          # G B of the inner law
        self.neg_c_n, self.neg_W = -m.c_n, -m.W
        self.half_hold = 0.5 * p.hold_opening
        self.neg_hold = -p.hold_opening
        self.hold_rate = p.hold_integral * p.Ts
        self.settle_after = int(round(p.hold_settle / p.Ts)) if p.hold_settle > 0.0 else -1   # samples; -1 never
        # the learning's hold (learning_settle), where the inner loop is less than two samples late
        self.learn_hold = p.learning and not p.paper_law and p.learning_settle > 0.0
        self.settle_learn = int(round(p.learning_settle / p.Ts)) if self.learn_hold else self.settle_after
        self.ramp_learn = 2.0 * m.a_hyst / m.b_hyst * p.Ts / LEARN_RAMP    # [V a sample], the Jacobi hold's flip
        self.Q_hold = -m.K_q * p.hold_opening
        self.two_band = 2.0 * p.seat_band
        self.W_half = m.W * 0.5
        self.A_e = m.A_AK + m.K2Lidx


class Additions:
    """Which additions to the paper's law are on: each its parameter, none with ``paper_law``."""

    def __init__(self, p):
        on = not p.paper_law
        self.position_surface = on and p.outer_surface == 1
        self.inner_integral = on and p.integral_inner > 0.0
        self.branch_from_play = on and p.branch_from_play
        self.disturbance_observer = on and p.disturbance_observer
        self.charge = on and p.liftoff_lift > 0.0
        self.load_capture = on and p.load_capture
        self.load_model = on and p.load_capture and p.load_model
        self.hold = on and p.hold
        self.set_down = on and p.set_down
        self.delay_compensation = on and p.delay_compensation
        self.gas_feedforward = on and p.gas_feedforward
        self.ff_reference = on and p.inner_ff_reference
        # how the valve's acceleration is estimated is not an addition: the printed law needs it
        # as a state and does not say how it is found, so it is a choice for the paper's law too
        self.pressure_observer = p.accel_estimate == 0
        self.learning = on and p.learning


class SampleData:
    """What one sample knows: the measurements, the reference and the state re-timed over the
    loop delay (reused from sample to sample)."""

    def __init__(self):
        self.rest = False          # the reference rests on the seat
        self.x_meas = 0.0          # measured valve lift [m] (the modes decide on it)
        self.x_ref_host = 0.0      # the reference lift as the host delivered it [m]
        self.j_ref = 0.0           # differenced reference jerk [m/s3]
        self.x_ref = self.v_ref = self.a_ref = 0.0     # reference at the instant the command acts
        self.x_v = self.v_v = self.a_v = 0.0           # valve state at that instant
        self.x_p = self.v_p = 0.0                      # piezo state at that instant
        self.F_gas = self.dF_gas = 0.0                 # modelled gas force and its rate


class HoldPhase:
    """Dwell with the valve on its seat (docs/model.md 5.7, 5.10).

    Entry: the reference rests and the measured lift is within the seat band (once holding,
    within twice the band: a noisy reading must not toggle hold and set-down, each hold start
    being a branch flip). Law: a small closing flow holds the valve (the law itself would read
    the seat reaction as a missing acceleration and lift the valve); the inner law runs with
    ``eta_hold`` and the hold integral; the next lift-off starts with a charge. With learning,
    from the dwell after the second learned event on and where the inner loop is less than two
    samples late (as the controller finds it, :mod:`camless_fmu.physics.timing`), the hold is that of ``hold_branch = 3`` and ``hold_settle = learning_settle``, so that
    every dwell ends in one state (docs/model.md 5.11); the rule is chosen as the hold begins.
    """

    name = "hold"

    def active(self, c, s) -> bool:
        return c.on.hold and s.rest and (s.x_meas <= c._p.seat_band or (c.holding and s.x_meas <= c.g.two_band))

    def flow(self, c, s):
        if s.x_meas > 0.0 and c.on.set_down:
            c.landing_errors(s)    # the set-down reference goes on descending while a lift is seen
        if not c.holding:          # a hold begins: the learning's (learning_settle) once two events are learned
            learn = c.g.learn_hold and c.learner.events > 1
            long_loop = c.timing.n_p >= 2
            c._hb = (1 if long_loop else 3) if learn else c._p.hold_branch
            c.settle_now = c.g.settle_learn if learn else c.g.settle_after
            c._ramp_now = c.g.ramp_learn if learn and long_loop else c._ramp_step
        n = c.rested if c.holding else 0
        if n < REST_SAMPLES:       # hold_branch 3: the flip waits for the valve at rest, or REST_LIMIT
            n = n + 1 if abs(s.v_v) < REST_SPEED and s.x_meas <= c._half_band else 0
            if c.holding and c.held >= REST_LIMIT:
                n = REST_SAMPLES
        c.rested = n
        c.p_charge = None
        c.ex_int = 0.0
        c.holding = True
        c.charging = True
        c._gas_ff, c._gas_peak = c.on.gas_feedforward, -1.0    # the next load is found anew
        return c.g.Q_hold, c.g.Q_hold, 0.0


class SetDownPhase:
    """A valve still open when the reference is back on its seat (docs/model.md 5.7).

    Entry: the reference rests, the valve does not. Law: the outer law on a virtual reference
    from the measured lift down at ``landing_speed`` (:meth:`CascadeController.landing_errors`),
    the event's disturbance estimate cancelled only with ``dob_in_landing``.
    """

    name = "set-down"

    def active(self, c, s) -> bool:
        return c.on.set_down and s.rest

    def flow(self, c, s):
        e_x, e_v, e_a = c.landing_errors(s)
        Q, s_o = c.outer_law(e_x, e_v, e_a, s)
        Q_ff = c.feedforward(s)
        p = c._p
        if p.dob_in_landing:
            Q -= c.d_hat
        c.p_charge = None
        c.holding = False
        return Q, Q_ff, s_o


class EventPhase:
    """The valve follows its lift profile: the outer law on the reference, the disturbance
    estimate cancelled (the flow that reaches the valve is the flow the law designed)."""

    name = "event"

    def active(self, c, s) -> bool:
        return True

    def flow(self, c, s):
        if not s.rest:
            c.x_land = None
        if c.on.set_down and s.v_ref < 0.0 and s.x_ref < c._p.landing_height:
            c.aim_above_seat(s)
        Q, s_o = c.outer_law(s.x_ref - s.x_v, s.v_ref - s.v_v, s.a_ref - s.a_v, s)
        Q_ff = c.feedforward(s)
        p = c._p
        if not s.rest or p.dob_in_landing:
            Q -= c.d_hat
        c.p_charge = None
        c.holding = False
        return Q, Q_ff, s_o


class ChargePhase(EventPhase):
    """The reference opens while the valve still sits: the event's law, or the lift-off
    charge where that demands more (:meth:`CascadeController.charge`, docs/model.md 5.9).
    Entry: charging (armed by the hold, ended by the lift-off) and the reference moving."""

    name = "charge"

    def active(self, c, s) -> bool:
        return c.charging and c.on.charge and not s.rest

    def flow(self, c, s):
        c.x_land = None
        Q, s_o = c.outer_law(s.x_ref - s.x_v, s.v_ref - s.v_v, s.a_ref - s.a_v, s)
        Q_ff = c.feedforward(s)
        Q = c.charge(Q - c.d_hat, s.x_ref_host + (c.learner.charge_lift if c.timing.n_p < 2 else 0.0))
        c.holding = False
        return Q, Q_ff, s_o
