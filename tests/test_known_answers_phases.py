"""Known answers of the controller's named parts, FMU-free: the phases of a valve event
(:mod:`camless_fmu.physics.phases`), the PID-PID cascade (:mod:`camless_fmu.physics.pid`) and the
disturbance observer (:mod:`camless_fmu.physics.observer`).

Each expected value is the model's (the docstrings, docs/model.md 5.5-5.11, the parameters'
descriptions), evaluated here apart from the code under test. The phases are driven directly,
one ``flow`` at a time, on a :class:`SampleData` that states the sample.
"""

import math

import pytest

from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.observer import FlowDisturbanceObserver, discrete_eso, eso_gains
from camless_fmu.physics.params import ControllerModel, ControllerParams, PIDParams
from camless_fmu.physics.phases import (LEARN_RAMP, Additions, ChargePhase, EventPhase, HoldPhase, SampleData,
                                        SetDownPhase)
from camless_fmu.physics.pid import PIDCascadeController
from camless_fmu.physics.sampling import REST_SAMPLES

TS = 20e-6


def flight(**values) -> SampleData:
    """A sample with the reference moving (not resting); the rest of its quantities 0."""
    s = SampleData()
    for k, v in values.items():
        setattr(s, k, v)
    return s


def resting(**values) -> SampleData:
    s = flight(**values)
    s.rest = True
    return s


# -- what a sample and the additions are ------------------------------------------------------------
def test_a_new_sample_is_the_zero_sample():
    """A :class:`SampleData` starts as the zero sample: every quantity 0.0 and the reference not
    resting. The phases' tests (these among them) state a sample by the quantities they set on a
    new one, the others being 0."""
    s = SampleData()
    names = ("x_meas", "x_ref_host", "j_ref", "x_ref", "v_ref", "a_ref", "x_v", "v_v", "a_v", "x_p", "v_p",
             "F_gas", "dF_gas")
    assert s.rest is False
    assert {n: getattr(s, n) for n in names} == {n: 0.0 for n in names}
    assert all(type(getattr(s, n)) is float for n in names)


FLAGS = {  # addition: the parameter that switches it (Additions' names)
    "position_surface": "outer_surface", "inner_integral": "integral_inner",
    "branch_from_play": "branch_from_play", "disturbance_observer": "disturbance_observer",
    "charge": "liftoff_lift", "load_capture": "load_capture", "load_model": "load_model", "hold": "hold",
    "set_down": "set_down", "delay_compensation": "delay_compensation", "gas_feedforward": "gas_feedforward",
    "ff_reference": "inner_ff_reference", "learning": "learning",
}
ON = {"outer_surface": 1, "integral_inner": 1.0, "liftoff_lift": 40e-6, "gas_feedforward": True, "learning": True}
OFF = {"outer_surface": 0, "integral_inner": 0.0, "liftoff_lift": 0.0}


def test_each_addition_is_its_parameter_and_none_is_on_with_paper_law():
    """``Additions``: each addition is on exactly when its parameter says so (``integral_inner``
    and ``liftoff_lift`` at 0 mean none, ``outer_surface`` 1 the position surface), the load model
    only with the load capture it feeds forward, and with ``paper_law`` none at all, whatever the
    parameters (the acceleration estimate is no addition: the observer with ``accel_estimate``
    0, with the paper's law too)."""
    everything = {**{p: True for p in FLAGS.values()}, **ON}
    on = Additions(ControllerParams(**everything))
    assert all(getattr(on, a) is True for a in FLAGS), vars(on)
    paper = Additions(ControllerParams(paper_law=True, **everything))
    assert not any(getattr(paper, a) for a in FLAGS), vars(paper)
    for addition, name in FLAGS.items():
        off = Additions(ControllerParams(**{**everything, name: OFF.get(name, False)}))
        want = {a: a != addition for a in FLAGS}
        if name == "load_capture":
            want["load_model"] = False          # nothing captured, nothing to feed forward
        assert {a: bool(getattr(off, a)) for a in FLAGS} == want, name
    assert Additions(ControllerParams(accel_estimate=0)).pressure_observer
    assert Additions(ControllerParams(accel_estimate=0, paper_law=True)).pressure_observer
    assert not Additions(ControllerParams(accel_estimate=1)).pressure_observer


