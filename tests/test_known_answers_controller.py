"""Known answers for the parts of the cascade controller, its learning and the piezo stage, each
from the equations its docstring states (controller.py, learning.py, piezo.py) or computed apart
here; FMU-free, a few samples each."""

import math

import pytest

from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.gas import gas_force
from camless_fmu.physics.learning import CycleLearning, LandingTarget
from camless_fmu.physics.params import ControllerParams, PiezoElectricalParams
from camless_fmu.physics.phases import SampleData
from camless_fmu.physics.piezo import PiezoElectrical, PreisachOperator

TS = 20e-6


def _hold_sample(c):
    """One sample of the dwell: the reference rests, the valve sits, the piezo at its hold
    position. The hold arms the lift-off charge (``charging``)."""
    return c.sample(0.0, 0.0, 0.0, 0.0, 0.0, c.x_p_ref, 0.0)


# -- the controller: inversion, inner law, estimates ------------------------------------------------
def test_the_inversion_block_commands_the_servo_position_of_the_flow():
    """Module docstring: x_SK,ref = x_null + Q_th / K_q, x_p,ref = x_SK,ref / W. In the dwell the
    flow is the hold's, -K_q hold_opening, so the servo is commanded to x_null - hold_opening."""
    c = CascadeController()
    m, p = c.m, c.p
    _hold_sample(c)
    assert c.phase.name == "hold"
    assert c.Q_th_ref == pytest.approx(-m.K_q * p.hold_opening, rel=1e-12)
    assert c.x_sk_ref == pytest.approx(m.x_sk_null - p.hold_opening, rel=1e-12)
    assert c.x_p_ref == pytest.approx((m.x_sk_null - p.hold_opening) / m.W, rel=1e-12)
    c.sample(0.3e-3, 0.5, 0.0, 0.28e-3, 0.45, c.x_p_ref, 0.0)      # in flight: whatever the law's flow
    assert c.phase.name == "event"
    assert c.x_sk_ref == pytest.approx(m.x_sk_null + c.Q_th_ref / m.K_q, rel=1e-12)
    assert c.x_p_ref == pytest.approx(c.x_sk_ref / m.W, rel=1e-12)


def test_the_inner_law_and_its_sliding_variable():
    """:meth:`CascadeController.inner` in flight: s_i = lambda e + (v_ref - v_p) + kappa int(e),
    u = (lambda v_ref + a_ref + kappa e - G A_n x + eta s_i) / (G B_n), the reference velocity and
    acceleration backward differences, the integral Ts e after one sample; no switching term
    (``hysteresis_compensation`` off) and no limit within reach. Without the inner integral
    (``integral_inner = 0``) the integral does not run at all (its docstring)."""
    p = ControllerParams(hysteresis_compensation=False, V_min=-1000.0, V_max=1000.0)
    c = CascadeController(p)
    m, g = c.m, c.g
    c.holding = False                       # in flight: eta_inner (the start holds the seated valve)
    x0 = c.x_p_ref_prev                     # the reference the controller starts from, at rest
    x_ref, x_p, v_p = x0 + 2e-9, x0 + 0.5e-9, 1e-4
    V = c.inner(x_ref, x_p, v_p)
    lam, kappa = p.lambda_inner, p.integral_inner * p.lambda_inner ** 2 / 4.0
    eta = p.eta_inner / (1.0 + p.eta_inner * TS)                     # Backward Euler
    v_ref = (x_ref - x0) / TS
    a_ref = (v_ref - 0.0) / TS
    e = x_ref - x_p
    s_i = lam * e + (v_ref - v_p) + kappa * TS * e
    GAx = lam * v_p + (-m.c_n * x_p - m.b_n * v_p) / m.a_n
    want = (lam * v_ref + a_ref + kappa * e - GAx + eta * s_i) / (m.K_x * m.b_hyst / m.a_n)
    assert c.s_inner == pytest.approx(s_i, rel=1e-12)
    assert V == pytest.approx(want, rel=1e-12) and abs(V) < 1000.0
    assert c.e_int == pytest.approx(TS * e, rel=1e-12) and g.kappa_i == pytest.approx(kappa, rel=1e-15)

    off = CascadeController(ControllerParams(integral_inner=0.0, hysteresis_compensation=False))
    for holding in (False, True):
        off.holding = holding
        for _ in range(3):
            off.inner(off.x_p_ref_prev + 1e-6, off.x_p_ref_prev, 0.0)
        assert off.e_int == 0.0 and off.e_hold == 0.0


