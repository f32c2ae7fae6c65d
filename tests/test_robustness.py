"""The controller at its defaults on plants that differ from its model (docs/results.md, robustness).

The controller keeps its own nominal model; only the plant FMUs' parameters change, through the
plants' own parameters, as a user of the FMUs would change them.
"""

import math
import random

import numpy as np
import pytest

from camless_fmu.analysis.robustness import ACCEPTANCE, PARAMETERS, draw_plants, nominal_value
from camless_fmu.studies.metrics import cycle_metrics
from camless_fmu.studies.monolithic import ActuatorConfig, simulate_monolithic
from camless_fmu.studies.runner import metrics, run_scenario, simulate_system
from camless_fmu.studies.scenario import SCENARIO_DIR
from camless_fmu.cosim.system import default_system
from camless_fmu.physics.hydraulic import HydraulicPlant
from camless_fmu.physics.observer import FlowDisturbanceObserver, discrete_eso
from camless_fmu.physics.params import ControllerModel, ControllerParams, HydraulicParams

RECORD = ["lift.x_v_ref", "hydraulic.x_v", "hydraulic.v_seat", "hydraulic.seated", "controller.V_in"]


def _run(fmu_dir, changes, scheme="gauss-seidel", controller=None, cycles=1.0):
    s = default_system(fmu_dir)
    for key, value in changes.items():
        comp, name = key.split(".", 1)
        s.component(comp).parameters[name] = value
    s.component("controller").parameters.update(controller or {})
    return simulate_system(s, scheme=scheme, cycles=cycles, record=RECORD)


@pytest.mark.parametrize("name, changes", ACCEPTANCE, ids=[a for a, _ in ACCEPTANCE])
def test_one_plant_change_at_a_time_tracks_and_lands(fmu_dir, name, changes):
    """8000 rpm, Gauss-Seidel, 20 us, controller at its defaults: within 1.0 % of the lift and
    landing below 0.15 m/s; nominal within 0.5 % and 0.1 m/s (the figures: ``camless-fmu report
    robustness``)."""
    values = {k: (v if op == "=" else v * nominal_value(k)) for k, (op, v) in changes.items()}
    m = metrics(_run(fmu_dir, values))
    limit_e, limit_v = (0.005, 0.1) if not changes else (0.01, 0.15)
    assert m["landed"] and m["max_position_error_rel"] <= limit_e and m["seating_velocity"] <= limit_v, m


@pytest.mark.slow
def test_the_controller_does_not_need_the_gas_model(fmu_dir):
    """Off by default, the modelled gas force changes nothing: its model's peak at zero or
    doubled gives the same trajectory to the bit (the load is the one found at lift-off; only
    the model's decay length shapes how it is fed forward, docs/model.md 5.9), and without the
    load model the decay length changes nothing either."""
    assert ControllerParams().gas_feedforward is False
    ref = _run(fmu_dir, {})["hydraulic.x_v"]
    for over in ({"model.F_gas_peak": 0.0}, {"model.F_gas_peak": 1400.0}):
        np.testing.assert_array_equal(_run(fmu_dir, {}, controller=over)["hydraulic.x_v"], ref)
    no_model = _run(fmu_dir, {}, controller={"load_model": False})["hydraulic.x_v"]
    np.testing.assert_array_equal(
        _run(fmu_dir, {}, controller={"load_model": False, "model.x_gas": 2e-3})["hydraulic.x_v"], no_model)


@pytest.mark.parametrize("F", [700.0, 1000.0, 490.0])
def test_the_load_is_found_at_lift_off(F):
    """Known answer: the load the controller takes over at lift-off is the plant's gas force, to
    what its seated pressure estimate lags the plant in the fast charge (about two samples: the
    servo position the chamber saw is taken half a sample late, timing.py; monolithic loop: 38 %
    of 490 N, 67 % of 700 N, 76 % of 1000 N); the observer takes the rest."""
    cfg = ActuatorConfig(hydraulic=HydraulicParams(F_gas_peak=F))
    made = []
    make = cfg.make_controller
    cfg.make_controller = lambda: made.append(make()) or made[-1]
    simulate_monolithic(cfg)
    assert 0.3 * F <= made[0].F_liftoff <= 1.1 * F


