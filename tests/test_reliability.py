"""Reliability: bad input everywhere, broken files, determinism, restart, passivity, long runs."""

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from hypothesis import given, settings, strategies as st

from camless_fmu.fmi.registry import SPECS
from conftest import pressure_is_driven_to_its_clamp, rewrite_zip
from camless_fmu.physics.hydraulic import HydraulicPlant
from camless_fmu.cosim.master import CoSimulationError, FmuSlave, Master, MasterError
from standins import PythonSlave
from camless_fmu.physics.piezo import PiezoElectrical
from camless_fmu.studies.runner import run_scenario, simulate_system
from camless_fmu.studies.scenario import scenario_from_dict
from camless_fmu.physics.servo import ServoValve
from camless_fmu.cosim.system import default_system


def _master(system, scheme="gauss-seidel", reverse=False):
    comps = list(reversed(system.components)) if reverse else system.components
    slaves = [FmuSlave(c.name, c.source) for c in comps]
    conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections]
    return Master(slaves, conns, scheme=scheme)


REC = ["hydraulic.x_v", "controller.V_in", "piezo.V_z", "servo.x_sk", "hydraulic.p"]


# -- every parameter, every bad value -------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", list(SPECS))
def test_every_parameter_at_negative_zero_nan_and_infinite(fmu, runner, name):
    params = [v for v in SPECS[name].variables() if v["causality"] == "parameter" and v["kind"] == "real"]
    refused = 0
    for var in params:
        for value in (-1e30, -1.0, 0.0, math.nan, math.inf):
            r = runner(fmu(name), {var["name"]: value}, name=f"{var['name']}")
            r.init_done()
            try:
                for _ in range(3):
                    r.step(20e-6)
                outs = [r.get(p.name) for p in SPECS[name].outputs]
                assert all(math.isfinite(x) for x in outs), (var["name"], value, outs)
                assert var["min"] <= value <= var["max"], f"{var['name']} = {value} accepted"
            except FMICallException:
                refused += 1
                text = " ".join(m for _, m in r.messages)
                assert var["name"] in text and (repr(value) in text or f"{value!r}" in text), text
            r.close()
    assert refused >= len(params) * 2            # NaN and inf at least


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in SPECS if SPECS[n].inputs])
def test_every_input_nan_and_infinite(fmu, runner, name):
    for p in SPECS[name].inputs:
        for value in (math.nan, math.inf, -math.inf):
            r = runner(fmu(name))
            r.init_done()
            r.step(20e-6)
            r.set(**{p.name: value})
            with pytest.raises(FMICallException):
                r.step(20e-6)
            assert p.name in r.messages[-1][1] and repr(value) in r.messages[-1][1]
            r.close()


# -- broken files -----------------------------------------------------------------------------------
@pytest.mark.parametrize("damage", ["not a zip", "truncated", "bad model description", "no resources"])
def test_broken_fmu_gives_a_clear_error(fmu_dir, tmp_path, damage):
    src = fmu_dir / "MechanicalServoValve.fmu"
    bad = tmp_path / "MechanicalServoValve.fmu"
    raw = src.read_bytes()
    if damage == "not a zip":
        bad.write_bytes(b"PK but not really")
    elif damage == "truncated":
        bad.write_bytes(raw[: len(raw) // 2])
    else:
        def edit(name, data):
            if damage == "bad model description" and name == "modelDescription.xml":
                return data[: len(data) // 2]
            if damage == "no resources" and name.startswith("resources/"):
                return None
            return data

        rewrite_zip(src, bad, edit)
    system = default_system(fmu_dir).replace_source("servo", bad)
    with pytest.raises(MasterError) as e:
        _master(system)
    assert "servo" in str(e.value) and str(bad) in str(e.value)
    if damage == "no resources":
        assert "damaged" in str(e.value)


def test_fault_in_the_middle_of_a_run_keeps_the_results(fmu_dir):
    class Disturbance(PythonSlave):
        outputs = {"F_ext": "N"}

        def step(self, t, h, u):
            return {"F_ext": math.nan if t + h > 5e-3 else 0.0}

    system = default_system(fmu_dir)
    slaves = [FmuSlave(c.name, c.source) for c in system.components] + [Disturbance("load")]
    conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections]
    conns.append(("load", "F_ext", "hydraulic", "F_ext"))
    with pytest.raises(CoSimulationError) as e:
        Master(slaves, conns).run(0.015, record=["hydraulic.x_v"])
    err = e.value
    assert err.component == "hydraulic" and "F_ext = nan" in str(err)
    # the load emits NaN from t = 5.02 ms; the hydraulic plant refuses the step that starts there
    assert err.time == pytest.approx(5.02e-3)
    assert err.result.status == "failed" and len(err.result.time) == 252     # 0 .. 5.02 ms kept
    assert np.all(np.isfinite(err.result["hydraulic.x_v"]))


# -- determinism and restart ------------------------------------------------------------------------
@pytest.mark.slow
def test_same_scenario_twice_is_bit_identical(fmu_dir):
    sc = scenario_from_dict({"name": "d", "position_sensor": True, "parameters": {"sensor": {"noise_rms": 5e-6}}})
    a = run_scenario(sc, fmu_dir=fmu_dir, write=False).result
    b = run_scenario(sc, fmu_dir=fmu_dir, write=False).result
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k]), k