def test_the_pressure_estimate_is_bounded_by_the_supply_pressure():
    """The (v, p) observer's pressure is limited to [-p_S, p_S] (``p_S``: limit of the pressure
    estimate): a servo held wide open (closed) drives it to p_S (-p_S) and no further."""
    c = CascadeController()
    p_S = c.m.p_S
    for x_p, bound in ((1e-3, p_S), (-1e-3, -p_S)):
        for _ in range(3):
            c.sample(0.0, 0.0, 0.0, 0.0, 0.0, x_p, 0.0)
        assert c.p_hat == bound


def test_the_gas_feedforward_acts_only_while_the_reference_opens():
    """:meth:`CascadeController.feedforward`, the outer law along the reference: (a_m j + b_m a +
    c_m v + V_M (F - T_H F v / x_gas)) / d_m with the modelled gas force F while the reference
    opens the valve (v_ref > 0), none while it stands (v_ref = 0: the dwell, the peak)."""
    c = CascadeController(ControllerParams(gas_feedforward=True))
    m, g = c.m, c.g
    s = SampleData()
    s.x_ref, s.v_ref, s.a_ref, s.j_ref = 0.4e-3, 0.0, 0.0, 0.0
    assert c.feedforward(s) == 0.0
    s.v_ref, s.a_ref, s.j_ref = 0.2, 50.0, -1e5
    F = m.F_gas_peak * math.exp(-0.4e-3 / m.x_gas)
    want = (m.T_H * m.T_M * s.j_ref + (m.T_H + m.T_M) * s.a_ref + g.c_m * s.v_ref
            + m.V_M * (F - m.T_H * F * s.v_ref / m.x_gas)) / g.d_m
    assert c.feedforward(s) == pytest.approx(want, rel=1e-12)


# -- the lift-off: the load found, the charge ------------------------------------------------------
P_LIFT = 5.0e6      # the seated chamber pressure estimate at the lift-off [Pa]


def _lift_off(params, p_chamber=P_LIFT, d=0.0):
    """A dwell sample (arms the charge), the disturbance observer's state set to a chamber
    pressure ``p_chamber`` and a disturbance ``d``, then the sample in which the valve moves off
    its seat under an opening reference. Returns the controller."""
    c = CascadeController(params)
    assert not c.charging and c.F_liftoff == 0.0           # no hold seen yet, no load found yet
    _hold_sample(c)
    assert c.charging
    c.dob_state = (0.0, p_chamber, d, 0.0)
    c.sample(10e-6, 0.1, 0.0, 5e-6, 0.05, c.x_p_ref, 0.0)  # 5 um off the seat (band 2 um), moving
    assert not c.charging
    return c


@pytest.mark.parametrize("load_model", [True, False])
def test_the_load_found_at_lift_off_is_the_pressure_that_lifted_the_valve(load_model):
    """docs/model.md 5.9, :meth:`CascadeController._load_at_liftoff`: in the first sample the
    valve moves, the load that held it is F = A_AK p of the seated pressure estimate. With
    ``load_model`` it is fed forward with the gas model's decay: the modelled force of the next
    opening sample is F exp(-x_v / x_gas)."""
    c = _lift_off(ControllerParams(load_model=load_model))
    m = c.m
    F = m.A_AK * P_LIFT
    assert c.F_liftoff == F
    c.sample(20e-6, 0.1, 0.0, 8e-6, 0.05, c.x_p_ref, 0.0)
    assert c.F_gas_model == (pytest.approx(gas_force(F, m.x_gas, 8e-6), rel=1e-12) if load_model else 0.0)


def test_no_load_is_found_without_the_capture_or_from_a_pressure_below_zero():
    """F = max(A_AK p, 0): a chamber estimate below zero held nothing; without ``load_capture``
    no load is taken over (F = 0)."""
    assert _lift_off(ControllerParams(), p_chamber=-1.0e6).F_liftoff == 0.0
    assert _lift_off(ControllerParams(load_capture=False)).F_liftoff == 0.0


