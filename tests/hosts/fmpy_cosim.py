"""A co-simulation host on fmpy alone: the Jacobi scheme of this project's master
(camless_fmu/cosim/master.py) in any Python that has fmpy and numpy, without camless_fmu.

    python fmpy_cosim.py PLAN.json OUT.csv

The plan is the one tests/c/fmi2_cosim.c reads, as JSON (tests/test_host_matrix.py writes both):
the FMUs with their bound inputs (value reference, source FMU, index among the source's
outputs) and outputs, the initialization order, the recorded outputs. Writes one row per
communication point; exits 0, or 3 with the FMUs' messages when one fails.
"""

import json
import sys

from fmpy.fmi2 import FMU2Slave


def main(plan_path, out_path):
    with open(plan_path) as f:
        plan = json.load(f)
    h, n, stop = plan["step"], plan["steps"], plan["stop"]
    fmus = []
    for p in plan["fmus"]:
        s = FMU2Slave(guid=p["guid"], unzipDirectory=p["dir"], modelIdentifier=p["id"], instanceName=p["id"])
        s.instantiate(loggingOn=False)
        s.setupExperiment(startTime=0.0, stopTime=stop)
        s.enterInitializationMode()
        fmus.append(s)
    ins = [[vr for vr, _, _ in p["inputs"]] for p in plan["fmus"]]
    outs = [p["outputs"] for p in plan["fmus"]]
    buf = [None] * len(fmus)

    def gather(k):
        return [buf[src][i] for _, src, i in plan["fmus"][k]["inputs"]]

    for k in plan["init_order"]:
        buf[k] = fmus[k].getReal(outs[k])
    last = {}
    for _ in range(len(fmus) + 1):
        changed = False
        for k in plan["init_order"]:
            if ins[k]:
                u = gather(k)
                if u != last.get(k):
                    fmus[k].setReal(ins[k], u)
                    last[k] = u
            new = fmus[k].getReal(outs[k])
            changed = changed or new != buf[k]
            buf[k] = new
        if not changed:
            break
    for k in plan["init_order"]:
        fmus[k].exitInitializationMode()
        buf[k] = fmus[k].getReal(outs[k])
    rows = []
    rec = plan["record"]
    for step in range(n + 1):
        rows.append([buf[k][i] for k, i in rec])
        if step == n:
            break
        t = step * h
        new_in = [gather(k) if ins[k] else None for k in range(len(fmus))]
        for k, s in enumerate(fmus):
            if new_in[k] is not None:
                s.setReal(ins[k], new_in[k])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        buf = [s.getReal(outs[k]) for k, s in enumerate(fmus)]
    with open(out_path, "w") as f:
        for row in rows:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    for s in fmus:
        s.terminate()
        s.freeInstance()
    # the FMUs' camless_fmu runs in this interpreter: which step path did it take
    piezo = sys.modules.get("camless_fmu.physics.piezo")
    path = "compiled" if piezo is not None and not piezo.__file__.endswith(".py") else "python"
    print(f"Python {sys.version.split()[0]}: {len(rows)} rows, step path {path}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
