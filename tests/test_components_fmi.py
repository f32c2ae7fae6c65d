"""Component tests through the FMI interface (fmpy), against known answers."""

import math

import fmpy
import fmpy.validation
import numpy as np
import pytest
from scipy import signal

from camless_fmu.fmi.registry import SPECS
from camless_fmu.physics.piezo import PreisachOperator
from camless_fmu.physics.rest import hold_point
from camless_fmu.physics.params import HydraulicParams, LiftProfileParams, PiezoElectricalParams, ServoValveParams

NAMES = ["PiezoElectrical", "MechanicalServoValve", "HydraulicValvePlant", "ValveLiftProfile",
         "CascadeController", "PIDCascadeController"]


@pytest.mark.parametrize("name", NAMES)
def test_fmu_validates_and_runs_alone(fmu, name):
    assert fmpy.validation.validate_fmu(fmu(name)) == []
    md = fmpy.read_model_description(fmu(name))
    assert float(md.defaultExperiment.stepSize) == 20e-6
    declared = {v["name"]: v["unit"] for v in SPECS[name].variables()}
    for v in md.modelVariables:
        assert v.description, v.name
        # every dimensional quantity carries its unit (dimensionless ones have none)
        assert (v.unit or "") == declared[v.name], v.name
        if v.type == "Real" and v.causality == "parameter":
            assert v.min is not None and v.max is not None, v.name
    reals = [v["unit"] for v in SPECS[name].variables() if v["kind"] == "real"]
    assert sum(1 for u in reals if u) > 0.7 * len(reals)
    res = fmpy.simulate_fmu(fmu(name), stop_time=2e-3, output_interval=20e-6)
    assert len(res) == 101
    for col in res.dtype.names:
        assert np.all(np.isfinite(res[col].astype(float))), col


@pytest.mark.parametrize("name", NAMES)
def test_model_structure_is_complete(fmu, name):
    md = fmpy.read_model_description(fmu(name))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    # outputs are computed by doStep: no direct feedthrough while stepping
    assert all(u.dependencies == [] for u in md.outputs)
    assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in outputs}


def test_piezo_step_response_is_the_series_rc_solution(fmu, runner):
    # V_h large and a small step: the I-layer stays below V_h (R_a high), so the circuit is
    # R_0 in series with C_a and C_z: V_z = V C_s/C_z (1 - exp(-t/(R_0 C_s))).
    p = PiezoElectricalParams(V_h=50.0, R_0=2.0, R_a_high=1e12)
    r = runner(fmu("PiezoElectrical"), dict(V_h=p.V_h, R_0=p.R_0, R_a_high=p.R_a_high))
    r.set(V_in=0.0)          # uncharged at V_in = 0 (the default start is the hold voltage)
    r.init_done()
    V, h = 10.0, 20e-6
    C_s = p.C_a * p.C_z / (p.C_a + p.C_z)
    tau = p.R_0 * C_s
    r.set(V_in=V)
    for k in range(1, 51):
        r.step(h)
        t = k * h
        V_z, i = r.get("V_z", "i")
        assert V_z == pytest.approx(V * C_s / p.C_z * (1 - math.exp(-t / tau)), rel=1e-5, abs=1e-9)
        assert i == pytest.approx(V / p.R_0 * math.exp(-t / tau), rel=1e-4, abs=1e-9)


def _loop_width(x, V, level):
    """Horizontal width (in stroke) of a loop at V = level between rising and falling branches."""
    dV = np.diff(V)
    up = np.interp(level, V[1:][dV > 0], x[1:][dV > 0])
    down_V, down_x = V[1:][dV < 0][::-1], x[1:][dV < 0][::-1]
    down = np.interp(level, down_V, down_x)
    return down - up