@pytest.mark.parametrize("d0, clamped", [(1.0e-4, False), (-6.4e-4, True)])
def test_without_the_load_model_the_load_is_handed_to_the_observer_as_a_flow(d0, clamped):
    """``load_model = false`` (docstring of ``_load_at_liftoff``): the observer's pressure loses
    F / A_AK (the load is the effective pressure), its velocity is the measured one, its ramp 0,
    and its disturbance takes the equivalent flow d - F / (A_AK V_H), within +-d_max; the
    controller's estimate is the observer's. Called on its own: the observer's update of the same
    sample (:meth:`sample`) would move every state again."""
    c = CascadeController(ControllerParams(load_model=False))
    m = c.m
    c.dob_state = (0.0, P_LIFT, d0, 0.3)
    F = c._load_at_liftoff(0.02)
    assert F == m.A_AK * P_LIFT
    d_max = c.p.dob_limit * m.K_q
    d = d0 - F / (m.A_AK * m.V_H)
    assert (d < -d_max) == clamped
    v, p, d_got, r = c.dob_state
    assert (v, r) == (0.02, 0.0)
    assert p == pytest.approx(0.0, abs=1e-9 * P_LIFT)
    assert d_got == (-d_max if clamped else pytest.approx(d, rel=1e-12))
    assert c.d_hat == d_got


def test_the_lift_off_charge_follows_its_target():
    """:meth:`CascadeController.charge`: target p* = p_S (x_ref / liftoff_lift)^(1/3) (the host
    seen on time: n_v = 0), dp = rate + max(p* - p, 0) / (liftoff_pull Ts), rate = max(p*(k) -
    p*(k-1), 0) / Ts (0 at the first sample of the charge), the flow (p + T_H dp) / V_H - d_hat,
    or the law's if that is more. p the disturbance observer's pressure, or without it the
    (v, p) observer's."""
    p = ControllerParams()
    c = CascadeController(p)
    m = c.m
    assert c.timing.n_v == 0.0 and c.d_hat == 0.0

    def target(x):
        return m.p_S * (x / p.liftoff_lift) ** (1.0 / 3.0)

    c.dob_state = (0.0, 0.0, 0.0, 0.0)
    assert c.charge(-1.0, 0.0) == 0.0                 # nothing to charge yet, nothing rising
    x1 = 5e-6
    want = (0.0 + m.T_H * (target(x1) / TS + target(x1) / (p.liftoff_pull * TS))) / m.V_H
    assert c.charge(-1.0, x1) == pytest.approx(want, rel=1e-12)
    above = target(x1) + 1e5                          # the chamber above the target: no pull
    c.dob_state = (0.0, above, 0.0, 0.0)
    assert c.charge(-1.0, x1) == pytest.approx(above / m.V_H, rel=1e-12)    # the target stands: no rate
    assert c.charge(1.0, x1) == 1.0                   # the law demands more

    no_dob = CascadeController(ControllerParams(disturbance_observer=False))
    no_dob.p_hat = 3.0e6                              # the (v, p) observer's pressure (the charge's estimate)
    assert no_dob.charge(-1.0, 0.0) == pytest.approx(3.0e6 / m.V_H, rel=1e-12)


# -- the hold integral -----------------------------------------------------------------------------
def test_the_hold_integral_band_is_open_and_a_settle_shorter_than_a_sample_runs_at_once():
    """``_integrate_inner``: while holding the integral runs only where the servo has drifted
    *more* than half the hold opening towards opening or *more* than the hold opening towards
    closing: at the two edges it stands still. ``hold_settle`` rounds to samples: one shorter
    than half a sample (0 samples) lets it run within the band from the first held sample."""
    p = ControllerParams()
    c = CascadeController(p)
    W = c.m.W
    # the errors at the edges: the servo W e towards opening by half the hold opening, towards
    # closing by the hold opening (exactly: the products are checked)
    e_open, e_close = -0.5 * p.hold_opening / W, p.hold_opening / W
    assert -W * e_open == 0.5 * p.hold_opening and -W * e_close == -p.hold_opening
    assert c.holding
    for e in (e_open, e_close):
        c._integrate_inner(e)
        assert c.e_hold == 0.0
    c._integrate_inner(e_open * (1.0 + 1e-9))             # just beyond the edge: it runs
    assert c.e_hold != 0.0

    quick = CascadeController(ControllerParams(hold_settle=0.4 * TS))
    e_in = -0.25 * p.hold_opening / W                     # within the band
    for k in range(1, 4):
        quick._integrate_inner(e_in)
        assert quick.e_hold == pytest.approx(k * p.hold_integral * TS * e_in, rel=1e-12)


