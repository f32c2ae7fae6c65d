"""One FMU imported alone: the hydraulic valve plant in fmpy's ``simulate_fmu``, driven by a
servo opening of its own (held closed, opened at 1 ms, closed again at 3 ms) against the 700 N
gas load, with the supply pressure set to 180 bar as any importer sets a parameter.

    python examples/fmu_alone.py
"""

import numpy as np
from fmpy import read_model_description, simulate_fmu

import camless_fmu

fmu = next(p for p in camless_fmu.build_fmus() if p.stem == "HydraulicValvePlant")
md = read_model_description(str(fmu))
start = {v.name: v.start for v in md.modelVariables}
x_null = float(start["x_sk_null"])                   # the servo position that closes both edges [m]

h, stop = 20e-6, 6e-3
t = np.arange(round(stop / h) + 1) * h
inputs = np.zeros(len(t), dtype=[("time", float), ("x_sk", float), ("F_ext", float)])
inputs["time"] = t
inputs["x_sk"] = np.select([t < 1e-3, t < 3e-3], [x_null - 7.5e-6, x_null + 0.09e-3], x_null - 0.07e-3)

res = simulate_fmu(str(fmu), stop_time=stop, step_size=h, output_interval=h, input=inputs,
                   start_values={"p_S": 180e5}, output=["x_v", "v_v", "p", "F_gas"])
lift = res["x_v"].max()
print(md.modelName)
print(f"lift {lift * 1e3:.2f} mm at {res['time'][res['x_v'].argmax()] * 1e3:.2f} ms, "
      f"chamber pressure up to {res['p'].max() / 1e5:.0f} bar, gas force at lift-off {res['F_gas'].max():.0f} N, "
      f"back on its seat: {res['x_v'][-1] <= 0.0}")
