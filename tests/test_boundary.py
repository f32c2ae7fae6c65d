"""Bad input at the boundary: every value a user gives is checked before any FMU runs.

Each row of the table is tried through every way a value reaches a run: the command line
(``run --set``, ``run --step``/``--cycles``), a scenario file (``run FILE.toml``), the Python API
(``camless_fmu.simulate_scenario``) and ``camless-fmu validate`` (which must refuse what ``run``
refuses). Each gives exit status 1 (the API: an ``InputError``) and one line that names the
parameter, the value, its unit and its range, without a traceback; nothing is written.

The parameters are the plant's and the lift profile's, one of each kind (Real, Integer,
Boolean); the check itself knows no names: :func:`test_every_declared_parameter_is_checked`
runs it over every parameter every FMU declares.
"""

from __future__ import annotations

import re
import subprocess
import sys
from dataclasses import dataclass

import pytest

import camless_fmu
from camless_fmu.cli import main

#: the unit and range of the lift profile's speed as its model description declares them
RPM = ("1/min", "[1, 20000] 1/min")


@dataclass(frozen=True)
class Case:
    key: str                  # 'component.parameter', or a run setting ('step', 'cycles')
    value: str                # as typed on the command line
    toml: str                 # as written in a scenario file
    unit: str                 # the unit the message names ('' for none)
    range: str                # the range the message names
    api: object = None        # as given to the API (default: the TOML value's Python form)

    @property
    def setting(self) -> bool:
        return "." not in self.key


CASES = [
    # the table
    Case("lift.rpm", "-5", "-5", *RPM, api=-5),
    Case("lift.rpm", "1e9", "1e9", *RPM, api=1e9),
    Case("lift.rpm", "0", "0", *RPM, api=0),
    Case("lift.rpm", "fast", '"fast"', *RPM, api="fast"),
    Case("step", "0", "0", "s", "(0, 0.01] s", api=0.0),
    Case("cycles", "0", "0", "", "(0, 10000] (no unit)", api=0.0),
    Case("step", "fast", '"fast"', "s", "(0, 0.01] s", api="fast"),
    # one of each kind of parameter
    Case("hydraulic.p_S", "-1", "-1.0", "Pa", "(0, 1e+09] Pa", api=-1.0),                # Real, open lower end
    Case("hydraulic.p_S", "0", "0.0", "Pa", "(0, 1e+09] Pa", api=0.0),
    Case("lift.opening_angle", "nan", "nan", "deg", "[0, 720] deg", api=float("nan")),
    Case("piezo.hysteresis_model", "5", "5", "", "[0, 1] (no unit)", api=5),            # Integer
    Case("piezo.hysteresis_model", "0.5", "0.5", "", "[0, 1] (no unit)", api=0.5),
    Case("piezo.start_charged", "2", "2", "", "false or true (no unit)", api=2),        # Boolean
    Case("piezo.start_charged", "maybe", '"maybe"', "", "false or true (no unit)", api="maybe"),
]
IDS = [f"{c.key}={c.value}" for c in CASES]


def _check_line(text: str, case: Case):
    """One line naming the parameter, the value, its unit and its range; no traceback."""
    assert "Traceback" not in text, text
    lines = [line for line in text.strip().splitlines() if line.strip()]
    assert len(lines) == 1, text
    line = lines[0]
    m = re.search(rf"(?:^|\s){re.escape(case.key)} = (\S+)", line)
    assert m, line
    shown = m.group(1).strip("'")
    try:
        assert float(shown) == float(case.value) or (shown == case.value == "nan")
    except ValueError:
        assert shown == case.value.strip('"'), line
    assert case.range in line, line
    assert (case.unit in line) if case.unit else ("no unit" in line), line


def _scenario(tmp_path, case: Case):
    """A scenario file that sets the case's value (and nothing else wrong)."""
    if case.setting:
        body = f'name = "bad"\n{case.key} = {case.toml}\n'
    else:
        comp, name = case.key.split(".", 1)
        body = f'name = "bad"\ncycles = 0.1\n[parameters.{comp}]\n{name} = {case.toml}\n'
    path = tmp_path / "bad.toml"
    path.write_text(body)
    return path


