"""Analysis on top of co-simulation results: reports, plots, generated documentation."""

#: the reports of ``camless-fmu report`` (``camless_fmu.analysis.reports.REPORTS`` implements them)
REPORT_NAMES = ("controllers", "faults", "force", "eta", "error-models", "coupling", "loops", "robustness", "hosts",
                "orders", "ablation", "learning", "margins")
