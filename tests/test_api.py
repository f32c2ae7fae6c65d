"""The Python API: its page against the package's public names, the examples that use it, result
folders that other tools open (CSV with units, MATLAB 5), runs named after what they run, the
build's name, and the FMUs built into the package's own folder."""

from __future__ import annotations

import inspect
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import camless_fmu

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


def _plain(name: str, f) -> str:
    """``name(a, b=1, *, c=None)``: the signature as docs/api.md writes it (no annotations)."""
    sig = inspect.signature(f)
    params = [p.replace(annotation=inspect.Parameter.empty) for p in sig.parameters.values() if p.name != "self"]
    return f"{name}{sig.replace(parameters=params, return_annotation=inspect.Signature.empty)}"


def _methods(cls) -> dict:
    return {m: f for m, f in vars(cls).items() if not m.startswith("_") and inspect.isfunction(f)}


def test_the_api_page_lists_every_public_name_with_its_signature():
    page = (ROOT / "docs" / "api.md").read_text()
    assert set(re.findall(r"^### `([\w.]+)`$", page, re.M)) == set(camless_fmu.__all__)
    assert set(camless_fmu.__all__) <= set(dir(camless_fmu))
    for name in camless_fmu.__all__:
        obj = getattr(camless_fmu, name)
        if inspect.isfunction(obj):
            assert _plain(name, obj) in page, f"docs/api.md: the signature of {name} is not {_plain(name, obj)}"
        elif inspect.isclass(obj):
            for m, f in _methods(obj).items():
                assert _plain(f"{name}.{m}", f) in page, f"docs/api.md: {_plain(f'{name}.{m}', f)}"


def test_every_public_function_has_a_numpydoc_docstring():
    for name in camless_fmu.__all__:
        obj = getattr(camless_fmu, name)
        doc = inspect.getdoc(obj) or ""
        assert doc, name
        if inspect.isfunction(obj):
            if inspect.signature(obj).parameters:
                assert "Parameters\n----------" in doc, name
            assert "Returns\n-------" in doc, name
    for cls in (camless_fmu.SimulationResult, camless_fmu.SweepResult):
        assert "Attributes\n----------" in inspect.getdoc(cls)


def test_the_api_is_not_packed_into_an_fmu():
    """The package's top level names the API without importing it: an FMU's script, which imports
    camless_fmu, ships neither the API nor the layers it runs on."""
    from camless_fmu.fmi.build import runtime_files

    for name in ("PiezoElectrical", "CascadeController"):
        files = runtime_files(name)
        assert "camless_fmu/__init__.py" in files
        assert not [f for f in files if f.startswith(("camless_fmu/api", "camless_fmu/studies", "camless_fmu/cosim"))]


def test_a_run_by_name_with_parameters_is_named_after_them(fmu_dir, tmp_path):
    r = camless_fmu.simulate_scenario("exhaust-8000rpm", {"lift.rpm": 7000, "hydraulic.p_S": "180e5"},
                                      fmu_dir=fmu_dir, output_dir=tmp_path, cycles=0.5)
    assert r.scenario == "exhaust-7000rpm+cycles=0.5+hydraulic.p_S=18000000" and r.based_on == "exhaust-8000rpm"
    assert r.folder.parent == tmp_path and r.folder.name.startswith(f"{r.scenario}_")
    meta = json.loads((r.folder / "metadata.json").read_text())
    assert meta["scenario"]["name"] == r.scenario and meta["scenario"]["based_on"] == "exhaust-8000rpm"
    assert meta["scenario"]["parameters"]["lift"]["rpm"] == 7000.0             # the effective scenario
    assert meta["scenario"]["changes"] == {"cycles": 0.5, "lift.rpm": 7000.0, "hydraulic.p_S": 18e6}
    assert meta["parameters"]["lift"]["parameters"]["rpm"] == 7000.0 == r.parameters["lift"]["rpm"]
    assert meta["parameters"]["hydraulic"]["parameters"]["p_S"] == 18e6
    assert (r.folder / "overview.png").exists() and (r.folder / "error.png").exists()   # the API draws
    # a setting or a parameter equal to the scenario's changes nothing
    assert camless_fmu.validate_scenario("exhaust-8000rpm", {"lift.rpm": 8000}, fmu_dir=fmu_dir)["name"] == \
        "exhaust-8000rpm"


