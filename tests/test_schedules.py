"""The closed loop in any host schedule, wired as a user wires it: the twelve physical
connections, nothing else (the default system; the FMUs have no other ports to connect).

The controller finds the loop delay from the signals (physics/timing.py). Every figure here is
of the FMUs with the default parameters, two engine cycles, the worst cycle; the matrix of all
120 Gauss-Seidel orders and the hosts is ``camless-fmu report orders`` / ``report hosts``.
"""

import numpy as np
import pytest

from conftest import without_the_project

from camless_fmu.studies.runner import metrics, simulate_system
from camless_fmu.studies.metrics import cycle_metrics
from camless_fmu.cosim.system import default_system

LIFT = 8e-3
CONTROLLER_FIRST = None          # the system's order: controller, piezo, servo, hydraulic, lift
LIFT_FIRST = ["lift", "controller", "piezo", "servo", "hydraulic"]
PLANT_FIRST = ["lift", "hydraulic", "servo", "piezo", "controller"]
RECORD = ["lift.x_v_ref", "lift.v_v_ref", "hydraulic.x_v", "hydraulic.v_v", "hydraulic.v_seat",
          "hydraulic.seated", "controller.V_in", "servo.x_p"]


def _run(fmu_dir, scheme, order=None, rpm=8000.0, cycles=2, step=20e-6, exchange_init=True, **params):
    s = default_system(fmu_dir)
    s.component("lift").parameters["rpm"] = rpm
    for key, value in params.items():
        comp, name = key.split("__", 1)
        s.component(comp).parameters[name] = value
    res = simulate_system(s, step=step, scheme=scheme, order=order, record=RECORD, cycles=cycles,
                          exchange_init=exchange_init)
    return res, cycle_metrics(res, 120.0 / rpm)


def _worst(cycles):
    err = max(m["max_position_error_rel"] for m in cycles)
    landed = all(m["landed"] for m in cycles)
    land = max((m["seating_velocity"] or np.inf) for m in cycles) if landed else None
    return err, land


def test_the_system_wires_the_physical_ports_only(fmu_dir):
    s = default_system(fmu_dir)
    wired = {(c.start_connector, c.end_connector) for c in s.connections}
    assert len(s.connections) == 12 and all(a == b for a, b in wired)
    assert not any(c.end_connector.startswith("t_") for c in s.connections)


@pytest.mark.parametrize("rpm", [8000.0, 7000.0])
@pytest.mark.parametrize("order, bound", [(CONTROLLER_FIRST, 0.005), (PLANT_FIRST, 0.01)],
                         ids=["controller-first", "plant-first"])
def test_gauss_seidel_tracks_and_lands_in_every_cycle(fmu_dir, rpm, order, bound):
    """Controller first is the ideal sampled loop; plant first delays the command by a sample
    in the inner loop and two in the outer one: the controller finds both."""
    err, land = _worst(_run(fmu_dir, "gauss-seidel", order, rpm)[1])
    assert err <= bound
    assert land is not None and land <= 0.1


@pytest.mark.parametrize("rpm", [8000.0, 7000.0])
def test_jacobi_tracks_and_lands_in_every_cycle(fmu_dir, rpm):
    """Every connection a step late: two samples more in the inner loop, three in the outer.
    The bound is the product's (docs/results.md has the figures: about 1 % at 8000 rpm, a little
    more at 7000; the aim of 1 % is not met at 7000 rpm)."""
    err, land = _worst(_run(fmu_dir, "jacobi", None, rpm)[1])
    assert err <= 0.015
    assert land is not None and land <= 0.1


