"""The learning from past events (physics/learning.py, docs/model.md 5.11): the update against its
closed form on a synthetic repeating error, the Q-filter against its frequency response, the
index across a change of speed, the state, the reset; then the closed loop on the cores."""

import copy
import math

import numpy as np
import pytest

from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.learning import CycleLearning, LandingTarget, zero_phase_lowpass
from camless_fmu.physics.lift import LiftProfile
from camless_fmu.physics.params import ControllerModel, ControllerParams, LiftProfileParams
from camless_fmu.studies.cycles import CycleHost, run_cycles

TS = 20e-6


def _event(rpm=8000.0, lift=8e-3):
    """One event of the default profile, sampled at TS: (x_ref, v_ref) from the first sample off
    its rest, and a dwell after it."""
    prof = LiftProfile(LiftProfileParams(rpm=rpm, lift=lift))
    out, k = [], int(prof.event_start / TS)
    while True:
        x, v, *_ = prof.evaluate(k * TS)
        k += 1
        if x > 0.0:
            out.append((x, v))
        elif out:
            return out


def _learn_synthetic(L, events, d, delay, rpm=8000.0):
    """``events`` events of a valve that follows the corrected reference exactly, ``delay``
    samples late, with a repeating disturbance ``d`` (the error without learning); returns the
    error of each event."""
    ev = _event(rpm)
    errs = []
    for _ in range(events):
        applied, e_event = [], []
        for n, (x, v) in enumerate(ev):
            e = d[n] - (applied[n - delay] if n >= delay else 0.0)
            applied.append(L.step(False, x, v, e, True))
            e_event.append(e)
        for k in range(delay + 2):
            L.step(True, 0.0, 0.0, 0.0, False)
        errs.append(np.array(e_event))
    return errs


def test_the_update_converges_as_its_closed_form():
    """With Q the identity (corner far above Nyquist), the lead equal to the loop's delay and no
    forgetting, e_j+1 = (1 - gamma) e_j at every sample the correction reaches; with forgetting f
    the error settles at f / (f + gamma) of the disturbance."""
    ev = _event()
    N = len(ev)
    d = 20e-6 * np.sin(np.linspace(0.0, 3.0 * math.pi, N))
    for gamma, f in ((0.5, 0.0), (1.0, 0.0), (0.7, 0.05)):
        L = CycleLearning(TS, gamma, 3, 1e9, f, 1.0)
        errs = _learn_synthetic(L, 25, d, 3)
        inner = slice(3, N - 3)
        if f == 0.0:
            for j in range(1, 5):
                assert np.allclose(errs[j][inner], (1.0 - gamma) ** j * d[inner], rtol=0, atol=1e-12)
        else:
            assert np.allclose(errs[-1][inner], f / (f + gamma) * d[inner], rtol=0, atol=1e-9)


def test_the_q_filter_is_zero_phase_with_its_stated_magnitude():
    """A sinusoid through Q (L4) in the middle of a long record: the amplitude
    (1 - a)^2 / |1 - a e^-jw|^2, no shift of its zero crossings."""
    a = math.exp(-2.0 * math.pi * 2000.0 * TS)
    for f in (200.0, 2000.0, 6000.0):
        w = 2.0 * math.pi * f * TS
        n = np.arange(4000)
        y = np.array(zero_phase_lowpass(np.sin(w * n).tolist(), a))
        mid = slice(1500, 2500)
        gain = (1.0 - a) ** 2 / abs(1.0 - a * np.exp(-1j * w)) ** 2
        assert np.allclose(y[mid], gain * np.sin(w * n[mid]), rtol=0, atol=1e-9)


def test_the_q_filter_holds_the_last_value_beyond_the_end():
    """Forwards from zero, backwards from the signal held: a step from zero to 1 ends at 1 and
    starts at sum (1 - a) a^k (1 - a^(k+1)) = 1 / (1 + a)."""
    a = 0.6
    y = zero_phase_lowpass([1.0] * 200, a)
    assert y[-1] == pytest.approx(1.0, abs=1e-12) and y[0] == pytest.approx(1.0 / (1.0 + a), abs=1e-12)


