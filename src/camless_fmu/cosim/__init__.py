"""The co-simulation engine: FMU slaves, the master, its ordering and unit checks, systems (SSP),
sources, result containers and folders. What is run on it is in :mod:`camless_fmu.studies`."""