@pytest.mark.parametrize("omega", [1e4, 3e4, 6e4])
def test_sampled_observer_places_every_pole_at_exp_minus_omega_ts(omega):
    Ts = 20e-6
    Phi, Gamma, L = discrete_eso(ControllerModel(), omega, Ts)
    C = np.array([1.0, 0.0, 0.0, 0.0])
    M = (np.eye(4) - np.outer(L, C)) @ Phi
    np.testing.assert_allclose(np.poly(M), np.poly([math.exp(-omega * Ts)] * 4), atol=1e-9)


def test_sampled_observer_follows_a_ramping_disturbance_without_lag():
    """Free flight on the observer's own model with a flow disturbance that ramps: the order-2
    observer ends on it, the order-1 one lags."""
    m, Ts = ControllerModel(), 20e-6
    A_e = m.A_AK + m.K2Lidx
    found = {}
    for order in (1, 2):
        obs = FlowDisturbanceObserver(m, 2e4, Ts, d_max=1e-2, order=order)
        v = p = 0.0
        Q = 2e-4
        for k in range(3000):
            d_true = -1e-5 - 2e-2 * k * Ts     # -1e-5 m3/s falling 2e-2 m3/s per second
            for _ in range(20):
                dt = Ts / 20
                v, p = (v + dt * (m.V_M * m.A_AK * p - v) / m.T_M,
                        p + dt * (m.V_H * (Q + d_true - A_e * v) - p) / m.T_H)
            obs.update(Q, v, 0.0, seated=False)
        found[order] = abs(obs.d - d_true) / abs(d_true)
    assert found[2] < 0.001 and found[2] < found[1] / 5


@pytest.mark.slow
def test_twenty_cycles_of_varying_gas_force(fmu_dir):
    """The cycle-to-cycle scenario: gas force peak drawn per cycle within +-30 %; every cycle
    tracks within 1 % and lands below 0.15 m/s."""
    out = run_scenario(SCENARIO_DIR / "gas-variation-8000rpm.toml", fmu_dir=fmu_dir, write=False)
    per = cycle_metrics(out.result, 120.0 / 8000.0)
    assert len(per) == 20
    assert max(p["max_position_error_rel"] for p in per) <= 0.01
    assert all(p["landed"] and p["seating_velocity"] <= 0.15 for p in per)
    peaks = {round(HydraulicPlant(HydraulicParams(gas_variation=0.3)).gas_scale(k), 6) for k in range(20)}
    assert len(peaks) == 20     # each cycle its own peak


def test_gas_draw_is_seeded_bounded_and_survives_a_restart():
    plant = HydraulicPlant(HydraulicParams(gas_variation=0.3, gas_seed=7))
    scales = [plant.gas_scale(k) for k in range(200)]
    assert min(scales) >= 0.7 and max(scales) <= 1.3 and np.std(scales) > 0.1
    assert scales == [HydraulicPlant(HydraulicParams(gas_variation=0.3, gas_seed=7)).gas_scale(k) for k in range(200)]
    assert scales != [HydraulicPlant(HydraulicParams(gas_variation=0.3, gas_seed=8)).gas_scale(k) for k in range(200)]
    assert HydraulicPlant().gas_scale(5) == 1.0
    plant.landings = 3
    twin = HydraulicPlant(HydraulicParams(gas_variation=0.3, gas_seed=7))
    twin.set_state(plant.get_state())
    assert twin.F_gas == plant.F_gas == pytest.approx(700.0 * scales[3])


def test_the_in_flight_error_leaves_out_the_first_and_last_2_percent_of_the_lift():
    """A known answer: a valve 30 um above a reference that ends on the seat (a landing margin)
    and 10 um off at mid-lift. The error over the event is the 30 um, the error in flight (the
    reference above 2 % of the 8 mm lift, as the cycle reports count) the 10 um."""
    from camless_fmu.cosim.result import Result

    ref = np.array([0.0, 1e-6, 4e-3, 8e-3, 4e-3, 1e-6, 0.0])
    x = np.array([0.0, 31e-6, 4e-3 - 10e-6, 8e-3, 4e-3, 31e-6, 0.0])
    m = metrics(Result(time=np.arange(7) * 20e-6, signals={"lift.x_v_ref": ref, "hydraulic.x_v": x}, units={}))
    assert m["max_position_error"] == pytest.approx(30e-6)
    assert m["max_position_error_rel"] == pytest.approx(30e-6 / 8e-3)
    assert m["max_position_error_in_flight_rel"] == pytest.approx(10e-6 / 8e-3)