def test_the_index_follows_the_speed():
    """At the speed of the last event the progress is the sample; at 6000 rpm after 8000 rpm it
    is 0.75 of it, found from the lift on each branch, and the correction is taken there."""
    L = CycleLearning(TS, 1.0, 0, 1e9, 0.0, 1.0)
    ev8 = _event(8000.0)
    for x, v in ev8:
        L.step(False, x, v, 1e-6, True)
    L.step(True, 0.0, 0.0, 0.0, False)
    assert len(L.u) == len(ev8) and L.events == 1
    L.u = [float(i) for i in range(len(ev8))]       # a correction equal to its index
    got = [L.step(False, x, v, 0.0, True) for x, v in ev8]
    assert got[10:-10] == pytest.approx(list(range(10, len(ev8) - 10)), abs=1e-9)
    L.step(True, 0.0, 0.0, 0.0, False)
    L.u = [float(i) for i in range(len(L.X))]
    ev6 = _event(6000.0)
    got = np.array([L.step(False, x, v, 0.0, True) for x, v in ev6])
    n = np.arange(len(ev6))
    near = slice(8, len(ev6) - 8)
    assert np.allclose(got[near], 0.75 * n[near], atol=0.6)


def test_a_change_of_lift_clears_what_was_learned():
    L = CycleLearning(TS, 1.0, 0, 2000.0, 0.0, 1.0)
    _learn_synthetic(L, 2, [5e-6] * 400, 1)
    assert L.events == 2 and L.norm > 0.0
    prof = LiftProfile(LiftProfileParams(lift=7e-3))
    for k in range(int(prof.event_start / TS), int((prof.event_start + prof.T) / TS) + 2):
        x, v, *_ = prof.evaluate(k * TS)
        L.step(x <= 1e-6, x, v, 5e-6, True)
    L.step(True, 0.0, 0.0, 0.0, False)
    assert L.events == 0 and L.norm == 0.0 and max(L.X) <= 7e-3


def test_the_correction_is_bounded():
    L = CycleLearning(TS, 2.0, 0, 2000.0, 0.0, 50e-6)
    _learn_synthetic(L, 6, [1e-3] * 400, 1)
    assert max(abs(u) for u in L.u) <= 50e-6


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_charge_takes_its_share_of_a_raising_correction_while_the_valve_sits(sign):
    """(L6): while the valve sits the correction is not applied (the seat holds the valve), but
    ``charge`` of it, where it raises the reference, goes to the lift-off charge; a lowering
    one goes nowhere; in flight and at rest the charge takes nothing."""
    ev = _event()
    L = CycleLearning(TS, 1.0, 0, 4000.0, 0.0, 1e-3, charge=0.25)
    for x, v in ev:                                  # an event with a constant error of 20 um
        L.step(False, x, v, sign * 20e-6, True)
    L.step(True, 0.0, 0.0, 0.0, False)               # its end: the update (lead 0)
    assert L.events == 1 and sign * min(L.u[:20]) > 5e-6
    for n in range(20):                              # the next event, the valve still seated
        x, v = ev[n]
        assert L.sample(False, True, x, v, 0.0) == 0.0
        assert L.u_seen == pytest.approx(L._correction(L.g)) and sign * L.u_seen > 0.0
        assert L.charge_lift == (0.25 * L.u_seen if sign > 0 else 0.0)
    x, v = ev[20]
    assert L.sample(False, False, x, v, x) == L.u_seen != 0.0   # in flight: applied, not charged
    assert L.charge_lift == 0.0
    L.sample(True, False, 0.0, 0.0, 0.0)
    assert L.charge_lift == 0.0
    off = CycleLearning(TS, 1.0, 0, 4000.0, 0.0, 1e-3)
    off.set_state(L.get_state())
    off.sample(False, True, ev[0][0], ev[0][1], 0.0)
    assert off.charge_lift == 0.0                    # learning_charge = 0: the charge as designed


def test_the_landing_target():
    """Below landing_height on the closing stroke the target is raised by the learning's margin
    (full at the seat, none at the height); after the event the margin comes down at the landing
    speed."""
    p = ControllerParams(learning=True)
    L = CycleLearning(TS, 1.0, 3, 2000.0, 0.0, 1.0, LandingTarget.of(p))
    h, M = p.landing_height, p.learning_landing_margin
    assert L.target(False, 2 * h, -1.0) == 2 * h
    assert L.target(False, 0.5 * h, 1.0) == 0.5 * h
    assert L.target(False, 0.5 * h, -1.0) == pytest.approx(0.5 * h + 0.5 * M)
    assert L.target(True, 0.0, 0.0) == pytest.approx(M - p.landing_speed * TS)
    assert LandingTarget.of(ControllerParams(set_down=False)).margin == 0.0


