"""Co-simulation: FMU slaves, the master, systems (SSP), scenarios, runner, other hosts, sweeps."""
