"""Physics cores and parameter records: no FMI, no master; stepped and tested on their own."""
