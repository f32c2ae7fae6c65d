"""The FMUs in hosts this project did not write: OSP libcosim, a plain C importer, fmpy's
container FMU; and an FMU copied away from the source tree."""

import numpy as np
import pytest

from camless_fmu.studies.runner import run_scenario, simulate_system
from camless_fmu.studies.scenario import scenario_from_dict
from camless_fmu.cosim.system import default_system
from conftest import without_the_project


LIFT = 8e-3


@pytest.mark.slow
def test_libcosim_runs_the_actuator_like_the_master(fmu_dir):
    from camless_fmu.studies.hosts import run_libcosim

    system = default_system(fmu_dir)
    rec = ["hydraulic.x_v", "controller.V_in", "lift.x_v_ref"]
    lc = run_libcosim(system, 0.015, record=rec)
    ours = simulate_system(system, scheme="jacobi", record=rec)
    assert lc.status == "complete" and lc.steps_done == 750
    # libcosim's fixed-step algorithm is Jacobi; after the first step the trajectories agree to
    # the rounding of the time each host hands the FMUs (measured 2.2e-16 m, 3.7e-10 V and 7.8e-18 m;
    # the bands are ten times that, rounded up)
    band = {"hydraulic.x_v": 3e-15, "controller.V_in": 4e-9, "lift.x_v_ref": 1e-16}
    for k in rec:
        np.testing.assert_allclose(lc[k][1:], ours[k][1:], rtol=0, atol=band[k])
    assert lc["hydraulic.x_v"].max() > 0.9 * LIFT


@pytest.mark.slow
def test_libcosim_gets_the_parameters(fmu_dir):
    from camless_fmu.studies.hosts import run_libcosim

    system = default_system(fmu_dir)
    system.component("lift").parameters.update(lift=5e-3)
    lc = run_libcosim(system, 0.015, record=["lift.x_v_ref"])
    assert lc["lift.x_v_ref"].max() == pytest.approx(5e-3, rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["ecos", "ssp", "fmu-container"])
def test_the_other_jacobi_hosts_get_the_parameters_and_run_the_loop(fmu_dir, engine):
    """Vico/ecos, fmpy's simulate_ssp and the FMU Container: the physical wiring, a Real and a
    Boolean parameter reach the FMUs (the profile's lift; the paper's law, whose valve stays
    open), and the default loop lands."""
    from camless_fmu.studies.hosts import ENGINES

    run = ENGINES[engine][0]
    rec = ["lift.x_v_ref", "hydraulic.x_v"]
    system = default_system(fmu_dir)
    system.component("lift").parameters.update(lift=5e-3)
    r = run(system, 0.015, record=rec)
    assert r.status == "complete"
    assert r["lift.x_v_ref"].max() == pytest.approx(5e-3, rel=1e-3)
    event = r["lift.x_v_ref"] > 0      # (simulate_ssp's zero inputs of the first step lift the valve
    #                                      by 0.15 mm before the event: docs/results.md, hosts)
    assert np.abs(r["hydraulic.x_v"] - r["lift.x_v_ref"])[event].max() < 0.02 * 5e-3
    assert abs(r["hydraulic.x_v"][-1]) < 1e-6          # landed
    paper = default_system(fmu_dir)
    paper.component("controller").parameters.update(paper_law=True)
    p = run(paper, 0.015, record=rec)
    assert np.abs(p["hydraulic.x_v"] - r["hydraulic.x_v"]).max() > 1e-4   # another law ran


@pytest.mark.slow
def test_any_scenario_runs_through_libcosim(fmu_dir, tmp_path):
    out = run_scenario(scenario_from_dict({"name": "lc", "parameters": {"lift": {"rpm": 7000.0}}}),
                       out_dir=tmp_path, fmu_dir=fmu_dir, engine="libcosim")
    assert out.result.status == "complete"
    assert (out.folder / "signals.csv").exists() and (out.folder / "metadata.json").exists()
    assert out.metrics["lift"] > 0.9 * LIFT


# -- a plain C importer -----------------------------------------------------------------------------
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

C_SOURCE = Path(__file__).parent / "c" / "fmi2_importer.c"

CASES = {   # FMU: (input, value, outputs)
    "PiezoElectrical": ("V_in", 80.0, ["V_z", "i", "dx_p"]),
    "MechanicalServoValve": ("dx_p", 30e-6, ["x_p", "x_sk", "F_z"]),
    "HydraulicValvePlant": ("x_sk", 0.45e-3, ["x_v", "v_v", "p"]),
    "ValveLiftProfile": (None, 0.0, ["x_v_ref", "v_v_ref", "crank_angle"]),
    "CascadeController": ("x_v_ref", 1e-3, ["V_in", "x_sk_ref", "s_outer"]),
    "PIDCascadeController": ("x_v_ref", 1e-3, ["V_in", "x_sk_ref"]),
    "PositionSensor": ("x_v_true", 2e-3, ["x_v"]),
}


