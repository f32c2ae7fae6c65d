"""The cascade controller: the paper's claims on the error models, and in closed loop."""

import json
from pathlib import Path

import numpy as np
import pytest

from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.error_models import error_recursion
from camless_fmu.physics.params import ControllerModel
from camless_fmu.physics.params import ControllerParams
from camless_fmu.studies.runner import metrics, simulate_system
from camless_fmu.cosim.system import default_system

TS = 20e-6
LIFT = 8e-3
RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"


# -- claims (a) and (b) on the discrete error models (38)-(41) -------------------------------------
@pytest.mark.parametrize("eta", [1e2, 1e4, 5e4, 9.9e4])
def test_forward_euler_is_stable_below_2_over_ts(eta):
    e = error_recursion("forward", eta, TS, np.zeros(3000), e0=1.0)
    assert abs(e[-1]) < abs(e[0])


@pytest.mark.parametrize("eta", [1.01e5, 2e5, 1e6])
def test_forward_euler_diverges_above_2_over_ts(eta):
    e = error_recursion("forward", eta, TS, np.zeros(400), e0=1.0)
    assert abs(e[-1]) > 1e3


@pytest.mark.parametrize("eta", [1e1, 1e3, 1e5, 1e7, 1e9])
def test_backward_euler_contracts_for_every_eta(eta):
    e = error_recursion("backward", eta, TS, np.zeros(50), e0=1.0)
    assert all(abs(b) < abs(a) for a, b in zip(e, e[1:]))


def test_error_under_imperfect_cancellation():
    delta = np.ones(20000)
    etas = [1e3, 1e4, 5e4, 9e4]
    fe = [error_recursion("forward", eta, TS, delta)[-1] for eta in etas]
    be = [error_recursion("backward", eta, TS, delta)[-1] for eta in etas]
    # both converge to Delta/eta: with Forward Euler too, eta *does* reduce the error (the
    # paper's "eta does not influence the reduction of the error" does not hold for (39)) ...
    np.testing.assert_allclose(fe, 1 / np.array(etas), rtol=1e-3)
    np.testing.assert_allclose(be, 1 / np.array(etas), rtol=1e-3)
    # ... but only Backward Euler goes on reducing it beyond 2/Ts
    big = [error_recursion("backward", eta, TS, delta[:200])[-1] for eta in (1e6, 1e7, 1e8)]
    assert big[0] > big[1] > big[2] > 0


def _inner_loop_under_a_cancellation_error(method: int, eta: float, delta: float, n: int = 300):
    """The realised inner law (``CascadeController.inner``, the paper's law: no integral, no
    switching term, no voltage limit within reach) on its own model of the mechanics sampled by
    Forward Euler, x(k+1) = x(k) + Ts (A_n x + B_n u + Delta): the sliding variable
    s = lambda e + e' of every sample, the reference resting."""
    p = ControllerParams(paper_law=True, method=method, eta_inner=eta, hysteresis_compensation=False,
                         V_min=-1000.0, V_max=1000.0)
    c = CascadeController(p)
    m = c.m
    c.holding = False                       # in flight: eta_inner, not eta_hold
    x_ref = x = c.x_p_ref_prev             # at the reference the controller starts from, at rest
    v, s = 0.0, []
    for _ in range(n):
        u = c.inner(x_ref, x, v)
        s.append(p.lambda_inner * (x_ref - x) - v)
        a = (-m.c_n * x - m.b_n * v) / m.a_n + m.K_x * m.b_hyst / m.a_n * u + delta
        x, v = x + TS * v, v + TS * a
    return np.array(s)


