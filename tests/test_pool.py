"""FMU instances kept across runs (cosim.pool): the results of new instances to the bit, a failed
run that does not reach into the next, and nothing of a finished run kept alive."""

import gc
import weakref

import numpy as np
import pytest

from camless_fmu.cosim import callbacks
from camless_fmu.cosim.master import CoSimulationError, Master, MasterError
from camless_fmu.cosim.pool import SlavePool
from camless_fmu.cosim.system import default_system
from camless_fmu.studies.metrics import metrics
from camless_fmu.studies.scenario import DEFAULT_RECORD

#: one engine cycle at 8000 rpm
STOP = 750 * 20e-6

#: points in the order a sweep worker may meet them: a discard (a parameter out of range) and a
#: parameter the FMU does not have, each followed by good points
POINTS = [
    ({}, "gauss-seidel"),
    ({"hydraulic.C_d": 0.5}, "gauss-seidel"),
    ({"controller.model.K_q": -1.0}, "gauss-seidel"),        # the controller refuses to step
    ({"hydraulic.C_d": 0.5}, "gauss-seidel"),                 # the same point again, after it
    ({"servo.no_such_parameter": 1.0}, "gauss-seidel"),      # refused before the first step
    ({"lift.rpm": 7000.0, "hydraulic.F_gas_peak": 1000.0}, "jacobi"),
    ({}, "gauss-seidel"),
]


def _run(fmu_dir, point, scheme, slaves=None):
    """The run of a point: (status, signals, metrics, message) on ``slaves`` (None: new ones)."""
    system = default_system(fmu_dir)
    params = {c.name: dict(c.parameters) for c in system.components}
    for key, value in point.items():
        comp, name = key.split(".", 1)
        params.setdefault(comp, {})[name] = value
    master = Master.from_system(system, scheme=scheme, parameters=params, slaves=slaves)
    try:
        res = master.run(STOP, record=DEFAULT_RECORD)
    except CoSimulationError as e:
        res = e.result
    except MasterError as e:
        return "refused", {}, {}, str(e)
    return res.status, res.signals, metrics(res), res.message


def _same(a, b):
    assert a[0] == b[0] and a[3] == b[3], (a[0], b[0], a[3], b[3])
    assert a[1].keys() == b[1].keys()
    for k in a[1]:
        assert np.array_equal(a[1][k], b[1][k], equal_nan=True), k
    assert a[2] == b[2]


def test_kept_instances_give_the_results_of_new_ones_to_the_bit(fmu_dir):
    pool = SlavePool()
    try:
        for point, scheme in POINTS:
            fresh = _run(fmu_dir, point, scheme)
            with pool.borrow(default_system(fmu_dir)) as slaves:
                kept = _run(fmu_dir, point, scheme, slaves)
            _same(fresh, kept)
            assert pool.instances() == 5          # reset between the points, never reloaded
        statuses = [_run(fmu_dir, p, s)[0] for p, s in POINTS[2:5]]
        assert statuses == ["failed", "complete", "refused"]
    finally:
        pool.close()
    assert pool.instances() == 0


def test_an_instance_that_failed_fatally_is_replaced(fmu_dir):
    pool = SlavePool()
    try:
        system = default_system(fmu_dir)
        with pool.borrow(system) as slaves:
            _run(fmu_dir, {}, "gauss-seidel", slaves)
            old = slaves[0].fmu
            slaves[0].dead = True                  # as after fmi2Fatal: only fmi2FreeInstance is allowed
            slaves[0].free()                       # the master frees a dead instance
        with pool.borrow(system) as slaves:
            kept = _run(fmu_dir, {"hydraulic.C_d": 0.6}, "gauss-seidel", slaves)
            assert slaves[0].fmu is not old and not slaves[0].dead
        _same(_run(fmu_dir, {"hydraulic.C_d": 0.6}, "gauss-seidel"), kept)
    finally:
        pool.close()


def test_a_finished_master_and_its_slaves_are_released(fmu_dir):
    """No reference to a master, its slaves or its callbacks outlives its run (each run used to
    stay alive through the callbacks it instantiated its FMUs with)."""
    routed = callbacks.routed()
    master = Master.from_system(default_system(fmu_dir))
    master.run(10 * 20e-6, record=["hydraulic.x_v"])
    refs = [weakref.ref(master)] + [weakref.ref(s) for s in master.slaves]
    del master
    gc.collect()
    assert [r() for r in refs] == [None] * len(refs)
    assert callbacks.routed() == routed            # every instance freed, its messages no longer routed


def test_each_instance_gets_its_own_messages(fmu_dir):
    """Two live instances of one FMU under the same name (two masters' ``servo``): the message of
    the one that fails reaches its own slave only."""
    from camless_fmu.cosim.slaves import FmuSlave

    good, bad = (FmuSlave("servo", fmu_dir / "MechanicalServoValve.fmu") for _ in range(2))
    for s, params in ((good, {}), (bad, {"W": -1.0})):
        s.instantiate(0.0, 1.0)
        s.set_parameters(params)
        s.enter_init()
        s.exit_init()
        s.bind([], [])
    try:
        assert bad.do_step(0.0, 20e-6) == 2 and good.do_step(0.0, 20e-6) == 0
        assert any("W" in text for _, text in bad.messages())
        assert good.messages() == []
    finally:
        for s in (good, bad):
            s.terminate()
            s.free()


@pytest.mark.parametrize("reuse", [True, False])
def test_a_scenario_run_twice_in_one_process_is_bit_identical(fmu_dir, reuse):
    """``run_scenario`` on this process's kept instances (the default) or on new ones."""
    from camless_fmu.studies.runner import run_scenario
    from camless_fmu.studies.scenario import SCENARIO_DIR

    a, b = (run_scenario(SCENARIO_DIR / "exhaust-8000rpm.toml", fmu_dir=fmu_dir, write=False, reuse=reuse)
            for _ in range(2))
    for k in a.result.signals:
        assert np.array_equal(a.result.signals[k], b.result.signals[k]), k