@pytest.fixture(scope="module")
def importer(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    exe = tmp_path_factory.mktemp("c") / "fmi2_importer"
    subprocess.run([cc, "-O2", "-Wall", "-Werror", "-o", str(exe), str(C_SOURCE), "-ldl"], check=True)
    return exe


def _fmpy_reference(path, inp, value, outs, n, h):
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    from camless_fmu.cosim.slaves import extracted

    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=extracted(path), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="ref")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    rows = []
    for k in range(n):
        if inp:
            f.setReal([vr[inp]], [value])
        f.doStep(k * h, h)
        rows.append([(k + 1) * h] + f.getReal([vr[o] for o in outs]))
    f.terminate()
    f.freeInstance()
    return np.array(rows), md, vr


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_each_fmu_in_a_plain_c_importer(fmu_dir, tmp_path, importer, name):
    inp, value, outs = CASES[name]
    path = str(fmu_dir / f"{name}.fmu")
    n, h = 60, 20e-6
    ref, md, vr = _fmpy_reference(path, inp, value, outs, n, h)
    unzip = tmp_path / "fmu"
    with zipfile.ZipFile(path) as z:
        z.extractall(unzip)
    # no LD_PRELOAD, PYTHONHOME or PYTHONPATH: the FMU finds libpython and its environment
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    p = subprocess.run([str(importer), str(unzip), md.coSimulation.modelIdentifier, md.guid, repr(h), str(n),
                        str(vr[inp]) if inp else "-1", repr(value)] + [str(vr[o]) for o in outs],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]        # a normal exit, destructors included
    lines = p.stdout.strip().splitlines()
    assert lines[-1] == "state-roundtrip ok"
    got = np.array([[float(x) for x in line.split(",")] for line in lines[:-1]])
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-300)


@pytest.mark.slow
def test_fmu_runs_copied_away_from_the_source_tree(fmu_dir, tmp_path):
    """An FMU copied elsewhere runs with the same Python and its dependencies, without this
    project importable: its own copy of camless_fmu in resources/ is used."""
    fmu = tmp_path / "away" / "MechanicalServoValve.fmu"
    fmu.parent.mkdir()
    shutil.copy(fmu_dir / "MechanicalServoValve.fmu", fmu)
    script = tmp_path / "run.py"
    script.write_text(
        without_the_project() +
        "import sys\n"
        "import fmpy, numpy as np\n"
        "sig = np.array([(0.0, 30e-6), (1.0, 30e-6)], dtype=[('time', float), ('dx_p', float)])\n"
        "r = fmpy.simulate_fmu(sys.argv[1], stop_time=2e-3, output_interval=20e-6, input=sig, output=['x_p'])\n"
        "import camless_fmu\n"
        "print(camless_fmu.__file__)\n"
        "print(repr(float(r['x_p'][-1])), flush=True)\n")
    p = subprocess.run([sys.executable, "-I", str(script), str(fmu)], capture_output=True, text=True,
                       cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]        # a normal exit, the interpreter finalized
    where, x = p.stdout.strip().splitlines()[-2:]
    assert "/resources/camless_fmu/" in where
    # the static gain of eq. (17): c_n x_p = K_x dx_p + W F_sk, F_sk at its start value (the hold point's)
    from camless_fmu.physics.rest import hold_point

    assert float(x) == pytest.approx((5.1e7 * 30e-6 + 10 * hold_point()["F_sk"]) / 5.4e7, rel=1e-6)


def test_fmu_refuses_to_run_with_other_code_loaded(fmu_dir, tmp_path, runner):
    """All pythonfmu FMUs of a process share the camless_fmu loaded first; an FMU built with other
    variables detects it and refuses to step instead of reading the wrong value references."""
    src = fmu_dir / "PositionSensor.fmu"
    bad = tmp_path / "PositionSensor.fmu"
    from conftest import rewrite_zip

    rewrite_zip(src, bad, lambda name, data: data.replace(b'name="noise_rms"', b'name="noise_sigma"')
                if name == "modelDescription.xml" else data)
    r = runner(str(bad))
    r.init_done()
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException):
        r.step(20e-6)
    assert any("does not match the variables" in m for _, m in r.messages)