# -- the learning in the controller's sample -------------------------------------------------------
GRID = [20e-6 * (k + 1) for k in range(6)] + [20e-6 * (6 - k) for k in range(1, 6)]   # a last event [m]


def _learned(c, u):
    """The controller's learning as after an event whose reference was :data:`GRID`, with the
    correction ``u`` learned (one point a sample of that event)."""
    L = c.learner
    L.X, L.peak, L.lift, L.u, L.events = list(GRID), 5, max(GRID), list(u), 1
    return L


def test_the_learned_correction_raises_the_reference_once_the_valve_is_in_flight():
    """(L2) in :meth:`CascadeController.sample`: at the last event's speed the progress is the
    sample (g = n), and the correction u[n] is added to the position reference the outer law
    tracks, from the sample in which the controller sees the valve move; while the valve still
    sits (the charge) none is added and no error is learned. The learning gets the reference as
    the host gave it and the measured lift: its error is target - x_v."""
    p = ControllerParams(learning=True, delay_compensation=False)
    c = CascadeController(p)
    u = [1e-6 * (k + 1) for k in range(len(GRID))]
    L = _learned(c, u)
    _hold_sample(c)                                          # the dwell: arms the charge
    c.sample(GRID[0], 0.2, 0.0, 0.0, 0.0, c.x_p_ref, 0.0)   # the reference opens, the valve sits
    assert c.charging and c.phase.name == "charge"
    assert c.s.x_ref == GRID[0] and L.e_now == [0.0] and L.u_now == [u[0]]
    assert L.charge_lift == pytest.approx(p.learning_charge * u[0], rel=1e-12)   # (L6): the charge's share
    x_v = 6e-6
    c.sample(GRID[1], 0.2, 0.0, x_v, 0.05, c.x_p_ref, 0.0)  # off the seat: in flight
    assert not c.charging
    assert c.s.x_ref == pytest.approx(GRID[1] + u[1], rel=1e-12)
    assert L.x_now == GRID[:2] and L.e_now[-1] == pytest.approx(GRID[1] - x_v, rel=1e-12)
    assert L.delay == 0
    h, M = p.landing_height, p.learning_landing_margin      # the target of the set-down (LandingTarget)
    assert L.target(False, 0.5 * h, -0.1) == pytest.approx(0.5 * h + M * (1.0 - 0.5), rel=1e-12)


def test_the_learning_lead_grows_by_the_loop_delay_the_controller_found():
    """A host whose inner loop is two samples late (n_p = 2, the valve n_v = 2 samples): the
    learning's lead grows by the valve's delay, int(n_v + 1/2) samples (docs/model.md 5.11,
    ``Sampled._learn_delay``). The delay is set as the loop timing would find it
    (``delay_compensation`` off, so the sample does not identify it anew)."""
    c = CascadeController(ControllerParams(learning=True, delay_compensation=False))
    _learned(c, [1e-6] * len(GRID))
    c.timing.n_p, c.timing.n_v = 2, 2.0
    c.sample(GRID[0], 0.2, 0.0, 5e-6, 0.05, c.x_p_ref, 0.0)
    assert c.learner.delay == 2


def test_without_learning_the_charge_follows_the_host_reference():
    """The charge's reference is the host's plus the learning's share (``ChargePhase``, (L6)):
    without learning the share is 0 in every sample of the charge."""
    c = CascadeController()
    _hold_sample(c)
    for x in (10e-6, 20e-6):
        c.sample(x, 0.2, 0.0, 0.0, 0.0, c.x_p_ref, 0.0)
        assert c.phase.name == "charge" and c.learner.charge_lift == 0.0