# -- the order of the phases ------------------------------------------------------------------------
def test_the_phase_is_the_first_whose_entry_condition_holds():
    """Entry conditions (module docstring): the hold while the reference rests and the valve is
    within the seat band (twice the band once holding), the set-down while the reference rests,
    the charge while charging and the reference moves, the event always; the controller takes
    the first that holds, in that order."""
    c = CascadeController()
    band = c.p.seat_band
    assert [type(ph) for ph in c.phases] == [HoldPhase, SetDownPhase, ChargePhase, EventPhase]

    def entries(s):
        return [ph.active(c, s) for ph in c.phases]

    c.holding, c.charging = False, True
    assert entries(resting(x_meas=0.5 * band)) == [True, True, False, True]
    assert entries(resting(x_meas=1.5 * band)) == [False, True, False, True]     # not yet holding
    c.holding = True
    assert entries(resting(x_meas=1.5 * band)) == [True, True, False, True]      # within twice the band
    assert entries(resting(x_meas=2.5 * band)) == [False, True, False, True]
    assert entries(flight(x_meas=0.0)) == [False, False, True, True]
    c.charging = False
    assert entries(flight(x_meas=0.0)) == [False, False, False, True]
    off = CascadeController(ControllerParams(hold=False, set_down=False, liftoff_lift=0.0))
    off.charging = True
    assert [ph.active(off, resting()) for ph in off.phases] == [False, False, False, True]
    assert [ph.active(off, flight()) for ph in off.phases] == [False, False, False, True]
    # the controller's choice over samples (reference, then valve lift and speed): the hold,
    # the valve seen open in the dwell, the reference opening with the valve seated (the hold
    # armed the charge), the valve moving (its lift-off ends the charge)
    c = CascadeController()
    x_p = c.x_p_ref                               # the piezo where the hold puts it
    chosen = []
    for x_ref, v_ref, x_v, v_v in ((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 5 * band, -0.01), (0.0, 0.0, 0.0, 0.0),
                                   (10e-6, 0.1, 0.0, 0.0), (20e-6, 0.1, 5e-6, 0.05)):
        c.sample(x_ref, v_ref, 0.0, x_v, v_v, x_p, 0.0)
        chosen.append(type(c.phase))
    assert chosen == [HoldPhase, SetDownPhase, HoldPhase, ChargePhase, EventPhase]


# -- the hold ---------------------------------------------------------------------------------------
def test_the_hold_commands_the_closing_opening_and_arms_the_charge():
    """The hold's law (docs/model.md 5.7): the flow of the servo ``hold_opening`` towards closing,
    Q = K_q (x_sk - x_null) = -K_q hold_opening, as the commanded flow and as its feed-forward,
    with no outer sliding variable (the outer law does not run); it arms the lift-off charge."""
    for opening in (7.5e-6, 3e-6):
        c = CascadeController(ControllerParams(hold_opening=opening))
        c.holding = False
        Q, Q_ff, s_o = HoldPhase().flow(c, resting(x_meas=0.0))
        assert Q == Q_ff == pytest.approx(-c.m.K_q * opening, rel=1e-12)
        assert s_o == 0.0
        assert c.holding and c.charging


def test_a_hold_that_begins_with_the_valve_at_rest_counts_from_one():
    """``hold_branch = 3``: the count of samples at rest starts anew with each hold, so the first
    sample of a hold with the valve already at rest counts 1, and REST_SAMPLES samples at rest
    in a row are REST_SAMPLES (then the flip)."""
    c = CascadeController(ControllerParams(hold_branch=3))
    c.rested = REST_SAMPLES            # the last hold ended with the valve at rest (its count latched)
    c.holding = False                  # a set-down hands over: a hold begins
    counts = []
    for _ in range(REST_SAMPLES):
        HoldPhase().flow(c, resting(x_meas=0.0, v_v=0.0))
        counts.append(c.rested)
    assert counts == list(range(1, REST_SAMPLES + 1))


def rule_of_a_new_hold(events, n_p, **params):
    """``hold_rule`` once a hold has begun after ``events`` learned events, the inner loop found
    ``n_p`` samples late."""
    c = CascadeController(ControllerParams(**params))
    # what the learner and the timing find over whole events, stated: the events learned from,
    # the delay found from the signals (n_v = n_p + 1 from two samples on, docs/model.md 5.7)
    c.learner.events = events
    c.timing.n_p, c.timing.n_v = n_p, (n_p + 1.0 if n_p >= 2 else n_p + 0.5)
    c.holding = False
    HoldPhase().flow(c, resting(x_meas=0.0))
    return c.hold_rule