@pytest.mark.parametrize("method, eta", [(0, 1e4), (0, 1e6), (1, 1e4), (1, 5e4)])
def test_the_realised_law_under_a_cancellation_error(method, eta):
    """What the implemented law does with a cancellation error Delta (an acceleration its model
    does not know), against the paper's recursions. The realised Backward Euler law applies the
    gain eta_BE = eta / (1 + eta Ts) in the law (35), so its sliding variable obeys
    s(k+1) = s(k) / (1 + eta Ts) - Ts Delta: the Forward Euler recursion (39) at eta_BE, which
    passes Ts Delta, where (41) passes Ts Delta / (1 + eta Ts). So it settles at
    -Delta (1 + eta Ts) / eta, not at (41)'s -Delta / eta: with eta = 1e6 twenty-one times more, and
    never below Ts Delta however large eta is. "BE = FE at eta / (1 + eta Ts)" is a property of
    this implementation, not of (41)."""
    delta = 50.0
    s = _inner_loop_under_a_cancellation_error(method, eta, delta)
    applied = eta / (1.0 + eta * TS) if method == 0 else eta
    step = s[:-1] * (1.0 - TS * applied) - TS * delta            # (39) at the applied gain
    assert np.abs(s[1:] - step).max() < 1e-12 * np.abs(s).max()
    assert s[-1] == pytest.approx(-delta / applied, rel=1e-9)
    if method == 0:
        paper = -np.array(error_recursion("backward", eta, TS, np.full(len(s), delta)))   # (41), same sign
        assert paper[-1] == pytest.approx(-delta / eta, rel=1e-9)
        assert s[-1] / paper[-1] == pytest.approx(1.0 + eta * TS, rel=1e-9)
        step41 = (s[:-1] - TS * delta) / (1.0 + eta * TS)        # what (41) would give from each sample
        assert np.abs(s[1:] - step41).max() > 0.5 * TS * delta * eta * TS / (1.0 + eta * TS)


@pytest.mark.parametrize("paper_law", [False, True])
def test_backward_euler_is_forward_euler_at_the_gains_it_applies(paper_law):
    """In this implementation Backward Euler at eta is Forward Euler at eta / (1 + eta Ts), every
    gain of the law mapped (outer, inner and holding): the same valve trajectory and drive, to
    the bit, in the monolithic loop. Mapping only the outer and the inner gain is another law in
    the dwell of the default controller, which holds with min(eta_inner, eta_hold)."""
    from camless_fmu.studies.monolithic import ActuatorConfig, simulate_monolithic

    def run_(method, **gains):
        cfg = ActuatorConfig(controller=ControllerParams(method=method, paper_law=paper_law, **gains))
        return simulate_monolithic(cfg, step=TS)

    p = ControllerParams()
    be = run_(0)
    ba = lambda eta: eta / (1.0 + eta * TS)  # noqa: E731 - the gain Backward Euler applies
    fe = run_(1, eta_outer=ba(p.eta_outer), eta_inner=ba(p.eta_inner), eta_hold=ba(p.eta_hold))
    assert np.array_equal(be["x_v"], fe["x_v"]) and np.array_equal(be["V_in"], fe["V_in"])
    if not paper_law:
        partly = run_(1, eta_outer=ba(p.eta_outer), eta_inner=ba(p.eta_inner))
        assert not np.array_equal(be["V_in"], partly["V_in"])


def test_backward_euler_gain_of_the_realisable_law():
    c = CascadeController(ControllerParams(method=0))
    for eta in (1e3, 1e5, 1e9):
        assert c._eta(eta) == pytest.approx(eta / (1 + eta * TS))
        assert c._eta(eta) < 1 / TS
    assert CascadeController(ControllerParams(method=1))._eta(1e5) == 1e5


def test_hysteresis_switching_follows_the_band_with_a_deadband():
    c = CascadeController()
    Vh = c.m.a_hyst / c.m.b_hyst
    assert c.holding and c.q == 1 and c.y_play == pytest.approx(c.V_in - Vh)  # hold equilibrium start
    c.holding, c.y_play = False, None                            # an event, from an uncharged band
    V = [c._compensate(u) for u in (20.0, 40.0, 60.0)]
    for v in V:
        c._track_play(v)
    assert c.q == 1 and V[-1] == pytest.approx(60.0 + Vh)       # rising: lower bound, V = u + a/b
    assert c.y_play == pytest.approx(60.0)                       # the band now gives V_z = 60 V
    c._track_play(c._compensate(60.0 - 0.1 * Vh))                # a wiggle back: stays rising
    assert c.q == 1
    V = c._compensate(50.0)                                      # a real reversal
    assert c.q == 2 and V == pytest.approx(50.0 - Vh)
    c.holding = True                                             # holding the seated valve:
    assert c._compensate(40.0) == pytest.approx(40.0 + Vh) and c.q == 1   # the rising branch, once
    assert c._compensate(20.0) == pytest.approx(20.0 + Vh) and c.q == 1   # and no flip after it



