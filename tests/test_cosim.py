"""The real FMUs in the master: monolithic agreement, SSP round trip, swapping, scenarios, CLI."""

import json
from pathlib import Path

import numpy as np
import pytest

from camless_fmu.cli import main as cli
from conftest import rewrite_zip
from camless_fmu.cosim.master import Master
from camless_fmu.studies.monolithic import ActuatorConfig, simulate_monolithic
from camless_fmu.studies.checks import InputError
from camless_fmu.studies.runner import run_scenario
from camless_fmu.studies.scenario import ScenarioError, load_scenario, scenario_from_dict
from camless_fmu.cosim.system import SystemError_, default_system, read_ssp, validate_system, write_ssp

ROOT = Path(__file__).resolve().parents[1]
LIFT = 8e-3


def run_system(system, scheme="gauss-seidel", step=20e-6, stop=0.015, record=("hydraulic.x_v", "lift.x_v_ref"),
               propagate_init=True):
    return Master.from_system(system, step=step, scheme=scheme,
                              propagate_init=propagate_init).run(stop, record=list(record))


def test_cosimulation_reproduces_the_monolithic_loop(fmu_dir):
    r = run_system(default_system(fmu_dir))
    mono = simulate_monolithic(ActuatorConfig())
    assert r.status == "complete"
    np.testing.assert_allclose(r["hydraulic.x_v"], mono["x_v"], rtol=0, atol=1e-9 * LIFT)
    np.testing.assert_allclose(r["lift.x_v_ref"], mono["x_v_ref"], rtol=0, atol=1e-12)


@pytest.mark.slow
def test_coupling_error_converges_against_the_tightly_coupled_reference(fmu_dir):
    """The model-based law (no switching on measurements) shows the order; the default controller's
    coupling error at 20 us stays small (docs/results.md, coupling report)."""
    from camless_fmu.analysis.reports import MODEL_BASED
    from camless_fmu.physics.params import ControllerParams

    def errors(ctrl, steps):
        ref = simulate_monolithic(ActuatorConfig(controller=ControllerParams(**ctrl)), step=1e-6)
        out = {}
        for h in steps:
            s = default_system(fmu_dir)
            s.component("controller").parameters.update(ctrl)
            r = run_system(s, step=h)
            k = int(round(20e-6 / h))
            out[h] = np.abs(r["hydraulic.x_v"][::k] - ref["x_v"]).max() / LIFT
        return out

    errs = errors(MODEL_BASED, (20e-6, 10e-6, 5e-6))
    # the figures: the coupling table of `camless-fmu report coupling` (docs/results/coupling.md)
    assert errs[20e-6] < 0.005
    assert errs[20e-6] > errs[10e-6] > errs[5e-6]
    assert errors({}, (20e-6,))[20e-6] < 0.005


def _fmpy_parameter_set(system):
    from camless_fmu.studies.hosts import _parameter_set

    return _parameter_set(system)


@pytest.mark.slow
@pytest.mark.parametrize("drive", ["constant", "closed loop"])
def test_ssp_round_trip_and_fmpy_simulate_ssp(fmu_dir, tmp_path, drive):
    """The exported .ssp runs in fmpy.ssp.simulate_ssp; with the same scheme (Jacobi), the same result."""
    from fmpy.ssp.simulation import simulate_ssp

    system = default_system(fmu_dir)
    if drive == "constant":
        # the controller saturated at 90 V: the plant FMUs in open loop, a well-conditioned comparison
        system.component("controller").parameters.update(V_min=90.0, V_max=90.0 + 1e-9)
    ssp = write_ssp(system, tmp_path / "actuator.ssp")
    back = read_ssp(ssp, extract_to=tmp_path / "x")
    assert [c.name for c in back.components] == [c.name for c in system.components]
    assert set(back.connections) == set(system.connections)
    stop = 5e-3 if drive == "constant" else 0.015
    # fmpy starts every connection at 0; this master normally starts them at the initial
    # outputs (the hold equilibrium). Compared with fmpy's start (a zero drive voltage in the
    # first step, a transient that the hold equilibrium otherwise avoids):
    ours = run_system(back, scheme="jacobi", stop=stop, propagate_init=False)
    theirs = simulate_ssp(str(ssp), stop_time=stop, step_size=20e-6, parameter_set=_fmpy_parameter_set(back))
    # fmpy's rows carry the time before the step and the values after it
    n = min(len(theirs), len(ours.time) - 1)
    x_fmpy, x_ours = theirs["hydraulic.x_v"][:n], ours["hydraulic.x_v"][1:n + 1]
    if drive == "constant":
        assert x_ours.max() > 1e-3                       # the valve moves
        # measured: 1.0e-9 m (the lift-off instant located on slightly different floats)
        np.testing.assert_allclose(x_fmpy, x_ours, rtol=0, atol=1e-6 * LIFT)
    else:
        # fmpy keeps time as a running sum (differences of 1e-11 s in the sample times) and the
        # closed loop carries them along, far below 8 nm sample by sample; both track the profile
        # within 2 % of the lift from fmpy's zero start, open the valve and close it.
        np.testing.assert_allclose(x_fmpy, x_ours, rtol=0, atol=1e-6 * LIFT)
        for x, ref in ((x_fmpy, theirs["lift.x_v_ref"][:n]), (x_ours, ours["lift.x_v_ref"][1:n + 1])):
            assert np.abs(x - ref).max() < 0.02 * LIFT
            assert x.max() > 0.9 * LIFT and x[-1] == 0.0