# -- the controller ---------------------------------------------------------------------------------
def _states(host):
    """Every core's state and the values on the connections (what a master's checkpoint holds)."""
    return copy.deepcopy({c: (u.core.get_state(), u.y, u.u) for c, u in host.units.items()})


def _restore(host, states, k):
    for c, u in host.units.items():
        core, u.y, u.u = copy.deepcopy(states[c])
        u.core.set_state(core)
    host.k = k


def _run(host, cycles):
    return [host.cycle() for _ in range(cycles)]


def test_learning_off_leaves_the_learning_untouched():
    r = run_cycles(2, params={"controller": {"learning": False}})
    L = r["host"].controller.learner
    assert L.u == [] and L.e_now == [] and not L.active and L.events == 0


def test_state_saved_at_cycle_5_continues_to_the_bit_in_a_new_instance():
    """The whole loop saved after five cycles with learning (the controller's state carries what
    it learned and the event under way), restored into new cores: the same trajectory."""
    params = {"controller": {"learning": True}}
    a = CycleHost(params=params)
    _run(a, 5)
    saved = _states(a)
    ahead = _run(a, 2)
    b = CycleHost(params=params)
    _restore(b, saved, 5 * len(ahead[0]["x_v"]))
    again = _run(b, 2)
    for x, y in zip(ahead, again):
        assert x["x_v"] == y["x_v"] and x["v_v"] == y["v_v"]
    assert b.controller.learner.get_state() == a.controller.learner.get_state()


def test_reset_clears_the_learning():
    """After cycles with learning, reset (fmi2Reset, a new initialization) leaves the learning as
    a new controller's, and the next cycle is that of a controller that never learned."""
    params = {"controller": {"learning": True}}
    a = CycleHost(params=params)
    _run(a, 3)
    ctrl = a.controller
    assert ctrl.learner.events == 3 and ctrl.learner.norm > 0.0
    ctrl.reset()
    fresh = CascadeController(ControllerParams(learning=True))
    assert ctrl.learner.get_state() == fresh.learner.get_state()
    assert ctrl.get_state()["learner"] == fresh.get_state()["learner"]


@pytest.mark.slow
@pytest.mark.parametrize("scheme, bound, land", [("gauss-seidel", 0.001, 0.05), ("jacobi", 0.002, 0.05)])
def test_learning_in_closed_loop(scheme, bound, land):
    """The first cycle is that of the controller without learning, to the bit; the later ones
    track better, the valve lands in each, and the learned correction stays bounded. From cycle
    10 within the learning issue's targets for the nominal plant (report learning): 0.1 % of the
    lift under Gauss-Seidel, 0.2 % under Jacobi, landing within 0.05 m/s."""
    on = run_cycles(12, scheme, params={"controller": {"learning": True}}, traces=True)["cycles"]
    off = run_cycles(2, scheme, params={"controller": {"learning": False}}, traces=True)["cycles"]
    assert on[0]["x_v"] == off[0]["x_v"]
    assert all(c["landing"] is not None and c["landing"] < 0.1 for c in on)
    assert all(c["landing"] <= land for c in on[9:])
    assert max(c["error"] for c in on[9:]) < bound < off[1]["error"]
    assert all(c["learned"] < 100e-6 for c in on)


def _dwell_ends(controller: dict, cycles: int = 16):
    """Jacobi, nominal plant: each cycle's error and the held chamber pressure at its end [Pa]."""
    ends = []
    r = run_cycles(cycles, "jacobi", params={"controller": controller},
                   each=lambda host, k: ends.append(host.units["hydraulic"].y["p"]))
    return [c["error"] for c in r["cycles"]], ends


@pytest.mark.slow
def test_a_settled_hold_ends_the_dwells_in_one_state_and_the_jacobi_learning_settles():
    """docs/model.md 5.11: with learning under Jacobi and the hold as set (``learning_settle =
    0``) each dwell ends at another chamber pressure (the servo anywhere within its band), and
    the learned cycles scatter; with the learning's hold (the default: settled, the rising branch,
    the flip ramped) the dwells end at the same pressure, the model's hold pressure
    V_H K_q (x_SK - x_null) = -3.44 MPa, and the learned error from cycle 10 stays within 0.2 %
    of the lift (0.176 % measured): 13 of 16 dwells end within 0.1 MPa of it (the first one held
    as set, two not yet settled when the event came), none with the hold as set."""
    m = ControllerModel()
    p_hold = -m.V_H * m.K_q * ControllerParams().hold_opening

    def at_hold(p):
        return sum(abs(x - p_hold) < 0.1e6 for x in p)

    err, p = _dwell_ends({"learning": True, "learning_settle": 0.0})
    assert max(p) - min(p) > 1e6 and at_hold(p) == 0 and max(err[9:]) > 0.003
    err, p = _dwell_ends({"learning": True})
    assert at_hold(p) >= 12 and abs(p[-1] - p_hold) < 0.1e6
    assert max(err[9:]) <= 0.002


