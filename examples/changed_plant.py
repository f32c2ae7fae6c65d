"""A run with a changed plant: the supply pressure 20 % below its nominal value and a valve 30 %
heavier, against the nominal actuator; the changed run's result folder (signals as CSV and MAT,
metadata, plots) is written under ``results/`` (or the folder given).

    python examples/changed_plant.py [OUTPUT_FOLDER]
"""

import sys

import camless_fmu

out = sys.argv[1] if len(sys.argv) > 1 else "results"
nominal = camless_fmu.list_parameters("exhaust-8000rpm")         # every parameter, with unit and range
p_S, m_v = (float(nominal[k].start) for k in ("hydraulic.p_S", "hydraulic.m_v"))
print(f"nominal supply pressure {p_S / 1e5:g} bar, moving mass {m_v * 1e3:g} g")

runs = [camless_fmu.simulate_scenario("exhaust-8000rpm"),
        camless_fmu.simulate_scenario("exhaust-8000rpm", {"hydraulic.p_S": 0.8 * p_S, "hydraulic.m_v": 1.3 * m_v},
                                      output_dir=out)]
for r in runs:
    m = r.metrics
    print(f"{r.scenario}: max error {m['max_position_error'] * 1e6:.1f} µm "
          f"({100 * m['max_position_error_rel']:.2f} % of the lift), landing at {m['seating_velocity']:.3f} m/s, "
          f"drive up to {m['V_in_max']:.1f} V")
changed = runs[1]
x_v = changed["hydraulic.x_v"]                                  # a signal by name, in its FMU's unit
print(f"hydraulic.x_v [{changed.unit('hydraulic.x_v')}]: up to {x_v.max():.6f}; "
      f"{len(changed.time)} samples of {len(changed.names)} signals")
print(changed.summary())