@pytest.mark.slow
def test_parameters_travel_through_the_ssp(fmu_dir, tmp_path):
    system = default_system(fmu_dir)
    system.component("lift").parameters.update(rpm=7000.0, lift=6e-3)
    back = read_ssp(write_ssp(system, tmp_path / "p.ssp"), extract_to=tmp_path / "x")
    assert back.component("lift").parameters == {"rpm": 7000.0, "lift": 6e-3}
    r = run_system(back, stop=round(720 / (6 * 7000) / 20e-6) * 20e-6)
    assert r["lift.x_v_ref"].max() == pytest.approx(6e-3, rel=1e-3)


@pytest.mark.slow
def test_swapping_the_controller_is_one_source_change(fmu_dir, tmp_path):
    ssp = write_ssp(default_system(fmu_dir), tmp_path / "a.ssp")
    # edit the archive: the controller element's source, and the new FMU beside it
    old = b'source="resources/CascadeController.fmu"'

    def edit(name, data):
        if name == "SystemStructure.ssd":
            assert data.count(old) == 1
            return data.replace(old, b'source="resources/PIDCascadeController.fmu"')
        return data

    swapped = rewrite_zip(ssp, tmp_path / "b.ssp", edit,
                          extra=[(fmu_dir / "PIDCascadeController.fmu", "resources/PIDCascadeController.fmu")])
    system = read_ssp(swapped, extract_to=tmp_path / "x")
    assert Path(system.component("controller").source).name == "PIDCascadeController.fmu"
    r = run_system(system)
    assert r.status == "complete"
    err = np.abs(r["hydraulic.x_v"] - r["lift.x_v_ref"]).max()
    assert err < 0.05 * LIFT


# -- malformed input ------------------------------------------------------------------------------
def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("text,msg", [
    ('name = "x"\nstop = 1\n', "unknown key(s) stop"),
    ('description = "no name"\n', "missing required key 'name'"),
    ('name = "x"\nstep = "fast"\n', "step = 'fast' is not a number; its range is (0, 0.01] s"),
    ('name = "x"\nstep = -1.0\n', "step = -1 s is outside its range (0, 0.01] s"),
    ('name = "x"\nscheme = "magic"\n', "'jacobi' or 'gauss-seidel'"),
    ('name = "x"\nsystem = "missing.ssp"\n', "does not exist"),
    ('name = "x"\n[replace]\ncontroller = "none.fmu"\n', "does not exist"),
    ('name = "x"\nplots = ["pie"]\n', "unknown plot(s) pie"),
    ('name = "x"\n[parameters.lift]\nrpm = [1, 2]\n', "must be a number, a boolean or a text"),
    ('name = "x"\ncycles = 1\nstop_time = 0.01\n', "either 'cycles' or 'stop_time'"),
    ('name = "x\n', "not valid TOML"),
])
def test_malformed_scenarios_stop_with_the_key_named(tmp_path, text, msg):
    p = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    assert msg in str(e.value) and str(p) in str(e.value)