def test_a_reference_a_sample_ahead_of_the_valve_needs_reference_lead(fmu_dir):
    """Lift first: the reference of t_k+1 beside the valve of t_k. No signal can tell this order
    from controller first with a profile a sample earlier (docs/model.md 5.7): the default
    tracks a sample off (about the lift's speed times Ts), reference_lead = 1 takes it out."""
    err_default, land = _worst(_run(fmu_dir, "gauss-seidel", LIFT_FIRST)[1])
    err_lead, land_lead = _worst(_run(fmu_dir, "gauss-seidel", LIFT_FIRST, controller__reference_lead=1.0)[1])
    assert 0.01 < err_default < 0.02 and land is not None and land <= 0.1
    assert err_lead <= 0.005 and land_lead is not None and land_lead <= 0.1


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_a_host_that_exchanges_nothing_during_initialization_starts_quiet(fmu_dir, scheme):
    """Each FMU starts from its inputs' start values, which are its sources' outputs at rest:
    over the first 2 ms V_in moves less than 5 V and x_p less than 1 um (the hold point)."""
    res, cycles = _run(fmu_dir, scheme, cycles=1, exchange_init=False)
    first = res.time <= 2e-3
    assert np.ptp(res["controller.V_in"][first]) < 5.0
    assert np.ptp(res["servo.x_p"][first]) < 1e-6
    assert all(m["landed"] for m in cycles)


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_the_dwell_settles(fmu_dir, scheme):
    res, _ = _run(fmu_dir, scheme, cycles=1)
    t, V = res.time, res["controller.V_in"]
    landed = np.where((t > 5e-3) & (res["hydraulic.seated"] > 0.5))[0][0]
    assert np.ptp(V[t > t[landed] + 1e-3]) < 2.0
    assert res["hydraulic.x_v"][-1] == 0.0


@pytest.mark.parametrize("step", [10e-6, 20e-6, 30e-6, 40e-6, 100e-6])
def test_every_communication_step_runs(fmu_dir, step):
    """Ts/2, Ts, 3 Ts/2 (off the grid), 2 Ts and 5 Ts: the controller samples at every grid
    instant inside a step with the inputs held, the plant sees the last voltage held over the
    step. Ts/2 and Ts track; the coarser steps run to the end with finite results (their
    figures are in docs/results.md: the loop was designed for Ts)."""
    res, cycles = _run(fmu_dir, "gauss-seidel", cycles=1, step=step)
    assert res.status == "complete"
    assert np.all(np.isfinite(res["hydraulic.x_v"]))
    if step <= 20e-6:
        err, land = _worst(cycles)
        assert err <= 0.005 and land is not None and land <= 0.1


def test_power_on_start_stays_available(fmu_dir):
    res, m = _run(fmu_dir, "gauss-seidel", cycles=1, controller__power_on_start=True, piezo__start_charged=False)
    assert res["controller.V_in"][0] == 0.0
    assert np.ptp(res["controller.V_in"][res.time <= 2e-3]) > 50.0     # it charges


def test_a_valve_left_open_is_reported_as_not_landed(fmu_dir):
    # a drive held at 120 V (both limits there): the servo stays open and the valve never closes
    res, _ = _run(fmu_dir, "gauss-seidel", cycles=1, controller__V_min=120.0, controller__V_max=120.0 + 1e-9)
    m = metrics(res)
    assert m["landed"] is False
    assert m["seating_velocity"] is None
    assert m["residual_lift"] > 1e-3


def test_a_profile_resting_at_1e9_m_lands_as_well_as_the_nominal_one(fmu_dir):
    """A third-party profile need not rest at exactly 0: a stand-in profile whose dwell value is
    1e-9 m replaces the lift FMU."""
    from standins import PythonSlave

    from camless_fmu.cosim.master import Master
    from camless_fmu.physics.lift import LiftProfile

    profile = LiftProfile()

    class OffsetProfile(PythonSlave):
        outputs = {"x_v_ref": "m", "v_v_ref": "m/s", "a_v_ref": "m/s2", "crank_angle": "deg"}

        def _at(self, t):
            x, v, a, _, crank = profile.evaluate(t)
            return dict(x_v_ref=x + 1e-9, v_v_ref=v, a_v_ref=a, crank_angle=crank)

        def exit_init(self):
            self.y.update(self._at(0.0))

        def step(self, t, h, u):
            return self._at(t + h)

    s = default_system(fmu_dir)
    res = Master.from_system(s, slaves=[OffsetProfile("lift")]).run(round(profile.cycle_time / 20e-6) * 20e-6, record=RECORD)
    m = metrics(res)
    nominal = metrics(_run(fmu_dir, "gauss-seidel", cycles=1)[0])
    assert m["landed"] and m["seating_velocity"] <= max(0.1, 1.2 * nominal["seating_velocity"])
    assert m["max_position_error_rel"] <= nominal["max_position_error_rel"] + 0.0005
    assert res["hydraulic.x_v"][-1] == 0.0


