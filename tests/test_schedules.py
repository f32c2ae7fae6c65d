"""The closed loop in any host schedule: Gauss-Seidel in both orders, Jacobi, libcosim.

Measured with the FMUs and the default parameters (no setting knows the host); the tests hold
bounds, the figures of each schedule are those of the recorded run of ``camless-fmu report
hosts`` (``docs/results/hosts.json``, quoted in the README and the import guide from there).
"""

import numpy as np
import pytest

from camless_fmu.studies.runner import metrics, simulate_system
from camless_fmu.cosim.system import default_system
from conftest import without_the_project

LIFT = 8e-3
SOURCE_FIRST = ["lift", "controller", "piezo", "servo", "hydraulic"]
RECORD = ["lift.x_v_ref", "lift.v_v_ref", "hydraulic.x_v", "hydraulic.v_v", "hydraulic.v_seat",
          "hydraulic.seated", "controller.V_in", "servo.x_p"]


def _run(fmu_dir, scheme, order=None, rpm=8000.0, **params):
    s = default_system(fmu_dir)
    s.component("lift").parameters["rpm"] = rpm
    for key, value in params.items():
        comp, name = key.split("__", 1)
        s.component(comp).parameters[name] = value
    res = simulate_system(s, scheme=scheme, order=order, record=RECORD)
    return res, metrics(res)


@pytest.mark.parametrize("rpm", [8000.0, 7000.0])
@pytest.mark.parametrize("order", [None, SOURCE_FIRST], ids=["controller-first", "source-first"])
def test_gauss_seidel_in_either_order_tracks_and_lands(fmu_dir, rpm, order):
    res, m = _run(fmu_dir, "gauss-seidel", order, rpm)
    assert m["max_position_error_rel"] <= 0.005
    assert m["landed"] and m["seating_velocity"] <= 0.1


@pytest.mark.parametrize("rpm", [8000.0, 7000.0])
def test_jacobi_tracks_within_one_percent(fmu_dir, rpm):
    res, m = _run(fmu_dir, "jacobi", None, rpm)
    assert m["max_position_error_rel"] <= 0.01
    assert m["landed"] and m["seating_velocity"] <= 0.1


@pytest.mark.parametrize("scheme, order", [("gauss-seidel", None), ("gauss-seidel", SOURCE_FIRST), ("jacobi", None)],
                         ids=["gs", "gs-source-first", "jacobi"])
@pytest.mark.slow
def test_every_cycle_of_a_long_run_meets_the_figures(fmu_dir, scheme, order):
    """Three cycles at 8000 rpm: the dwell leaves the actuator ready for the next event."""
    s = default_system(fmu_dir)
    res = simulate_system(s, scheme=scheme, order=order, cycles=3, record=RECORD)
    e = np.abs(res["lift.x_v_ref"] - res["hydraulic.x_v"])
    per_cycle = e[:-1].reshape(3, -1).max(axis=1) / LIFT
    assert per_cycle.max() <= (0.01 if scheme == "jacobi" else 0.005), per_cycle
    assert res["hydraulic.v_seat"].max() <= 0.1 and res["hydraulic.x_v"][-1] == 0.0


def test_without_stamps_jacobi_is_what_it_was(fmu_dir):
    """The stamps carry the improvement: cut them and the controller assumes Gauss-Seidel."""
    s = default_system(fmu_dir)
    s.connections = [c for c in s.connections if not c.end_connector.startswith("t_")]
    m = metrics(simulate_system(s, scheme="jacobi", record=RECORD))
    assert m["max_position_error_rel"] > 0.02


def test_start_is_quiet_and_the_dwell_settles(fmu_dir):
    res, m = _run(fmu_dir, "gauss-seidel")
    t, V, x_p = res.time, res["controller.V_in"], res["servo.x_p"]
    first = t <= 2e-3                                     # seated, before the event
    assert np.ptp(V[first]) < 5.0 and np.ptp(x_p[first]) < 1e-6
    landed = np.where((t > 5e-3) & (res["hydraulic.seated"] > 0.5))[0][0]
    dwell = t > t[landed] + 1e-3
    assert np.ptp(V[dwell]) < 2.0