def test_the_result_files_round_trip_with_every_signal_and_its_unit(fmu_dir, tmp_path):
    """signals.csv: names, then units, then samples (read back with the csv module and numpy);
    signals.mat: what scipy.io.loadmat reads, every signal under its MATLAB name with its unit;
    both give back the run's values to the bit."""
    import csv

    from scipy.io import loadmat

    from camless_fmu.cosim.result import mat_name

    r = camless_fmu.simulate_scenario("exhaust-8000rpm", fmu_dir=fmu_dir, output_dir=tmp_path, cycles=0.25)
    assert len(r.names) > 10 and r.units["hydraulic.x_v"] == "m" and r.units["controller.V_in"] == "V"
    lines = (r.folder / "signals.csv").read_text().splitlines()
    assert lines[0] == ",".join(f'"{n}"' for n in ["time", *r.names])
    assert lines[1] == ",".join(f'"{u}"' for u in ["s", *(r.units[n] for n in r.names)])
    with open(r.folder / "signals.csv", newline="") as f:
        names, units = next(csv.reader(f)), next(csv.reader(f))
    assert names == ["time", *r.names] and dict(zip(names, units)) == {"time": "s", **r.units}
    data = np.loadtxt(r.folder / "signals.csv", delimiter=",", skiprows=2)
    assert data.shape == (len(r.time), len(names)) and np.array_equal(data[:, 0], r.time)
    assert all(np.array_equal(data[:, i], r[n]) for i, n in enumerate(names) if i)

    m = loadmat(r.folder / "signals.mat")
    cell = [[str(x[0][0]) if x[0].size else "" for x in m[k]] for k in ("names", "variables", "units")]
    assert cell[0] == ["time", *r.names] and cell[2] == ["s", *(r.units[n] for n in r.names)]
    assert cell[1] == ["time", *(mat_name(n) for n in r.names)]
    for n in r.names:
        assert np.array_equal(m[mat_name(n)].ravel(), r[n]), n
    assert np.array_equal(m["time"].ravel(), r.time)

    back = camless_fmu.load_result(r.folder)
    assert back.names == r.names and back.units == r.units and back.metrics == r.metrics
    assert all(np.array_equal(back[n], r[n]) for n in r.names)
    # the form of fmpy's results, which fmpy's own writer takes
    from fmpy.util import write_csv

    write_csv(tmp_path / "fmpy.csv", back.to_structured())
    assert (tmp_path / "fmpy.csv").read_text().splitlines()[0].startswith('"time","lift.x_v_ref"')
    with pytest.raises(KeyError, match="no signal 'hydraulic.xv'"):
        r["hydraulic.xv"]


def test_a_run_that_ends_during_the_event_gives_no_landing(fmu_dir):
    """A quarter of a cycle at 8000 rpm stops in the middle of the lift: the summary says so
    instead of a seating velocity of 0."""
    r = camless_fmu.simulate_scenario("exhaust-8000rpm", fmu_dir=fmu_dir, cycles=0.25)
    assert r["lift.x_v_ref"][-1] > 0.0
    (position,) = [ln for ln in r.summary().splitlines() if ln.startswith("position")]
    assert position.endswith("; the run ends before the valve lands") and "seating" not in position, position
    full = camless_fmu.simulate_scenario("exhaust-8000rpm", fmu_dir=fmu_dir)
    assert f"seating velocity {full.metrics['seating_velocity']:.3f} m/s" in full.summary()