def test_missing_scenario_file(tmp_path):
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "nope.toml")


def test_unknown_component_or_parameter_in_a_scenario(fmu_dir, tmp_path):
    sc = scenario_from_dict({"name": "x", "parameters": {"pump": {"p": 1.0}}})
    with pytest.raises(SystemError_, match="no component 'pump'"):
        run_scenario(sc, out_dir=tmp_path, fmu_dir=fmu_dir)
    sc = scenario_from_dict({"name": "x", "parameters": {"lift": {"rmp": 1.0}}})
    with pytest.raises(InputError, match="no parameter 'rmp'; did you mean 'rpm'"):
        run_scenario(sc, out_dir=tmp_path, fmu_dir=fmu_dir)


@pytest.fixture(scope="module")
def nominal_ssp(fmu_dir, tmp_path_factory):
    """The default system written as SSP once (it packs the five FMUs): the damaged files below
    are made from it."""
    return write_ssp(default_system(fmu_dir), tmp_path_factory.mktemp("ssp") / "a.ssp")


def _edited_ssp(ssp, tmp_path, old, new):
    def edit(name, data):
        if name == "SystemStructure.ssd":
            assert old.encode() in data
            return data.replace(old.encode(), new.encode(), 1)
        return data

    return rewrite_zip(ssp, tmp_path / "bad.ssp", edit)


def test_connection_to_a_missing_port(nominal_ssp, tmp_path):
    bad = _edited_ssp(nominal_ssp, tmp_path, 'endConnector="x_sk"', 'endConnector="x_servo"')
    with pytest.raises(SystemError_, match="HydraulicValvePlant|no input 'x_servo'"):
        validate_system(read_ssp(bad, extract_to=tmp_path / "x"))


def test_unit_mismatch_between_connected_ports(nominal_ssp, tmp_path):
    bad = _edited_ssp(nominal_ssp, tmp_path, 'startElement="servo" startConnector="x_sk"',
                      'startElement="servo" startConnector="F_z"')
    with pytest.raises(SystemError_, match=r"unit mismatch, output in N and input in m"):
        validate_system(read_ssp(bad, extract_to=tmp_path / "x"))


