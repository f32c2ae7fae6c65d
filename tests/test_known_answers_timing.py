"""Known answers of the loop timing (``physics/timing.py``, model.md 5.7): the delay found from
the commands and the measured piezo state, the state that survives a save, the piezo's path over
the committed voltages and the valve's prediction over the servo positions to come."""

import numpy as np
import pytest

from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.params import ControllerParams
from camless_fmu.physics.timing import LoopTiming

TS = 20e-6


@pytest.fixture
def c():
    return CascadeController(ControllerParams())


def _identify(timing, model, delay, samples=300, seed=1):
    """A piezo that obeys the controller's own model, driven by the voltage ``delay`` samples
    older than the newest; the histories hold exactly ``CANDIDATES`` voltages, newest first."""
    rng = np.random.default_rng(seed)
    hist = [0.0] * LoopTiming.CANDIDATES
    x = v = 0.0
    for _ in range(samples):
        x, v = model.step(x, v, hist[delay])
        timing.update(x, v, hist)
        hist = [float(rng.uniform(0.0, 150.0))] + hist[:-1]
    return timing


@pytest.mark.parametrize("delay, n_v", [(0, 0.5), (1, 1.5), (2, 3.0), (3, 4.0)])
def test_the_inner_delay_is_found_and_the_valves_follows_from_it(c, delay, n_v):
    """The candidate that predicts the measured piezo state exactly is the delay; the valve's is
    half a sample more below two samples and a whole one from two on (model.md 5.7)."""
    t = _identify(LoopTiming(TS, c.predictor), c.predictor, delay)
    assert (t.n_p, t.n_v) == (delay, n_v)
    assert t.J[delay] == pytest.approx(0.0, abs=1e-30) and min(t.J[d] for d in range(4) if d != delay) > 0.0


def test_without_identification_the_loop_is_the_ideal_one(c):
    """``delay_compensation`` off: no delay is looked for and none is bridged."""
    t = _identify(LoopTiming(TS, c.predictor, identify=False), c.predictor, 2)
    assert (t.n_p, t.n_v) == (0, 0.0)


@pytest.mark.parametrize("warm", [False, True])
def test_the_timing_state_survives_a_save_into_a_fresh_one(c, warm):
    """get_state/set_state: a fresh timing set from a saved one (before and after its first
    sample) goes on as the original does, sample for sample."""
    a = _identify(LoopTiming(TS, c.predictor), c.predictor, 2, samples=40 if warm else 0)
    s = a.get_state()
    b = LoopTiming(TS, c.predictor)
    b.set_state(s)
    assert b.prev == a.prev and (b.n_p, b.n_v, b.J) == (a.n_p, a.n_v, a.J)
    hist = [10.0, 20.0, 30.0, 40.0]
    for t in (a, b):
        t.update(1e-6, 1e-3, hist)
    assert (b.n_p, b.n_v, b.J, b.prev) == (a.n_p, a.n_v, a.J, a.prev)


def test_the_piezo_path_is_as_long_as_the_delay_or_the_models_run(c):
    """``piezo_path``: one state per committed voltage, ``n_p`` of them, or as many as the
    parallel model has run (its first entry is the start); each the measured state plus the
    model's change since then."""
    t = LoopTiming(TS, c.predictor)
    t.parallel = [(4e-6, 4.0), (3e-6, 3.0), (2e-6, 2.0)]        # newest first
    for n_p, want in ((0, []), (1, [(1e-6 + 1e-6, 1.0 + 1.0)]),
                      (2, [(1e-6 + 1e-6, 1.0 + 1.0), (1e-6 + 2e-6, 1.0 + 2.0)]),
                      (3, [(1e-6 + 1e-6, 1.0 + 1.0), (1e-6 + 2e-6, 1.0 + 2.0)]),
                      (7, [(1e-6 + 1e-6, 1.0 + 1.0), (1e-6 + 2e-6, 1.0 + 2.0)])):
        t.n_p = n_p
        got = t.piezo_path(1e-6, 1.0)
        assert len(got) == len(want) and all(g == pytest.approx(w, rel=1e-12) for g, w in zip(got, want)), (n_p, got)


def test_the_valve_prediction_holds_the_last_servo_position_and_predicts_nothing_over_zero_samples(c):
    """``OuterPredictor.predict``: over ``n`` samples the servo at ``x_sk_seq[i]`` during sample i,
    the last one held; over zero samples the state as it is."""
    op, W = c.outer_predictor, c.m.W
    state = (1e-3, 0.2, -30.0)
    seq = [W * 3e-6, W * 5e-6]
    assert op.predict(*state, 0.0, seq, 0.0, n=0.0) == state
    held = op.predict(*state, 0.0, seq, 0.0, n=3.0)
    assert held == op.predict(*state, 0.0, seq + [seq[-1]], 0.0, n=3.0)
    assert held != op.predict(*state, 0.0, seq, 0.0, n=2.0)
    assert op.predict(*state, 0.0, seq, 0.0) == op.predict(*state, 0.0, seq, 0.0, n=2.0)   # default: one per position