def test_a_first_sample_with_the_reference_already_open_runs_the_event_law():
    """The charge is armed by the hold (:class:`ChargePhase`): a controller whose first sample
    already has the reference open and the valve seated has seen no dwell and runs the event's law."""
    c = CascadeController()
    c.sample(10e-6, 0.1, 0.0, 0.0, 0.0, c.x_p_ref, 0.0)
    assert c.phase.name == "event" and not c.charging


# -- the learning on its own -----------------------------------------------------------------------
def _plain(lead=0):
    """Learning with Q the identity (corner far above Nyquist: a = 0), no forgetting, no bound
    within reach, gain 1: the update is u = u_applied + e[n + lead]."""
    L = CycleLearning(TS, 1.0, lead, 1e9, 0.0, 1.0)
    assert L.a == 0.0
    return L


def _event(L, xs, vs, es):
    """An event through :meth:`CycleLearning.step` (applied), then the reference at rest."""
    got = [L.step(False, x, v, e, True) for x, v, e in zip(xs, vs, es)]
    L.step(True, 0.0, 0.0, 0.0, False)
    return got


def test_a_two_sample_event_is_learned_and_indexes_the_next():
    """(L1)-(L3) on the smallest event: two samples make a grid (one segment). The update gives
    u = e (Q the identity), the peak is the larger sample (the second); in the next event, at half
    the speed, the lift between the two points is found at g = (x - X[0]) / (X[1] - X[0]) and the
    correction is interpolated there; in the peak band the progress advances at the rate (1) and
    leaves the grid (no correction)."""
    L = _plain()
    _event(L, [0.2e-3, 1.0e-3], [1.0, 1.0], [3e-6, 5e-6])
    assert L.events == 1 and L.u == [3e-6, 5e-6]
    assert L.X == [0.2e-3, 1.0e-3] and L.peak == 1 and L.lift == 1.0e-3
    got = [L.step(False, x, 1.0, 0.0, True) for x in (0.2e-3, 0.6e-3, 0.97e-3)]
    assert got[0] == 3e-6
    assert got[1] == pytest.approx(3e-6 + 0.5 * (5e-6 - 3e-6), rel=1e-12)
    assert got[2] == 0.0 and L.g == pytest.approx(1.5, rel=1e-12)


def test_the_peak_is_the_largest_sample_wherever_it_lies():
    """The index of the last event's peak and its lift: the largest reference sample, the first
    one too (an event that starts at its top)."""
    L = _plain()
    _event(L, [1.0e-3, 0.5e-3, 0.2e-3], [-1.0, -1.0, -1.0], [0.0, 0.0, 0.0])
    assert L.peak == 0 and L.lift == 1.0e-3
    L = _plain()
    _event(L, [0.1e-3, 0.9e-3, 0.4e-3], [1.0, 0.0, -1.0], [0.0, 0.0, 0.0])
    assert L.peak == 1 and L.lift == 0.9e-3


COARSE = [0.1e-3, 0.5e-3, 1.0e-3, 0.4e-3, 0.1e-3]     # a coarse last event: rising to index 2, falling
COARSE_V = [1.0, 1.0, 1.0, -1.0, -1.0]
COARSE_U = [1e-6, 2e-6, 4e-6, 8e-6, 16e-6]


def _coarse():
    L = _plain()
    _event(L, COARSE, COARSE_V, COARSE_U)
    assert L.u == COARSE_U and L.peak == 2
    return L, L.get_state()


def _u_at(g):
    i = min(int(g), len(COARSE_U) - 2)
    return COARSE_U[i] + (g - i) * (COARSE_U[i + 1] - COARSE_U[i])