@pytest.mark.slow
def test_fmu_state_carries_the_learning(fmu_dir):
    """The FMUs through the master with learning on: saved with fmi2GetFMUstate after five cycles,
    restored into fresh instances, the rest of the run to the bit."""
    from camless_fmu.cosim.master import Master
    from camless_fmu.cosim.slaves import FmuSlave
    from camless_fmu.cosim.system import default_system

    def master(learning):
        system = default_system(fmu_dir)
        system.component("controller").parameters["learning"] = learning
        slaves = [FmuSlave(c.name, c.source) for c in system.components]
        conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections]
        params = {c.name: dict(c.parameters) for c in system.components if c.parameters}
        return Master(slaves, conns, parameters=params)

    rec = ["hydraulic.x_v", "controller.V_in"]
    full = master(True).run(0.105, record=rec, checkpoint_at=0.075)
    rest = master(True).run(0.105, record=rec, resume=full.checkpoint)
    k = full.checkpoint.k
    assert k == 3750
    for name in rec:
        assert np.array_equal(full[name][k:], rest[name]), name
    without = master(False).run(0.03, record=rec)
    assert np.array_equal(full["hydraulic.x_v"][:750], without["hydraulic.x_v"][:750])
    assert not np.array_equal(full["hydraulic.x_v"][750:1500], without["hydraulic.x_v"][750:1500])


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_the_report_host_and_the_fmus_through_the_master_learn_alike(fmu_dir, scheme):
    """The learning report steps the FMUs' cores through their adapters (studies.cycles); the
    FMUs through this master, on the twelve physical connections with learning on, give the same
    valve trajectory over three cycles, to the bit: the report's figures are the FMUs'."""
    import dataclasses

    from camless_fmu.studies.runner import run_scenario
    from camless_fmu.studies.scenario import SCENARIO_DIR, load_scenario

    sc = dataclasses.replace(load_scenario(SCENARIO_DIR / "exhaust-8000rpm.toml"), name="learning-alike",
                             scheme=scheme, cycles=3.0)
    fmus = np.asarray(run_scenario(sc, fmu_dir=fmu_dir, write=False,
                                   overrides={"controller.learning": True}).result.signals["hydraulic.x_v"])
    cores = run_cycles(3, scheme, params={"controller": {"learning": True}}, traces=True)["cycles"]
    x = np.concatenate([np.asarray(c["x_v"]) for c in cores])
    assert len(fmus) == len(x) + 1            # the master records t = 0 too
    assert np.array_equal(fmus[1:], x)
    assert cores[2]["error"] < cores[0]["error"]   # and it has learned


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_compiled_and_python_learning_give_the_same_trajectory(scheme):
    """Five cycles with learning, once with the compiled step path and once with the Python
    modules: the same valve trajectory and the same correction, to the bit. Each run says which
    modules it loaded compiled: the first must have loaded every one (else the test would compare
    the Python modules with themselves, and it fails), the second none."""
    import json
    import os
    import subprocess
    import sys

    code = ("import json; from camless_fmu.studies.cycles import run_cycles; "
            "from camless_fmu._compiled import compiled_modules; "
            f"r = run_cycles(5, {scheme!r}, params={{'controller': {{'learning': True}}}}, traces=True); "
            "print(json.dumps([r['cycles'][-1]['x_v'], r['host'].controller.learner.u, compiled_modules()]))")
    out = []
    for pure in (False, True):
        env = {k: v for k, v in os.environ.items() if k != "CAMLESS_FMU_PURE"}
        if pure:
            env["CAMLESS_FMU_PURE"] = "1"
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
        assert r.returncode == 0, r.stderr
        out.append(json.loads(r.stdout))
    compiled, pure = out[0][2], out[1][2]
    assert compiled and all(compiled.values()), \
        f"the compiled step path is not loaded: {sorted(m for m, c in compiled.items() if not c)} (pip install -e .)"
    assert not any(pure.values())
    assert out[0][:2] == out[1][:2]


