"""Load, run and leave every FMU in a plain C importer and in a plain fmpy script, many times.

Acceptance of the clean exit: every run exits with status 0. The C importer (tests/c) runs with
no LD_PRELOAD, PYTHONHOME or PYTHONPATH: the FMU finds libpython and its Python environment by
itself. Prints the count of clean exits per FMU and host.

    python benchmarks/exit_clean.py [--runs 30] [--fmus fmus]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {  # FMU: (input, value, outputs)
    "PiezoElectrical": ("V_in", 80.0, ["V_z", "dx_p"]),
    "MechanicalServoValve": ("dx_p", 30e-6, ["x_p", "x_sk"]),
    "HydraulicValvePlant": ("x_sk", 0.45e-3, ["x_v", "p"]),
    "ValveLiftProfile": (None, 0.0, ["x_v_ref"]),
    "CascadeController": ("x_v_ref", 1e-3, ["V_in"]),
}
FMPY_SCRIPT = """
import shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path, inp, value = sys.argv[1], sys.argv[2], float(sys.argv[3])
unzip = extract(path)
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
f = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="x")
f.instantiate()
f.setupExperiment(startTime=0.0)
f.enterInitializationMode()
f.exitInitializationMode()
for k in range(100):
    if inp != "-":
        f.setReal([vr[inp]], [value])
    f.doStep(k * 20e-6, 20e-6)
f.terminate()
f.freeInstance()
shutil.rmtree(unzip)
"""


def c_importer(tmp: Path) -> Path:
    exe = tmp / "fmi2_importer"
    subprocess.run([shutil.which("cc") or "gcc", "-O2", "-o", str(exe), str(ROOT / "tests" / "c" / "fmi2_importer.c"),
                    "-ldl"], check=True)
    return exe


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--fmus", default=str(ROOT / "fmus"))
    a = ap.parse_args()
    from fmpy import read_model_description

    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    table = {}
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        exe = c_importer(tmp)
        script = tmp / "run.py"
        script.write_text(FMPY_SCRIPT)
        for name, (inp, value, outs) in CASES.items():
            path = Path(a.fmus) / f"{name}.fmu"
            md = read_model_description(str(path))
            vr = {v.name: v.valueReference for v in md.modelVariables}
            unzip = tmp / name
            with zipfile.ZipFile(path) as z:
                z.extractall(unzip)
            argv = [str(exe), str(unzip), md.coSimulation.modelIdentifier, md.guid, "2e-05", "100",
                    str(vr[inp]) if inp else "-1", repr(value)] + [str(vr[o]) for o in outs]
            c_ok = sum(subprocess.run(argv, capture_output=True, env=env, timeout=120).returncode == 0
                       for _ in range(a.runs))
            py_ok = sum(subprocess.run([sys.executable, str(script), str(path), inp or "-", repr(value)],
                                       capture_output=True, env=env, timeout=120).returncode == 0
                        for _ in range(a.runs))
            table[name] = dict(c_importer=f"{c_ok}/{a.runs}", fmpy_script=f"{py_ok}/{a.runs}")
            print(f"{name:22s} C importer {c_ok}/{a.runs}   fmpy script {py_ok}/{a.runs}", flush=True)
    print(json.dumps(table))


if __name__ == "__main__":
    main()