def test_a_folder_that_holds_no_result_is_named(tmp_path, capsys):
    from camless_fmu.cli import main

    with pytest.raises(FileNotFoundError, match=rf"^{re.escape(str(tmp_path))} is not a result folder \(no metadata.json\)$"):
        camless_fmu.load_result(tmp_path)
    assert main(["plot", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err == f"camless-fmu plot: error: {tmp_path} is not a result folder (no metadata.json)\n", err


def test_the_version_is_the_build_name(capsys):
    from camless_fmu.cli import main

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"camless-fmu {camless_fmu.__version__}"
    assert re.fullmatch(r"\d+\.\d+\.\d+\+[0-9a-f]{10}", camless_fmu.__version__)


def test_the_fmus_go_to_the_packages_own_folder(monkeypatch, tmp_path):
    from camless_fmu.studies import paths

    monkeypatch.delenv("CAMLESS_FMU_DIR", raising=False)
    assert paths.default_fmu_dir() == (paths.CHECKOUT / "fmus" if paths.CHECKOUT else paths.default_fmu_dir())
    monkeypatch.setattr(paths, "CHECKOUT", None)                 # an installed wheel
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert paths.default_fmu_dir() == tmp_path / "camless-fmu" / "fmus"
    monkeypatch.setenv("CAMLESS_FMU_DIR", str(tmp_path / "mine"))
    assert paths.default_fmu_dir() == tmp_path / "mine"


@pytest.mark.slow
def test_run_from_another_folder_writes_only_its_results_there(fmu_dir, tmp_path):
    """``camless-fmu run`` in an empty folder: the FMUs stay in their own folder (here the
    session's, through CAMLESS_FMU_DIR), which the run names; only ``results/`` is written."""
    env = dict(os.environ, CAMLESS_FMU_DIR=str(fmu_dir))
    p = subprocess.run([sys.executable, "-m", "camless_fmu.cli", "run", "--cycles", "0.25", "--no-progress"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert sorted(x.name for x in tmp_path.iterdir()) == ["results"]
    assert f"fmus       {fmu_dir}" in p.stdout
    v = subprocess.run([sys.executable, "-m", "camless_fmu.cli", "--version"], capture_output=True, text=True)
    assert v.stdout.strip() == f"camless-fmu {camless_fmu.__version__}"


@pytest.mark.slow
@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_runs(example, fmu_dir, tmp_path):
    env = dict(os.environ, CAMLESS_FMU_DIR=str(fmu_dir))
    p = subprocess.run([sys.executable, str(example), str(tmp_path / "out")], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert "Traceback" not in p.stderr and p.stdout.strip()
    if example.stem == "own_host":
        # the host wired by hand and this package's master, in the same order: the same loop
        host = float(re.search(r"max position error ([\d.]+) µm", p.stdout).group(1))
        master = camless_fmu.simulate_scenario("exhaust-8000rpm", fmu_dir=fmu_dir)
        assert host == pytest.approx(master.metrics["max_position_error"] * 1e6, abs=0.1)


def test_the_examples_are_the_four_the_readme_names():
    assert [p.stem for p in EXAMPLES] == ["changed_plant", "fmu_alone", "own_host", "sweep"]
    readme = (ROOT / "README.md").read_text()
    assert all(f"examples/{p.name}" in readme for p in EXAMPLES)


def test_the_readme_is_for_users():
    """At most 130 lines; the two commands of the quick start word for word; where to read more
    (the development material lives in docs/development.md)."""
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 130
    for command in ("python3 -m pip install -e . && camless-fmu run\n",
                    'python3 -m pip install -e ".[test]" && python3 -m pytest\n'):
        assert f"```\n{command}```" in readme
    for link in ("docs/import-guide.md", "docs/api.md", "docs/development.md", "CHANGELOG.md", "docs/fmus.md"):
        assert f"]({link})" in readme and (ROOT / link).exists(), link
    assert "<!-- begin: python -m camless_fmu.analysis.docgen -->" in readme
    changelog = (ROOT / "CHANGELOG.md").read_text()
    from camless_fmu._version import RELEASE

    assert f"## {RELEASE} (" in changelog and "## 0.1.0 (" in changelog
