"""The same components as FMI 3.0 co-simulation FMUs (pythonfmu3), run by the master."""

import subprocess
import sys

import numpy as np
import pytest
import pythonfmu3  # noqa: F401 - a dependency: a broken install fails here, it is not skipped

from camless_fmu.studies.runner import simulate_system
from camless_fmu.cosim.system import default_system
from camless_fmu.fmi.registry import SPECS

pytestmark = pytest.mark.slow       # the FMI 3.0 FMUs are built for this module


@pytest.fixture(scope="module")
def fmu3_dir(tmp_path_factory):
    from camless_fmu.cli import main as cli

    d = tmp_path_factory.mktemp("fmi3")
    assert cli(["build", "--fmi", "3", "--dest", str(d)]) == 0
    return d


def test_every_fmi3_fmu_validates(fmu3_dir):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    for name in SPECS:
        path = fmu3_dir / f"{name}.fmu"
        assert validate_fmu(str(path)) == [], name
        md = read_model_description(str(path))
        assert md.fmiVersion == "3.0" and md.coSimulation.canGetAndSetFMUstate
        units = {v.name: v.unit for v in md.modelVariables}
        assert units["time"] == "s"
        assert all(units[v["name"]] == (v["unit"] or None) for v in SPECS[name].variables() if v["kind"] == "real")


def test_fmi3_closed_loop_gives_the_fmi2_trajectory(fmu_dir, fmu3_dir, tmp_path):
    """The FMI 3.0 actuator in the master (in a process of its own: pythonfmu and pythonfmu3
    FMUs do not share one interpreter) against the FMI 2.0 one, within 1e-9 m (measured: 0)."""
    ref = simulate_system(default_system(fmu_dir), record=["hydraulic.x_v", "controller.V_in"])
    out = tmp_path / "x3.npz"
    code = ("import numpy as np, os, sys\n"
            "from camless_fmu.studies.runner import simulate_system\n"
            "from camless_fmu.cosim.system import default_system\n"
            "r = simulate_system(default_system(sys.argv[1]), record=['hydraulic.x_v', 'controller.V_in'])\n"
            "np.savez(sys.argv[2], x=r['hydraulic.x_v'], V=r['controller.V_in'], status=r.status)\n"
            "sys.stdout.flush()\n")
    p = subprocess.run([sys.executable, "-c", code, str(fmu3_dir), str(out)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    r3 = np.load(out)
    assert str(r3["status"]) == "complete"
    assert np.abs(r3["x"] - ref["hydraulic.x_v"]).max() <= 1e-9
    assert np.abs(r3["V"] - ref["controller.V_in"]).max() <= 1e-6
