"""Analysis on top of co-simulation results: reports, plots, generated documentation."""