@pytest.mark.parametrize("settle", [0.0, 0.5e-3])
def test_the_hold_integral_runs_within_its_band_only_after_hold_settle(settle):
    """Within the band (the servo drifted less than half the hold opening towards opening) the
    hold integral stands still, unless the valve has been held for ``hold_settle``: then it runs
    at ``hold_integral`` of the rate in flight, e_hold += hold_integral Ts e. Outside the band
    it runs from the first held sample either way, and the count starts again with each hold."""
    p = ControllerParams(hold_settle=settle)
    c = CascadeController(p)
    n = round(settle / p.Ts)
    assert c.holding and c.held == 0
    e_in = -0.25 * p.hold_opening / c.m.W      # towards opening, within half the hold opening
    for k in range(1, 40):
        before = c.e_hold
        c._integrate_inner(e_in)
        assert c.held == k
        runs = settle > 0.0 and k > n
        assert c.e_hold == (before + p.hold_integral * p.Ts * e_in if runs else before)
    e_out = -0.75 * p.hold_opening / c.m.W     # outside the band: runs from the start
    c.holding = False
    c._integrate_inner(0.0)
    assert c.held == 0 and c.e_hold == 0.0
    c.holding = True
    c._integrate_inner(e_out)
    assert c.held == 1 and c.e_hold == p.hold_integral * p.Ts * e_out
    c._integrate_inner(e_in)
    assert c.e_hold == p.hold_integral * p.Ts * e_out        # within the band, held 2 samples only


@pytest.mark.parametrize("ramp", [0.0, 0.2e-3])
def test_the_switching_term_ramps_to_the_rising_branch_over_hold_ramp(ramp):
    """Eqs. (11)-(13): V_in = u + (-1)^(q+1) a/b. While the seated valve is held, ``hold_ramp``
    limits the change of the switching term to 2 (a/b) Ts / hold_ramp per sample, so the flip
    from the falling branch (closing) to the rising one takes hold_ramp / Ts samples; 0 flips at
    once. In flight the term follows the branch at once either way."""
    p = ControllerParams(hold_ramp=ramp, hold_branch=1)
    c = CascadeController(p)
    Vh = c.m.a_hyst / c.m.b_hyst
    u = 40.0
    c.holding = False
    c.y_play = u + Vh                                # the demand falls below the band: q = 2
    assert c._compensate(u) == u - Vh and c.q == 2
    c.y_play = u - Vh                                # a flip in flight is a step
    assert c._compensate(u) == u + Vh and c.q == 1
    c.y_play = u + Vh
    assert c._compensate(u) == u - Vh                # closing ends on the falling branch
    c.holding = True                                 # the hold begins: q goes to the rising branch
    n = round(ramp / p.Ts)
    got = [c._compensate(u) - u for _ in range(n + 3)]
    assert c.q == 1
    if ramp == 0.0:
        assert got == pytest.approx([Vh] * len(got), abs=1e-12)
    else:
        want = [min(-Vh + 2.0 * Vh * (k + 1) / n, Vh) for k in range(n + 3)]
        assert got == pytest.approx(want, abs=1e-9)
        assert got[n - 2] < Vh - 1e-9 and got[n - 1] == pytest.approx(Vh)   # there after n samples