def test_rest_detection_accepts_a_profile_resting_at_1e9_m():
    """A third-party profile need not rest at exactly 0: the dwell and landing modes take a
    reference within half the seat band and slower than 1 mm/s as resting."""
    from camless_fmu.physics.controller import CascadeController

    c = CascadeController()
    assert c.at_rest(1e-9, 0.0) and c.at_rest(0.0, 0.0)
    assert not c.at_rest(2e-6, 0.0) and not c.at_rest(1e-9, 0.01)


@pytest.mark.slow
@pytest.mark.parametrize("rpm", [8000.0, 7000.0])
def test_renault_fmu_container_in_parallel_mode(fmu_dir, rpm):
    """Renault's FMU Container (a compiled C host, parallel mode: Jacobi, initialized from the
    inputs' start values), with the physical wiring: it tracks and lands."""
    from camless_fmu.studies.hosts import run_fmu_container

    s = default_system(fmu_dir)
    s.component("lift").parameters["rpm"] = rpm
    res = run_fmu_container(s, 2 * round(120.0 / rpm / 20e-6) * 20e-6, record=RECORD)
    err, land = _worst(cycle_metrics(res, 120.0 / rpm))
    assert err <= 0.015
    assert land is not None and land <= 0.1


@pytest.mark.slow
def test_five_fmus_share_an_interpreter_without_the_project(fmu_dir, tmp_path):
    """Each FMU carries only its part of camless_fmu; loaded into one interpreter that has no
    camless_fmu of its own (the FMU Container run by fmpy in a clean process), each finds its own
    modules."""
    import subprocess
    import sys

    from camless_fmu.studies.hosts import build_fmu_container

    fmu = build_fmu_container(default_system(fmu_dir), tmp_path / "actuator.fmu",
                              record=["lift.x_v_ref", "hydraulic.x_v"])
    script = tmp_path / "run.py"
    script.write_text(
        without_the_project() +
        "import sys\n"
        "import fmpy, numpy as np\n"
        "r = fmpy.simulate_fmu(sys.argv[1], stop_time=0.015, step_size=20e-6, output_interval=20e-6)\n"
        "print(repr(float(np.abs(r['lift__x_v_ref'] - r['hydraulic__x_v']).max())), flush=True)\n")
    p = subprocess.run([sys.executable, "-I", str(script), str(fmu)], capture_output=True, text=True,
                       cwd=tmp_path, timeout=300)
    assert p.returncode == 0, (p.stdout[-2000:], p.stderr[-2000:])
    assert float(p.stdout.strip().splitlines()[-1]) <= 0.01 * LIFT


@pytest.mark.parametrize("scheme, order", [("gauss-seidel", None), ("gauss-seidel", LIFT_FIRST), ("jacobi", None)],
                         ids=["gs", "gs-source-first", "jacobi"])
def test_pid_pid_alternative_runs_in_the_same_hosts(fmu_dir, scheme, order):
    """Reported, not barred (its figures: the PID-PID rows of ``camless-fmu report hosts``)."""
    s = default_system(fmu_dir, controller="PIDCascadeController")
    m = metrics(simulate_system(s, scheme=scheme, order=order, record=RECORD))
    assert m["landed"] and m["max_position_error_rel"] < 0.02 and m["seating_velocity"] < 0.3