def test_harder_landings_pairs_each_plant_with_itself_without_learning():
    from camless_fmu.analysis.learning_stats import harder_landings

    def rows(*landings):
        return [dict(landing=[0.05, v]) for v in landings]

    # plant 1 harder by 0.1, plant 2 not landed with learning, plant 3 softer, plant 4 unlanded both ways
    n, worst = harder_landings(rows(0.03, 0.2, None, 0.01, None), rows(0.03, 0.1, 0.5, 0.02, None))
    assert n == 2
    assert worst[0] == 2 and worst[1] == 0.5 and math.isinf(worst[2])
    assert harder_landings(rows(0.01, 0.02), rows(0.01, 0.03)) == (0, None)
    # cycle 0 rather than the last
    assert harder_landings(rows(0.1), rows(0.2), k=0) == (0, None)
    with pytest.raises(ValueError, match="2 plants with learning, 1 without"):
        harder_landings(rows(0.1, 0.2), rows(0.1))


def test_repeatability_counts_the_plants_whose_cycles_scatter():
    from camless_fmu.analysis.learning_stats import repeatability

    def plant(errors, landings):
        return dict(error=errors, landing=landings)

    rows = [plant([0.002, 0.002, 0.002], [0.03, 0.03, 0.03]),      # repeats
            plant([0.002, 0.009, 0.003], [0.03, 0.05, 0.04]),      # error scatters by 0.7 %
            plant([0.004, 0.004, 0.005], [0.02, 0.25, 0.03]),      # landing scatters by 0.23 m/s
            plant([0.004, 0.004, 0.004], [0.02, None, 0.02]),      # lands in some cycles only
            plant([0.004, 0.004, 0.004], [None, None, None])]      # never lands, every cycle alike
    r = repeatability(rows, cycles=(0, 3))
    assert r["scattered"] == 3 and r["error_scattered"] == 1 and r["landing_scattered"] == 2
    assert r["error_range_p95"] == pytest.approx(0.007)
    assert math.isinf(r["landing_range_p95"])
    # the cycles measured: only the first two
    r = repeatability(rows, cycles=(0, 2))
    assert r["error_scattered"] == 1 and r["landing_scattered"] == 2
    assert repeatability(rows[:1], cycles=(0, 3))["landing_range_p95"] == 0.0

def test_drive_limited_counts_the_saturated_samples_up_to_the_largest_error():
    from camless_fmu.studies.cycles import LIMIT_WINDOW, cycle_figures

    n, at = 200, 120
    ref = [0.0] * 20 + [1e-3] * 160 + [0.0] * 20
    x = [r - (5e-5 if k == at else 1e-6) * (r > 0) for k, r in enumerate(ref)]
    v = [0.0] * n
    sat = [False] * n
    for k in range(at - 9, at + 20):      # ten saturated steps up to the largest error, more after it
        sat[k] = True
    f = cycle_figures(x, v, ref, 20e-6, sat)
    assert f["error"] == pytest.approx(0.05)
    assert f["drive_limited"] == pytest.approx(10 / LIMIT_WINDOW)
    assert "drive_limited" not in cycle_figures(x, v, ref, 20e-6)
    # the error without the flags is the same as with them, and max() picks the first of equals
    x[at + 5] = x[at]
    assert cycle_figures(x, v, ref, 20e-6, [True] * (at + 1) + [False] * (n - at - 1))["drive_limited"] == 1.0


def test_the_charge_learns_the_late_lift_off_and_leaves_an_early_one_alone():
    """Gauss-Seidel, learning on (with its own hold, the default), the twelve physical
    connections. Plant 97 of the Monte-Carlo lifts off late: with ``learning_charge = 0.2`` its
    error from cycle 6 stays within 0.2 %, without the share above 0.6 % (model.md 5.11). The
    nominal valve lifts off early, so the charge takes nothing and its errors are those without
    the share, to the bit."""
    from camless_fmu.analysis.learning_report import _sets
    from camless_fmu.analysis.robustness import draw_plants

    plant = draw_plants(200)[97]
    err = {k: [c["error"] for c in run_cycles(8, "gauss-seidel", params=_sets(
        {"learning": True, "learning_charge": k}, plant))["cycles"]] for k in (0.0, 0.2)}
    assert max(err[0.2][5:]) <= 0.002 and min(err[0.0][5:]) > 0.006
    nominal = [[c["error"] for c in run_cycles(4, "gauss-seidel", params=_sets(
        {"learning": True, "learning_charge": k}))["cycles"]] for k in (0.0, 0.2)]
    assert nominal[0] == nominal[1]


