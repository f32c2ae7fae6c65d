"""The physics cores in closed loop, without FMUs or master: pinned figures of every branch.

``tests/golden.py`` lists the configurations; the figures were written by it and are compared
to 1e-9 relative (the loop is deterministic; the tolerance only absorbs the last bits of a
different libm). With the FMU-free core tests this is what the mutation run
(``tools/mutation.sh``) uses.
"""

import json

import pytest

from golden import CASES, GOLDEN, HOSTED, figures, hosted_figures, sizing_figures

PINNED = json.loads(GOLDEN.read_text())


def test_every_case_is_pinned():
    assert set(PINNED) == set(CASES) | {f"hosted-{n}" for n in HOSTED} | {"event_demand"}


def _same(got, want, where):
    assert set(got) == set(want), where
    for key, value in want.items():
        if isinstance(value, dict):
            _same(got[key], value, (where, key))
        else:
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-15), (where, key)


@pytest.mark.parametrize("name", sorted(HOSTED))
def test_hosted_figures_are_pinned(name):
    """Through the master with spec-backed stand-ins: Jacobi and a source-first order."""
    _same(hosted_figures(*HOSTED[name]), PINNED[f"hosted-{name}"], name)


def test_event_demand_is_pinned():
    _same(sizing_figures(), PINNED["event_demand"], "event_demand")


@pytest.mark.parametrize("name", sorted(CASES))
def test_closed_loop_figures_are_pinned(name):
    cfg, cycles = CASES[name]
    _same(figures(cfg, cycles), PINNED[name], name)


def test_the_nominal_case_is_a_good_one():
    """The pinned figures are a correct loop, not just a repeatable one."""
    nominal = PINNED["nominal"]
    assert nominal["max_abs_error"] < 0.005 * 8e-3
    assert 0.0 < max(nominal["v_seat"]) < 0.1


def test_recording_every_nth_sample_keeps_the_trajectory():
    """``record_every`` thins what is recorded, not what is computed; it must be positive."""
    import numpy as np

    from camless_fmu.studies.monolithic import simulate_monolithic

    full = simulate_monolithic(stop_time=0.003)
    thin = simulate_monolithic(stop_time=0.003, record_every=7)
    idx = list(range(0, len(full["time"]) - 1, 7)) + [len(full["time"]) - 1]
    for k in ("time", "x_v", "V_in", "p"):
        assert np.array_equal(thin[k], full[k][idx]), k
    with pytest.raises(ValueError, match="record_every"):
        simulate_monolithic(stop_time=0.001, record_every=0)
