"""The FMUs in a third-party engine: OSP libcosim (libcosimpy)."""

import numpy as np
import pytest

from camless_fmu.runner import run_scenario, simulate_system
from camless_fmu.scenario import scenario_from_dict
from camless_fmu.system import default_system

pytest.importorskip("libcosimpy")

LIFT = 8e-3


def test_libcosim_runs_the_actuator_like_the_master(fmu_dir):
    from camless_fmu.hosts import run_libcosim

    system = default_system(fmu_dir)
    rec = ["hydraulic.x_v", "controller.V_in", "lift.x_v_ref"]
    lc = run_libcosim(system, 0.015, record=rec)
    ours = simulate_system(system, scheme="jacobi", record=rec)
    assert lc.status == "complete" and lc.steps_done == 750
    # libcosim's fixed-step algorithm is Jacobi; after the first step the trajectories agree
    # (measured: 1.1e-14 m)
    for k in rec:
        np.testing.assert_allclose(lc[k][1:], ours[k][1:], rtol=0, atol=1e-6 * max(1.0, np.abs(ours[k]).max()))
    assert lc["hydraulic.x_v"].max() > 0.9 * LIFT


def test_libcosim_gets_the_parameters(fmu_dir):
    from camless_fmu.hosts import run_libcosim

    system = default_system(fmu_dir)
    system.component("lift").parameters.update(lift=5e-3)
    lc = run_libcosim(system, 0.015, record=["lift.x_v_ref"])
    assert lc["lift.x_v_ref"].max() == pytest.approx(5e-3, rel=1e-3)


def test_any_scenario_runs_through_libcosim(fmu_dir, tmp_path):
    out = run_scenario(scenario_from_dict({"name": "lc", "parameters": {"lift": {"rpm": 7000.0}}}),
                       out_dir=tmp_path, fmu_dir=fmu_dir, engine="libcosim")
    assert out.result.status == "complete"
    assert (out.folder / "position.png").exists()
    assert out.metrics["lift"] > 0.9 * LIFT
