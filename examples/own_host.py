"""The closed loop in a host you wire yourself: the five FMUs instantiated with fmpy's FMU2Slave,
each input fed by the output of the same name of another FMU (the twelve connections; ``F_ext``
stays free), stepped one after the other (Gauss-Seidel, the controller first) at 20 µs for one
engine cycle at 8000 rpm. No camless_fmu code runs in the loop: only the FMI calls.

    python examples/own_host.py
"""

import shutil

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

import camless_fmu

ORDER = ["CascadeController", "PiezoElectrical", "MechanicalServoValve", "HydraulicValvePlant", "ValveLiftProfile"]
paths = {p.stem: p for p in camless_fmu.build_fmus()}
h, rpm = 20e-6, 8000.0
n = round(120.0 / rpm / h)                          # one engine cycle: 720 crank degrees

fmus, folders = {}, []
for name in ORDER:
    md = read_model_description(str(paths[name]))
    folders.append(extract(str(paths[name])))
    s = FMU2Slave(guid=md.guid, unzipDirectory=folders[-1], modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    real = {v.name: v.valueReference for v in md.modelVariables if v.type == "Real"}
    ports = {c: [v.name for v in md.modelVariables if v.causality == c and v.type == "Real"] for c in ("input", "output")}
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    if name == "ValveLiftProfile":
        s.setReal([real["rpm"]], [rpm])
    s.enterInitializationMode()
    s.exitInitializationMode()
    fmus[name] = (s, real, ports)

values = {}                                          # the latest value of every output, by name
for s, real, ports in fmus.values():
    values.update(zip(ports["output"], s.getReal([real[o] for o in ports["output"]])))

x_ref, x_v = [], []
for k in range(n):
    for s, real, ports in fmus.values():
        fed = [i for i in ports["input"] if i in values]
        s.setReal([real[i] for i in fed], [values[i] for i in fed])
        s.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        values.update(zip(ports["output"], s.getReal([real[o] for o in ports["output"]])))
    x_ref.append(values["x_v_ref"])
    x_v.append(values["x_v"])

for s, _, _ in fmus.values():
    s.terminate()
    s.freeInstance()
for f in folders:
    shutil.rmtree(f, ignore_errors=True)

x_ref, x_v = np.array(x_ref), np.array(x_v)
error = np.abs(x_ref - x_v)[x_ref > 0].max()
print(f"{n} steps of {h * 1e6:g} µs: max position error {error * 1e6:.1f} µm = {100 * error / x_ref.max():.2f} % "
      f"of the {x_ref.max() * 1e3:g} mm lift, valve back on its seat: {x_v[-1] <= 1e-9}")
