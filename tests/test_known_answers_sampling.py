"""Known answers of what both controllers share (``physics/sampling.py``): the paper's branch rule,
the learning's delay, the re-timing of the states over the loop delay, the snapshot of the state
and the modelled gas force's peak. Each expected value is written from the method's docstring
(model.md 5.3, 5.7, 5.11), not taken from a run."""

import pytest

from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.gas import gas_force
from camless_fmu.physics.params import ControllerParams
from camless_fmu.physics.timing import advance_reference

TS = 20e-6


@pytest.fixture
def c():
    return CascadeController(ControllerParams())


def test_the_papers_branch_follows_the_direction_of_the_piezo_reference(c):
    """Eqs. (11)-(13): q = 1 while the piezo position reference rises, 2 while it falls; a
    reference that stands still keeps the branch it had, and the first sample has no direction."""
    c._dir_prev = None     # the rule's memory: no public port says where the last sample was
    seen = []
    for x, q_before in ((5e-6, 2), (6e-6, 2), (6e-6, 1), (4e-6, 1), (4e-6, 2), (4.5e-6, 2)):
        c.q = q_before
        c.x_p_ref = x
        c._branch_from_motion()
        seen.append(c.q)
    # first: no direction (kept 2); rises: 1; stands (q was 1): 1; falls: 2; stands (q was 2): 2; rises: 1
    assert seen == [2, 1, 1, 2, 2, 1]


@pytest.mark.parametrize("n_p, n_v, delay", [(0, 3.0, 0), (1, 2.4, 0), (2, 0.0, 0), (2, 1.4, 1), (2, 1.5, 2),
                                             (3, 2.6, 3)])
def test_the_learnings_delay_counts_the_valves_samples_once_the_inner_loop_is_two_late(c, n_p, n_v, delay):
    """model.md 5.11: the learning's lead grows by the valve's measured delay, rounded to whole
    samples, only where the inner loop is two samples late or more."""
    c.timing.n_p, c.timing.n_v = n_p, n_v
    assert c._learn_delay() == delay


def _retime(c, x_ref, rest, n_p=0, n_v=0.0, lead=0.0, v_ref=0.3, a_ref=-50.0, j_ref=1e5):
    c.timing.n_p, c.timing.n_v, c.timing.lead_ref = n_p, n_v, lead
    return c._retime(x_ref, v_ref, a_ref, j_ref, 1e-3, 0.2, 0.0, rest, 2e-6, 1e-3, 0.0)


@pytest.mark.parametrize("x_ref, rest, want", [(2e-3, False, 2e-3), (-1e-6, False, 0.0), (-1e-6, True, -1e-6),
                                               (0.5, False, 0.5)])
def test_the_ideal_loop_passes_the_states_and_keeps_a_flying_reference_above_the_seat(c, x_ref, rest, want):
    """No delay to bridge: every state as measured; the reference in flight is not below the
    seat (a reference below it at rest, the seated valve's hold, is the hold's own)."""
    out = _retime(c, x_ref, rest)
    assert out == (want, 0.3, -50.0, 1e-3, 0.2, 0.0, 2e-6, 1e-3)


def test_a_lead_alone_moves_the_reference_back_by_it(c):
    """``reference_lead`` with no loop delay: the reference ``lead`` seconds earlier, by its Taylor
    series to the jerk; the valve and the piezo as measured."""
    lead = 0.25 * TS
    out = _retime(c, 2e-3, False, lead=lead)
    want = advance_reference(2e-3, 0.3, -50.0, 1e5, -lead)
    tau = -lead
    assert want[0] == pytest.approx(2e-3 + 0.3 * tau - 25.0 * tau ** 2 + 1e5 * tau ** 3 / 6, rel=1e-14)
    assert out[:3] == want and out[3:] == (1e-3, 0.2, 0.0, 2e-6, 1e-3)


@pytest.mark.parametrize("n_v, lead", [(1.0, 0.0), (2.0, 0.1 * TS)])
def test_the_valves_delay_moves_the_reference_on_by_its_samples(c, n_v, lead):
    """``n_v`` samples of valve delay: the reference ``n_v Ts`` on (less its lead), and the
    valve predicted over them (it moves at 0.2 m/s)."""
    out = _retime(c, 2e-3, False, n_v=n_v, lead=lead)
    assert out[:3] == advance_reference(2e-3, 0.3, -50.0, 1e5, n_v * TS - lead)
    assert out[3] > 1e-3                     # the valve goes on rising over the two samples


def test_the_piezos_delay_takes_the_change_of_the_parallel_model(c):
    """``n_p`` committed voltages: the measured piezo state plus the change of the parallel
    model over the same inputs (``LoopTiming.piezo_path``)."""
    c.timing.parallel = [(7e-6, 2e-3), (5e-6, 1e-3)]       # newest first
    out = _retime(c, 2e-3, False, n_p=1)
    assert out[6] == pytest.approx(2e-6 + (7e-6 - 5e-6), abs=1e-20)
    assert out[7] == pytest.approx(1e-3 + (2e-3 - 1e-3), abs=1e-18)
    assert out[:3] == (2e-3, 0.3, -50.0)     # no valve delay: the reference as it is


def test_a_state_set_from_a_snapshot_does_not_move_the_snapshot(c):
    """The snapshot's histories are copies both ways: a controller set from it and stepped on
    leaves the snapshot as it was (a second controller set from it starts where the first did)."""
    for _ in range(5):
        c.sample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    s = c.get_state()
    before = {k: list(s[k]) for k in ("y_hist", "xp_hist") if k in s}
    assert before, "the state has no histories"
    c.set_state(s)
    for _ in range(5):
        c.sample(1e-4, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert {k: s[k] for k in before} == before


def test_the_gas_force_feeds_forward_a_measured_peak_once_there_is_one(c):
    """A peak found at lift-off (>= 0: zero, or below a newton) replaces the model's own (< 0:
    none found)."""
    c.gas_armed, c._gas_ff = True, True   # armed and on: the switches gas_model sets
    m = c._m
    c._gas_peak = -1.0                    # the peak the load capture writes: no public port
    assert c._gas_force(1e-3) == gas_force(m.F_gas_peak, m.x_gas, 1e-3)
    c._gas_peak = 0.5
    assert c._gas_force(1e-3) == gas_force(0.5, m.x_gas, 1e-3)
    c._gas_peak = 0.0                     # a valve that lifted off against no load found none
    assert c._gas_force(1e-3) == 0.0