AS_SET = dict(hold_branch=1, hold_settle=0.2e-3, hold_ramp=0.1e-3)


@pytest.mark.parametrize("events, n_p, params, want", [
    # learning's hold from the dwell after the second learned event on (docs/model.md 5.11)
    (2, 0, dict(learning=True), "short"), (5, 1, dict(learning=True), "short"),
    (2, 2, dict(learning=True), "long"), (3, 3, dict(learning=True), "long"),
    (2, 0, dict(learning=True, **AS_SET), "short"), (2, 2, dict(learning=True, **AS_SET), "long"),
    # before it, or without learning, or learning_settle = 0: the hold as set
    (1, 0, dict(learning=True), "as set"), (0, 2, dict(learning=True), "as set"),
    (1, 2, dict(learning=True, **AS_SET), "as set"),
    (2, 0, dict(learning=False), "as set"), (2, 2, dict(learning=False, **AS_SET), "as set"),
    (2, 0, dict(learning=True, learning_settle=0.0), "as set"),
    (2, 2, dict(learning=True, learning_settle=0.0, **AS_SET), "as set"),
])
def test_the_rule_of_the_hold_is_the_learnings_from_the_second_learned_event(events, n_p, params, want):
    """The rule a hold takes as it begins (``hold_rule``: branch rule, samples to settle with -1
    never, the switching term's step a sample). With learning and ``learning_settle`` > 0, from
    the dwell after the second learned event on: ``hold_settle = learning_settle`` and
    ``hold_branch = 3`` (``hold_ramp`` as set) where the inner loop is less than two samples late,
    ``hold_branch = 1``
    with the flip ramped over LEARN_RAMP = 0.4 ms (2 (a/b) Ts / 0.4 ms a sample) where it is two
    or more; otherwise ``hold_branch``, ``hold_settle`` (0: never) and ``hold_ramp`` as set
    (2 (a/b) Ts / hold_ramp a sample, 0: at once)."""
    p = ControllerParams(**params)
    m = ControllerModel()
    Vh = m.a_hyst / m.b_hyst
    ramp_as_set = 2.0 * Vh * TS / p.hold_ramp if p.hold_ramp > 0.0 else 0.0
    settle_as_set = round(p.hold_settle / TS) if p.hold_settle > 0.0 else -1
    settle_learned = round(p.learning_settle / TS)          # 25 samples at the default 0.5 ms
    expected = {"short": (3, settle_learned, ramp_as_set),
                "long": (1, settle_learned, 2.0 * Vh * TS / 0.4e-3),
                "as set": (p.hold_branch, settle_as_set, ramp_as_set)}[want]
    assert LEARN_RAMP == 0.4e-3
    got = rule_of_a_new_hold(events, n_p, **params)
    assert got[:2] == expected[:2] and got[2] == pytest.approx(expected[2], rel=1e-12)


def test_the_rule_is_chosen_as_the_hold_begins_only():
    """The rule is chosen as the hold begins: a hold under way keeps it when the learner or the
    timing change."""
    c = CascadeController(ControllerParams(learning=True))
    c.learner.events = 2
    c.holding = False
    HoldPhase().flow(c, resting(x_meas=0.0))
    rule = c.hold_rule
    assert rule[:2] == (3, 25)
    c.learner.events, c.timing.n_p, c.timing.n_v = 0, 2, 3.0
    HoldPhase().flow(c, resting(x_meas=0.0))
    assert c.hold_rule == rule


# -- the set-down and the event ---------------------------------------------------------------------
def twins(**params):
    """Two controllers in the same state."""
    return CascadeController(ControllerParams(**params)), CascadeController(ControllerParams(**params))