def _cli_args(case: Case):
    return [f"--{case.key}", case.value] if case.setting else ["--set", f"{case.key}={case.value}"]


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_command_line(case, fmu_dir, tmp_path, capsys):
    rc = main(["run", "--fmus", str(fmu_dir), "--out", str(tmp_path / "r"), "--no-progress", *_cli_args(case)])
    out, err = capsys.readouterr()
    assert rc == 1
    _check_line(err, case)
    assert not (tmp_path / "r").exists()                  # refused before anything ran


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_scenario_file(case, fmu_dir, tmp_path, capsys):
    path = _scenario(tmp_path, case)
    rc = main(["run", str(path), "--fmus", str(fmu_dir), "--out", str(tmp_path / "r"), "--no-progress"])
    out, err = capsys.readouterr()
    assert rc == 1
    _check_line(err, case)
    assert str(path) in err                               # the file named
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_validate_refuses_what_run_refuses(case, fmu_dir, tmp_path, capsys):
    path = _scenario(tmp_path, case)
    assert main(["validate", str(path), "--fmus", str(fmu_dir)]) == 1
    _check_line(capsys.readouterr().out, case)
    # the same value given on validate's command line, on a scenario that is valid
    assert main(["validate", "exhaust-8000rpm", "--fmus", str(fmu_dir), *_cli_args(case)]) == 1
    _check_line(capsys.readouterr().out, case)


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_api(case, fmu_dir, tmp_path):
    kw = ({"step_size" if case.key == "step" else case.key: case.api} if case.setting
          else {"parameters": {case.key: case.api}})
    for call in (camless_fmu.simulate_scenario, camless_fmu.validate_scenario):
        with pytest.raises(camless_fmu.InputError) as e:
            call("exhaust-8000rpm", fmu_dir=fmu_dir, **kw)
        _check_line(str(e.value), case)
    with pytest.raises(camless_fmu.InputError) as e:          # the scenario file, through the API
        camless_fmu.simulate_scenario(_scenario(tmp_path, case), fmu_dir=fmu_dir, output_dir=tmp_path / "r")
    _check_line(str(e.value), case)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("argv,expected", [
    (["--set", "rpm=7000"], "'rpm' is not COMPONENT.PARAMETER (components: controller, piezo"),
    (["--set", "lift.rmp=7000"], "component lift has no parameter 'rmp'; did you mean 'rpm'?"),
    (["--set", "pump.p=1"], "the system has no component 'pump'"),
    (["--set", "lift.rpm"], "expected COMPONENT.PARAMETER=VALUE"),
    (["--scheme", "magic"], "scheme = 'magic' is not one of jacobi, gauss-seidel"),
    (["--cycles", "1e-7"], "stop_time = 1.5e-09 s (1e-07 cycles at 8000 1/min) is shorter than one step of 2e-05 s"),
    (["--engine", "nowhere"], "invalid choice: 'nowhere'"),
])
def test_other_refusals_are_one_line_too(argv, expected, fmu_dir, tmp_path, capsys):
    rc = main(["run", "--fmus", str(fmu_dir), "--out", str(tmp_path), "--no-progress", *argv])
    err = capsys.readouterr().err
    assert rc == 1 and expected in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err