def test_the_progress_on_the_coarse_grid_of_the_last_event():
    """(L1) on a grid of five points: a lift in the last rising segment (between X[1] and the
    peak, below the peak band) is found there, g = 1 + (x - X[1]) / (X[2] - X[1]), however low
    the falling branch goes; a reference that pauses (v = 0) on its way up is still rising (the
    branch turns when the velocity turns negative); in the peak band at the second sample the
    progress advances at the rate from the first."""
    L, saved = _coarse()
    got = [L.step(False, x, v, 0.0, True) for x, v in ((0.1e-3, 1.0), (0.7e-3, 1.0))]
    assert got[0] == COARSE_U[0]
    assert L.g == pytest.approx(1.4, rel=1e-12) and got[1] == pytest.approx(_u_at(1.4), rel=1e-12)

    L.set_state(saved)
    L.step(False, 0.1e-3, 1.0, 0.0, True)
    got = L.step(False, 0.3e-3, 0.0, 0.0, True)            # a pause on the way up: the rising branch
    assert L.rising and L.g == pytest.approx(0.5, rel=1e-12) and got == pytest.approx(_u_at(0.5), rel=1e-12)

    L.set_state(saved)
    L.step(False, 0.1e-3, 1.0, 0.0, True)                  # g = 0
    got = L.step(False, 0.98e-3, 1.0, 0.0, True)           # within 5 % of the last lift: g = 0 + rate
    assert L.g == 1.0 and got == COARSE_U[1]


def test_beyond_the_last_point_of_the_grid_the_progress_advances_at_its_rate():
    """A falling reference that goes lower than the last event's last point is not on the grid:
    the progress advances at the rate (1 at the last event's speed), g = 4 at the fifth sample,
    and the correction there is the grid's last point (not an extrapolation off the grid)."""
    L, _ = _coarse()
    for x, v in zip(COARSE[:4], COARSE_V[:4]):
        L.step(False, x, v, 0.0, True)
    assert L.g == pytest.approx(3.0, rel=1e-12)
    got = L.step(False, 0.05e-3, -1.0, 0.0, True)
    assert L.g == pytest.approx(4.0, rel=1e-12) and got == pytest.approx(COARSE_U[4], rel=1e-12)


def test_a_last_event_that_ended_at_its_peak_has_no_falling_branch():
    """A last event whose reference rested straight from its top (its peak its last sample): a
    falling reference finds no point of the grid, and the progress advances at its rate."""
    L = _plain()
    _event(L, COARSE[:3], COARSE_V[:3], COARSE_U[:3])
    assert L.peak == 2 == len(L.X) - 1
    got = [L.step(False, x, v, 0.0, True) for x, v in ((0.1e-3, 1.0), (0.99e-3, 1.0), (0.5e-3, -1.0))]
    assert L.g == 2.0 and got == [COARSE_U[0], COARSE_U[1], COARSE_U[2]]


def test_the_correction_is_zero_off_the_grid():
    """``_correction``: 0 at a progress off the grid, below 0 as above N - 1 (no public path gives
    a negative progress, so the method is called on its own)."""
    L, _ = _coarse()
    assert L._correction(-0.25) == 0.0 and L._correction(4.25) == 0.0
    assert L._correction(3.5) == pytest.approx(12e-6, rel=1e-12)


def test_the_tail_is_measured_against_the_landing_target_for_the_lead():
    """:meth:`CycleLearning.sample` after the event (the reference rests): the error is measured
    against the landing target, margin - speed Ts (tail + 1), for ``lead`` samples (no delay
    given: the loop as designed), then the update runs. A sample at rest takes no correction:
    what it saw (``u_seen``) is 0. Without a ``charge`` share the lift-off charge takes none of a
    correction seen while the valve sits (L6)."""
    p = ControllerParams(learning=True)
    lead = 2
    L = CycleLearning(TS, 1.0, lead, 1e9, 0.0, 1.0, LandingTarget.of(p))
    M, step = p.learning_landing_margin, p.landing_speed * TS
    L.u = [1e-6] * 4
    L.sample(False, True, 0.2e-3, 1.0, 0.0, 0)             # the valve still seated: nothing applied,
    assert L.u_seen == 1e-6 and L.charge_lift == 0.0        # and no charge share given: none taken
    for x in (0.6e-3, 1.0e-3):
        L.sample(False, False, x, 1.0, x, 0)
    assert L.u_seen == 1e-6 and L.delay == 0
    x_v = 1e-6
    L.sample(True, False, 0.0, 0.0, x_v)
    assert L.delay == 0 and L.active and L.tail == 1 and L.u_seen == 0.0
    assert L.e_now[-1] == pytest.approx(M - step - x_v, rel=1e-12)
    L.sample(True, False, 0.0, 0.0, x_v)
    assert L.active and L.tail == lead
    assert L.e_now[-1] == pytest.approx(M - 2 * step - x_v, rel=1e-12)
    L.sample(True, False, 0.0, 0.0, x_v)
    assert not L.active and L.events == 1