def test_hold_branch_3_lands_the_valve_that_hovered_after_a_flip_while_still_descending():
    """Gauss-Seidel, learning on, ``learning_charge = 0.2``, the learning's own hold off
    (``learning_settle = 0``: ``hold_branch`` as given), the twelve physical connections. Plant
    26 of the Monte-Carlo begins its hold in cycle 7 with the valve still descending, and the
    flip to the rising branch at once (``hold_branch = 2``) opens its servo before the seat has
    stopped the valve: it hovers to the end of the dwell. With 3 the flip waits until the valve
    rests on its seat, and it lands in every cycle (model.md 5.11)."""
    from camless_fmu.analysis.learning_report import _sets
    from camless_fmu.analysis.robustness import draw_plants

    plant = draw_plants(200)[26]
    landing = {hb: [c["landing"] for c in run_cycles(7, "gauss-seidel", params=_sets(
        {"learning": True, "learning_charge": 0.2, "learning_settle": 0.0, "hold_branch": hb}, plant))["cycles"]]
        for hb in (2, 3)}
    assert landing[2][6] is None
    assert all(v is not None and v < 0.1 for v in landing[3])


def test_the_learning_holds_with_the_flip_at_rest_and_a_settled_hold_after_the_second_event():
    """``learning_settle`` (model.md 5.11), the twelve physical connections, nominal plant. With
    learning under Gauss-Seidel the dwells after the second learned event on are held as
    ``hold_branch = 3`` and ``hold_settle = learning_settle`` set them, and that changes the
    later cycles; the first cycle, its landing and its dwell are those of the controller without
    learning, to the bit. Under Jacobi (the inner loop two samples late) the learning's hold is
    the settled one with the rising branch, its flip ramped over ``LEARN_RAMP``, the update's
    lead grows by the valve's measured delay (3 samples), and the lift-off charge takes no share
    of the correction, although there is one to take: ``learning_charge`` changes nothing there."""
    from camless_fmu.physics.phases import LEARN_RAMP

    from camless_fmu.analysis.learning_report import _sets
    from camless_fmu.analysis.robustness import draw_plants

    def holds(scheme, controller, cycles=4, plant=None):
        seen = []
        r = run_cycles(cycles, scheme, params=_sets(controller, plant), traces=True,
                       each=lambda host, k: seen.append(host.controller.hold_rule[:2]))
        c = r["host"].controller
        return seen, r, (c.hold_rule[2], c.learner.lead + c.learner.delay)

    Ts = ControllerParams().Ts
    settle = round(ControllerParams().learning_settle / Ts)
    seen, on, (ramp, lead) = holds("gauss-seidel", {"learning": True})
    assert seen == [(2, -1)] + [(3, settle)] * 3 and ramp == 0.0 and lead == ControllerParams().learning_lead
    off = run_cycles(1, "gauss-seidel", params={"controller": {"learning": False}}, traces=True)["cycles"]
    assert on["cycles"][0]["x_v"] == off[0]["x_v"] and on["cycles"][0]["landing"] == off[0]["landing"]
    seen, _, _ = holds("gauss-seidel", {"learning": True, "learning_settle": 0.0, "hold_settle": 1e-3})
    assert seen == [(2, 50)] * 4
    _, plain, _ = holds("gauss-seidel", {"learning": True, "learning_settle": 0.0})
    x, x_plain = on["cycles"][1]["x_v"], plain["cycles"][1]["x_v"]    # event 2 and the dwell after it
    seated = next(k for k in range(x.index(max(x)), len(x)) if x[k] <= ControllerParams().seat_band)
    assert x[:seated] == x_plain[:seated] and x != x_plain     # event 2 from the first dwell as set
    seen, on, (ramp, lead) = holds("jacobi", {"learning": True})
    assert seen == [(2, -1)] + [(1, settle)] * 3 and lead == ControllerParams().learning_lead + 3
    m = ControllerModel()
    assert ramp == 2.0 * m.a_hyst / m.b_hyst * Ts / LEARN_RAMP
    seen, _, _ = holds("jacobi", {"learning": True, "learning_settle": 0.0, "hold_branch": 1, "hold_settle": 1e-3})
    assert seen == [(1, 50)] * 4
    late = draw_plants(200)[97]                                   # lifts off late: a raising correction
    _, share, _ = holds("jacobi", {"learning": True}, 3, late)
    assert max(share["host"].controller.learner.u[:8]) > 0.0      # before the lift-off, to take
    _, without_share, _ = holds("jacobi", {"learning": True, "learning_charge": 0.0}, 3, late)
    assert [c["x_v"] for c in share["cycles"]] == [c["x_v"] for c in without_share["cycles"]]


