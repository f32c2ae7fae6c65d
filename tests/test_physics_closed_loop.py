"""The physics cores in closed loop, without FMUs or master: pinned figures of every branch.

``tests/golden.py`` lists the configurations and says how each figure's band is derived: the
spread that moving an input by a few units in the last place produces, measured when the file
is written (``python tests/golden.py``), times ``golden.BAND``. A figure outside its band is a
change of behaviour; a difference of floating point between machines stays well inside it. The
pinned data are checked for the physics they claim (a working actuator), and the cases too
sensitive to pin are checked by what all their perturbed runs share. With the FMU-free core
tests this is what the mutation run (``tools/mutation.sh``) uses.
"""

import json
import math

import numpy as np
import pytest

import golden
from golden import CASES, GOLDEN, HOSTED, SENSITIVE_CASES, all_cases, sensitive_figures, tolerance

STORED = json.loads(GOLDEN.read_text())
PINNED = STORED["cases"]
LIFT = 8e-3


def test_every_case_is_pinned_with_its_spread():
    assert set(PINNED) == set(all_cases())
    assert STORED["about"]["band"] == golden.BAND and STORED["about"]["ulps"] == golden.ULPS
    assert STORED["about"]["perturbed"] == list(golden.PERTURBED)
    for name, entry in PINNED.items():
        assert set(entry["spread"]) == set(entry["figures"]), name
        # every figure is moved by some perturbation: rounding reaches it, so does its band
        assert all(s > 0 for s in entry["spread"].values()), name


def test_the_sensitive_cases_are_the_declared_ones():
    """A case is pinned only where its figures are reproducible (every spread below
    ``golden.SENSITIVE`` of the figure's magnitude), and declared sensitive only where they are not."""
    measured = {name for name, entry in PINNED.items() if sensitive_figures(entry)}
    assert measured == set(SENSITIVE_CASES), ("regenerate (python tests/golden.py) and declare or undeclare",
                                              sorted(measured ^ set(SENSITIVE_CASES)))


def _within_bands(got: dict, entry: dict, where):
    want, spread = entry["figures"], entry["spread"]
    assert set(got) == set(want), where
    for key, value in want.items():
        d = np.abs(np.asarray(got[key], dtype=float) - np.asarray(value, dtype=float))
        band = tolerance(value, spread[key])
        assert d.max() <= band, (where, key, f"moved {d.max():.3g}, band {band:.3g}")


@pytest.mark.parametrize("name", sorted(HOSTED))
def test_hosted_figures_are_pinned(name):
    """Through the master with spec-backed stand-ins: Jacobi and a source-first order."""
    _within_bands(all_cases()[f"hosted-{name}"](), PINNED[f"hosted-{name}"], name)


def test_event_demand_is_pinned():
    _within_bands(golden.sizing_figures(), PINNED["event_demand"], "event_demand")


@pytest.mark.parametrize("name", sorted(set(CASES) - set(SENSITIVE_CASES)))
def test_closed_loop_figures_are_pinned(name):
    cfg, cycles = CASES[name]
    _within_bands(golden.figures(cfg, cycles), PINNED[name], name)


def test_a_band_tells_a_change_of_behaviour_from_rounding():
    """The smallest change of the physics worth the name, a valve 1e-6 heavier, moves the
    nominal figures far beyond their bands; moving it by 4 ulp, as the regeneration did, not."""
    import dataclasses

    cfg, cycles = CASES["nominal"]

    def moved(rel):
        return golden.figures(dataclasses.replace(cfg, hydraulic=dataclasses.replace(
            cfg.hydraulic, m_v=cfg.hydraulic.m_v * (1 + rel))), cycles)

    entry = PINNED["nominal"]
    _within_bands(moved(golden.ULPS * 2.0 ** -52), entry, "rounding")
    changed = moved(1e-6)
    outside = [k for k, v in entry["figures"].items()
               if np.abs(np.asarray(changed[k]) - np.asarray(v)).max() > tolerance(v, entry["spread"][k])]
    assert len(outside) >= len(entry["figures"]) - 2, outside