# -- the whole actuator as one FMU -------------------------------------------------------------------
@pytest.mark.slow
def test_container_fmu_validates_and_steps_like_the_master(fmu_dir, tmp_path):
    import json

    import fmpy
    import fmpy.validation

    from camless_fmu.cli import main as cli

    out = tmp_path / "CamlessActuator.fmu"
    assert cli(["build-container", "--fmus", str(fmu_dir), "-o", str(out)]) == 0
    assert fmpy.validation.validate_fmu(str(out)) == []
    with zipfile.ZipFile(out) as z:
        conf = json.loads(z.read("resources/container.json"))
    assert {c["variableType"] for c in conf["connections"]} == {"Float64"}      # workaround 1
    md = fmpy.read_model_description(str(out))
    assert md.modelVariables[0].name == "time" and md.modelVariables[0].valueReference == 0   # workaround 2
    assert len(md.outputs) == len(md.modelVariables) - 1                          # workaround 3
    r = fmpy.simulate_fmu(str(out), stop_time=0.015, step_size=20e-6, output_interval=20e-6)
    np.testing.assert_allclose(r["time"], np.arange(751) * 20e-6, atol=1e-12)
    ours = simulate_system(default_system(fmu_dir), scheme="jacobi",
                           record=["hydraulic.x_v", "controller.V_in", "servo.F_load"])
    # the container steps its FMUs Jacobi-wise at 20 us: the master's Jacobi trajectory (measured: identical)
    for k in ("hydraulic.x_v", "controller.V_in", "servo.F_load"):
        np.testing.assert_allclose(r[k], ours[k], rtol=0, atol=1e-9 * max(1.0, np.abs(ours[k]).max()))


@pytest.mark.slow
def test_import_guide_commands(fmu_dir, tmp_path):
    """The commands of docs/import-guide.md, as a user types them."""
    env = dict(os.environ)
    p = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu_dir / "CascadeController.fmu")],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0 and "No problems found" in p.stdout
    guide = (Path(__file__).resolve().parents[1] / "docs" / "import-guide.md").read_text()
    check = next(line for line in guide.splitlines() if line.startswith('python3 -c "import numpy, sysconfig'))
    p = subprocess.run(check.replace("python3", sys.executable, 1), shell=True, capture_output=True, text=True,
                       timeout=120)
    shared, version = p.stdout.split()
    assert shared == "1" and version[0].isdigit()


def test_export_library_is_corrected(fmu_dir, tmp_path):
    """The built Linux binaries: the loader as the FMU's library, linking no libpython and with no
    run path, and beside it pythonfmu's library with the unload finalizer that released its state
    a second time at exit pointed at the empty _fini."""
    import struct

    from camless_fmu.fmi.binary import STOCK_LIBRARY, _sections, disable_unload_finalizer

    with zipfile.ZipFile(fmu_dir / "CascadeController.fmu") as z:
        data = z.read(f"binaries/linux64/{STOCK_LIBRARY}")
        loader = z.read("binaries/linux64/CascadeController.so")
    assert disable_unload_finalizer(data) == (data, False)      # nothing left to correct
    sec = _sections(data)
    fa = sec[".fini_array"]
    entries = [struct.unpack_from("<Q", data, fa["offset"] + i)[0] for i in range(0, fa["size"], 8)]
    fini = next(v for off in range(sec[".dynamic"]["offset"], sec[".dynamic"]["offset"] + sec[".dynamic"]["size"], 16)
                for tag, v in [struct.unpack_from("<qQ", data, off)] if tag == 13)
    assert fini in entries
    so = tmp_path / "lib.so"
    so.write_bytes(loader)
    dynamic = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True).stdout
    assert "Shared library: [libpython" not in dynamic and "(RPATH)" not in dynamic and "(RUNPATH)" not in dynamic


@pytest.mark.slow
def test_fmpy_script_exits_cleanly(fmu_dir, tmp_path):
    """A plain fmpy script that instantiates, steps, frees and returns from the interpreter
    normally (finalization included); 30 runs per FMU in benchmarks/exit_clean.py."""
    script = tmp_path / "run.py"
    script.write_text(
        "import sys\n"
        "from fmpy import extract, read_model_description\n"
        "from fmpy.fmi2 import FMU2Slave\n"
        "md = read_model_description(sys.argv[1])\n"
        "f = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1], unzipdir=sys.argv[2]),\n"
        "              modelIdentifier=md.coSimulation.modelIdentifier, instanceName='x')\n"
        "f.instantiate(); f.setupExperiment(startTime=0.0)\n"
        "f.enterInitializationMode(); f.exitInitializationMode()\n"
        "for k in range(50):\n"
        "    f.doStep(k * 20e-6, 20e-6)\n"
        "f.terminate(); f.freeInstance()\n")
    for name in ("PiezoElectrical", "CascadeController"):
        for k in range(3):
            unzip = tmp_path / f"{name}-{k}"
            p = subprocess.run([sys.executable, str(script), str(fmu_dir / f"{name}.fmu"), str(unzip)],
                               capture_output=True, text=True, timeout=120)
            assert p.returncode == 0, (name, p.returncode, p.stderr[-500:])


