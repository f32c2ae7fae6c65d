"""Studies on the co-simulation engine: scenarios, the runner, metrics, other hosts, the monolithic
reference, sweeps, the container FMU. Plots of their results are drawn in :mod:`camless_fmu.analysis`."""
