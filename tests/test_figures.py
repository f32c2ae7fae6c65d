"""The figures read as an engineer reads them: every axis labelled with its unit (µm, not um),
tick labels as plain numbers (no ``2.4×10¹``), counts of plants on whole numbers; and a drive at
its voltage limit flagged in the run's summary."""

from __future__ import annotations

import re

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from camless_fmu.cosim.result import Result  # noqa: E402

PLAIN = re.compile(r"^[−-]?\d+(\.\d+)?$")        # matplotlib writes a minus sign as U+2212


def _ticks(ax, axis="y"):
    """The tick labels an axis shows, the minor ones with the major ones."""
    ax.figure.canvas.draw()
    get = ax.get_yticklabels if axis == "y" else ax.get_xticklabels
    return [t.get_text() for t in get() + get(minor=True) if t.get_text()]


def _run(n=400, V_top=150.0):
    """A synthetic run: a lift bump followed to 25 µm, the drive at its top for 3 samples."""
    t = np.arange(n) * 20e-6
    ref = 8e-3 * np.clip(np.sin(np.pi * t / t[-1]), 0, None)
    V = np.full(n, 40.0)
    V[100:103] = V_top
    sig = {"lift.x_v_ref": ref, "hydraulic.x_v": ref - 25e-6 * np.sin(np.pi * t / t[-1]),
           "lift.v_v_ref": np.gradient(ref, t), "hydraulic.v_v": np.gradient(ref, t), "controller.V_in": V,
           "piezo.V_z": V, "hydraulic.F_gas": np.zeros(n), "servo.F_load": np.zeros(n),
           "controller.x_sk_ref": np.zeros(n), "servo.x_sk": np.zeros(n), "hydraulic.v_seat": np.zeros(n),
           "hydraulic.seated": np.zeros(n)}
    return Result(t, sig, {k: "m" for k in sig}, step=20e-6)


def test_the_run_figure_labels_every_axis_with_its_unit():
    from camless_fmu.analysis.plots import PLOT_SPECS, result_figure

    fig = result_figure(_run())
    axes = fig.axes
    assert len(axes) == len(PLOT_SPECS)
    labels = [ax.get_ylabel() for ax in axes]
    assert labels[-1] == "desired - obtained [µm]"
    assert all(re.search(r"\[(mm|m/s|V|N|µm)\]$", lb) for lb in labels), labels
    assert axes[-1].get_xlabel() == "time [ms]"
    assert not any("um]" in lb and "µm]" not in lb for lb in labels)
    assert all(PLAIN.match(x) for ax in axes for x in _ticks(ax)), [_ticks(ax) for ax in axes]


def _rows(errors, rpms):
    return [{"lift.rpm": r, "max_position_error": e, "status": "complete"} for r, e in zip(rpms, errors)]


@pytest.mark.parametrize("errors", [[24e-6, 27e-6, 30e-6],            # within a decade: the 2.4×10¹
                                    [2e-6, 40e-6, 900e-6]])           # over decades: a log axis
def test_the_sweep_figure_has_plain_ticks_and_the_parameters_unit(errors):
    from camless_fmu.analysis.plots import sweep_figures

    (fig,) = sweep_figures(_rows(errors, [6000.0, 7000.0, 8000.0]), ["lift.rpm"], {"lift.rpm": "1/min"}).values()
    ax = fig.axes[0]
    assert ax.get_xlabel() == "lift.rpm [1/min]" and ax.get_ylabel() == "max position error [µm]"
    assert ax.get_yscale() == ("log" if errors[-1] / errors[0] > 20 else "linear")
    for axis in ("x", "y"):
        ticks = _ticks(ax, axis)
        assert ticks and all(PLAIN.match(x) for x in ticks), (axis, ticks)