@pytest.mark.parametrize("cancel", [False, True])
def test_the_set_down_cancels_the_estimate_only_with_dob_in_landing(cancel):
    """docs/model.md 5.8: the set-down does not cancel the event's disturbance estimate d_hat
    (its flow is the same whatever d_hat), unless ``dob_in_landing``: then its flow is d_hat less.
    The event in flight always cancels it."""
    c, twin = twins(dob_in_landing=cancel)
    c.holding = twin.holding = False
    c.d_hat, twin.d_hat = 2e-5, 0.0
    s = dict(x_meas=60e-6, x_v=60e-6, v_v=-0.05, a_v=3.0)
    Q, Q_ff, s_o = SetDownPhase().flow(c, resting(**s))
    Q0, Q0_ff, s0_o = SetDownPhase().flow(twin, resting(**s))
    assert (Q_ff, s_o) == (Q0_ff, s0_o)
    assert Q == pytest.approx(Q0 - 2e-5 if cancel else Q0, rel=1e-12, abs=1e-15)
    c, twin = twins(dob_in_landing=cancel)
    c.holding = twin.holding = False
    c.d_hat, twin.d_hat = 2e-5, 0.0
    s = dict(x_ref=4e-3, v_ref=1.0, x_v=3.99e-3, v_v=0.98, x_meas=3.99e-3)
    Q = EventPhase().flow(c, flight(**s))[0]
    assert Q == pytest.approx(EventPhase().flow(twin, flight(**s))[0] - 2e-5, rel=1e-12)


def test_each_set_down_starts_its_virtual_reference_at_the_measured_lift():
    """docs/model.md 5.7: the set-down's virtual reference runs from the measured lift down at
    ``landing_speed``, x_land = x_meas - landing_speed Ts at its first sample. An event in flight
    or a charge ends it, so the next set-down starts again from the lift then measured."""
    for between in (EventPhase(), ChargePhase()):
        c = CascadeController()
        c.holding, c.charging = False, True
        speed = c.p.landing_speed
        SetDownPhase().flow(c, resting(x_meas=80e-6, x_v=80e-6))
        assert c.x_land == pytest.approx(80e-6 - speed * TS, rel=1e-12)
        between.flow(c, flight(x_ref=1e-3, v_ref=0.5, x_v=1e-3, v_v=0.5, x_ref_host=1e-3))
        c.holding = False
        s_o = SetDownPhase().flow(c, resting(x_meas=30e-6, x_v=30e-6))[2]
        assert c.x_land == pytest.approx(30e-6 - speed * TS, rel=1e-12)
        # the outer surface on the set-down's errors, lambda^2 e_x + 2 lambda e_v + e_a:
        # e_x = x_land - x_v = -landing_speed Ts, e_v = -landing_speed, e_a = 0
        lam = c.p.lambda_outer
        assert s_o == pytest.approx(lam * lam * (-speed * TS) + 2 * lam * (-speed), rel=1e-9)


@pytest.mark.parametrize("phase", [SetDownPhase(), EventPhase()])
def test_a_phase_other_than_the_charge_ends_a_charge(phase):
    """A set-down or an event ends a charge under way: the next charge starts afresh, its first
    sample with no rate term, so its flow is the pull through the seated chamber model alone
    (docs/model.md 5.9): Q = (p + T_H (p* - p) / (liftoff_pull Ts)) / V_H - d_hat with
    p* = p_S (x_ref / liftoff_lift)^(1/3), the inner loop on time (n_v = 0)."""
    c = CascadeController()
    m, p = c.m, c.p
    c.holding = False
    c.p_charge = 0.2 * m.p_S                      # a charge under way (its last target, below p*)
    if isinstance(phase, SetDownPhase):
        phase.flow(c, resting(x_meas=50e-6, x_v=50e-6))
    else:
        phase.flow(c, flight(x_ref=1e-3, v_ref=0.5, x_v=1e-3, v_v=0.5))
    c.dob.p, c.d_hat = 2e6, 0.0                  # the seated pressure estimate, no disturbance
    x = 10e-6
    target = m.p_S * (x / p.liftoff_lift) ** (1.0 / 3.0)
    want = (2e6 + m.T_H * (target - 2e6) / (p.liftoff_pull * TS)) / m.V_H
    assert c.charge(-1.0, x) == pytest.approx(want, rel=1e-12)
    assert c.p_charge == pytest.approx(target, rel=1e-12)


