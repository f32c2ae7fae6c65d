"""What the tests of other hosts share: the C hosts, the Pythons of this machine with fmpy, a
view of the machine without a given libpython, and the Jacobi plan of the five-FMU actuator.

* :func:`compile_c` builds a host of ``tests/c`` with the system's C compiler and the FMI headers
  fmpy ships; :func:`clean_env` is this process's environment without what steers a Python or
  the FMUs' loader.
* :func:`interpreters` finds one Python per minor version, 3.10 to 3.13, among pyenv's versions,
  ``/usr/bin`` and this session's own; :func:`host_python` makes (once, in :data:`HOSTS`) a
  virtual environment of one with numpy and fmpy (fmpy without its optional dependencies: the
  hosts use ``fmpy.fmi2`` only), from the package index.
* :func:`without` runs a command in a private mount namespace (``unshare -m``, as root) in which
  every file of the given libpython names is an empty file: a machine without that Python.
* :func:`jacobi_plan` writes the wiring of this project's master (``Master.from_system``,
  Jacobi) for ``tests/hosts/fmpy_cosim.py`` (JSON) and ``tests/c/fmi2_cosim.c`` (text), and
  :func:`golden_misses` compares a host's recorded signals with the pinned figures of the hosted
  Jacobi loop (``tests/golden.py``, case ``hosted-jacobi``).
"""

from __future__ import annotations

import functools
import glob
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest

import golden

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
#: where the host environments are kept between runs (not committed)
HOSTS = Path(os.environ.get("CAMLESS_HOST_ENVS", ROOT / ".hosts"))
#: the signals the hosted golden figures are computed from
RECORD = golden.HOSTED_SIGNALS
STOP, STEP = 0.015, 20e-6


def fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def compile_c(name: str, dest: Path) -> Path:
    """``tests/c/<name>.c`` built into ``dest`` (skips the test without a C compiler)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    exe = Path(dest) / name
    subprocess.run([cc, "-O2", "-Wall", "-Werror", "-pthread", "-I", str(fmi_headers()), "-o", str(exe),
                    str(TESTS / "c" / f"{name}.c"), "-ldl"], check=True)
    return exe


#: what chooses or steers the Python an FMU runs (the loader, camless_fmu, the interpreter)
STEERING = ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH", "CAMLESS_FMU_PYTHON", "CAMLESS_FMU_PURE")


def clean_env(**extra) -> dict:
    """This process's environment without :data:`STEERING`, with ``extra``."""
    env = {k: v for k, v in os.environ.items() if k not in STEERING}
    env.update(extra)
    return env


def unzip(fmu, dest) -> Path:
    dest = Path(dest)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(dest)
    return dest


def model_info(folder) -> tuple[str, str, dict]:
    """(model identifier, GUID or instantiation token, {variable: value reference}) of an unpacked FMU."""
    from fmpy import read_model_description

    md = read_model_description(str(Path(folder) / "modelDescription.xml"))
    token = md.guid if md.fmiVersion.startswith("2") else md.instantiationToken
    return md.coSimulation.modelIdentifier, token, {v.name: v.valueReference for v in md.modelVariables}


# -- the Pythons of this machine ----------------------------------------------------------------------
def python_version(exe) -> tuple[int, int] | None:
    try:
        out = subprocess.run([str(exe), "-E", "-c", "import sys; print(*sys.version_info[:2])"],
                             capture_output=True, text=True, timeout=60).stdout.split()
        return int(out[0]), int(out[1])
    except (OSError, subprocess.TimeoutExpired, ValueError, IndexError):
        return None


@functools.lru_cache(maxsize=None)
def interpreters() -> dict:
    """``{"3.X": python executable}``, one per minor version from 3.10 to 3.13 found here: this
    session's own first, then pyenv's, then ``/usr/bin``'s."""
    found = {}
    own = Path(sys.base_prefix) / "bin" / f"python{sys.version_info[0]}.{sys.version_info[1]}"
    candidates = [own] + sorted(Path(p) for p in glob.glob(os.path.expanduser("~/.pyenv/versions/3.1[0-3].*/bin/python3")))
    candidates += [Path(f"/usr/bin/python3.{m}") for m in range(10, 14)]
    for exe in candidates:
        if exe.is_file() and os.access(exe, os.X_OK):
            v = python_version(exe)
            if v and v[0] == 3 and 10 <= v[1] <= 13:
                found.setdefault(f"3.{v[1]}", str(exe))
    return dict(sorted(found.items()))      # (the caller must not change it: it is kept)


def _pip_packages():
    import fmpy

    return [f"fmpy=={fmpy.__version__}", "attrs", "numpy"]


def host_python(base: str, numpy: bool = True) -> Path:
    """The python of a virtual environment of ``base`` with fmpy and numpy (``numpy=False``:
    nothing installed), made once in :data:`HOSTS`; skips the test when pip cannot install."""
    tag = f"{Path(base).resolve().parent.parent.name}-{python_version(base)[1]}" + ("" if numpy else "-bare")
    env = HOSTS / tag
    python = env / "bin" / "python"
    stamp = env / "ready.json"
    want = dict(base=str(Path(base).resolve()), packages=_pip_packages() if numpy else [])
    if stamp.is_file() and json.loads(stamp.read_text()) == want and python.exists():
        return python
    shutil.rmtree(env, ignore_errors=True)
    env.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([base, "-m", "venv", *([] if numpy else ["--without-pip"]), str(env)], check=True,
                   capture_output=True, timeout=600)
    if numpy:
        p = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                            "--no-deps", *want["packages"]], capture_output=True, text=True, timeout=1200)
        if p.returncode != 0:
            shutil.rmtree(env, ignore_errors=True)
            pytest.skip(f"cannot install {want['packages']} for {base}: {p.stderr.strip()[-300:]}")
    stamp.write_text(json.dumps(want))
    return python