def test_hold_branch_3_follows_the_play_until_the_valve_rests_then_flips_to_the_rising_branch():
    """``hold_branch = 3``: a hold that begins with the valve still moving keeps the branch rule
    of flight (the play: q = 2 while the demand is below the band) until the valve has been at
    rest on its seat (below half the seat band, slower than REST_SPEED) for REST_SAMPLES samples
    in a row (or once held REST_LIMIT samples); then q = 1 for the rest of the hold, as with 2.
    A new hold counts anew. Under a
    host that delays the inner loop by two samples (Jacobi) it is 2: the branch stays."""
    from camless_fmu.physics.phases import HoldPhase, SampleData
    from camless_fmu.physics.sampling import REST_LIMIT, REST_SAMPLES, REST_SPEED
    p = ControllerParams(hold_branch=3)
    c = CascadeController(p)
    Vh = c.m.a_hyst / c.m.b_hyst
    hold, s, u = HoldPhase(), SampleData(), 40.0
    s.rest = True
    c.holding = False                                     # the set-down hands over: a hold begins
    counts = []
    band = p.seat_band
    samples = ([(1.5e-6, -0.02), (0.3e-6, -0.01), (0.0, 0.0), (0.75 * band, 0.0)]   # fast; at rest; above half the band
               + [(0.0, 0.0)] * REST_SAMPLES + [(0.2e-6, 2 * REST_SPEED)])
    for x, v in samples:
        s.x_meas, s.v_v = x, v
        hold.flow(c, s)
        counts.append(c.rested)
    assert counts == [0, 0, 1, 0] + list(range(1, REST_SAMPLES + 1)) + [REST_SAMPLES]   # latched once at rest
    c.holding = False
    s.x_meas, s.v_v = 1.0e-6, -0.02
    hold.flow(c, s)
    assert c.rested == 0 and c.holding                                         # a new hold counts anew
    c.held = REST_LIMIT - 1
    hold.flow(c, s)
    assert c.rested == 0
    c.held = REST_LIMIT                                   # a valve never seen at rest: the flip at last
    hold.flow(c, s)
    assert c.rested == REST_SAMPLES
    c.rested = 0
    c.y_play = u + Vh                                     # the demand below the band: the falling branch
    assert c._compensate(u) == u - Vh and c.q == 2
    c.rested = REST_SAMPLES                               # at rest: the flip
    assert c._compensate(u) == u + Vh and c.q == 1
    c2 = CascadeController(ControllerParams(hold_branch=2))
    c2.holding, c2.y_play, c2.q, c2.rested = True, u + Vh, 2, 0
    assert c2._compensate(u) == u + Vh and c2.q == 1      # 2 flips at once
    c.rested, c.q, c.timing.n_p = 0, 2, 2                 # Jacobi: the branch stays where it is
    c.y_play = u - Vh
    assert c._compensate(u) == u - Vh and c.q == 2
    c3 = CascadeController(ControllerParams(hold_branch=3, integral_inner=0.0))
    c3.holding, c3.held = True, 0                         # the count of held samples runs without the integral
    for _ in range(3):
        c3.inner(c3.x_p_ref, c3.x_p_ref, 0.0)
    assert c3.held == 3


# -- closed loop on the co-simulated FMUs -----------------------------------------------------------
def run(fmu_dir, controller="CascadeController", **params):
    s = default_system(fmu_dir, controller=controller)
    for key, value in params.items():
        comp, name = key.split("__", 1)
        s.component(comp).parameters[name.replace("__", ".")] = value
    return metrics(simulate_system(s, raise_on_error=False))


@pytest.mark.parametrize("rpm", [8000.0, 7000.0])
def test_exhaust_event_is_tracked_and_lands_softly(fmu_dir, rpm):
    m = run(fmu_dir, lift__rpm=rpm)
    assert m["max_position_error_rel"] < 0.01          # acceptance 2 %, aim 1 %
    assert m["seating_velocity"] < 0.1                 # acceptance 0.3 m/s, aim 0.1 m/s
    assert m["max_velocity_error"] < 0.1 * 5.07 * rpm / 8000
    assert m["F_gas_peak"] == pytest.approx(700.0)


def test_hysteresis_compensation_reduces_the_error(fmu_dir):
    on, off = run(fmu_dir), run(fmu_dir, controller__hysteresis_compensation=False)
    assert off["max_position_error"] > 1.3 * on["max_position_error"]
    pid_on = run(fmu_dir, "PIDCascadeController")
    pid_off = run(fmu_dir, "PIDCascadeController", controller__hysteresis_compensation=False)
    assert pid_off["max_position_error"] > 2 * pid_on["max_position_error"]


def test_pid_pid_cascade_swapped_in(fmu_dir):
    for rpm in (8000.0, 7000.0):
        m = run(fmu_dir, "PIDCascadeController", lift__rpm=rpm)
        assert m["max_position_error_rel"] < 0.02 and m["seating_velocity"] < 0.3


def _recorded(name: str) -> dict:
    """A report's record (``docs/results/NAME``): what the documents quote."""
    return json.loads((RESULTS / name).read_text())


#: how far floating point moves a closed-loop figure between machines, relative (tests/golden.py
#: measures it per figure: all below 1e-6 of the figure, the landing speeds the widest)
MACHINE = 1e-6


