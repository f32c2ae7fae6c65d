"""One name per build: ``camless_fmu.__version__`` changes with the sources, and so do the FMUs'
model descriptions, their GUIDs, a run's metadata and what the FMU checks at instantiation."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import pytest

import camless_fmu
from camless_fmu import _version
from camless_fmu.fmi.model_description import model_description, model_guid
from camless_fmu.fmi.registry import SPECS
from conftest import run_in, scratch_package

#: an edit that changes no behaviour: the build must still get another name
ROOT = Path(__file__).resolve().parents[1]
COMMENT = ("physics/sizing.py", "from __future__ import annotations\n",
           "from __future__ import annotations\n\n# an edit\n")


def test_the_name_is_the_release_and_a_hash_of_the_sources():
    release, digest = camless_fmu.__version__.split("+")
    assert release == _version.RELEASE and digest == _version.source_digest()[:10]
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["dynamic"] == ["version"]          # the distribution's version is the release
    assert meta["tool"]["setuptools"]["dynamic"]["version"]["attr"] == "camless_fmu._version.RELEASE"


def test_the_hash_covers_every_source_file_and_nothing_else(tmp_path):
    pkg = tmp_path / "camless_fmu"
    (pkg / "physics").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "physics" / "core.py").write_text("x = 1\n")
    (pkg / "physics" / "core.pxd").write_text("cdef double x\n")
    first = _version.source_digest(str(pkg))
    (pkg / "physics" / "core.c").write_text("/* generated */")
    (pkg / "_compiled.json").write_text("{}")
    assert _version.source_digest(str(pkg)) == first               # build products do not count
    for f, text in (("physics/core.py", "x = 2\n"), ("physics/core.pxd", "cdef double y\n")):
        (pkg / f).write_text(text)
        assert _version.source_digest(str(pkg)) != first, f
        first = _version.source_digest(str(pkg))
    (pkg / "physics" / "core.py").rename(pkg / "physics" / "other.py")
    assert _version.source_digest(str(pkg)) != first               # a file's path counts too
    assert _version.build_name(str(pkg)).startswith(_version.RELEASE + "+")
    (pkg / _version.RECORD).write_text("0.2.0+recorded\n")          # an FMU's copy: the recorded name
    assert _version.build_name(str(pkg)) == "0.2.0+recorded"


def test_each_model_description_names_the_build():
    for name, spec in SPECS.items():
        root = model_description(spec, {})
        assert root.get("version") == camless_fmu.__version__
        assert root.get("generationTool") == f"camless-fmu {camless_fmu.__version__} on pythonfmu"
        assert root.get("guid") == model_guid(spec)
    assert len({model_guid(s) for s in SPECS.values()} | {model_guid(s, fmi=3) for s in SPECS.values()}) \
        == 2 * len(SPECS)


NAMES = """
import json, sys
import camless_fmu
from camless_fmu.fmi.model_description import model_description
from camless_fmu.fmi.registry import SPECS
from camless_fmu.cli import main
assert main(["run", sys.argv[3], "--fmus", sys.argv[1], "--cycles", "0.05", "--out", sys.argv[2], "--no-progress"]) == 0
mds = {n: {k: model_description(s, {}).get(k) for k in ("version", "guid", "generationTool")} for n, s in SPECS.items()}
print(json.dumps(dict(version=camless_fmu.__version__, mds=mds)))
"""


@pytest.mark.slow
def test_two_builds_from_different_sources_have_different_names(tmp_path):
    """Two copies of the package, one with a comment added: another ``__version__``, another
    version, generation tool and GUID in every model description (written and built), and
    another build in the run's metadata."""
    out = {}
    for key, edits in (("a", ()), ("b", (COMMENT,))):
        folder = scratch_package(tmp_path / key, edits)
        p = run_in(folder, NAMES, folder / "fmus", folder / "results", ROOT / "scenarios" / "exhaust-8000rpm.toml")
        names = json.loads(p.stdout.strip().splitlines()[-1])
        meta = json.loads(next((folder / "results").glob("*/metadata.json")).read_text())
        with zipfile.ZipFile(folder / "fmus" / "CascadeController.fmu") as z:
            from xml.etree import ElementTree

            built = ElementTree.fromstring(z.read("modelDescription.xml"))
            record = z.read(f"resources/camless_fmu/{_version.RECORD}").decode().strip()
        out[key] = dict(names, meta=meta["versions"]["camless_fmu"], built=built.get("guid"),
                        built_version=built.get("version"), record=record)
        assert out[key]["meta"] == out[key]["version"] == out[key]["built_version"] == record
        assert out[key]["built"] == names["mds"]["CascadeController"]["guid"]
    a, b = out["a"], out["b"]
    assert a["version"] != b["version"]
    assert a["version"].split("+")[0] == b["version"].split("+")[0] == _version.RELEASE
    for name in SPECS:
        for k in ("version", "guid", "generationTool"):
            assert a["mds"][name][k] != b["mds"][name][k], (name, k)
    assert a["meta"] != b["meta"] and a["built"] != b["built"]


def test_an_fmu_of_another_build_refuses_to_step(fmu_dir, tmp_path, runner):
    """The variables are the same, the build is not (another GUID, as another build writes it):
    the FMU names both builds and refuses to step, in a process whose camless_fmu is this one."""
    from fmpy.fmi1 import FMICallException

    from conftest import rewrite_zip

    src = fmu_dir / "PositionSensor.fmu"
    other = tmp_path / "PositionSensor.fmu"
    mine = model_guid(SPECS["PositionSensor"])
    theirs = "{00000000-0000-5000-8000-000000000000}"
    rewrite_zip(src, other, lambda name, data: data.replace(mine.encode(), theirs.encode()).replace(
        camless_fmu.__version__.encode(), b"0.2.0+0123456789") if name == "modelDescription.xml" else data)
    r = runner(str(other))
    r.init_done()
    with pytest.raises(FMICallException):
        r.step(20e-6)
    assert any(f"build {camless_fmu.__version__}" in m and "build 0.2.0+0123456789" in m for _, m in r.messages), \
        r.messages


def test_the_fmus_of_this_session_carry_its_build(fmu_dir):
    from xml.etree import ElementTree

    for name, spec in SPECS.items():
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            md = ElementTree.fromstring(z.read("modelDescription.xml"))
            record = z.read(f"resources/camless_fmu/{_version.RECORD}").decode().strip()
        assert md.get("guid") == model_guid(spec) and md.get("version") == record == camless_fmu.__version__


@pytest.mark.slow
def test_the_container_fmu_is_named_by_its_build_and_contents(fmu_dir, tmp_path):
    """The container's GUID follows the build and the FMUs inside (their GUIDs), the wiring and
    the exposed variables; its version is the build."""
    import fmpy

    from camless_fmu.cosim.system import default_system
    from camless_fmu.studies.container import build_container

    s = default_system(fmu_dir)
    a = fmpy.read_model_description(str(build_container(s, tmp_path / "a.fmu")))
    fewer = fmpy.read_model_description(str(build_container(s, tmp_path / "c.fmu", exposed=["hydraulic.x_v"])))
    assert a.version == camless_fmu.__version__ and a.generationTool.startswith(f"camless-fmu {a.version} ")
    assert a.guid != fewer.guid
