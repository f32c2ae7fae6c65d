"""Known answers for the small parts of the cores: timing and prediction, state, sampling grid,
sensor, right-hand sides, parameter records, lift profile (no FMUs)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.gas import gas_force, gas_force_array
from camless_fmu.physics.hydraulic import HydraulicPlant
from camless_fmu.physics.lift import LiftProfile
from camless_fmu.physics.params import (ControllerModel, HydraulicParams, LiftProfileParams, ParameterError,
                                        PiezoElectricalParams, SensorParams, ServoValveParams, describe,
                                        with_overrides)
from camless_fmu.physics.rest import hold_point
from camless_fmu.physics.pid import PIDCascadeController
from camless_fmu.physics.piezo import PiezoElectrical
from camless_fmu.physics.sensor import PositionSensor
from camless_fmu.physics.servo import ServoValve
from camless_fmu.physics.timing import InnerPredictor, LoopTiming, OuterPredictor, advance_reference

TS = 20e-6


# -- timing ----------------------------------------------------------------------------------------
def _delayed_model_run(d_true, n=120, seed=5):
    """The controller's own model of the mechanics as the plant, its input delayed by ``d_true``
    extra samples (what a host's schedule does), driven by a varied P-layer voltage."""
    m = ControllerModel()
    model = InnerPredictor(m.a_n, m.b_n, m.c_n, m.K_x, m.b_hyst, TS)
    rng = np.random.default_rng(seed)
    ys = list(70.0 + 10.0 * np.cumsum(rng.normal(0.0, 1.0, n)) / np.sqrt(n))
    x, v = 30e-6, 0.0
    states, applied = [], []
    for k in range(n):
        states.append((x, v))               # measured at sample k
        applied.insert(0, ys[k])            # the command of sample k, newest first
        y = applied[d_true] if len(applied) > d_true else ys[0]
        x, v = model.step(x, v, y)
    return model, states, ys


@pytest.mark.parametrize("d_true", [0, 1, 2, 3])
def test_loop_timing_finds_the_extra_delay_of_the_inner_loop(d_true):
    """Each candidate delay predicts the measured piezo state one sample ahead from the voltage
    applied that many samples earlier; the true delay explains the measurements exactly."""
    model, states, ys = _delayed_model_run(d_true)
    tm = LoopTiming(TS, model)
    hist = []
    for k, (x, v) in enumerate(states):
        tm.update(x, v, hist)
        hist.insert(0, ys[k])
        del hist[LoopTiming.MAX_LAG:]
    assert tm.n_p == d_true
    assert tm.n_v == d_true + (1.0 if d_true >= 2 else 0.5)
    assert tm.J[d_true] < 1e-12 * max(tm.J)


def test_loop_timing_holds_its_choice_without_excitation_and_resets():
    model, states, ys = _delayed_model_run(2)
    tm = LoopTiming(TS, model)
    hist = []
    for k, (x, v) in enumerate(states):
        tm.update(x, v, hist)
        hist.insert(0, ys[k])
    assert tm.n_p == 2
    x, v = model.step(*states[-1], ys[-3])
    for _ in range(400):                    # the dwell: the voltage held, nothing moves
        x, v = model.step(x, v, ys[-1])
        tm.update(x, v, [ys[-1]] * LoopTiming.MAX_LAG)
    assert tm.n_p == 2
    tm.reset()
    assert (tm.n_p, tm.n_v, tm.lead_ref, tm.parallel, tm.prev) == (0, 0.0, 0.0, [], None)
    assert LoopTiming(TS, model, identify=False).n_v == 0.0
    assert LoopTiming(TS, model, reference_lead=1.0).lead_ref == TS


def test_unbiased_predictor_adds_the_parallel_models_change():
    """piezo_path: the measured state plus the change of the model's own run over the committed
    voltages; a measured state off the model's by a constant stays off by that constant (no
    drift to the model's equilibrium), and with the plant equal to the model it is the exact
    prediction."""
    m = ControllerModel()
    model = InnerPredictor(m.a_n, m.b_n, m.c_n, m.K_x, m.b_hyst, TS)
    tm = LoopTiming(TS, model)
    x0 = 32e-6
    for y in (70.0, 72.0, 75.0, 71.0):
        tm.commit(y, x0)
    tm.n_p = 3
    par = tm.parallel                       # newest first: after 71, 75, 72, 70 V
    path = tm.piezo_path(*par[3])           # measured = the model's state before the last three
    flat = [z for xv in path for z in xv]
    assert flat == pytest.approx([z for xv in (par[2], par[1], par[0]) for z in xv], rel=1e-12, abs=1e-18)
    exact = model.predict(*par[3], [71.0, 75.0, 72.0], 3)
    assert flat == pytest.approx([z for xv in exact for z in xv], rel=1e-9, abs=1e-15)
    shifted = tm.piezo_path(par[3][0] + 1e-6, par[3][1] - 1e-3)
    for (xs, vs), (xp, vp) in zip(shifted, path):
        assert xs - xp == pytest.approx(1e-6, rel=1e-9) and vs - vp == pytest.approx(-1e-3, rel=1e-9)
    tm.n_p = 0
    assert tm.piezo_path(1.0, 2.0) == []


def test_reference_advanced_by_its_taylor_series():
    x, v, a, j, tau = 1e-3, 2.0, -300.0, 5e5, 60e-6
    want = (x + v * tau + a * tau ** 2 / 2 + j * tau ** 3 / 6, v + a * tau + j * tau ** 2 / 2, a + j * tau)
    assert advance_reference(x, v, a, j, tau) == pytest.approx(want, rel=1e-12)
    assert advance_reference(x, v, a, j, 0.0) == (x, v, a)
    back = advance_reference(x, v, a, j, -tau)
    assert back[0] == pytest.approx(x - v * tau + a * tau ** 2 / 2 - j * tau ** 3 / 6, rel=1e-12)


def test_inner_predictor_is_the_exact_mechanics_over_the_committed_inputs():
    m = ControllerModel()
    pred = InnerPredictor(m.a_n, m.b_n, m.c_n, m.K_x, m.b_hyst, TS)
    ys = [70.0, 60.0, 50.0]                        # newest first
    path = pred.predict(30e-6, 0.01, ys, 3)
    gain = m.K_x * m.b_hyst / m.a_n

    def f(t, s, y):
        return [s[1], -m.c_n / m.a_n * s[0] - m.b_n / m.a_n * s[1] + gain * y]

    s = [30e-6, 0.01]
    for i, y in enumerate(reversed(ys)):           # oldest first
        s = solve_ivp(f, (0, TS), s, args=(y,), rtol=1e-12, atol=1e-18).y[:, -1]
        assert path[i] == pytest.approx(tuple(s), rel=1e-7, abs=1e-14)
    assert pred.predict(1.0, 2.0, ys, 0) == []
    assert len(pred.predict(1.0, 2.0, ys[:2], 3)) == 2     # no more inputs than are known


def test_outer_predictor_follows_the_model_and_the_seat():
    m = ControllerModel()
    op = OuterPredictor(m, TS)
    g = m.V_M * m.A_AK * m.V_H / m.T_H
    A_e = m.A_AK + m.K2Lidx
    x_sk = m.x_sk_null + 20e-6
    Q = m.K_q * (x_sk - m.x_sk_null)
    F, d = 300.0, -1e-5

    def f(t, s):
        x, v, a = s
        da = (g * (Q + d - A_e * v) - (m.T_M * a + v + m.V_M * F) / m.T_H - a) / m.T_M
        return [v, a, da]

    ref = solve_ivp(f, (0, 3 * TS), [1e-3, 1.0, 2000.0], rtol=1e-11, atol=1e-15).y[:, -1]
    got = op.predict(1e-3, 1.0, 2000.0, F, [x_sk] * 3, d)
    # four Euler sub-steps per sample (Ts / T_H = 0.1): the displacement, velocity and
    # acceleration to a few per cent over three samples
    assert got[0] - 1e-3 == pytest.approx(ref[0] - 1e-3, rel=0.02)
    assert got[1:] == pytest.approx(tuple(ref[1:]), rel=0.05)
    # seated with a closing acceleration: stays on the seat; an opening one lifts it off
    assert op.predict(0.0, 0.0, -100.0, F, [m.x_sk_null - 10e-6] * 3)[:2] == (0.0, 0.0)
    lifted = op.predict(0.0, 0.0, 5000.0, 0.0, [m.x_sk_null + 50e-6] * 3)
    assert lifted[0] > 0.0 and lifted[1] > 0.0
    assert op.predict(1e-3, 1.0, 10.0, F, []) == (1e-3, 1.0, 10.0)


# -- states ----------------------------------------------------------------------------------------
def _drive(core, n, k0=0):
    out = []
    for k in range(k0, k0 + n):
        t = k * TS
        if isinstance(core, PiezoElectrical):
            core.step(80.0 + 40.0 * math.sin(2e3 * t), 5.0 * math.cos(3e3 * t), TS)
            out.append((core.V_z, core.V_a, core.i, core.dx_p))
        elif isinstance(core, ServoValve):
            core.step(30e-6 + 5e-6 * math.sin(2e3 * t), 2.0, TS)
            out.append((core.x, core.v, core.x_sk, core.F_z, core.F_load))
        elif isinstance(core, HydraulicPlant):
            core.step(0.33e-3 + 60e-6 * math.sin(4e2 * t), 0.0, TS)
            out.append((core.x_v, core.v, core.pressure, core.v_seat, core.F_gas, core.seated))
        elif isinstance(core, PositionSensor):
            core.step(1e-3 * math.sin(1e3 * t), t, TS)
            out.append(core.x_out)
        else:
            prof = LiftProfile(LiftProfileParams())
            x, v, a, _, _ = prof.evaluate(t + 2.6e-3)
            out.append(core.sample(x, v, a, x * 0.99, v * 0.99, 32e-6, 0.0))
    return out


@pytest.mark.parametrize("make", [lambda: PiezoElectrical(), lambda: ServoValve(),
                                  lambda: HydraulicPlant(HydraulicParams(gas_variation=0.3)),
                                  lambda: PositionSensor(SensorParams(noise_rms=1e-6, seed=4)),
                                  lambda: CascadeController(), lambda: PIDCascadeController()],
                         ids=["piezo", "servo", "hydraulic", "sensor", "cascade", "pid"])
def test_state_round_trip_continues_bit_for_bit(make):
    a = make()
    _drive(a, 400)
    saved = a.get_state()
    ahead = _drive(a, 300, 400)
    b = make()
    _drive(b, 37)                                   # somewhere else entirely
    b.set_state(saved)
    assert _drive(b, 300, 400) == ahead
    a.set_state(saved)
    assert _drive(a, 300, 400) == ahead


# -- sampling grid ---------------------------------------------------------------------------------
@pytest.mark.parametrize("h, samples", [(TS, [1, 1, 1, 1, 1, 1]), (TS / 2, [1, 0, 1, 0, 1, 0]),
                                        (2 * TS, [2, 2, 2, 2, 2, 2]), (1.5 * TS, [2, 1, 2, 1, 2, 1]),
                                        (5 * TS, [5, 5, 5, 5, 5, 5])])
def test_the_controller_samples_at_every_grid_instant_inside_a_step(h, samples):
    """A step [t, t + h) holds the grid instants t0 + k Ts in it: the controller samples at each,
    with the inputs held, whatever h is (30 us: two, one, two, ...)."""
    from camless_fmu.fmi.specs.controllers import _CtrlCore, _ctrl_init, _ctrl_step

    core = _CtrlCore(CascadeController())
    _ctrl_init(core, None, 0.0)
    u = [0.0, 0.0, 0.0, 0.0, 0.0, hold_point()["x_p"], 0.0]
    got = []
    for k in range(6):
        before = core.n
        _ctrl_step(core, u, k * h, h)
        got.append(core.n - before)
    assert got == samples
    assert core.n == round(6 * h / TS + 0.5 - 1e-9) or core.n == sum(samples)


# -- sensor ----------------------------------------------------------------------------------------
def test_sensor_noise_freeze_and_seed():
    s = PositionSensor(SensorParams(noise_rms=2e-6, seed=3, freeze_start=0.5, freeze_duration=0.25))
    s.reset(1e-3, 0.0)
    assert s.x_out == 1e-3
    xs = []
    h = 2e-4
    t1 = (np.arange(4000) + 1) * h
    for k in range(4000):
        s.step(1e-3, k * h, h)
        xs.append(s.x_out)
    xs = np.array(xs)
    live = xs[t1 < 0.5 - h / 2]
    assert np.std(live) == pytest.approx(2e-6, rel=0.1) and np.mean(live) == pytest.approx(1e-3, abs=2e-7)
    frozen = xs[(t1 >= 0.5 + h / 2) & (t1 < 0.75 - h / 2)]
    assert len(frozen) > 1000
    assert np.ptp(frozen) == 0.0                          # held while frozen
    assert np.ptp(xs[-100:]) > 0                          # and live again after
    twin = PositionSensor(SensorParams(noise_rms=2e-6, seed=3))
    twin.step(1e-3, 0.0, h)
    assert twin.x_out == xs[0]
    quiet = PositionSensor()
    quiet.step(2e-3, 0.0, 1e-4)
    assert quiet.x_out == 2e-3


# -- right-hand sides against the exact steps --------------------------------------------------
def test_right_hand_sides_are_the_stepped_dynamics():
    h = 1e-9
    sv = ServoValve()
    sv.reset(30e-6, 1.0)
    sv.x, sv.v = 2.9e-5, 0.02
    x0, v0 = sv.x, sv.v
    dx, dv = sv.rhs(x0, v0, 31e-6, 1.5)
    sv.step(31e-6, 1.5, h)
    assert ((sv.x - x0) / h, (sv.v - v0) / h) == pytest.approx((dx, dv), rel=1e-4)

    hy = HydraulicPlant(HydraulicParams(F_gas_peak=0.0))
    hy.reset(0.35e-3)
    hy.seated, hy.x_v, hy.v, hy.pressure = False, 1e-3, 1.0, 30e5
    s0 = (hy.pressure, hy.v, hy.x_v)
    d = hy.rhs(hy.pressure, hy.v, hy.x_v, 0.35e-3, 0.0, 0.0)
    hy.step(0.35e-3, 0.0, h)
    assert tuple((b - a) / h for a, b in zip(s0, (hy.pressure, hy.v, hy.x_v))) == pytest.approx(tuple(d), rel=1e-4)

    pz = PiezoElectrical()
    pz.reset(60.0)
    V_a0, V_z0 = pz.V_a, pz.V_z
    dVa, dVz = pz.rhs(V_a0, V_z0, 90.0)
    h = 1e-12                                       # the I-layer's conducting region is stiff
    pz.step(90.0, pz.F_prev, h)
    assert ((pz.V_a - V_a0) / h, (pz.V_z - V_z0) / h) == pytest.approx((dVa, dVz), rel=1e-3)


def test_servo_natural_frequency_is_2_58_khz():
    wn, zeta = ServoValve().natural_frequency()
    p = ServoValveParams()
    assert wn / (2 * math.pi) == pytest.approx(2580.0, rel=0.01)
    assert wn == pytest.approx(math.sqrt(p.c_n / p.a_n)) and zeta == pytest.approx(p.b_n / (2 * math.sqrt(p.a_n * p.c_n)))


# -- gas force, lift profile, records ----------------------------------------------------------
def test_gas_force_scalar_and_array_agree():
    xs = np.array([-1e-3, 0.0, 0.5e-3, 1e-3, 8e-3])
    want = [700.0, 700.0, 700.0 * math.exp(-0.5), 700.0 * math.exp(-1.0), 700.0 * math.exp(-8.0)]
    assert gas_force_array(700.0, 1e-3, xs) == pytest.approx(want, rel=1e-12)
    assert [gas_force(700.0, 1e-3, x) for x in xs] == pytest.approx(want, rel=1e-12)


def test_lift_profile_crank_angle_and_timing():
    lp = LiftProfile(LiftProfileParams(rpm=6000.0))
    assert lp.cycle_time == pytest.approx(0.02)
    assert lp.crank_angle(0.01) == pytest.approx(360.0)
    assert lp.crank_angle(0.025) == pytest.approx(180.0)
    p = LiftProfileParams(rpm=6000.0)
    assert lp.event_start == pytest.approx(p.opening_angle / 36000.0)
    x, v, a, j, crank = lp.evaluate(lp.event_start + lp.T / 2)
    assert x == pytest.approx(p.lift) and v == pytest.approx(0.0, abs=1e-9)


def test_hold_point_by_hand():
    """x_SK = 0.33 mm - 7.5 um; x_p = x_SK / 10; dx_p = c_n x_p / K_x with c_n = 5.1e7 + 1e6 +
    2e4 * 10^2 = 5.4e7 N/m; V_in = dx_p / D_x + V_h; the force in the stack
    F_z = K_x (dx_p - x_p); the flow force F_sk = -K_ff (x_SK - x_null) (p_S + p) at the seated
    pressure p = V_H K_q (x_SK - x_null) (closing side: the opening to tank)."""
    h = hold_point()
    x_sk = 0.33e-3 - 7.5e-6
    dx_p = 5.4e7 * x_sk / 10 / 5.1e7
    assert h["x_sk"] == pytest.approx(x_sk, rel=1e-12) and h["x_p"] == pytest.approx(x_sk / 10, rel=1e-12)
    assert h["dx_p"] == pytest.approx(dx_p, rel=1e-12)
    assert h["V_in"] == pytest.approx(dx_p / (70e-6 / 150.0) + 10.0, rel=1e-12)
    assert h["F_z"] == pytest.approx(5.1e7 * (dx_p - x_sk / 10), rel=1e-9)
    hp = HydraulicParams()
    p = hp.V_H * hp.K_q * (x_sk - hp.x_sk_null)
    assert h["F_sk"] == pytest.approx(-hp.K_flow_force * (x_sk - hp.x_sk_null) * (hp.p_S + p), rel=1e-9)
    assert hold_point(hold_opening=0.0)["x_sk"] == pytest.approx(0.33e-3)
    from camless_fmu.fmi.specs.controllers import X_P_REST
    assert X_P_REST == pytest.approx(h["x_p"], rel=1e-12)       # the controller FMU's start of x_p


def test_records_describe_their_fields_and_take_overrides():
    rows = {r["name"]: r for r in describe(HydraulicParams)}
    assert rows["p_S"] == dict(name="p_S", default=200e5, unit="Pa", min=0, max=1e9, description="supply pressure",
                               source="estimate", kind="real")
    assert rows["gas_seed"]["kind"] == "int" and rows["F_gas_peak"]["source"] == "paper"
    hp = with_overrides(HydraulicParams(), {"p_S": 150e5})
    assert hp.p_S == 150e5 and hp.C_d == HydraulicParams().C_d
    with pytest.raises(ParameterError, match="unknown parameter.*nope.*known:"):
        with_overrides(HydraulicParams(), {"nope": 1.0})
    # an open lower bound refuses the bound itself, a closed one takes it
    with pytest.raises(ParameterError, match=r"C_z = 0.*\(0, "):
        PiezoElectricalParams(C_z=0.0)
    assert HydraulicParams(F_gas_peak=0.0).F_gas_peak == 0.0
    with pytest.raises(ParameterError, match=r"F_gas_peak = -1.*\[0, 100000\]"):
        HydraulicParams(F_gas_peak=-1.0)
    with pytest.raises(ParameterError, match="must be an integer"):
        HydraulicParams(gas_seed=1.5)
    assert HydraulicParams(gas_seed=3.0).gas_seed == 3


def test_a_saved_controller_state_is_a_snapshot():
    """Saved, then driven on (the histories, the delay bank and the parallel model matter): the
    saved state does not move, and two restores from it continue alike."""
    import copy

    def drive(c, k0, n):
        out = []
        prof = LiftProfile(LiftProfileParams())
        for k in range(k0, k0 + n):
            t = k * TS
            x, v, a, _, _ = prof.evaluate(t)
            out.append(c.sample(x, v, a, 0.99 * x, 0.99 * v, 32e-6 + 1e-7 * (k % 7), 1e-4))
        return out

    for make in (CascadeController, PIDCascadeController):
        a = make()
        drive(a, 0, 180)
        saved = a.get_state()
        frozen = copy.deepcopy(saved)
        ahead = drive(a, 180, 200)
        assert saved == frozen
        b, c = make(), make()
        b.set_state(saved)
        assert drive(b, 180, 200) == ahead
        c.set_state(saved)
        assert drive(c, 180, 200) == ahead


def test_preisach_state_round_trip():
    p = PiezoElectricalParams(hysteresis_model=1)
    a = PiezoElectrical(p)
    a.reset(20.0)
    for k in range(300):
        a.step(20.0 + 100.0 * abs(math.sin(k / 40.0)), 0.0, TS)
    saved = a.get_state()
    ahead = []
    for k in range(200):
        a.step(60.0 + 50.0 * math.sin(k / 13.0), 0.0, TS)
        ahead.append((a.dx_p, a.V_z))
    b = PiezoElectrical(p)
    b.set_state(saved)
    assert [(b.step(60.0 + 50.0 * math.sin(k / 13.0), 0.0, TS), (b.dx_p, b.V_z))[1] for k in range(200)] == ahead


def test_sensor_reading_is_the_truth_plus_the_seeded_draw():
    s = PositionSensor(SensorParams(noise_rms=3e-6, seed=11, freeze_start=0.001, freeze_duration=0.001))
    assert s.x_out == 0.0
    ref = np.random.Generator(np.random.PCG64(11))
    h = 1e-4
    for k in range(30):
        t = k * h
        s.step(1e-3 + k * 1e-6, t, h)
        t1 = t + h
        if 0.001 <= t1 + 1e-15 and t1 < 0.002 - 1e-15:
            continue
        assert s.x_out == 1e-3 + k * 1e-6 + float(ref.normal(0.0, 3e-6)), k
    frozen = PositionSensor(SensorParams(noise_rms=0.0, freeze_start=0.001, freeze_duration=0.001))
    frozen.reset(5e-3, 0.0)
    frozen.step(7e-3, 0.0009, 0.0001)          # the step that ends at the freeze start: frozen
    assert frozen.x_out == 5e-3
    frozen.step(7e-3, 0.0019, 0.0001)          # the step that ends at its end: live again
    assert frozen.x_out == 7e-3
    twin = PositionSensor()
    twin.set_state({"x_out": 4e-3, "rng": twin.rng.bit_generator.state})
    assert twin.x_out == 4e-3 and isinstance(twin.x_out, float)


def test_hydraulic_state_carries_seat_and_gas():
    hy = HydraulicPlant()
    st = hy.get_state()
    assert st["seated"] is True and st["gas_armed"] is True and st["landings"] == 0
    hy.step(0.4e-3, 0.0, 2e-3)                 # lifts off
    st = hy.get_state()
    assert st["seated"] is False and st["x_v"] > 0
    twin = HydraulicPlant()
    twin.set_state(st)
    assert (twin.seated, twin.x_v, twin.pressure) == (False, st["x_v"], st["pressure"])


@pytest.mark.parametrize("F_ext", [0.0, 150.0, -150.0])
def test_lift_off_inside_a_step_by_hand(F_ext):
    """Seated, the pressure rises as p_inf + (p0 - p_inf) e^(-t/T_H); the valve leaves the seat
    when A_AK p + F_ext reaches the gas force, at t_c = -T_H ln((p_lift - p_inf)/(p0 - p_inf)),
    and flies freely for the rest of the step."""
    p = HydraulicParams()
    hy = HydraulicPlant(p)
    hy.reset(p.x_sk_null - 7.5e-6)                  # held shut: the hold pressure
    p0 = hy.pressure
    x_sk = p.x_sk_null + 40e-6
    p_inf = p.V_H * p.K_q * 40e-6
    p_lift = (p.F_gas_peak - F_ext) / p.A_AK
    t_c = -p.T_H * math.log((p_lift - p_inf) / (p0 - p_inf))
    h = 1.5 * t_c
    hy.step(x_sk, F_ext, h)
    assert not hy.seated and hy.x_v > 0.0
    free = HydraulicPlant(p)
    free.seated, free.x_v, free.v, free.pressure = False, 0.0, 0.0, p_lift
    free.step(x_sk, F_ext, h - t_c)
    assert (hy.x_v, hy.v, hy.pressure) == pytest.approx((free.x_v, free.v, free.pressure), rel=1e-6)
    # and a step that ends before t_c stays seated at the rising pressure
    hy2 = HydraulicPlant(p)
    hy2.reset(p.x_sk_null - 7.5e-6)
    hy2.step(x_sk, F_ext, 0.5 * t_c)
    assert hy2.seated and hy2.pressure == pytest.approx(p_inf + (p0 - p_inf) * math.exp(-0.5 * t_c / p.T_H), rel=1e-12)


def test_a_pressure_already_above_the_load_lifts_at_once():
    p = HydraulicParams(F_gas_peak=0.0)
    hy = HydraulicPlant(p)
    hy.reset(p.x_sk_null)
    hy.pressure = 1e5                               # 11 N against no load
    hy.step(p.x_sk_null, 0.0, TS)
    assert not hy.seated and hy.v > 0.0
    hy = HydraulicPlant(p)
    hy.reset(p.x_sk_null)
    hy.pressure = 0.0                               # exactly balanced: stays
    hy.step(p.x_sk_null, 0.0, TS)
    assert hy.seated


def test_lift_profile_derivatives_are_consistent():
    lp = LiftProfile(LiftProfileParams())
    t0, T = lp.event_start, lp.T
    for frac in (0.1, 0.25, 0.4, 0.6, 0.9):
        t = t0 + frac * T
        d = 1e-8
        x, v, a, j, _ = lp.evaluate(t)
        xp, vp, ap, _, _ = lp.evaluate(t + d)
        xm, vm, am, _, _ = lp.evaluate(t - d)
        assert v == pytest.approx((xp - xm) / (2 * d), rel=1e-5, abs=1e-9)
        assert a == pytest.approx((vp - vm) / (2 * d), rel=1e-5, abs=1e-6)
        assert j == pytest.approx((ap - am) / (2 * d), rel=1e-4, abs=1e-2)
    u = 4 * 0.25 * 0.75
    assert lp.evaluate(t0 + 0.25 * T)[0] == pytest.approx(8e-3 * u ** 3, rel=1e-12)
    assert lp.evaluate(t0 - 1e-5)[:4] == (0.0, 0.0, 0.0, 0.0)
    assert lp.evaluate(t0 + 1.01 * T)[:4] == (0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("A", [
    [[-3.0e3, -1.0e3], [-2.0e3, -2.5e3]],        # real distinct eigenvalues (the piezo's RC network)
    [[0.0, 1.0], [-4.0e8, -2.0e3]],              # complex eigenvalues (the servo mechanics)
    [[-1.0e3, 1.0], [0.0, -1.0e3]],              # defective (one eigenvalue twice): expm
    [[-5.0, -2.0, 0.0], [1.0, -3.0, 0.0], [0.0, 1.0, 0.0]],   # three states with an integrator
])
def test_first_component_is_the_first_state_of_the_one_off_step(A):
    """What the event location evaluates, ``first_component(x, w)(t)``, is
    ``step_uncached(x, w, t)[0]`` to the bit, on every path of AffineFlow."""
    from camless_fmu.physics.linear import AffineFlow

    f = AffineFlow(A)
    n = len(A)
    x, w = tuple(0.3 * (i + 1) for i in range(n)), tuple(7.0 - 2.0 * i for i in range(n))
    at = f.first_component(x, w)
    for t in (1e-9, 3.7e-6, 2e-5, 1e-3):
        assert at(t) == f.step_uncached(x, w, t)[0], t
    # the event function of the same crossing: that value minus the bound, the start's own
    # first state at t = 0 (not the formula's)
    from camless_fmu.physics.linear import Scalar, bisect_event

    g = f.crossing(x, w, 0.25)
    value = g.value if isinstance(g, Scalar) else g
    for t in (1e-9, 3.7e-6, 2e-5, 1e-3):
        assert value(t) == at(t) - 0.25, t
    assert value(0.0) == x[0] - 0.25 and value(-1.0) == x[0] - 0.25
    # located by the regula falsi where the first state crosses the bound
    bound = 0.5 * (x[0] + f.step_uncached(x, w, 1e-4)[0])
    t_c = bisect_event(f.crossing(x, w, bound), 0.0, 1e-4, tol=1e-13)
    assert abs(f.step_uncached(x, w, t_c)[0] - bound) <= 1e-9 * (1 + abs(bound))


@pytest.mark.parametrize("names", ["piezo", "servo", "hydraulic", "lift", "model", "controller", "pid"])
def test_a_view_holds_every_field_and_derived_quantity_of_its_record(names):
    """The cores read their parameters from a view: it must have every field and every
    property of the record, with the record's values (and keep the record)."""
    import dataclasses

    from camless_fmu.physics.params import control, plant, views

    view, record = {"piezo": (views.PiezoView, plant.PiezoElectricalParams(C_z=9e-6)),
                    "servo": (views.ServoView, plant.ServoValveParams(W=3.5)),
                    "hydraulic": (views.HydraulicView, plant.HydraulicParams(C_d=0.6)),
                    "lift": (views.LiftView, plant.LiftProfileParams(rpm=7000.0)),
                    "model": (views.ModelView, control.ControllerModel(K_q=2.0)),
                    "controller": (views.ControllerParamsView, control.ControllerParams(eta_inner=5e3)),
                    "pid": (views.PIDParamsView, control.PIDParams(kp_inner=2e5))}[names]
    props = sorted(k for k, v in vars(type(record)).items() if isinstance(v, property))
    expected = [f.name for f in dataclasses.fields(record)] + props
    assert list(view.NAMES) == expected
    v = view(record)
    for name in expected:
        assert getattr(v, name) == getattr(record, name), name
    assert v.record is record and repr(record) in repr(v)
    if names in ("controller", "pid"):   # the fields both laws have, in the controller's order
        other = control.PIDParams if names == "controller" else control.ControllerParams
        shared = [n for n in expected if n in {f.name for f in dataclasses.fields(other)}]
        assert list(views.StageView.NAMES) == [n for n in views.view_names(control.ControllerParams)
                                               if n in views.view_names(control.PIDParams)]
        assert set(shared) <= set(views.StageView.NAMES)


def test_every_kind_of_field_is_checked_at_construction():
    """The range check of a record (``params.base``), field kind by kind: a whole float is an
    integer, anything else not; a Boolean is 0, 1, True or False; a real is a finite number within
    its range, the lower end open or closed as declared; each refusal names the record, the field
    and the value."""
    from dataclasses import dataclass

    from camless_fmu.physics.params.base import P, P_default, _Checked

    @dataclass(frozen=True)
    class Rec(_Checked):
        n: int = P(2, "", 1, 5, "a count", kind="int")
        b: bool = P(False, "", 0, 1, "a switch", kind="bool")
        x: float = P(1.0, "m", 0, 2, "a length", "paper", lo_open=True)
        y: float = P(0.5, "s", -1, 1, "a time")

    @dataclass(frozen=True)
    class Other(Rec):
        y: float = P_default(Rec, "y", -0.5)

    r = Rec(n=4.0, b=1, x=2.0, y=-1.0)
    assert (r.n, type(r.n), r.b, type(r.b), r.x, r.y) == (4, int, True, bool, 2.0, -1.0)
    assert Rec(n=1, y=1).n == 1 and Rec(b=0).b is False and Rec(b=True).b is True
    for kw, message in (({"n": 2.5}, "Rec.n = 2.5: must be an integer"), ({"n": True}, "Rec.n = True: must be an integer"),
                        ({"n": "3"}, "Rec.n = '3': must be an integer"), ({"b": 2}, "Rec.b = 2: must be a boolean"),
                        ({"x": "a"}, "Rec.x = 'a': not a number"), ({"x": None}, "Rec.x = None: not a number"),
                        ({"x": math.nan}, "Rec.x = nan: must be finite"), ({"y": -math.inf}, "Rec.y = -inf: must be finite"),
                        ({"x": 0.0}, "Rec.x = 0.0 m: outside the valid range (0, 2]"),
                        ({"x": 2.0000001}, "Rec.x = 2.0000001 m: outside the valid range (0, 2]"),
                        ({"y": -1.0000001}, "Rec.y = -1.0000001 s: outside the valid range [-1, 1]"),
                        ({"n": 0}, "Rec.n = 0 : outside the valid range [1, 5]"), ({"n": 6}, "Rec.n = 6 : outside")):
        with pytest.raises(ParameterError) as e:
            Rec(**kw)
        assert str(e.value).startswith(message), (kw, str(e.value))
    assert Rec(x=1e-300).x == 1e-300 and Rec(y=-1.0).y == -1.0
    rows = describe(Rec)
    assert [r["name"] for r in rows] == ["n", "b", "x", "y"]
    assert rows[2] == dict(name="x", default=1.0, unit="m", min=0, max=2, description="a length", source="paper",
                           kind="real")
    assert rows[0]["kind"] == "int" and rows[1]["kind"] == "bool" and rows[3]["source"] == "estimate"
    o = Other()
    assert o.y == -0.5 and describe(Other)[3] == dict(rows[3], default=-0.5)
    with pytest.raises(ParameterError, match=r"Other.y = 2 s: outside the valid range \[-1, 1\]"):
        Other(y=2)
    changed = with_overrides(r, {"y": 0.25, "n": 3})
    assert (changed.y, changed.n, changed.x, r.y) == (0.25, 3, 2.0, -1.0)
    with pytest.raises(ParameterError, match=r"^Rec: unknown parameter\(s\) u, z; known: b, n, x, y$"):
        with_overrides(r, {"z": 1, "u": 2})


def test_the_controllers_model_of_a_plant_takes_each_value_from_the_plant():
    """``ControllerModel.from_plant``: every field from the plant records it names (a plant whose
    every parameter differs from the nominal one), and the nominal plant gives the default model;
    a drive whose upper limit is not above its lower one is refused."""
    from dataclasses import fields

    from camless_fmu.physics.params import ControllerParams, PIDParams

    pz = PiezoElectricalParams(D_x=0.9 * PiezoElectricalParams().D_x, V_h=7.0)
    sv = ServoValveParams(M_p=0.02, K_x=4e7, K=2e6, D=30.0, W=8.0, M_SK=3e-3, K_SK=3e4, D_SK=12.0, D_oil=40.0)
    hy = HydraulicParams(m_v=0.07, T_M=1.5e-3, V_chamber=2.5e-6, bulk_modulus=1.2e9, G_p=6e-12, A_AK=1.2e-4, K2Lidx=2e-7,
                         p_S=180e5, C_d=0.55, x_sk_null=0.3e-3, F_gas_peak=650.0, x_gas=1.2e-3)
    m = ControllerModel.from_plant(pz, sv, hy)
    want = dict(a_n=sv.a_n, b_n=sv.b_n, c_n=sv.c_n, K_x=sv.K_x, W=sv.W, b_hyst=pz.D_x, a_hyst=pz.D_x * pz.V_h,
                T_H=hy.T_H, T_M=hy.T_M, V_H=hy.V_H, V_M=hy.V_M, A_AK=hy.A_AK, K2Lidx=hy.K2Lidx, K_q=hy.K_q,
                x_sk_null=hy.x_sk_null, F_gas_peak=hy.F_gas_peak, x_gas=hy.x_gas, p_S=hy.p_S)
    assert {f.name for f in fields(ControllerModel)} == set(want)
    for name, value in want.items():
        assert getattr(m, name) == value, name
        assert getattr(m, name) != getattr(ControllerModel(), name), name
    nominal = ControllerModel.from_plant(PiezoElectricalParams(), ServoValveParams(), HydraulicParams())
    assert nominal == ControllerModel()
    assert m.c_m == 1.0 + m.V_H * m.V_M * m.A_AK * (m.A_AK + m.K2Lidx) and m.d_m == m.V_H * m.V_M * m.A_AK
    for rec in (ControllerParams, PIDParams):
        with pytest.raises(ParameterError, match=rf"{rec.__name__}: V_max = 100.0 V must exceed V_min = 100.0 V"):
            rec(V_min=100.0, V_max=100.0)
        assert rec(V_min=99.0, V_max=100.0).V_max == 100.0


def test_the_velocity_law_of_62_as_written():
    """Eq. (62) with the signs corrected, the paper's outer law (``paper_law``, or the velocity
    surface ``outer_surface = 0``): s_o = lambda e_v + e_a and, with the reference's velocity
    differenced, Q = (a_m (j_ref + lambda (dv_ref - a) + eta* s_o) + c_m v + b_m a) / d_m."""
    from camless_fmu.physics.params import ControllerParams
    from camless_fmu.physics.phases import SampleData

    for method in (0, 1):
        p = ControllerParams(paper_law=True, method=method)
        c = CascadeController(p)
        m, Ts, lam = c.m, p.Ts, p.lambda_outer
        eta = p.eta_outer / (1.0 + p.eta_outer * Ts) if method == 0 else p.eta_outer
        a_m, b_m = m.T_H * m.T_M, m.T_H + m.T_M
        s = SampleData()
        s.j_ref, s.v_v, s.a_v = 40.0, 1.5, 300.0
        v_prev = None
        for v_ref, e_v, e_a in ((1.0, 0.02, -3.0), (1.2, -0.01, 5.0), (0.9, 0.03, 1.0)):
            s.v_ref = v_ref
            Q, s_o = c._velocity_law(e_v, e_a, s)
            dv = 0.0 if v_prev is None else (v_ref - v_prev) / Ts
            assert s_o == pytest.approx(lam * e_v + e_a, rel=1e-12)
            want = (a_m * (s.j_ref + lam * (dv - s.a_v) + eta * s_o) + m.c_m * s.v_v + b_m * s.a_v) / m.d_m
            assert Q == pytest.approx(want, rel=1e-12)
            v_prev = v_ref


def test_the_papers_branch_rule_and_the_learnings_delay():
    """The paper's branch rule (``branch_from_play = false``): q = 1 while the piezo position
    reference rises, q = 2 while it falls, kept while it stands. The learning's lead grows by the
    valve's measured delay, rounded, only where the inner loop is two samples late or more."""
    from camless_fmu.physics.params import ControllerParams

    c = CascadeController(ControllerParams(branch_from_play=False))
    c.holding, c.q = False, 2
    seen = []
    for x in (1e-5, 1e-5, 2e-5, 3e-5, 3e-5, 2.5e-5, 2.5e-5, 2.6e-5):
        c.x_p_ref = x
        c._branch(0.0)
        seen.append(c.q)
    assert seen == [2, 2, 1, 1, 1, 2, 2, 1]
    for n_p, n_v, want in ((0, 0.5, 0), (1, 1.5, 0), (2, 3.0, 3), (2, 2.5, 3), (3, 3.4, 3), (3, 3.6, 4)):
        c.timing.n_p, c.timing.n_v = n_p, n_v
        assert c._learn_delay() == want, (n_p, n_v)


def test_the_error_models_step_by_step_and_the_coupling_refused():
    """(39) and (40)-(41) against a loop written out, with a cancellation error that varies from
    sample to sample (Forward Euler passes Delta(k-1), Backward Euler Delta(k)) and a start other
    than 0; another method is refused by name. A stack whose coupling k^2 reaches 1 is refused,
    just below 1 taken."""
    from camless_fmu.physics.error_models import error_recursion

    Ts, eta, e0 = 20e-6, 3e4, 0.2
    delta = [math.sin(0.3 * k) + 0.1 * k for k in range(40)]
    fe, be = [e0], [e0]
    for k in range(1, 40):
        fe.append((1.0 - Ts * eta) * fe[-1] + Ts * delta[k - 1])
        be.append((be[-1] + Ts * delta[k]) / (1.0 + Ts * eta))
    assert error_recursion("forward", eta, Ts, delta, e0) == pytest.approx(fe, rel=1e-13, abs=0)
    assert error_recursion("backward", eta, Ts, delta, e0) == pytest.approx(be, rel=1e-13, abs=0)
    assert error_recursion("backward", eta, Ts, [1.0]) == [0.0]
    with pytest.raises(ValueError, match="method must be 'forward' or 'backward', not 'midpoint'"):
        error_recursion("midpoint", eta, Ts, delta)
    p = PiezoElectricalParams()
    k1 = p.C_z / (p.D_x * p.K_x)                     # the D_y at which k^2 = 1
    assert PiezoElectricalParams(D_y=0.999 * k1).coupling_k2 == pytest.approx(0.999)
    for D_y in (k1, 1.5 * k1):
        with pytest.raises(ParameterError, match=r"^PiezoElectricalParams: coupling k\^2 = D_x D_y K_x / C_z = "
                                                 r"1(\.5)? >= 1; the back charge would make the clamped capacitance"):
            PiezoElectricalParams(D_y=D_y)
