"""The FMI layer: the generic pythonfmu slave, one spec per FMU, the list of the FMUs and the build."""
