"""A sweep: the tracking error over the engine speed and the supply pressure, one co-simulation
per point on a local Dask cluster of two worker processes; the table (``sweep.csv``) and the plots
of the error against each parameter go to ``results/sweep-example`` (or the folder given),
replacing an earlier run of this example.

    python examples/sweep.py [OUTPUT_FOLDER]
"""

import sys

import camless_fmu


def main(out: str) -> int:
    sweep = camless_fmu.run_sweep({"lift.rpm": [6000.0, 8000.0], "hydraulic.p_S": [160e5, 200e5]}, out,
                                  workers=2, overwrite=True)
    print(f"lift.rpm [{sweep.units['lift.rpm']}]  p_S [bar]  max error [µm]  landing [m/s]")
    for row in sweep.rows:
        head = f"{row['lift.rpm']:15.0f}  {row['hydraulic.p_S'] / 1e5:9.0f}"
        if row["status"] == "complete":
            print(f"{head}  {row['max_position_error'] * 1e6:14.1f}  {row['seating_velocity']:13.3f}")
        else:
            print(f"{head}  failed: {row['error']}")
    print(f"table {sweep.folder / 'sweep.csv'}, plots in {sweep.folder}")
    return 1 if sweep.failed else 0


if __name__ == "__main__":          # the workers are processes that import this file: run only here
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "results/sweep-example"))