@pytest.mark.parametrize("model", [0, 1])
def test_hysteresis_loop_width(fmu, runner, model):
    p = PiezoElectricalParams()
    r = runner(fmu("PiezoElectrical"), dict(hysteresis_model=model))
    r.init_done()
    h, n = 20e-6, 1000                       # one 20 ms triangle 0 -> 150 -> 0 V (quasi-static)
    V_in = np.concatenate([np.linspace(0, 150, n // 2), np.linspace(150, 0, n // 2)])
    xs = []
    for v in V_in:
        r.set(V_in=v)
        r.step(h)
        xs.append(r.get("dx_p"))
    width = _loop_width(np.array(xs), V_in, 75.0)
    if model == 0:
        # sandwich model: V_a clamps at +-V_h, so the branches are D_x V_h either side
        assert width == pytest.approx(2 * p.D_x * p.V_h, rel=0.05)
    else:
        # the Preisach operator applied to the input itself, quasi-statically (R_0 C_z = 2.5 us
        # settles within each step, so V_z crosses every relay's threshold in the sample V_in
        # does): measured equal to the bit
        P = PreisachOperator(p.V_max, 2.0 * p.V_h, p.preisach_cells)
        static = _loop_width(np.array([p.D_x * P(v) for v in V_in]), V_in, 75.0)
        assert width == pytest.approx(static, rel=1e-12)
    assert max(xs) == pytest.approx(p.D_x * (150 - (p.V_h if model == 0 else 0)), rel=0.03)


def test_servo_step_response_and_eigenfrequency(fmu, runner):
    p = ServoValveParams()
    r = runner(fmu("MechanicalServoValve"))
    r.set(dx_p=0.0, F_sk=0.0)    # at rest at zero stroke, no flow force (the default start is the hold point)
    r.init_done()
    d = 30e-6
    wn = math.sqrt(p.c_n / p.a_n)
    zeta = p.b_n / (2 * math.sqrt(p.a_n * p.c_n))
    wd = wn * math.sqrt(1 - zeta ** 2)
    x_ss = p.K_x * d / p.c_n
    r.set(dx_p=d)
    h = 5e-6
    for k in range(1, 201):
        r.step(h)
        t = k * h
        exact = x_ss * (1 - math.exp(-zeta * wn * t) * (math.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * math.sin(wd * t)))
        x, x_sk, F_z = r.get("x_p", "x_sk", "F_z")
        assert x == pytest.approx(exact, abs=1e-9 * x_ss + 1e-15)
        assert x_sk == pytest.approx(p.W * x)
        assert F_z == pytest.approx(p.K_x * (d - x))
    assert wn / (2 * math.pi) == pytest.approx(2583, rel=0.01)   # documented eigenfrequency


def test_hydraulic_step_response_is_transfer_function_49(fmu, runner):
    p = HydraulicParams()
    r = runner(fmu("HydraulicValvePlant"), dict(F_gas_peak=0.0))
    r.set(x_sk=p.x_sk_null)
    r.init_done()
    dx = 0.05e-3
    Q = p.K_q * dx
    a_m, b_m, c_m, d_m = p.transfer_coefficients()
    h = 20e-6
    t = np.arange(1, 151) * h
    _, v_exact = signal.step(signal.TransferFunction([d_m], [a_m, b_m, c_m]), T=np.concatenate([[0], t]))
    r.set(x_sk=p.x_sk_null + dx)
    vs, xs = [], []
    for _ in t:
        r.step(h)
        vs.append(r.get("v_v"))
        xs.append(r.get("x_v"))
    np.testing.assert_allclose(vs, Q * v_exact[1:], rtol=0, atol=1e-6 * Q * v_exact.max())
    _, x_exact = signal.step(signal.TransferFunction([d_m], [a_m, b_m, c_m, 0.0]), T=np.concatenate([[0], t]))
    np.testing.assert_allclose(xs, Q * x_exact[1:], rtol=0, atol=1e-6 * Q * x_exact.max())
    assert r.get("Q_th") == pytest.approx(Q)


def test_seat_contact_and_seating_velocity(fmu, runner):
    p = HydraulicParams()
    r = runner(fmu("HydraulicValvePlant"), dict(F_gas_peak=0.0))
    r.set(x_sk=p.x_sk_null)
    r.init_done()
    r.set(x_sk=p.x_sk_null + 0.05e-3)
    h = 20e-6
    for _ in range(50):
        r.step(h)
    r.set(x_sk=p.x_sk_null - 0.05e-3)      # close: the valve comes back and lands
    xs, vs = [], []
    for _ in range(300):
        r.step(h)
        xs.append(r.get("x_v"))
        vs.append(r.get("v_v"))
    assert min(xs) >= 0.0
    assert r.get("seated") == 1.0 and xs[-1] == 0.0 and vs[-1] == 0.0
    k = next(i for i, x in enumerate(xs) if x == 0.0)
    v_seat = r.get("v_seat")
    # the landing speed lies between the speeds of the two samples around the impact
    assert 0.0 < v_seat
    assert min(abs(vs[k - 1]), abs(vs[k - 2])) * 0.9 <= v_seat <= max(abs(vs[k - 1]), abs(vs[k - 2])) * 1.5


def test_gas_force_acts_while_opening_only(fmu, runner):
    p = HydraulicParams()
    r = runner(fmu("HydraulicValvePlant"))
    r.set(x_sk=p.x_sk_null)
    r.init_done()
    assert r.get("F_gas") == pytest.approx(700.0)
    r.set(x_sk=p.x_sk_null + 0.15e-3)
    h, rows = 20e-6, []
    for k in range(400):
        if k == 200:
            r.set(x_sk=p.x_sk_null - 0.15e-3)
        r.step(h)
        rows.append(r.get("x_v", "v_v", "F_gas"))
    rows = np.array(rows)
    opening = (rows[:, 1] > 0) & (rows[:, 0] > 0)
    assert opening.any()
    np.testing.assert_allclose(rows[opening, 2], 700 * np.exp(-rows[opening, 0] / p.x_gas), rtol=0.05)
    first_close = np.argmax(rows[:, 1] < 0)
    closing = np.arange(len(rows)) > first_close
    lifted = rows[:, 0] > 0
    assert np.all(rows[closing & lifted, 2] == 0.0)


def test_lift_profile(fmu, runner):
    p = LiftProfileParams()
    r = runner(fmu("ValveLiftProfile"))
    r.init_done()
    h = 5e-6
    T = 720 / (6 * p.rpm)
    n = int(round(2 * T / h))
    rows = []
    for _ in range(n):
        r.step(h)
        rows.append(r.get("x_v_ref", "v_v_ref", "a_v_ref", "crank_angle"))
    rows = np.array(rows)
    t = (np.arange(n) + 1) * h
    assert rows[:, 0].max() == pytest.approx(p.lift, rel=1e-5)
    open_t = t[rows[:, 0] > 0]
    dur = (open_t[(open_t < T)].max() - open_t[(open_t < T)].min())
    assert dur == pytest.approx(p.duration / (6 * p.rpm), abs=2 * h)
    assert open_t.min() == pytest.approx(p.opening_angle / (6 * p.rpm), abs=2 * h)
    # continuity: velocity and acceleration change by O(h) between samples everywhere
    assert np.max(np.abs(np.diff(rows[:, 1]))) < 2 * h * np.max(np.abs(rows[:, 2]))
    assert np.max(np.abs(np.diff(rows[:, 2]))) < 0.02 * np.max(np.abs(rows[:, 2]))
    # repeats every 720 degrees
    half = n // 2
    np.testing.assert_allclose(rows[:half, 0], rows[half:2 * half, 0], atol=1e-12)
    assert rows[:, 3].max() < 720.0


@pytest.mark.parametrize("name,inputs", [
    ("PiezoElectrical", dict(V_in=80.0, F_z=50.0)),
    ("MechanicalServoValve", dict(dx_p=30e-6, F_sk=-2.0)),
    ("HydraulicValvePlant", dict(x_sk=0.45e-3, F_ext=0.0)),
    ("ValveLiftProfile", dict()),
    ("CascadeController", dict(x_v_ref=1e-3, v_v_ref=1.0, a_v_ref=10.0, x_v=0.9e-3, v_v=0.9, x_p=33e-6, v_p=0.0)),
    ("PIDCascadeController", dict(x_v_ref=1e-3, v_v_ref=1.0, a_v_ref=10.0, x_v=0.9e-3, v_v=0.9, x_p=33e-6, v_p=0.0)),
])
def test_state_round_trip_reproduces_the_trajectory(fmu, runner, name, inputs):
    r = runner(fmu(name))
    r.init_done()
    r.set(**inputs)
    outs = [v.name for v in r.md.modelVariables if v.causality == "output"]
    h = 20e-6
    for _ in range(30):
        r.step(h)
    state = r.f.getFMUstate()
    t0 = r.t
    first = []
    for _ in range(40):
        r.step(h)
        first.append(r.get(*outs))
    r.f.setFMUstate(state)
    r.t = t0
    again = []
    for _ in range(40):
        r.step(h)
        again.append(r.get(*outs))
    assert first == again
    # serialised state too
    blob = r.f.serializeFMUstate(state)
    s2 = r.f.deSerializeFMUstate(blob)
    r.f.setFMUstate(s2)
    r.t = t0
    r.step(h)
    assert r.get(*outs) == first[0]


def test_several_instances_and_reset(fmu, runner):
    a = runner(fmu("MechanicalServoValve"), name="a")
    b = runner(fmu("MechanicalServoValve"), dict(W=5.0), name="b")
    a.init_done()
    b.init_done()
    a.set(dx_p=30e-6)
    b.set(dx_p=30e-6)
    for _ in range(100):
        a.step(20e-6)
        b.step(20e-6)
    # each at its own static position, x_SK = W x with c_n(W) x = K_x dx_p + W F_sk (eq. 17; F_sk
    # at its start value): 2 ms is 19 time constants of the mechanics' decay, so the transient left
    # is below 1e-8 of the stroke (measured 5e-10 and 6e-10 relative with W = 10 and 5)
    F_sk = next(q.start for q in SPECS["MechanicalServoValve"].inputs if q.name == "F_sk")
    for inst, W in ((a, 10.0), (b, 5.0)):
        sv = ServoValveParams(W=W)
        assert inst.get("x_sk") == pytest.approx(W * (sv.K_x * 30e-6 + W * F_sk) / sv.c_n, rel=3e-9)
    assert ServoValveParams().W == 10.0
    alone = runner(fmu("MechanicalServoValve"), name="alone")      # a without b beside it
    alone.init_done()
    alone.set(dx_p=30e-6)
    for _ in range(100):
        alone.step(20e-6)
    assert a.get("x_p", "x_sk", "F_z") == alone.get("x_p", "x_sk", "F_z")   # b changed nothing of a
    a.f.reset()
    a.t = 0.0
    a.f.setupExperiment(startTime=0.0)
    a.f.enterInitializationMode()
    a.f.exitInitializationMode()
    assert a.get("x_p") == pytest.approx(hold_point()["x_p"], rel=1e-12)   # back at its start


DRIVE = {
    "PiezoElectrical": dict(V_in=120.0),
    "MechanicalServoValve": dict(dx_p=40e-6),
    "HydraulicValvePlant": dict(x_sk=0.45e-3),
    "ValveLiftProfile": {},
    "CascadeController": dict(x_v_ref=1e-3, v_v_ref=1.0, a_v_ref=1e3),
    "PIDCascadeController": dict(x_v_ref=1e-3, v_v_ref=1.0, a_v_ref=1e3),
    "PositionSensor": dict(x_v_true=2e-3),
}


@pytest.mark.parametrize("name", NAMES + ["PositionSensor"])
def test_two_instances_and_reset_of_every_fmu(fmu, runner, name):
    t0 = 3.0e-3 if name == "ValveLiftProfile" else 0.0   # the profile moves from its event on
    a = runner(fmu(name), name="a", start=t0)
    b = runner(fmu(name), name="b", start=t0)
    for r in (a, b):
        r.init_done()
    outs = [v.name for v in a.md.modelVariables if v.causality == "output"]
    start = a.get(*outs)

    def drive(r):
        # inputs that move every FMU away from its start
        r.set(**{k: v for k, v in DRIVE[name].items() if k in r.vr})
        r.step(20e-6)

    after_one = None
    for k in range(20):
        drive(a)
        after_one = a.get(*outs) if k == 0 else after_one
    first = a.get(*outs)
    assert first != start                          # something was stepped
    # the instances are independent: b starts where a started, stepping b leaves a where it is
    assert b.get(*outs) == start
    drive(b)
    assert b.get(*outs) == after_one               # b's first step is a's first step
    assert a.get(*outs) == first                   # and a has not moved
    a.f.reset()
    a.f.setupExperiment(startTime=t0)
    a.f.enterInitializationMode()
    a.f.exitInitializationMode()
    a.t = t0
    assert a.get(*outs) == start                   # Reset goes back to the start
    assert b.get(*outs) == after_one               # and leaves b alone
    for _ in range(20):
        drive(a)
    assert a.get(*outs) == first                   # and the same trajectory again