def test_jacobi_dwell_settles(fmu_dir):
    res, m = _run(fmu_dir, "jacobi")
    t, V = res.time, res["controller.V_in"]
    landed = np.where((t > 5e-3) & (res["hydraulic.seated"] > 0.5))[0][0]
    assert np.ptp(V[t > t[landed] + 1e-3]) < 2.0


def test_power_on_start_stays_available(fmu_dir):
    res, m = _run(fmu_dir, "gauss-seidel", controller__power_on_start=True, piezo__start_charged=False)
    assert res["controller.V_in"][0] == 0.0
    assert np.ptp(res["controller.V_in"][res.time <= 2e-3]) > 50.0     # it charges


def test_a_valve_left_open_is_reported_as_not_landed(fmu_dir):
    # a drive held at 120 V (both limits there): the servo stays open and the valve never closes
    res, m = _run(fmu_dir, "gauss-seidel", controller__V_min=120.0, controller__V_max=120.0 + 1e-9)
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
        outputs = {"x_v_ref": "m", "v_v_ref": "m/s", "a_v_ref": "m/s2", "crank_angle": "deg", "t_ref": "s"}

        def _at(self, t):
            x, v, a, _, crank = profile.evaluate(t)
            return dict(x_v_ref=x + 1e-9, v_v_ref=v, a_v_ref=a, crank_angle=crank, t_ref=t)

        def exit_init(self):
            self.y.update(self._at(0.0))

        def step(self, t, h, u):
            return self._at(t + h)

    s = default_system(fmu_dir)
    res = Master.from_system(s, slaves=[OffsetProfile("lift")]).run(round(profile.cycle_time / 20e-6) * 20e-6, record=RECORD)
    m = metrics(res)
    nominal = _run(fmu_dir, "gauss-seidel")[1]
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
@pytest.mark.parametrize("rpm, error, landing", [(8000.0, 0.0058, 0.095), (7000.0, 0.0056, 0.074)])
def test_renault_fmu_container_in_parallel_mode(fmu_dir, rpm, error, landing):
    """Renault's FMU Container (a compiled C host, parallel mode: Jacobi) gives the figure of
    this master's Jacobi run, to the start: it initializes a loop from the input start values."""
    from camless_fmu.studies.hosts import run_fmu_container

    s = default_system(fmu_dir)
    s.component("lift").parameters["rpm"] = rpm
    res = run_fmu_container(s, round(120.0 / rpm / 20e-6) * 20e-6, record=RECORD)
    m = metrics(res)
    assert m["max_position_error_rel"] <= 0.01 and m["max_position_error_rel"] == pytest.approx(error, rel=0.05)
    assert m["landed"] and m["seating_velocity"] <= 0.1
    assert m["seating_velocity"] == pytest.approx(landing, rel=0.05)
    # a quiet start there too: no steps (this host starts the servo off its hold position, and
    # the hold's integral walks the drive back there, 11 V over the first 2 ms)
    V0 = res["controller.V_in"][res.time <= 2e-3]
    assert np.abs(np.diff(V0)).max() < 1.0 and np.ptp(V0) < 15.0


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


@pytest.mark.parametrize("scheme, order", [("gauss-seidel", None), ("gauss-seidel", SOURCE_FIRST), ("jacobi", None)],
                         ids=["gs", "gs-source-first", "jacobi"])
def test_pid_pid_alternative_runs_in_the_same_hosts(fmu_dir, scheme, order):
    """Reported, not barred (its figures: the PID-PID rows of ``camless-fmu report hosts``)."""
    s = default_system(fmu_dir, controller="PIDCascadeController")
    m = metrics(simulate_system(s, scheme=scheme, order=order, record=RECORD))
    assert m["landed"] and m["max_position_error_rel"] < 0.02 and m["seating_velocity"] < 0.3
