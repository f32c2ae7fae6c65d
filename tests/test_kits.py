"""Import test kits: the cross-check layout, replays in three hosts, and wrong results caught."""

import numpy as np
import pytest

from camless_fmu.analysis.kits import KITS, REPLAYS, build_kits, check_import, kit_dir, read_csv, write_result_csv
from camless_fmu.cli import main as cli


@pytest.fixture(scope="module")
def kits(fmu_dir, tmp_path_factory):
    dest = tmp_path_factory.mktemp("kits")
    build_kits(dest, fmu_dir)
    return dest


def test_every_declared_fmu_has_a_kit():
    from camless_fmu.fmi.registry import FMUS

    assert list(KITS) == list(FMUS)
    assert all(kit.model == name for name, kit in KITS.items())


@pytest.mark.slow
def test_every_kit_passes_fmpys_validator(kits):
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    for model in KITS:
        folder = kit_dir(kits, model)
        assert validate_test_fmu(str(folder)) == [], model
        for suffix in (".fmu", "_ref.csv", "_ref.opt"):
            assert (folder / f"{model}{suffix}").exists()
        assert (folder / f"{model}_in.csv").exists() == (KITS[model].inputs is not None)
        assert "check-import" in (folder / "ReadMe.md").read_text()


@pytest.mark.slow
def test_kit_inputs_exercise_the_component(kits):
    ref = {m: read_csv(kit_dir(kits, m) / f"{m}_ref.csv") for m in KITS}
    assert np.ptp(ref["PiezoElectrical"]["V_a"]) > 15.0               # through the band both ways
    assert ref["HydraulicValvePlant"]["x_v"].max() > 1e-3             # lifts off, flies
    assert ref["HydraulicValvePlant"]["x_v"][-1] == 0.0               # and lands
    assert np.ptp(ref["CascadeController"]["V_in"]) > 50.0
    assert np.ptp(ref["MechanicalServoValve"]["x_sk"]) > 0.3e-3


@pytest.mark.slow
@pytest.mark.parametrize("host", list(REPLAYS))
def test_each_kit_replayed_in_a_host_passes_check_import(kits, host, tmp_path):
    for model in KITS:
        result = write_result_csv(tmp_path / f"{model}_{host}.csv", REPLAYS[host](model, kits=kits))
        assert cli(["check-import", model, str(result), "--kits", str(kits)]) == 0, (host, model)


@pytest.mark.slow
def test_a_wrong_result_fails_with_the_signal_named(kits, tmp_path, capsys):
    model = "MechanicalServoValve"
    ref = read_csv(kit_dir(kits, model) / f"{model}_ref.csv")
    scaled = ref.copy()
    scaled["x_p"] = scaled["x_p"] * 1.05
    shifted = ref.copy()
    shifted["F_z"] = np.concatenate(([shifted["F_z"][0]], shifted["F_z"][:-1]))     # one step late
    for bad, name in ((scaled, "x_p"), (shifted, "F_z")):
        path = write_result_csv(tmp_path / f"bad_{name}.csv", bad)
        capsys.readouterr()
        assert cli(["check-import", model, str(path), "--kits", str(kits)]) == 1
        out = capsys.readouterr().out
        assert f"FAIL  {name}" in out and f"FAILED: {name}" in out, out
        others = [c for c in check_import(model, path, kits=kits) if c.name != name]
        assert all(c.passed for c in others)
    missing = write_result_csv(tmp_path / "missing.csv", ref[["time", "x_p", "v_p", "x_sk"]])
    assert cli(["check-import", model, str(missing), "--kits", str(kits)]) == 1
    out = capsys.readouterr().out
    assert "FAIL  F_z" in out and "missing from the result" in out
    plot = tmp_path / "check.png"
    assert cli(["check-import", model, str(tmp_path / "bad_x_p.csv"), "--kits", str(kits),
                "--plot", str(plot)]) == 1 and plot.exists()


@pytest.mark.slow
def test_check_import_refuses_what_it_cannot_read(kits, tmp_path, capsys):
    assert cli(["check-import", "NoSuchModel", str(tmp_path / "x.csv"), "--kits", str(kits)]) == 1
    assert "no kit for 'NoSuchModel'" in capsys.readouterr().err
    bad = tmp_path / "empty.csv"
    bad.write_text('"time","x_p"\n0,0\n')
    assert cli(["check-import", "MechanicalServoValve", str(bad), "--kits", str(kits)]) == 1


@pytest.mark.slow
def test_the_guides_three_steps_run_as_written(fmu_dir, tmp_path):
    """The commands of "Prove your import in three steps" in docs/import-guide.md, in a fresh folder."""
    import os
    import re
    import shlex
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    guide = (Path(__file__).resolve().parents[1] / "docs" / "import-guide.md").read_text()
    section = guide[guide.index("## Prove your import in three steps"):]
    block = re.search(r"```\n(.*?)```", section, re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip()]
    assert len(commands) == 3
    shutil.copytree(fmu_dir, tmp_path / "fmus")               # what `camless-fmu build` leaves
    exe = {"camless-fmu": [sys.executable, "-m", "camless_fmu.cli"], "python3": [sys.executable]}
    for line in commands:
        words = shlex.split(line)
        p = subprocess.run(exe[words[0]] + words[1:], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                           env=dict(os.environ))
        assert p.returncode == 0, (line, p.stdout[-1500:], p.stderr[-1500:])
    assert "all signals within the band" in p.stdout
    assert (tmp_path / "check.png").exists()