@pytest.mark.parametrize("v_ref, raised", [(-0.4, True), (0.0, False), (0.4, False)])
def test_only_the_closing_stroke_aims_above_the_seat(v_ref, raised):
    """docs/model.md 5.7: below ``landing_height`` h, on the closing stroke only (the reference
    descending), the reference is raised by ``landing_margin`` m as m (1 - x_ref / h), its
    derivatives scaled by 1 - m / h; a reference that rises or stands still is left as it is."""
    c = CascadeController()
    c.holding = False
    m, h = c.p.landing_margin, c.p.landing_height
    x = 50e-6
    s = flight(x_ref=x, v_ref=v_ref, a_ref=-20.0, j_ref=1e4, x_v=x, v_v=v_ref)
    EventPhase().flow(c, s)
    f = 1.0 - m / h if raised else 1.0
    assert s.x_ref == pytest.approx(x + m * (1.0 - x / h) if raised else x, rel=1e-12)
    assert (s.v_ref, s.a_ref, s.j_ref) == pytest.approx((v_ref * f, -20.0 * f, 1e4 * f), rel=1e-12)
    s_high = flight(x_ref=h + 1e-6, v_ref=v_ref, x_v=h, v_v=v_ref)
    EventPhase().flow(c, s_high)
    assert s_high.x_ref == h + 1e-6                # above landing_height: as it is


# -- the charge -------------------------------------------------------------------------------------
def test_the_charge_is_the_events_law_where_that_demands_more():
    """ChargePhase: the event's law on the reference (errors x_ref - x_v, v_ref - v_v,
    a_ref - a_v, d_hat cancelled), unless the lift-off charge demands more. Here the charge's
    reference is at the seat and the pressure estimate at p_S / 10 (target 0, no pull): the
    charge demands p_S / (10 V_H) - d_hat, less than the law, so the flow is the event's."""
    c, twin = twins()
    m = c.m
    for k in (c, twin):
        k.holding, k.charging = False, True
        k.dob.p, k.d_hat = 0.1 * m.p_S, 1e-6
    s = dict(x_ref=30e-6, v_ref=0.2, a_ref=40.0, j_ref=1e4, x_v=0.0, v_v=0.01, a_v=5.0, x_ref_host=0.0)
    got = ChargePhase().flow(c, flight(**s))
    want = EventPhase().flow(twin, flight(**s))
    assert want[0] > 0.1 * m.p_S / m.V_H - 1e-6                   # the law demands more here
    assert got == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("n_p", [0, 1, 2, 3])
def test_the_charge_takes_the_learned_lift_where_the_inner_loop_is_on_time(n_p):
    """docs/model.md 5.9, 5.11 (L6): where the charge demands more than the law it is the pull
    towards p* = p_S (x / liftoff_lift)^(1/3) (1 + n_v)^-liftoff_lag_exponent through the seated
    chamber model, x the host's reference plus the learner's ``charge_lift`` where the inner
    loop is less than two samples late, the host's reference alone where it is two or more."""
    c = CascadeController(ControllerParams(learning=True))
    m, p = c.m, c.p
    c.holding, c.charging = False, True
    n_v = n_p + 1.0 if n_p >= 2 else n_p + 0.5
    c.timing.n_p, c.timing.n_v = n_p, n_v          # the delay as the timing finds it
    c.dob.p, c.d_hat = 0.0, 0.0
    c.learner.charge_lift = 4e-6                   # what the learner hands the charge this sample
    host = 10e-6
    s = flight(x_ref=host, v_ref=0.1, x_ref_host=host)
    Q = ChargePhase().flow(c, s)[0]
    x = host + 4e-6 if n_p < 2 else host
    target = (1 + n_v) ** -p.liftoff_lag_exponent * m.p_S * (x / p.liftoff_lift) ** (1.0 / 3.0)
    assert c.p_charge == pytest.approx(target, rel=1e-12)
    assert Q == pytest.approx(m.T_H * target / (p.liftoff_pull * TS) / m.V_H, rel=1e-12)
    assert Q > EventPhase().flow(CascadeController(ControllerParams(learning=True)), s)[0]