def test_a_stop_time_that_is_not_a_whole_number_of_steps(fmu_dir, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nstop_time = 0.01501\n')
    with pytest.raises(camless_fmu.InputError, match=r"stop_time = 0\.01501 s is not a whole number of 2e-05 s steps"):
        camless_fmu.validate_scenario(path, fmu_dir=fmu_dir)


def test_every_declared_parameter_is_checked(fmu_dir):
    """Over every parameter of every FMU (the controllers' included, whatever their names): the
    start value passes, a value beyond the declared range is refused with the parameter, the
    value, the unit and the range in one line."""
    from camless_fmu.cosim.system import fmu_ports
    from camless_fmu.studies.checks import InputError, check_parameters, declarations

    fmus = sorted(fmu_dir.glob("*.fmu"))
    assert len(fmus) >= 7
    kinds = set()
    for path in fmus:
        ports = {"c": fmu_ports(path)}
        for name, d in declarations("c", ports["c"]).items():
            kinds.add(d.type)
            assert check_parameters({f"c.{name}": d.start}, ports)          # the start value is valid
            bad = {"Boolean": 2, "Integer": (d.max or 0) + 1}.get(d.type, (d.max if d.max is not None else 0) * 2 + 1)
            with pytest.raises(InputError) as e:
                check_parameters({f"c.{name}": bad}, ports)
            line = str(e.value)
            assert "\n" not in line and f"c.{name} = " in line and d.range_text() in line, line
            assert (d.unit in line) if d.unit else ("no unit" in line), line
    assert kinds == {"Real", "Integer", "Boolean"}


def test_the_open_lower_ends_come_from_the_parameter_records(fmu_dir):
    """FMI 2.0 declares closed ranges; the records say which lower ends are open, and 0 is then
    refused at the boundary as the FMU would refuse it at its first step."""
    from dataclasses import fields

    from camless_fmu.cosim.system import fmu_ports
    from camless_fmu.fmi.registry import SPECS
    from camless_fmu.studies.checks import declarations

    for name, spec in SPECS.items():
        decl = declarations("c", fmu_ports(fmu_dir / f"{name}.fmu"))
        for prefix, rec in spec.params:
            for f in fields(rec):
                assert decl[prefix + f.name].lo_open == bool(f.metadata.get("lo_open")), (name, f.name)


@pytest.mark.slow
@pytest.mark.parametrize("argv", [["--set", "lift.rpm=-5"], ["--step", "0"], ["--set", "piezo.start_charged=2"]])
def test_the_console_command_exits_1_with_one_line(argv, fmu_dir, tmp_path):
    """As a user runs it: a new process, the status it exits with, nothing but the line."""
    p = subprocess.run([sys.executable, "-m", "camless_fmu.cli", "run", "--fmus", str(fmu_dir), "--no-progress",
                        *argv], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert p.returncode == 1 and p.stdout == "" and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "Traceback" not in p.stderr and not list(tmp_path.iterdir())


def test_a_system_files_parameter_bindings_are_checked_too(fmu_dir, tmp_path, capsys):
    """An .ssp binds parameter values of its own: validate and a scenario that runs the system
    refuse one outside its range, naming the file."""
    from camless_fmu.cosim.system import default_system, write_ssp

    system = default_system(fmu_dir)
    system.component("hydraulic").parameters["p_S"] = -1.0
    ssp = write_ssp(system, tmp_path / "bad.ssp")
    assert main(["validate", str(ssp)]) == 1
    out = capsys.readouterr().out
    assert "hydraulic.p_S = -1 Pa is outside its range (0, 1e+09] Pa" in out and str(ssp) in out
    sc = tmp_path / "s.toml"
    sc.write_text('name = "s"\nsystem = "bad.ssp"\n')
    with pytest.raises(camless_fmu.InputError, match=r"bad\.ssp: hydraulic\.p_S = -1 Pa is outside its range"):
        camless_fmu.validate_scenario(sc)


def test_validate_names_a_scenario_it_cannot_find(capsys):
    assert main(["validate", "exhaust-9000rpm"]) == 1
    out = capsys.readouterr().out
    assert out.startswith("exhaust-9000rpm: no scenario 'exhaust-9000rpm' (looked for") and out.count("\n") == 1, out


def test_the_band_of_an_import_check_is_checked_before_the_kit(tmp_path, capsys):
    assert main(["check-import", "PiezoElectrical", str(tmp_path / "mine.csv"), "--kits", str(tmp_path),
                 "--tolerance", "-1"]) == 1
    err = capsys.readouterr().err
    assert err == "camless-fmu check-import: error: tolerance = -1 is outside its range (0, 1] (no unit)\n", err


def test_numpy_scalars_are_numbers_and_booleans(fmu_dir):
    """A value from a numpy array (a loop over ``np.arange``, a grid) is checked as the number or
    the Boolean it is, and comes back as the plain Python value the FMU takes."""
    import numpy as np

    from camless_fmu.studies.checks import Declaration, check_value

    v = camless_fmu.validate_scenario("exhaust-8000rpm", {"lift.rpm": np.arange(6000, 8001, 1000)[1],
                                                           "piezo.start_charged": np.bool_(False),
                                                           "piezo.hysteresis_model": np.int64(1)}, fmu_dir=fmu_dir)
    assert v["changes"]["lift.rpm"] == 7000.0 and type(v["changes"]["lift.rpm"]) is float
    assert v["name"].startswith("exhaust-7000rpm")
    with pytest.raises(camless_fmu.InputError, match=r"^lift\.rpm = -5 1/min is outside its range \[1, 20000\] 1/min$"):
        camless_fmu.validate_scenario("exhaust-8000rpm", {"lift.rpm": np.float32(-5)}, fmu_dir=fmu_dir)
    assert check_value(Declaration("b", "Boolean"), np.bool_(True)) is True
    assert check_value(Declaration("n", "Integer", "", 0, 3), np.int32(2)) == 2


def test_the_tables_ranges_are_those_the_fmus_declare(fmu_dir):
    """The units and ranges the table expects, read from the model descriptions with fmpy alone
    (the lower end of p_S is open: the parameter record says so, FMI 2.0 cannot)."""
    from fmpy import read_model_description

    def declared(model, name):
        v = next(v for v in read_model_description(str(fmu_dir / f"{model}.fmu")).modelVariables if v.name == name)
        return v.unit, f"{float(v.min):g}, {float(v.max):g}] {v.unit}"

    assert declared("ValveLiftProfile", "rpm") == (RPM[0], RPM[1][1:])
    p_S = next(c for c in CASES if c.key == "hydraulic.p_S")
    assert declared("HydraulicValvePlant", "p_S") == (p_S.unit, p_S.range[1:])