# -- the piezo stage -------------------------------------------------------------------------------
def test_the_electrical_right_hand_side_is_that_of_eqs_1_2_5():
    """:meth:`PiezoElectrical.rhs`: i = (V_in - V_a - V_z) / R_0, C_a V_a' = i - g(V_a) with
    g(V_a) = V_a / R_a_high + sign(V_a) max(|V_a| - V_h, 0) / R_a_low, C_z V_z' = i + D_y F';
    without a force rate, F' = 0. Above and below the band and within it."""
    pz = PiezoElectrical()
    p = pz.p
    for V_a, V_z, V_in, dF in ((10.5, 80.0, 95.0, 2.0e3), (-10.2, 30.0, 15.0, -4.0e3), (4.0, 60.0, 70.0, 0.0)):
        i = (V_in - V_a - V_z) / p.R_0
        over = max(abs(V_a) - p.V_h, 0.0)
        g = V_a / p.R_a_high + (over if V_a > 0 else -over) / p.R_a_low
        want = ((i - g) / p.C_a, (i + p.D_y * dF) / p.C_z)
        assert pz.rhs(V_a, V_z, V_in, dF) == pytest.approx(want, rel=1e-12)
        if dF == 0.0:
            assert pz.rhs(V_a, V_z, V_in) == pytest.approx(want, rel=1e-12)
    assert pz.rhs(1.0, 2.0, 3.0)[1] == pytest.approx((3.0 - 1.0 - 2.0) / p.R_0 / p.C_z, abs=1e-9)


def test_the_eigenvalues_default_to_the_hysteresis_region():
    """:meth:`PiezoElectrical.eigenvalues` (default region 1, |V_a| > V_h): the roots of the
    characteristic polynomial of the linear part of eqs. (1), (2), (5) with the conductance
    1/R_a_high + 1/R_a_low; region 0 with 1/R_a_high only."""
    pz = PiezoElectrical()
    p = pz.p
    for region, G in ((1, 1.0 / p.R_a_high + 1.0 / p.R_a_low), (0, 1.0 / p.R_a_high)):
        a11, a12 = -(1.0 / p.R_0 + G) / p.C_a, -1.0 / (p.R_0 * p.C_a)
        a21 = a22 = -1.0 / (p.R_0 * p.C_z)
        tr, det = a11 + a22, a11 * a22 - a12 * a21
        root = math.sqrt(tr * tr / 4.0 - det)
        big = tr / 2.0 - root                         # tr < 0: the root of the larger magnitude
        want = sorted([big, det / big])               # the other from the product (no cancellation)
        got = sorted(pz.eigenvalues(region).real) if region == 0 else sorted(pz.eigenvalues().real)
        # the creep root is 5e8 times smaller than the charging one: a general eigensolver resolves
        # it to about eps |big / small| = 1e-7
        assert got == pytest.approx(want, rel=1e-6)


def _preisach_apart(V_max, band, cells, up):
    """The Preisach output computed apart: relays on the cell centres (alpha >= beta), weights
    exp(-(alpha - beta) / band) normalised to 1, ``up(alpha, beta)`` the relays that are up."""
    dv = V_max / cells
    c = [(k + 0.5) * dv for k in range(cells)]
    relays = [(a, b) for a in c for b in c if a >= b]
    w = [math.exp(-(a - b) / band) for a, b in relays]
    return V_max * sum(wi for wi, r in zip(w, relays) if up(*r)) / sum(w)