# -- the learning's arithmetic, against a second computation -----------------------------------------
def _progress_apart(X, ev, same_speed=False):
    """The progress (L1) of each sample of the event ``ev`` on the last event's reference ``X``,
    computed apart from ``CycleLearning``: outside the band within 5 % of the lift, the point of
    the branch the reference is on (rising until its velocity turns negative) where ``X`` takes
    the present reference, linear between its points; inside it, or where no point is found, the
    last progress advanced at the rate found since the first sample the lift told."""
    X = np.asarray(X)
    peak = int(np.argmax(X))
    idx = np.arange(len(X), dtype=float)
    up, down = (X[:peak + 1], idx[:peak + 1]), (X[peak:][::-1], idx[peak:][::-1])
    out, rising, first, rate, g = [], True, None, 1.0, 0.0
    for n, (x, v) in enumerate(ev):
        rising = rising and v >= 0.0
        xs, gs = up if rising else down
        found = x < 0.95 * X[peak] and xs[0] <= x <= xs[-1]
        if found:
            g = float(np.interp(x, xs, gs))
            if first is None:
                first = (n, g)
            elif n - first[0] >= 4:
                rate = (g - first[1]) / (n - first[0])
        else:
            g = g + rate if n > 0 else 0.0
        out.append(g)
    return np.array(out)


@pytest.mark.parametrize("rpm", [8000.0, 6000.0, 9000.0])
def test_the_progress_and_the_correction_taken_there_as_computed_apart(rpm):
    """(L1), (L2): after an event at 8000 rpm, the correction taken at each sample of an event at
    ``rpm`` is the learned one at its progress, linear between the grid's points and 0 off the
    grid; the progress as :func:`_progress_apart` computes it, to rounding."""
    L = CycleLearning(TS, 1.0, 0, 1e9, 0.0, 1e9)
    ev8 = _event(8000.0)
    for x, v in ev8:
        L.step(False, x, v, 0.0, True)
    L.step(True, 0.0, 0.0, 0.0, False)
    X = list(L.X)
    assert X == [x for x, _ in ev8] and L.peak == int(np.argmax(X)) and L.lift == max(X)
    N = len(X)
    L.u = [0.3 * i + 0.01 * i * i for i in range(N)]           # a correction that is not linear in its index
    ev = _event(rpm)
    got = np.array([L.step(False, x, v, 0.0, True) for x, v in ev])
    g = _progress_apart(X, ev)
    inside = (g >= 0.0) & (g <= N - 1)
    i = np.minimum(np.floor(g), N - 2).astype(int)
    u = np.array(L.u + [0.0])
    want = np.where(inside, u[i] + (g - i) * (u[i + 1] - u[i]), 0.0)
    assert np.allclose(got, want, rtol=0, atol=1e-9 * max(L.u))
    if rpm == 8000.0:
        assert np.allclose(g, np.arange(len(ev)), rtol=0, atol=1e-9)     # at the last event's speed, the sample
    assert L.step(False, ev[0][0], ev[0][1], 0.0, False) == 0.0         # not applied: 0, whatever was learned