# -- the PID-PID cascade ----------------------------------------------------------------------------
def pid_by_hand(p, m, x_p_prev, i_outer, i_inner, x_ref, v_ref, a_ref, x_v, v_v, x_p, v_p, F_gas):
    """docs/model.md 5.5, pid.py: the outer PID on the valve position with the velocity
    feed-forward, the flow from the steady state of (49), the inversion block, the inner PID
    through the static inverse c_n x + b_n x' = K_x b V; returns (V, Q, x_p_ref, e_x, e_p, i_outer,
    i_inner), the integrators after the sample."""
    e_x, e_v = x_ref - x_v, v_ref - v_v
    i_outer += TS * e_x
    v_cmd = v_ref + p.kp_outer * e_x + p.ki_outer * i_outer + p.kd_outer * e_v
    d_m = m.V_H * m.V_M * m.A_AK
    c_m = 1.0 + m.V_H * m.V_M * m.A_AK * (m.A_AK + m.K2Lidx)
    Q = (c_m * v_cmd + m.T_M * a_ref + m.V_M * F_gas) / d_m
    xr = (m.x_sk_null + Q / m.K_q) / m.W
    vr = (xr - x_p_prev) / TS if x_p_prev is not None else 0.0
    e_p = xr - x_p
    i_inner += TS * e_p
    dx = p.kp_inner * e_p + p.ki_inner * i_inner + p.kd_inner * (vr - v_p)
    V = (m.c_n * (xr + dx) + m.b_n * vr) / (m.K_x * m.b_hyst)
    return V, Q, xr, e_x, e_p, i_outer, i_inner


PID_OPEN = dict(delay_compensation=False, hysteresis_compensation=False, V_min=-1e3, V_max=1e3,
                ki_outer=2e5, kd_inner=2e-5)


@pytest.mark.parametrize("power_on", [False, True])
def test_the_pid_cascade_by_hand_over_two_samples(power_on):
    """Two samples in flight, every gain nonzero, the switching term and the limits out of reach:
    the voltage and every port (Q_th_ref, x_p_ref, s_outer = e_x, s_inner = e_p, F_gas_model the
    gas model's F_peak exp(-x_v / x_gas) while the reference opens) as the equations give them.
    The integrators start at 0; the reference velocity of the inner loop is the backward
    difference of x_p,ref from the hold's reference, or 0 from a power-on start (none before)."""
    p = PIDParams(power_on_start=power_on, **PID_OPEN)
    c = PIDCascadeController(p)
    m = c.m
    x_p_prev = None if power_on else (m.x_sk_null - p.hold_opening) / m.W
    i_o = i_i = 0.0
    for x_ref, v_ref, a_ref, x_v, v_v, x_p, v_p in ((1e-3, 0.8, 300.0, 0.99e-3, 0.78, 3.2e-5, 1e-3),
                                                    (1.02e-3, 0.81, 290.0, 1.01e-3, 0.80, 3.3e-5, 2e-3)):
        F = m.F_gas_peak * math.exp(-x_v / m.x_gas)
        V, Q, xr, e_x, e_p, i_o, i_i = pid_by_hand(p, m, x_p_prev, i_o, i_i, x_ref, v_ref, a_ref, x_v, v_v,
                                                   x_p, v_p, F)
        assert c.sample(x_ref, v_ref, a_ref, x_v, v_v, x_p, v_p) == pytest.approx(V, rel=1e-9)
        assert c.F_gas_model == pytest.approx(F, rel=1e-12)
        assert c.Q_th_ref == pytest.approx(Q, rel=1e-12)
        assert c.x_p_ref == pytest.approx(xr, rel=1e-12)
        assert (c.s_outer, c.s_inner) == pytest.approx((e_x, e_p), rel=1e-9)
        assert c.p_hat == 0.0                      # no pressure estimate: the port reads 0
        x_p_prev = xr


def test_the_pid_landing_and_hold_clear_the_outer_integral():
    """The resting reference with the valve above the seat band: the landing, v_cmd =
    -landing_speed + kd_outer (-landing_speed - v_v); on the seat the hold, Q = -K_q hold_opening;
    both clear the outer integral, so the next event's first sample integrates from 0."""
    p = PIDParams(**PID_OPEN)
    m = ControllerModel()
    d_m = m.V_H * m.V_M * m.A_AK
    c_m = 1.0 + d_m * (m.A_AK + m.K2Lidx)
    for x_v in (40e-6, 0.0):
        c = PIDCascadeController(p)
        for x, v in ((2e-3, 0.5), (2.1e-3, 0.5)):                   # wind the outer integral up
            c.sample(x, v, 0.0, x - 5e-5, v, 3.2e-5, 0.0)
        assert c.i_outer != 0.0
        c.sample(0.0, 0.0, 0.0, x_v, -0.01, 3.2e-5, 0.0)            # the reference rests
        if x_v > p.seat_band:
            v_cmd = -p.landing_speed + p.kd_outer * (-p.landing_speed + 0.01)
            assert c.Q_th_ref == pytest.approx(c_m * v_cmd / d_m, rel=1e-12)
        else:
            assert c.Q_th_ref == pytest.approx(-m.K_q * p.hold_opening, rel=1e-12)
        x_p_prev = c.x_p_ref
        args = (1e-3, 0.8, 300.0, 0.99e-3, 0.78, 3.2e-5, 1e-3)
        F = m.F_gas_peak * math.exp(-args[3] / m.x_gas)
        want = pid_by_hand(p, m, x_p_prev, 0.0, c.i_inner, *args, F)
        c.sample(*args)
        assert c.Q_th_ref == pytest.approx(want[1], rel=1e-12)