def test_cycle_metrics_split_a_run_by_cycle(fmu_dir):
    res = _run(fmu_dir, {}, cycles=3.0)
    per = cycle_metrics(res, 120.0 / 8000.0)
    whole = metrics(res)
    assert len(per) == 3
    assert max(p["max_position_error"] for p in per) == pytest.approx(whole["max_position_error"])
    assert all(p["landed"] for p in per)


def test_a_saturation_lock_up_shows_in_the_metrics(fmu_dir):
    nominal = metrics(_run(fmu_dir, {}))["drive_at_extreme_time"]
    locked = metrics(_run(fmu_dir, {}, controller={"V_max": 110.0}))["drive_at_extreme_time"]
    assert nominal <= 40e-6 < 1e-3 < locked


def test_the_report_ranges_are_valid_plant_parameters():
    """Every point of the sweep and every Monte-Carlo draw is a plant the FMUs accept."""
    from camless_fmu.physics.params import PiezoElectricalParams, ServoValveParams

    records = {"hydraulic": HydraulicParams, "piezo": PiezoElectricalParams, "servo": ServoValveParams}
    for plant in draw_plants(50, seed=random.randrange(1000)):
        for comp, rec in records.items():
            rec(**{k.split(".", 1)[1]: v for k, v in plant.items() if k.startswith(comp + ".")})
    for key, _, lo, hi in PARAMETERS:
        assert 0.5 <= lo < 1.0 < hi <= 2.0, key
    from camless_fmu.analysis.robustness import SWEEP_LIMITS
    assert set(SWEEP_LIMITS) <= {k for k, _, _, _ in PARAMETERS}


def _monolithic_plant(plant: dict) -> dict:
    """One plant of the Monte-Carlo on the monolithic loop (the Gauss-Seidel data flow with the
    controller first, to the bit): max error [% of the lift] and landing [m/s] (inf: not landed)."""
    from camless_fmu.physics.params import LiftProfileParams, PiezoElectricalParams, ServoValveParams

    kw = {"hydraulic": {"F_gas_peak": 700.0}, "piezo": {}, "servo": {}}
    for key, value in plant.items():
        comp, name = key.split(".", 1)
        kw[comp][name] = value
    cfg = ActuatorConfig(piezo=PiezoElectricalParams(**kw["piezo"]), servo=ServoValveParams(**kw["servo"]),
                         hydraulic=HydraulicParams(**kw["hydraulic"]), lift=LiftProfileParams(rpm=8000.0, lift=8e-3),
                         model=ControllerModel())
    r = simulate_monolithic(cfg, stop_time=0.015)
    event = r["x_v_ref"] > 0.0
    err = 100.0 * float(np.abs(r["x_v_ref"] - r["x_v"])[event].max()) / 8e-3
    return err, (float(r["v_seat"].max()) if r["x_v"][-1] <= 0.0 else math.inf)


@pytest.mark.slow
def test_monte_carlo_of_the_report_meets_its_percentiles():
    """The 200 plants of `camless-fmu report robustness` (the same draw), Gauss-Seidel data flow:
    95th percentile of the error <= 1.5 % of the lift, of the landing <= 0.2 m/s, every plant
    landed (the report runs them through the FMUs on Dask; the monolithic loop gives the same
    figures, docs/results.md)."""
    res = [_monolithic_plant(p) for p in draw_plants(200)]
    err = np.array([e for e, _ in res])
    land = np.array([v for _, v in res])
    assert np.isfinite(land).all(), int((~np.isfinite(land)).sum())
    assert np.percentile(err, 95, method="inverted_cdf") <= 1.5
    assert np.percentile(land, 95, method="inverted_cdf") <= 0.2
