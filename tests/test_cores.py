"""Physics cores without FMI: accuracy against solve_ivp, consistency rules, parameter checks."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from camless_fmu.physics.params import ControllerModel
from camless_fmu.physics.hydraulic import HydraulicPlant
from camless_fmu.physics.params import (ControllerParams, HydraulicParams, LiftProfileParams, ParameterError,
                                PiezoElectricalParams, ServoValveParams, describe)
from camless_fmu.physics.piezo import PiezoElectrical
from camless_fmu.physics.servo import ServoValve
from camless_fmu.physics.sizing import event_demand
from conftest import pressure_is_driven_to_its_clamp

H = 20e-6


def _piecewise_ivp(rhs, x0, inputs, h=H, atol=1e-14):
    """Reference: Radau with rtol 1e-10 over each held-input interval."""
    out, x = [], np.array(x0, float)
    for u in inputs:
        sol = solve_ivp(lambda t, y: rhs(y, u), (0.0, h), x, method="Radau", rtol=1e-10, atol=atol)
        x = sol.y[:, -1]
        out.append(x.copy())
    return np.array(out)


def _chirp(n, lo, hi, f0=100.0, f1=3000.0, h=H):
    t = np.arange(n) * h
    T = n * h
    return lo + (hi - lo) * 0.5 * (1 - np.cos(2 * math.pi * (f0 * t + (f1 - f0) * t ** 2 / (2 * T))))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["step", "chirp"])
def test_piezo_accuracy_against_radau(kind):
    pz = PiezoElectrical()
    n = 300
    V = np.full(n, 120.0) if kind == "step" else _chirp(n, 10.0, 140.0)
    ref = _piecewise_ivp(lambda y, u: pz.rhs(y[0], y[1], u), [0.0, 0.0], V)
    got = []
    for u in V:
        pz.step(u, 0.0, H)
        got.append((pz.V_a, pz.V_z))
    got = np.array(got)
    peak = np.abs(ref[:, 1]).max()
    assert np.abs(got[:, 1] - ref[:, 1]).max() < 1e-3 * peak
    assert np.abs(got[:, 0] - ref[:, 0]).max() < 1e-3 * np.abs(ref[:, 0]).max()


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["step", "chirp"])
def test_servo_accuracy_against_radau(kind):
    sv = ServoValve()
    n = 300
    d = np.full(n, 40e-6) if kind == "step" else _chirp(n, 0.0, 60e-6)
    F = np.zeros(n) if kind == "step" else 5.0 * np.sin(np.arange(n) * 0.05)
    # the velocity's absolute tolerance 1e-12 m/s (1e-11 of its peak): at 1e-14 m/s, below the
    # rounding of the acceleration of a servo at rest, Radau took 120 steps per interval once the
    # step response had settled (80 s); the reference moves by 2e-12 of its peak
    ref = _piecewise_ivp(lambda y, u: sv.rhs(y[0], y[1], u[0], u[1]), [0.0, 0.0], list(zip(d, F)),
                         atol=[1e-14, 1e-12])
    got = []
    for a, b in zip(d, F):
        sv.step(a, b, H)
        got.append((sv.x, sv.v))
    got = np.array(got)
    assert np.abs(got[:, 0] - ref[:, 0]).max() < 1e-3 * np.abs(ref[:, 0]).max()
    assert np.abs(got[:, 1] - ref[:, 1]).max() < 1e-3 * np.abs(ref[:, 1]).max()


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["step", "chirp"])
def test_hydraulic_accuracy_against_radau(kind):
    p = HydraulicParams()
    hy = HydraulicPlant(p)
    n = 250
    # stays open: a positive mean opening; the gas force (continuous in the reference) acts
    xs = np.full(n, p.x_sk_null + 0.1e-3) if kind == "step" else p.x_sk_null + _chirp(n, 0.02e-3, 0.2e-3, 50, 800)
    hy.reset(x_sk=p.x_sk_null)
    hy.pressure = 1.0e7
    hy.seated = False
    hy.x_v, hy.v = 1e-4, 0.5
    x0 = [hy.pressure, hy.v, hy.x_v]

    def rhs(y, u):
        return hy.rhs(y[0], y[1], y[2], u, 0.0, p.F_gas_peak * math.exp(-max(y[2], 0) / p.x_gas))

    ref = _piecewise_ivp(rhs, x0, xs)
    got = []
    for u in xs:
        hy.step(u, 0.0, H)
        got.append((hy.pressure, hy.v, hy.x_v))
    got = np.array(got)
    assert ref[:, 2].min() > 0 and hy.landings == 0
    for j in range(3):
        assert np.abs(got[:, j] - ref[:, j]).max() < 1e-3 * np.abs(ref[:, j]).max(), j


@pytest.mark.parametrize("h", [1e-6, 20e-6, 50e-6, 100e-6])
def test_cores_stable_for_any_step_up_to_100us(h):
    pz, sv, hy = PiezoElectrical(), ServoValve(), HydraulicPlant()
    sv.reset(0, 0)
    hy.reset(sv.x_sk)
    n = int(round(5e-3 / h))
    for k in range(n):
        V = 75 + 60 * math.sin(2 * math.pi * 400 * k * h)
        pz.step(V, sv.F_z, h)
        sv.step(pz.dx_p, hy.F_sk, h)
        p0, v0 = hy.pressure, hy.v
        hy.step(sv.x_sk, 0.0, h)
        assert abs(pz.V_z) < 200 and abs(sv.x) < 1e-3
        assert pressure_is_driven_to_its_clamp(hy, p0, v0), (k, hy.pressure, hy.Q_th, hy.v)
        assert math.isfinite(hy.v) and 0.0 <= hy.x_v < 0.02


# -- consistency rules of the parameter set -------------------------------------------------------
def test_piezo_at_least_ten_times_faster_than_mechanics_and_hydraulics():
    el = PiezoElectrical()
    # charging modes of the electrical stage (the creep mode R_a_high C_a is slow on purpose)
    creep = 1.0 / (el.p.R_a_high * el.p.C_a)
    charging = [abs(l) for r in (0, 1) for l in el.eigenvalues(r).real if abs(l) > 100 * creep]
    slow_electrical = min(charging)
    fast_mech = max(abs(l) for l in np.concatenate([ServoValve().eigenvalues(), HydraulicPlant().eigenvalues()]))
    assert slow_electrical >= 10 * fast_mech, (slow_electrical, fast_mech)


def test_coupling_is_passive():
    p = PiezoElectricalParams()
    assert p.coupling_k2 == pytest.approx(0.5)
    assert p.coupling_k2 < 1
    # datasheet large-signal figures used as small-signal constants (D_y = D_x) violate it
    with pytest.raises(ParameterError, match="k\\^2"):
        PiezoElectricalParams(D_y=p.D_x)


@pytest.mark.parametrize("rpm", [8000.0, 7000.0])
def test_actuator_sized_for_the_event(rpm):
    d = event_demand(lift=LiftProfileParams(rpm=rpm))
    assert d["opening_fraction"] <= 0.8
    assert d["voltage_fraction"] <= 0.8
    assert d["pressure_max"] < HydraulicParams().p_S


def test_back_charge_impulse():
    p = PiezoElectricalParams(R_0=1e3)          # slow source: the jump is visible after one short step
    pz = PiezoElectrical(p)
    pz.step(0.0, 100.0, 1e-9)
    assert pz.V_z == pytest.approx(p.D_y * 100.0 / p.C_z, rel=1e-3)


# -- parameter records ----------------------------------------------------------------------------
@pytest.mark.parametrize("record", [PiezoElectricalParams, ServoValveParams, HydraulicParams, LiftProfileParams,
                                    ControllerParams, ControllerModel])
def test_every_parameter_has_unit_range_description_and_source(record):
    for row in describe(record):
        assert row["description"] and row["source"]
        assert row["min"] <= row["default"] <= row["max"], row["name"]


@pytest.mark.parametrize("bad", [-1.0, 0.0, float("nan"), float("inf")])
def test_out_of_range_parameters_are_refused_with_their_name(bad):
    with pytest.raises(ParameterError, match="C_z"):
        PiezoElectricalParams(C_z=bad)


def test_cross_checks():
    with pytest.raises(ParameterError, match="V_max"):
        ControllerParams(V_min=100.0, V_max=50.0)
    with pytest.raises(ParameterError, match="integer"):
        PiezoElectricalParams(hysteresis_model=0.5)


def test_piezo_without_hysteresis_band():
    # V_h = 0: the hysteresis disappears (the paper's limit case); both boundaries coincide
    pz = PiezoElectrical(PiezoElectricalParams(V_h=0.0))
    for _ in range(5):
        pz.step(150.0, 0.0, H)
    assert pz.V_z > 140.0
    for _ in range(5):
        pz.step(0.0, 0.0, H)
    assert abs(pz.V_z) < 10.0


def test_derived_coefficients_against_hand_derived_numbers():
    """The coefficients the cores and the controller derive from the parameter records, worked
    out by hand from the nominal values (so a wrong formula fails here, not in a later test)."""
    from camless_fmu.physics.params import HydraulicParams, PiezoElectricalParams, ServoValveParams

    sv, hy, pz = ServoValveParams(), HydraulicParams(), PiezoElectricalParams()
    assert sv.a_n == pytest.approx(0.015 / 3 + 100 * 2e-3, rel=1e-12)          # 0.205 kg
    assert sv.b_n == pytest.approx(20 + 100 * (10 + 30), rel=1e-12)            # 4020 N s/m
    assert sv.c_n == pytest.approx(5.1e7 + 1e6 + 100 * 2e4, rel=1e-12)         # 5.4e7 N/m
    assert hy.T_H == pytest.approx(0.2e-3, rel=1e-12)                          # V/(beta G_p)
    assert hy.V_H == pytest.approx(1.4e9 * 0.2e-3 / 2e-6, rel=1e-12)           # 1.4e11 Pa s/m3
    assert hy.V_M == pytest.approx(2e-3 / 0.08, rel=1e-12)                     # T_M / m_v
    assert hy.K_q == pytest.approx(3.27494, rel=1e-5)                          # 0.61*0.035*sqrt(2e7/850)
    a_m, b_m, c_m, d_m = hy.transfer_coefficients()
    assert (a_m, b_m) == (pytest.approx(4e-7), pytest.approx(2.2e-3))
    assert d_m == pytest.approx(1.4e11 * 0.025 * 1.13e-4, rel=1e-12)           # 395500
    assert c_m == pytest.approx(1 + 395500 * (1.13e-4 + 1e-7), rel=1e-12)      # 45.73
    assert pz.coupling_k2 == pytest.approx(0.5, rel=1e-12)