def test_jacobi_does_not_depend_on_the_loading_order(fmu_dir):
    system = default_system(fmu_dir)
    a = _master(system, "jacobi").run(6e-3, record=REC)
    b = _master(system, "jacobi", reverse=True).run(6e-3, record=REC)
    for k in REC:
        assert np.array_equal(a[k], b[k]), k


def test_restart_from_a_saved_state_is_bit_identical(fmu_dir):
    system = default_system(fmu_dir)
    full = _master(system).run(0.015, record=REC, checkpoint_at=4e-3)
    ck = full.checkpoint
    assert ck.k == 200 and set(ck.states) == {c.name for c in system.components}
    rest = _master(system).run(0.015, record=REC, resume=ck)
    assert rest.time[0] == pytest.approx(4e-3)
    for k in REC:
        assert np.array_equal(full[k][ck.k:], rest[k]), k


# -- property-based: the cores ----------------------------------------------------------------------
volts = st.lists(st.floats(-200, 200), min_size=1, max_size=60)


@settings(max_examples=40, deadline=None)
@given(volts, st.lists(st.floats(-5e3, 5e3), min_size=1, max_size=60))
def test_piezo_bounded_inputs_give_finite_outputs(V, F):
    pz = PiezoElectrical()
    for v, f in zip(V, F * (len(V) // len(F) + 1)):
        pz.step(v, f, 20e-6)
        assert math.isfinite(pz.V_z) and math.isfinite(pz.V_a) and abs(pz.V_z) < 1e4


@settings(max_examples=40, deadline=None)
@given(volts)
def test_electrical_stage_creates_no_energy(V):
    p = PiezoElectrical().p
    pz = PiezoElectrical()
    E0, supplied = 0.0, 0.0
    for v in V:
        Vz0 = pz.V_z
        pz.step(v, 0.0, 20e-6)
        supplied += v * p.C_z * (pz.V_z - Vz0)      # V_in times the charge through R_0
    stored = 0.5 * p.C_z * pz.V_z ** 2 + 0.5 * p.C_a * pz.V_a ** 2
    assert stored - E0 <= supplied + 1e-9 * (1 + abs(supplied))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e-4, 1e-4), st.floats(-100, 100)), min_size=1, max_size=80))
def test_mechanics_creates_no_energy(inputs):
    sv = ServoValve()
    p = sv.p
    work = 0.0
    for dxp, fsk in inputs:
        x0 = sv.x
        sv.step(dxp, fsk, 20e-6)
        work += (p.K_x * dxp + p.W * fsk) * (sv.x - x0)      # held force times displacement
    E = 0.5 * p.a_n * sv.v ** 2 + 0.5 * p.c_n * sv.x ** 2
    assert E <= work + 1e-12 * (1 + abs(work))


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.5e-3, 1.2e-3), st.floats(-2e3, 2e3)), min_size=1, max_size=80))
def test_hydraulic_bounded_inputs_give_finite_outputs(inputs):
    hy = HydraulicPlant()
    for xsk, fext in inputs:
        p0, v0 = hy.pressure, hy.v
        hy.step(xsk, fext, 20e-6)
        assert math.isfinite(hy.x_v) and hy.x_v >= 0 and math.isfinite(hy.v)
        assert pressure_is_driven_to_its_clamp(hy, p0, v0), (hy.pressure, hy.Q_th, hy.v)


# -- long runs (short version; benchmarks/soak.py runs 1000 cycles) ---------------------------------
@pytest.mark.slow
def test_repeated_cycles_do_not_drift(fmu_dir):
    import tracemalloc

    system = default_system(fmu_dir)
    tracemalloc.start()
    res = simulate_system(system, cycles=5, record=["hydraulic.x_v", "lift.x_v_ref"])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    e = np.abs(res["hydraulic.x_v"] - res["lift.x_v_ref"])
    per_cycle = e[:-1].reshape(5, -1).max(axis=1)
    assert per_cycle.max() < 0.01 * 8e-3
    # cycles 2..5 start from the same dwell state: the same error to the nanometre
    assert np.ptp(per_cycle[1:]) < 1e-9
    assert peak < 50e6