def test_the_update_as_computed_apart():
    """(L3): at the end of an event, u = sat(Q{(1 - f) u_applied + gamma e[n + m]}), the error
    m = lead + delay samples later (its last value beyond the tail), Q the zero-phase filter; the
    tail records the ``lead + delay`` samples after the reference rests, and an event that begins
    within the tail ends the last one with the errors it has."""
    rng = np.random.default_rng(3)
    lead, delay, gamma, f, limit, corner = 4, 2, 0.8, 0.1, 8e-6, 3000.0
    L = CycleLearning(TS, gamma, lead, corner, f, limit)
    a, keep = math.exp(-2.0 * math.pi * corner * TS), 1.0 - f
    ev = _event()
    N = len(ev)
    u_prev = np.zeros(N)
    for event in range(3):
        e = rng.normal(0.0, 20e-6, N + lead + delay)
        applied = [L.sample(False, False, x, v, x - e[n], delay) for n, (x, v) in enumerate(ev)]
        assert np.allclose(applied, u_prev, rtol=0, atol=1e-15)    # the last update, at the same speed
        for k in range(lead + delay):                              # the tail: the error, the target at rest
            assert L.sample(True, False, 0.0, 0.0, L.target(True, 0.0, 0.0) - e[N + k], delay) == 0.0
            assert L.active and L.tail == k + 1
        L.sample(True, False, 0.0, 0.0, 0.0, delay)                # the tail is full: the update
        assert not L.active and L.events == event + 1
        m = lead + delay
        v = [keep * u_prev[i] + gamma * e[i + m] for i in range(N)]
        want = np.clip(zero_phase_lowpass(v, a), -limit, limit)
        assert np.allclose(L.u, want, rtol=0, atol=1e-18) and max(abs(want)) == limit
        u_prev = want
    # an event that begins within the tail: the update runs on the errors recorded so far
    for n, (x, v) in enumerate(ev):
        L.step(False, x, v, 1e-6, True)
    L.step(True, 0.0, 0.0, 2e-6, False)
    L.step(False, ev[0][0], ev[0][1], 0.0, True)               # the next event, one sample into the tail
    v = [keep * u_prev[i] + gamma * (1e-6 if i + m < N else 2e-6) for i in range(N)]
    assert L.events == 4 and np.allclose(L.u, np.clip(zero_phase_lowpass(v, a), -limit, limit), rtol=0, atol=1e-18)
    assert L.active and L.n == 1 and L.x_now == [ev[0][0]]


def test_an_event_too_short_or_too_long_teaches_nothing():
    """A single sample is no event to learn from; one longer than ``MAX_SAMPLES`` (a reference that
    never rests) neither, and its samples beyond the bound get no correction."""
    L = CycleLearning(TS, 1.0, 0, 2000.0, 0.0, 1.0)
    L.step(False, 1e-3, 1.0, 5e-6, True)
    L.step(True, 0.0, 0.0, 0.0, False)
    assert L.events == 0 and L.u == [] and L.X == []
    n = CycleLearning.MAX_SAMPLES
    L.u = [1e-6] * 10 ** 6                      # a correction there is, to be taken up to the bound
    got = [L.step(False, 1e-3, 1.0, 5e-6, True) for _ in range(n + 3)]
    assert got[n - 1] == 1e-6 and got[n:] == [0.0] * 3
    assert L.n == n and len(L.e_now) == n
    L.step(True, 0.0, 0.0, 0.0, False)
    assert L.events == 0 and len(L.u) == 10 ** 6


def test_the_landing_target_at_its_edges_and_the_state_snapshot():
    """The target (:class:`LandingTarget`): not raised at the height itself, nor while the
    reference stands or rises; the margin after the event comes down a step a tail sample, to 0
    and no lower; without a margin, the reference and 0. A saved state does not move with the
    learning, and a restored one is not the saved one's lists."""
    p = ControllerParams(learning=True)
    L = CycleLearning(TS, 1.0, 3, 2000.0, 0.0, 1.0, LandingTarget.of(p))
    h, M, step = p.landing_height, p.learning_landing_margin, p.landing_speed * TS
    assert L.target(False, h, -1.0) == h and L.target(False, 0.5 * h, 0.0) == 0.5 * h
    assert L.target(False, 0.0, -1.0) == M
    L.tail = 4
    assert L.target(True, 5.0, 1.0) == pytest.approx(M - 5 * step, abs=1e-18)
    L.tail = int(M / step) + 3
    assert L.target(True, 0.0, 0.0) == 0.0
    plain = CycleLearning(TS, 1.0, 3, 2000.0, 0.0, 1.0)
    assert plain.target(False, 0.5 * h, -1.0) == 0.5 * h and plain.target(True, 0.0, 0.0) == 0.0
    ev = _event()
    for x, v in ev[:50]:
        L.sample(False, False, x, v, 0.0, 1)
    assert L.delay == 1
    s = L.get_state()
    L.sample(False, False, ev[50][0], ev[50][1], 0.0, 1)
    assert len(s["x_now"]) == 50 and len(L.x_now) == 51 and s["n"] == 50
    other = CycleLearning(TS, 1.0, 3, 2000.0, 0.0, 1.0, LandingTarget.of(p))
    other.set_state(s)
    assert other.x_now == s["x_now"] and other.x_now is not s["x_now"] and other.n == 50
    other.sample(False, True, ev[50][0], ev[50][1], 1.0, 1)     # seated: no error learned, whatever is measured
    assert other.e_now[-1] == 0.0 and len(s["e_now"]) == 50