def numpy_version(python) -> str:
    return subprocess.run([str(python), "-I", "-c", "import numpy; print(numpy.__version__)"], capture_output=True,
                          text=True, timeout=120).stdout.strip()


# -- a machine without a Python -------------------------------------------------------------------------
def libpython_files(minor: int) -> list[str]:
    """Every libpython3.<minor> file of this machine (the files, not their links)."""
    folders = {"/usr/lib", "/usr/lib64", "/usr/local/lib", "/lib", f"/usr/lib/{sysconfig.get_config_var('MULTIARCH')}"}
    folders |= {os.path.dirname(os.path.dirname(p)) + "/lib"
                for p in glob.glob(os.path.expanduser("~/.pyenv/versions/*/bin/python3"))}
    found = set()
    for folder in folders:
        for f in glob.glob(f"{folder}/libpython3.{minor}*"):
            if os.path.isfile(f):
                found.add(os.path.realpath(f))
    return sorted(found)


def unshare_reason() -> str | None:
    """Why :func:`without` cannot run here, or None."""
    if shutil.which("unshare") is None:
        return "no unshare command"
    p = subprocess.run(["unshare", "-m", "sh", "-c", "mount --bind /dev/null /dev/null"], capture_output=True,
                       text=True, timeout=60)
    return None if p.returncode == 0 else f"unshare -m is not permitted here: {p.stderr.strip()[:200]}"


def without(files, cmd, empty: Path, **kwargs) -> subprocess.CompletedProcess:
    """Run ``cmd`` where each of ``files`` reads as the empty file ``empty`` (a private mount
    namespace: nothing changes outside it)."""
    empty.write_bytes(b"")
    script = 'e="$1"; n="$2"; shift 2; i=0; while [ "$i" -lt "$n" ]; do mount --bind "$e" "$1" || exit 97; ' \
             'shift; i=$((i+1)); done; exec "$@"'
    return subprocess.run(["unshare", "-m", "sh", "-c", script, "sh", str(empty), str(len(files)), *files, *map(str, cmd)],
                          **kwargs)


# -- the actuator under Jacobi, for hosts without camless_fmu ----------------------------------------------
def jacobi_plan(fmu_dir, unzip_root: Path) -> dict:
    """The wiring of ``Master.from_system(default_system(fmu_dir), scheme="jacobi")`` with each
    FMU unpacked below ``unzip_root``: ``{"json": path, "text": path}``."""
    from camless_fmu.cosim.master import Master
    from camless_fmu.cosim.system import default_system

    m = Master.from_system(default_system(fmu_dir), scheme="jacobi")
    assert not m.parameters, "the default system sets no parameters"
    _, _, rec_plan = m._record_plan(RECORD)        # binds the inputs and outputs the run uses
    index = {s.name: k for k, s in enumerate(m.slaves)}
    fmus = []
    for s in m.slaves:
        folder = unzip(s.path, Path(unzip_root) / s.name)
        ins = [(s.vars[i].valueReference, index[m.feeds[(s.name, i)][0]],
                m._needed[m.feeds[(s.name, i)][0]].index(m.feeds[(s.name, i)][1])) for i in m._in[s.name]]
        fmus.append(dict(id=s.md.coSimulation.modelIdentifier, guid=s.md.guid, dir=str(folder), inputs=ins,
                         outputs=[s.vars[o].valueReference for o in m._needed[s.name]]))
    assert all(kind == "buf" for kind, _, _ in rec_plan)
    plan = dict(step=STEP, steps=round(STOP / STEP), stop=STOP, fmus=fmus,
                init_order=[index[n] for n in m.init_order], record=[(index[c], x) for _, c, x in rec_plan])
    paths = {"json": Path(unzip_root) / "plan.json", "text": Path(unzip_root) / "plan.txt"}
    paths["json"].write_text(json.dumps(plan))
    lines = [f"{len(fmus)} {plan['steps']} {STEP!r} {STOP!r}"]
    for f in fmus:
        lines += [f"{f['id']} {f['guid']} {len(f['inputs'])} {len(f['outputs'])}", f["dir"],
                  " ".join(f"{vr} {src} {i}" for vr, src, i in f["inputs"]), " ".join(map(str, f["outputs"]))]
    lines.append(" ".join(map(str, [len(plan["init_order"]), *plan["init_order"]])))
    lines.append(" ".join(map(str, [len(plan["record"]), *[x for pair in plan["record"] for x in pair]])))
    paths["text"].write_text("\n".join(lines) + "\n")
    return paths


def read_signals(csv_path) -> dict:
    data = np.loadtxt(csv_path, delimiter=",", ndmin=2)
    return {name: data[:, j] for j, name in enumerate(RECORD)}


def golden_misses(signals: dict) -> dict:
    """The figures of the recorded ``signals`` that lie outside their band around the pinned
    figures of the hosted Jacobi loop: ``{figure: (deviation, band)}`` (empty: all within)."""
    stored = json.loads(golden.GOLDEN.read_text())["cases"]["hosted-jacobi"]
    got = golden.signal_figures(signals)
    out = {}
    for k, want in stored["figures"].items():
        d = float(np.max(np.abs(np.asarray(got[k], dtype=float) - np.asarray(want, dtype=float))))
        band = golden.tolerance(want, stored["spread"][k])
        if not d <= band:
            out[k] = (d, band)
    return out