@pytest.mark.parametrize("damage", ["not a zip", "truncated", "no ssd", "bad xml", "missing fmu"])
def test_malformed_ssp_files(nominal_ssp, tmp_path, damage):
    ssp = nominal_ssp
    bad = tmp_path / "bad.ssp"
    raw = ssp.read_bytes()
    if damage == "not a zip":
        bad.write_bytes(b"hello")
    elif damage == "truncated":
        bad.write_bytes(raw[: len(raw) // 3])
    else:
        def edit(name, data):
            if name == "SystemStructure.ssd":
                return None if damage == "no ssd" else (data[:200] if damage == "bad xml" else data)
            if damage == "missing fmu" and name == "resources/PiezoElectrical.fmu":
                return None
            return data

        rewrite_zip(ssp, bad, edit)
    with pytest.raises(SystemError_) as e:
        read_ssp(bad, extract_to=tmp_path / "x")
    assert str(bad) in str(e.value)


def test_broken_fmu_is_reported(tmp_path, fmu_dir):
    from camless_fmu.cosim.system import fmu_ports

    bad = tmp_path / "broken.fmu"
    bad.write_bytes((fmu_dir / "PiezoElectrical.fmu").read_bytes()[:5000])
    with pytest.raises(SystemError_, match="not a valid FMI 2.0 FMU"):
        fmu_ports(bad)


# -- runs and their result folders ----------------------------------------------------------------
@pytest.mark.slow
def test_cli_run_default_writes_the_result_folder(fmu_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc = cli(["run", "--fmus", str(fmu_dir), "--out", "results", "--no-progress"])
    out = capsys.readouterr().out
    assert rc == 0, out
    folder = Path(next(line.split()[-1] for line in out.splitlines() if line.startswith("results")))
    for f in ("signals.csv", "signals.npz", "metadata.json", "position.png", "velocity.png", "voltage.png",
              "servo.png", "forces.png", "error.png", "overview.png"):
        assert (folder / f).exists(), f
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["status"] == "complete" and meta["scheme"] == "gauss-seidel"
    assert set(meta["versions"]) >= {"camless_fmu", "fmpy", "pythonfmu"}
    assert meta["parameters"]["lift"]["parameters"]["rpm"] == 8000.0
    header = (folder / "signals.csv").read_text().splitlines()[0]
    assert header.startswith('"time","lift.x_v_ref"')
    assert not (folder / "INCOMPLETE").exists()
    (folder / "position.png").unlink()
    assert cli(["plot", str(folder)]) == 0                  # redraws the plots from the folder
    assert (folder / "position.png").exists()


def test_failed_run_keeps_what_it_computed(fmu_dir, tmp_path, capsys):
    """Each value within its declared range, the combination refused by the piezo FMU at its
    first step (the coupling k^2 = D_x D_y K_x / C_z reaches 5 with a tenth of the capacitance)."""
    sc = tmp_path / "bad.toml"
    sc.write_text('name = "bad"\ncycles = 1.0\n[parameters.piezo]\nC_z = 1e-6\n')
    rc = cli(["run", str(sc), "--fmus", str(fmu_dir), "--out", str(tmp_path / "r"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "piezo" in err and "coupling" in err and "INCOMPLETE" in err
    folder = next((tmp_path / "r").iterdir())
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["status"] == "failed" and (folder / "INCOMPLETE").exists()
    assert (folder / "signals.csv").exists()


@pytest.mark.slow
def test_cli_validate_list_and_export(fmu_dir, tmp_path, capsys):
    assert cli(["validate", *map(str, sorted(fmu_dir.glob("*.fmu")))]) == 0
    assert cli(["list", "ports", str(fmu_dir / "HydraulicValvePlant.fmu")]) == 0
    assert "x_sk" in capsys.readouterr().out
    assert cli(["list", "ports", "HydraulicValvePlant", "--fmus", str(fmu_dir)]) == 0   # by model name
    assert "v_seat" in capsys.readouterr().out
    assert cli(["list", "ports", "NoSuchModel", "--fmus", str(fmu_dir)]) == 1
    assert "neither an FMU file nor a model name" in capsys.readouterr().err
    assert cli(["list", "scenarios"]) == 0
    out = tmp_path / "e.ssp"
    assert cli(["export-ssp", "--fmus", str(fmu_dir), "-o", str(out)]) == 0
    assert cli(["validate", str(out)]) == 0
    assert cli(["validate", str(tmp_path / "nothing.fmu")]) == 1


@pytest.mark.parametrize("path", sorted((ROOT / "scenarios").glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_scenario_parses(path):
    load_scenario(path)


def test_generated_fmu_tables_are_current():
    """docs/fmus.md, the README's table of the FMUs and the model's table of nominal quantities are
    what the generator writes from the specs and the records (run: python -m camless_fmu.analysis.docgen)."""
    from camless_fmu.analysis.docgen import COMMAND, QUANTITIES, between_markers, fmu_tables, model_quantities, readme_table

    assert (ROOT / "docs" / "fmus.md").read_text() == fmu_tables(), f"run: {COMMAND}"
    readme = (ROOT / "README.md").read_text()
    assert between_markers(readme, COMMAND, readme_table()) == readme, f"run: {COMMAND}"
    model = (ROOT / "docs" / "model.md").read_text()
    assert between_markers(model, QUANTITIES, model_quantities()) == model, f"run: {COMMAND}"
    assert "| mechanics natural frequency sqrt(c_n / a_n) | 2.58e+03 | Hz | derived |" in model


def test_readme_table_of_the_fmus_lists_every_port_once():
    """Every FMU of the registry is a row (or the same ports as a row above it), every port is
    in its row once, and an output is in the coupling column exactly when another FMU has an
    input of its name."""
    from camless_fmu.analysis.docgen import readme_table
    from camless_fmu.fmi.registry import SPECS

    rows = {r.split(" | ")[0].strip("| `"): r.strip("|").split(" | ") for r in readme_table().splitlines()[2:]}
    assert list(rows) == list(SPECS)
    for name, (_, inputs, coupling, other) in rows.items():
        if inputs.startswith("same as "):
            twin = SPECS[inputs.removeprefix("same as ").strip("`")]
            assert (twin.inputs, twin.outputs) == (SPECS[name].inputs, SPECS[name].outputs)
            continue
        fed = {p.name for n, s in SPECS.items() if n != name for p in s.inputs}
        for p in SPECS[name].inputs:
            assert inputs.count(f"`{p.name}`") == 1, (name, p.name)
        for p in SPECS[name].outputs:
            assert (coupling if p.name in fed else other).count(f"`{p.name}`") == 1, (name, p.name)
            assert f"`{p.name}`" not in (other if p.name in fed else coupling), (name, p.name)
    assert "none (parameters `rpm`" in rows["ValveLiftProfile"][1]


def test_a_document_without_the_markers_is_refused(tmp_path):
    from camless_fmu.analysis.docgen import write_docs

    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text("no table here\n")
    with pytest.raises(ValueError, match="README.md: no markers"):
        write_docs(tmp_path)
    (tmp_path / "README.md").write_text("a\n<!-- begin: python -m camless_fmu.analysis.docgen -->\nold\n"
                                         "<!-- end: python -m camless_fmu.analysis.docgen -->\nb\n")
    (tmp_path / "docs" / "model.md").write_text("no table here\n")
    with pytest.raises(ValueError, match="model.md: no markers"):
        write_docs(tmp_path)
    (tmp_path / "docs" / "model.md").write_text("<!-- begin: python -m camless_fmu.analysis.docgen: quantities -->\n"
                                                "<!-- end: python -m camless_fmu.analysis.docgen: quantities -->\n")
    write_docs(tmp_path)
    text = (tmp_path / "README.md").read_text()
    assert text.startswith("a\n") and text.endswith("b\n") and "old" not in text and "| `PositionSensor` |" in text


def test_reports_splice_into_the_documents_between_their_markers(tmp_path):
    from camless_fmu.analysis.reports import splice

    doc = tmp_path / "results.md"
    doc.write_text("intro\n<!-- begin: camless-fmu report force -->\nold 7.1 N\n"
                   "<!-- end: camless-fmu report force -->\nprose\n")
    assert splice(doc, "force", "| peak | 7.3 |\n![f](force.png)", tmp_path / "results")
    text = doc.read_text()
    assert "old" not in text and "| peak | 7.3 |" in text and "](results/force.png)" in text
    assert text.startswith("intro\n") and text.endswith("prose\n")
    assert not splice(doc, "eta", "x", tmp_path)              # no markers: left alone
    assert not splice(tmp_path / "missing.md", "force", "x")


def test_every_report_has_its_place_in_the_documents():
    docs = "".join(p.read_text() for p in (Path(__file__).resolve().parents[1] / "docs").glob("*.md"))
    from camless_fmu.analysis import REPORT_NAMES

    for name in REPORT_NAMES:
        assert f"<!-- begin: camless-fmu report {name} -->" in docs, name


def test_one_physical_quantity_two_fmus_one_value(fmu_dir):
    """The stack stiffness is a parameter of the piezo stage (coupling) and of the servo valve
    (mechanics); a system that gives them two values is refused with both named."""
    from camless_fmu.cosim.system import SystemError_, default_system, validate_system

    s = default_system(fmu_dir)
    validate_system(s)
    s.component("servo").parameters["K_x"] = 6e7
    with pytest.raises(SystemError_, match=r"stiffness of the piezo stack.*piezo\.K_x = 5\.1e\+07, servo\.K_x = 6e\+07"):
        validate_system(s)
    s.component("piezo").parameters["K_x"] = 6e7
    validate_system(s)


def test_published_benchmark_tables_are_those_of_the_recorded_run():
    """docs/development.md and docs/performance.md show the run recorded in benchmarks/bench.json
    (the figures come from `python benchmarks/bench.py --per-fmu --repeat 7 --json ...`)."""
    import json

    rows = {r["case"]: r for r in json.loads((ROOT / "benchmarks" / "bench.json").read_text()) if "us_per_step" in r}
    readme, perf = (ROOT / "docs" / "development.md").read_text(), (ROOT / "docs" / "performance.md").read_text()
    for case in ("master-gs", "master-jacobi", "monolithic", "physics", "bare-fmi", "floor", "pure:physics",
                 "pure:bare-fmi"):
        r = rows[case]
        cell = f"| {r['us_per_step']:.1f} | {r['rtf']:.3f} |"
        assert cell in readme, (case, cell)
        assert f"| {case} |" in perf and cell in perf, (case, cell)