def test_gas_force_reaches_the_piezo_as_a_few_newtons(fmu_dir):
    """Claim (c): the 700 N on the valve reach the piezo as a few newtons. The figure is the
    recorded run's (``camless-fmu report force``); the claim, "a few", is the bound."""
    s1, s0 = default_system(fmu_dir), default_system(fmu_dir)
    s0.component("hydraulic").parameters["F_gas_peak"] = 0.0
    r1, r0 = simulate_system(s1), simulate_system(s0)
    dF = np.abs(r1["servo.F_load"] - r0["servo.F_load"]).max()
    assert r1["hydraulic.F_gas"].max() == pytest.approx(700.0)
    assert dF == pytest.approx(_recorded("force.json")["dF_load_peak"], rel=MACHINE)
    assert dF < 0.02 * 700.0


LAWS = {"controller__paper_law": True}   # the paper's law as printed (analysis.reports.PAPER_LAW)


@pytest.mark.slow
def test_found_in_closed_loop_inner_loop(fmu_dir):
    """The eta report's inner sweep on the paper's law (the outer law at the same applied gain for
    both methods), at three points: each figure is the recorded run's (``camless-fmu report
    eta``, docs/results/eta_sweep.json). Backward Euler stays bounded at every eta; Forward Euler
    beyond its limit 2/Ts loses more than twice the error it has at the limit."""
    from camless_fmu.analysis.controllers_report import DEFAULT_ETA, effective_eta, eta_for

    sweep = _recorded("eta_sweep.json")["inner"]
    outer = effective_eta(DEFAULT_ETA["outer"], 0)
    got = {}
    for method, label in ((0, "Backward Euler"), (1, "Forward Euler")):
        for eta in (1e5, 1e6):
            i = min(range(len(sweep["eta"])), key=lambda k: abs(sweep["eta"][k] / eta - 1))
            e = run(fmu_dir, controller__method=method, controller__eta_inner=eta,
                    controller__eta_outer=eta_for(outer, method), **LAWS)["max_position_error"]
            assert e == pytest.approx(sweep[f"{label}, nominal model"][i], rel=MACHINE), (label, eta)
            got[(method, eta)] = e
    assert all(got[(0, eta)] < LIFT for eta in (1e5, 1e6))
    assert got[(1, 1e6)] > 2 * got[(1, 1e5)]


@pytest.mark.slow
def test_found_in_closed_loop_outer_loop(fmu_dir):
    """Claim (b) on the outer law of the paper (62), Backward Euler, in the eta report's sweep
    (the inner law at the same applied gain for both methods): the error falls from eta_outer =
    1e4 to 1e5 and rises again beyond, where the applied gain nears 1/Ts; the figures are the
    recorded run's (``camless-fmu report eta``). The default controller is far below both, and
    under a -20 % mismatch (flow gain and band) it stays within three times its nominal error
    while the paper's law is dominated by the mismatch: those bounds are the claims' (factors of
    2 to 5), the figures are pinned by the eta report's records."""
    from camless_fmu.analysis.controllers_report import effective_eta, eta_for

    sweep = _recorded("eta_sweep.json")["outer"]
    inner = eta_for(effective_eta(1e5, 0), 0)             # as the eta report sets it
    e = {}
    for eta in (1e4, 1e5, 1e6):
        i = min(range(len(sweep["eta"])), key=lambda k: abs(sweep["eta"][k] / eta - 1))
        e[eta] = run(fmu_dir, controller__eta_outer=eta, controller__eta_inner=inner, **LAWS)["max_position_error"]
        assert e[eta] == pytest.approx(sweep["Backward Euler, nominal model"][i], rel=MACHINE), eta
    assert e[1e5] < e[1e4] and e[1e6] > e[1e5]
    m0 = ControllerModel()
    mm = {"controller__model__K_q": 0.8 * m0.K_q, "controller__model__a_hyst": 0.8 * m0.a_hyst}
    nominal = run(fmu_dir)["max_position_error"]
    assert nominal < 0.5 * e[1e5]
    assert run(fmu_dir, **mm, **LAWS)["max_position_error"] > 5 * nominal
    assert run(fmu_dir, **mm)["max_position_error"] < 3 * nominal