@pytest.mark.slow
def test_a_test_session_with_fmus_loaded_exits_normally(fmu_dir, tmp_path):
    """A pytest session that loads the FMUs into its interpreter and steps them ends with
    pytest's own status, through the interpreter's normal finalization, twice in a row
    (this suite's conftest leaves the same way: a crash at teardown would show as a failure)."""
    test = tmp_path / "test_one.py"
    test.write_text(
        "import os\n"
        "from camless_fmu.cosim.master import Master\n"
        "from camless_fmu.cosim.system import default_system\n"
        "def test_run():\n"
        "    assert Master.from_system(default_system(os.environ['FMUS'])).run(2e-3).status == 'complete'\n")
    for _ in range(2):
        p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(test)],
                           capture_output=True, text=True, cwd=tmp_path, timeout=300,
                           env=dict(os.environ, FMUS=str(fmu_dir)))
        assert p.returncode == 0, (p.returncode, p.stdout[-1000:], p.stderr[-1000:])
        assert "1 passed" in p.stdout and "corrupted" not in p.stderr + p.stdout


@pytest.mark.slow
def test_the_master_unpacks_each_fmu_once_and_leaves_nothing_behind(fmu_dir, tmp_path):
    """Every slave of one FMU shares one unpacked folder; the folders go when the process ends,
    a script's or the console script's."""
    from camless_fmu.cosim.slaves import FmuSlave, extracted

    a = FmuSlave("a", fmu_dir / "PiezoElectrical.fmu")
    b = FmuSlave("b", fmu_dir / "PiezoElectrical.fmu")
    assert a.unzip_dir == b.unzip_dir == extracted(fmu_dir / "PiezoElectrical.fmu")
    assert FmuSlave("c", fmu_dir / "ValveLiftProfile.fmu").unzip_dir != a.unzip_dir

    script = tmp_path / "run.py"
    script.write_text(
        "import sys\n"
        "from camless_fmu.cosim.master import Master\n"
        "from camless_fmu.cosim.system import default_system\n"
        "for _ in range(3):\n"
        "    r = Master.from_system(default_system(sys.argv[1])).run(1e-3)\n"
        "print(r.status, flush=True)\n")
    for i, cmd in enumerate([[sys.executable, str(script), str(fmu_dir)],
                             [sys.executable, "-m", "camless_fmu.cli", "run", "--fmus", str(fmu_dir),
                              "--cycles", "0.1", "--out", str(tmp_path / "out"), "--no-progress"]]):
        tmp = tmp_path / f"tmp{i}"
        tmp.mkdir()
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                           env=dict(os.environ, TMPDIR=str(tmp)))
        assert p.returncode == 0, p.stderr[-2000:]
        assert list(tmp.iterdir()) == [], [x.name for x in tmp.iterdir()]


def test_two_instances_of_one_fmu_share_its_folder_and_outlive_each_other(fmu_dir):
    """Two live instances of the same FMU (one unpacked folder, one loaded library) step
    independently, and the second keeps stepping after the first is freed."""
    from camless_fmu.cosim.slaves import FmuSlave

    a, b = (FmuSlave(n, fmu_dir / "PiezoElectrical.fmu") for n in ("a", "b"))
    assert a.unzip_dir == b.unzip_dir
    for s in (a, b):
        s.instantiate(0.0, 0.01)
        s.enter_init()
        s.exit_init()
        s.bind(["V_in", "F_z"], ["V_z"])
    for s, V in ((a, 80.0), (b, 100.0)):
        s.set_inputs([V, 0.0])
        for k in range(50):
            s.do_step(k * 20e-6, 20e-6)
    V_a, V_b = a.get_outputs()[0], b.get_outputs()[0]
    assert V_a < V_b - 10.0          # each instance its own state
    a.terminate()
    a.free()
    b.do_step(50 * 20e-6, 20e-6)
    assert b.get_outputs()[0] == pytest.approx(V_b, abs=0.1)
    b.terminate()
    b.free()
