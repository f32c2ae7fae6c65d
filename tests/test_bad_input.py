"""Bad input through FMI: an error status with a message naming the variable, never a crash."""

import math

import pytest
from fmpy.fmi1 import FMICallException

from camless_fmu.fmi.registry import SPECS


def _first_real_param(name):
    return next(v for v in SPECS[name].variables() if v["causality"] == "parameter" and v["kind"] == "real")


@pytest.mark.parametrize("name", list(SPECS))
@pytest.mark.parametrize("value", [-1e30, 0.0, math.nan, math.inf])
def test_bad_parameter_is_refused_at_the_first_step(fmu, runner, name, value):
    par = next(v for v in SPECS[name].variables()
               if v["causality"] == "parameter" and v["kind"] == "real" and v["min"] >= 0 and v["max"] < 1e29)
    r = runner(fmu(name), {par["name"]: value})
    r.init_done()
    if value == 0.0 and par["min"] == 0 and not _lo_open(name, par):
        pytest.skip(f"{par['name']} = 0 is valid")
    with pytest.raises(FMICallException, match="discard"):
        r.step(20e-6)
    text = " ".join(m for _, m in r.messages)
    assert par["name"] in text and ("outside the valid range" in text or "finite" in text)
    # the instance stays usable for queries and keeps refusing steps, the process lives on
    with pytest.raises(FMICallException):
        r.step(20e-6)
    assert "refuses to step" in r.messages[-1][1]


def _lo_open(name, var):
    from dataclasses import fields

    for prefix, rec in SPECS[name].params:
        for f in fields(rec):
            if prefix + f.name == var["name"]:
                return f.metadata.get("lo_open", False)
    return False


@pytest.mark.parametrize("name", ["PiezoElectrical", "MechanicalServoValve", "HydraulicValvePlant", "CascadeController"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_during_a_step(fmu, runner, name, value):
    inp = SPECS[name].inputs[0].name
    r = runner(fmu(name))
    r.init_done()
    for _ in range(3):
        r.step(20e-6)
    before = r.get(SPECS[name].outputs[0].name)
    r.set(**{inp: value})
    with pytest.raises(FMICallException, match="discard"):
        r.step(20e-6)
    msg = r.messages[-1][1]
    assert inp in msg and repr(value) in msg and "t=6e-05" in msg
    assert r.get(SPECS[name].outputs[0].name) == before      # outputs of the last good step kept


def test_controller_takes_a_step_off_its_grid(fmu, runner):
    """A step of 15 us is not Ts/n: the controller samples at the grid instants inside each step
    (0, 20, 40 us fall in the steps starting at 0, 15, 30 us) and holds its output between."""
    r = runner(fmu("CascadeController"))
    r.init_done()
    V0 = r.get("V_in")
    for _ in range(4):
        r.step(15e-6)
    assert r.get("V_in") == pytest.approx(V0, abs=5.0)      # at rest: the hold voltage


def test_controller_holds_its_output_between_samples(fmu, runner):
    r = runner(fmu("CascadeController"))
    r.init_done()
    r.set(x_v_ref=1e-3, v_v_ref=1.0, a_v_ref=0.0, x_v=0.0, v_v=0.0, x_p=33e-6, v_p=0.0)
    r.step(5e-6)
    v0, s0 = r.get("V_in", "s_outer")
    r.set(x_v=0.5e-3)                 # a new measurement between samples is not used
    for _ in range(3):
        r.step(5e-6)
        assert r.get("V_in", "s_outer") == [v0, s0]
    r.step(5e-6)                      # t = 20 us: a new sample
    assert r.get("s_outer") != s0


def test_parameter_change_after_initialization_is_an_error(fmu, runner):
    r = runner(fmu("MechanicalServoValve"))
    r.init_done()
    r.set(W=20.0)
    with pytest.raises(FMICallException):
        r.step(20e-6)
    assert any("cannot be changed after initialization" in m for _, m in r.messages)


def test_step_at_the_wrong_time_is_an_error(fmu, runner):
    r = runner(fmu("MechanicalServoValve"))
    r.init_done()
    r.step(20e-6)
    with pytest.raises(FMICallException):
        r.f.doStep(1.0, 20e-6)
    assert "the FMU is at t=" in r.messages[-1][1]


def test_reset_clears_the_error(fmu, runner):
    r = runner(fmu("MechanicalServoValve"), dict(W=-1.0))
    r.init_done()
    with pytest.raises(FMICallException):
        r.step(20e-6)
    r.f.reset()
    r.f.setupExperiment(startTime=0.0)
    r.f.enterInitializationMode()
    r.f.exitInitializationMode()
    r.t = 0.0
    r.step(20e-6)                                 # defaults again: fine