def test_a_failed_point_of_a_sweep_is_marked_and_named():
    from camless_fmu.analysis.plots import sweep_figures

    rows = _rows([24e-6, None, 30e-6], [6000.0, 7000.0, 8000.0])
    rows[1]["status"] = "failed"
    (fig,) = sweep_figures(rows, ["lift.rpm"], {"lift.rpm": "1/min"}).values()
    assert "failed" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def test_the_monte_carlo_histograms_count_whole_plants():
    from camless_fmu.analysis.robustness import plants_figure

    st = {"errors": [0.2, 0.25, 0.3, 0.31], "landings": [0.05, 0.06, 0.061, 0.07]}
    fig = plants_figure({"gauss-seidel": st}, 4)
    for ax in fig.axes:
        assert ax.get_ylabel() == "plants"
        ticks = _ticks(ax)
        assert ticks and all(re.match(r"^\d+$", x) for x in ticks), ticks
    assert [ax.get_xlabel().split(" (")[0] for ax in fig.axes] == ["max position error [% of the lift]",
                                                                    "seating velocity [m/s]"]


def test_the_check_import_figure_gives_each_signal_its_unit(tmp_path):
    from camless_fmu.analysis.kits import SignalCheck, kit_dir, write_result_csv
    from camless_fmu.analysis.plots import import_check_figure

    model = "MechanicalServoValve"
    t = np.arange(50) * 20e-6
    ref = np.zeros(50, dtype=[("time", float), ("x_p", float), ("v_p", float), ("x_sk", float), ("F_z", float)])
    ref["time"], ref["x_p"], ref["x_sk"], ref["F_z"] = t, 1e-5 * t, 1e-4 * t, 500.0
    folder = kit_dir(tmp_path, model)
    folder.mkdir(parents=True)
    write_result_csv(folder / f"{model}_ref.csv", ref)
    write_result_csv(tmp_path / "mine.csv", ref)
    checks = [SignalCheck(n, True, 0.0, 0, 50) for n in ("x_p", "v_p", "x_sk", "F_z")]
    fig = import_check_figure(model, tmp_path / "mine.csv", checks, kits=tmp_path)
    assert [ax.get_ylabel() for ax in fig.axes] == ["x_p [m]", "v_p [m/s]", "x_sk [m]", "F_z [N]"]
    assert fig.axes[-1].get_xlabel() == "time [s]"


def test_a_drive_at_its_limit_is_flagged_in_the_summary():
    from camless_fmu.api import SimulationResult
    from camless_fmu.studies.metrics import metrics

    for top, flagged in ((150.0, True), (149.0, False)):
        res = _run(V_top=top)
        m = metrics(res, drive_limit=150.0)
        assert m["drive_limit"] == 150.0 and m["drive_at_limit_time"] == pytest.approx(3 * 20e-6 if flagged else 0.0)
        text = SimulationResult(res, dict(metrics=m, step=20e-6, scenario=dict(name="x"))).summary()
        (drive,) = [ln for ln in text.splitlines() if ln.startswith("drive")]
        assert ("SATURATED at its 150 V limit for 60 µs (3 steps)" in drive) == flagged, drive
    assert "µm" in text and "um " not in text


def test_a_run_whose_drive_sits_at_the_controllers_clamp_is_flagged(fmu_dir):
    """The limit a run is judged against is the lower of the controller's clamp and the stack's
    rating (both 150 V by default): with the clamp lowered to 120 V the drive sits there, and the
    summary says so."""
    import camless_fmu

    r = camless_fmu.simulate_scenario("exhaust-8000rpm", {"controller.V_max": 120.0}, fmu_dir=fmu_dir)
    m = r.metrics
    assert m["V_in_max"] == pytest.approx(120.0) and m["drive_limit"] == 120.0
    assert m["drive_at_limit_time"] >= 10 * 20e-6
    (drive,) = [ln for ln in r.summary().splitlines() if ln.startswith("drive")]
    assert "SATURATED at its 120 V limit" in drive, drive
