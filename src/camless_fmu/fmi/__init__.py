"""The FMI layer: the generic pythonfmu slave, one spec per FMU, the FMU scripts and the build."""
