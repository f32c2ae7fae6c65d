"""One spec module per FMU. Empty on purpose: an FMU imports its own spec module only."""