# -- the disturbance observer -----------------------------------------------------------------------
def test_the_default_observer_is_the_constant_disturbance_one():
    """``order`` 1 by default: a constant disturbance, the continuous gains of ``eso_gains``."""
    m = ControllerModel()
    obs = FlowDisturbanceObserver(m, 2e4, TS, d_max=1e-2)
    assert obs.order == 1
    assert (obs.L1, obs.L2, obs.L3) == eso_gains(m, 2e4)


def test_the_sampled_observers_ramp_state_is_the_disturbances_rate():
    """The order-2 observer's state r is d' (the model d' = r, r' = 0): on its own model in free
    flight, integrated finely apart, with a disturbance falling at 2e-2 m3/s per second, r ends
    on -2e-2 m3/s2 and d on the disturbance."""
    m = ControllerModel()
    obs = FlowDisturbanceObserver(m, 2e4, TS, d_max=1e-2, order=2)
    A_e = m.A_AK + m.K2Lidx
    v = p = 0.0
    Q, rate = 2e-4, -2e-2
    for k in range(600):
        for j in range(20):
            dt = TS / 20
            d_true = -1e-5 + rate * (k * TS + j * dt)
            v, p = (v + dt * (m.V_M * m.A_AK * p - v) / m.T_M,
                    p + dt * (m.V_H * (Q + d_true - A_e * v) - p) / m.T_H)
        obs.update(Q, v, 0.0, seated=False)
    assert obs.r == pytest.approx(rate, rel=0.01)
    assert obs.d == pytest.approx(-1e-5 + rate * 600 * TS, rel=0.01)


@pytest.mark.parametrize("order", [1, 2])
def test_the_observer_at_its_equilibrium_stays_there(order):
    """The observer is linear: from the zero state, with no flow, no force and the valve still,
    every state stays 0, in flight and on the seat."""
    obs = FlowDisturbanceObserver(ControllerModel(), 3e4, TS, d_max=1e-3, order=order)
    for seated in (False, True, False):
        assert obs.update(0.0, 0.0, 0.0, seated) == 0.0
        assert obs.get_state() == (0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("order", [1, 2])
def test_the_observer_bounds_the_pressure_and_the_disturbance(order):
    """The pressure estimate stays within the supply pressure, -p_S <= p <= p_S, in flight and on
    the seat; the disturbance within -d_max <= d <= d_max, each bound reached where the
    unbounded update would pass it (with the sign of its gain on the innovation)."""
    m = ControllerModel()
    d_max = 1e-3
    obs = FlowDisturbanceObserver(m, 3e4, TS, d_max=d_max, order=order)
    gain = discrete_eso(m, 3e4, TS)[2][2] if order == 2 else eso_gains(m, 3e4)[2]
    for sign in (1.0, -1.0):
        obs.set_state((0.0, sign * 10 * m.p_S, 0.0, 0.0))       # seated: the chamber alone, decaying
        obs.update(0.0, 0.0, 0.0, True)
        assert obs.p == sign * m.p_S
        for seated in (False, True):
            obs.set_state((0.0, 0.0, 0.0, 0.0))
            obs.update(sign * 1e3, 0.0, 0.0, seated)             # a flow that fills the chamber at once
            assert obs.p == sign * m.p_S
    for sign in (1.0, -1.0):
        obs.set_state((0.0, 0.0, 0.0, 0.0))
        obs.update(0.0, sign * 1e3, 0.0, False)                  # an innovation of 1000 m/s
        assert obs.d == math.copysign(d_max, sign * gain)
        obs.set_state((0.0, 0.0, sign * 10 * d_max, 0.0))
        obs.update(0.0, 0.0, 0.0, False)
        assert abs(obs.d) == d_max