# -- what the pinned data say about the actuator --------------------------------------------------
@pytest.mark.parametrize("name", sorted(set(CASES) - set(SENSITIVE_CASES)))
def test_every_pinned_case_opens_and_closes_the_valve(name):
    """In every pinned case the valve opens to most of its lift and is closed at the end of each
    simulated cycle; the drive never leaves its rails; every figure is finite."""
    cfg, _ = CASES[name]
    f = PINNED[name]["figures"]
    assert all(math.isfinite(x) for v in f.values() for x in np.atleast_1d(v)), name
    x_v = np.asarray(f["x_v"])
    assert cfg.lift.lift * 0.85 <= x_v.max() <= cfg.lift.lift * 1.03, x_v.max()
    assert x_v[-1] == 0.0 and x_v[0] == 0.0                       # seated at the start and the end
    V = np.asarray(f["V_in"])
    assert V.min() >= cfg.controller.V_min and V.max() <= cfg.controller.V_max


def test_the_nominal_case_is_a_good_actuator():
    """The nominal figures are the actuator the documents describe, not only a repeatable run:
    the valve follows its profile within 0.5 % of the lift, reaches the lift within 1 %, and
    lands slower than 0.1 m/s; the drive stays inside 10-140 V (the stack's 0-150 V with margin)."""
    f = PINNED["nominal"]["figures"]
    assert f["max_abs_error"] < 0.005 * LIFT
    assert max(f["x_v"]) == pytest.approx(LIFT, rel=0.01)
    assert 0.0 < max(f["v_seat"]) < 0.1
    assert 10.0 < min(f["V_in"]) and max(f["V_in"]) < 140.0


def test_a_lower_drive_limit_costs_tracking_and_is_reached():
    """``saturating`` (V_max 110 V): the drive sits on its rail and the valve falls behind."""
    f, nominal = PINNED["saturating"]["figures"], PINNED["nominal"]["figures"]
    assert max(f["V_in"]) == 110.0
    assert f["max_abs_error"] > 10 * nominal["max_abs_error"]


# -- the sensitive cases: what each of their perturbed runs has ----------------------------------------
def test_forward_euler_at_the_nominal_gains_chatters_between_the_rails():
    """Forward Euler beyond its stability limit: in every run (the case and its perturbed
    copies) the drive spends time on both rails, the valve still opens and closes, and the error
    is many times Backward Euler's but bounded by the drive's limits (a few per cent of the lift)."""
    run = all_cases()["forward-euler"]
    cfg, _ = CASES["forward-euler"]
    backward = PINNED["nominal"]["figures"]["max_abs_error"]
    for where, ulps in [(None, 0)] + [(w, u) for w in golden.PERTURBED[:2] for u in (-golden.ULPS, golden.ULPS)]:
        f = run(where, ulps)
        V = np.asarray(f["V_in"])
        assert V.min() == cfg.controller.V_min and V.max() == cfg.controller.V_max, where
        assert 5 * backward < f["max_abs_error"] < 0.1 * LIFT, (where, f["max_abs_error"])
        assert max(f["x_v"]) > 0.9 * LIFT, where


def test_recording_every_nth_sample_keeps_the_trajectory():
    """``record_every`` thins what is recorded, not what is computed; it must be positive."""
    from camless_fmu.studies.monolithic import simulate_monolithic

    full = simulate_monolithic(stop_time=0.003)
    thin = simulate_monolithic(stop_time=0.003, record_every=7)
    idx = list(range(0, len(full["time"]) - 1, 7)) + [len(full["time"]) - 1]
    for k in ("time", "x_v", "V_in", "p"):
        assert np.array_equal(thin[k], full[k][idx]), k
    with pytest.raises(ValueError, match="record_every"):
        simulate_monolithic(stop_time=0.001, record_every=0)