def test_a_new_preisach_operator_starts_with_every_relay_down_at_zero_input():
    """:class:`PreisachOperator`: a new (and a reset) operator stands at input 0 with every relay
    down, so a first input u rises: the relays with alpha <= u switch up and the output is
    V_max times their weight (computed apart); a fall to u' switches down those with beta >= u'."""
    V_max, band, cells = 1.0, 0.2, 10
    P = PreisachOperator(V_max, band, cells)
    assert P.output() == 0.0
    assert P(0.5) == pytest.approx(_preisach_apart(V_max, band, cells, lambda a, b: a <= 0.5), rel=1e-12)
    assert P(0.32) == pytest.approx(_preisach_apart(V_max, band, cells, lambda a, b: a <= 0.5 and b < 0.32),
                                    rel=1e-12)
    assert P.output() == pytest.approx(_preisach_apart(V_max, band, cells, lambda a, b: a <= 0.5 and b < 0.32),
                                       rel=1e-12)
    P.reset()
    assert P.output() == 0.0
    assert P(0.32) == pytest.approx(_preisach_apart(V_max, band, cells, lambda a, b: a <= 0.32), rel=1e-12)


def test_a_preisach_operator_without_a_band_has_no_hysteresis():
    """With V_h = 0 the hysteresis disappears (module docstring): the weights of a band 0 leave
    only the relays with alpha = beta, so the output is V_max times the share of cells whose centre
    the input has reached, the same rising and falling."""
    P = PreisachOperator(1.0, 0.0, 10)
    assert P(0.5) == pytest.approx(0.5, rel=1e-12)
    assert P(0.32) == pytest.approx(0.3, rel=1e-12)         # centres 0.05, 0.15, 0.25 left up
    Q = PreisachOperator(1.0, 0.0, 10)
    assert Q(0.32) == pytest.approx(0.3, rel=1e-12)


def test_the_start_charged_and_the_power_on_states():
    """:meth:`PiezoElectrical.reset`: charged to V_in along the rising branch, V_a = min(V_in C_z /
    (C_a + C_z), V_h) (the capacitors share the charge until the band edge), V_z = V_in - V_a, no
    region change counted yet; with ``start_charged`` off both capacitors are uncharged; with the
    Preisach operator the stage is R_0 C_z only, V_z = V_in."""
    pz = PiezoElectrical()
    p = pz.p
    for V_in in (5.0, -5.0, 60.0, -60.0):
        pz.reset(V_in)
        share = V_in * p.C_z / (p.C_a + p.C_z)
        V_a = share if abs(share) < p.V_h else math.copysign(p.V_h, share)
        assert pz.V_a == pytest.approx(V_a, rel=1e-12) and pz.V_z == pytest.approx(V_in - V_a, rel=1e-12)
        assert pz.switches == 0 and pz.i == pytest.approx(0.0, abs=1e-9)
    off = PiezoElectrical(PiezoElectricalParams(start_charged=False))
    off.reset(60.0)
    assert (off.V_a, off.V_z) == (0.0, 0.0)
    pre = PiezoElectrical(PiezoElectricalParams(hysteresis_model=1))
    pre.reset(60.0)
    assert (pre.V_a, pre.V_z) == (0.0, 60.0)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_on_the_band_edge_the_stage_goes_where_the_field_points(sign):
    """``_region``: on a boundary |V_a| = V_h the vector field is continuous, so a step starts in
    the region it points into: charged at rest on the edge (reset), a drive further out starts in
    the clamp region and stays there, at rest the creep current pulls V_a inside the band. Neither
    is a region change (``switches``); a step that crosses the edge is one, a swing through the
    whole band two more."""
    pz = PiezoElectrical()
    V_h = pz.p.V_h
    pz.reset(sign * 60.0)
    assert pz.V_a == sign * V_h
    pz.step(sign * 80.0, 0.0, TS)
    assert sign * pz.V_a > V_h and pz.switches == 0
    pz.reset(sign * 60.0)
    pz.step(sign * 60.0, 0.0, TS)
    assert sign * pz.V_a < V_h and pz.switches == 0
    pz.reset(0.0)
    pz.step(sign * 100.0, 0.0, TS)                        # out of the band once
    assert sign * pz.V_a > V_h and pz.switches == 1
    pz.step(-sign * 100.0, 0.0, TS)                       # through the band to the other edge
    assert -sign * pz.V_a > V_h and pz.switches == 3
