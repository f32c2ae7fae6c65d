"""What the API returns: the result of a run (:class:`SimulationResult`) and of a sweep or a
Monte-Carlo run (:class:`SweepResult`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

__all__ = ["SimulationResult", "SweepResult"]


class SimulationResult:
    """The result of one run: named signals with their units, the figures of merit, the
    effective parameters and the run's settings.

    Attributes
    ----------
    time : numpy.ndarray
        The communication points [s].
    names : list of str
        The recorded signals, ``component.variable`` (``hydraulic.x_v``).
    units : dict
        Signal name -> unit as its FMU declares it (``'m'``; ``''`` for none).
    metrics : dict
        Figures of merit in SI units: ``max_position_error`` [m], ``max_position_error_rel``
        (share of the lift), ``seating_velocity`` [m/s] (None when the valve did not land),
        ``V_in_min`` / ``V_in_max`` [V], ``drive_limit`` [V] and ``drive_at_limit_time`` [s]
        (the time the drive sat at the top of its range: the lower of the controller's clamp
        and the stack's rating), ``F_gas_peak`` [N], ...
    parameters : dict
        Component -> {parameter: value}: every parameter of every FMU as the run used it.
    scenario : str
        The run's name: the scenario's, after the changes made to it
        (``exhaust-7000rpm`` for ``exhaust-8000rpm`` with ``lift.rpm = 7000``).
    based_on : str
        The scenario it was run from.
    changes : dict
        What differs from the scenario file: ``{'lift.rpm': 7000.0, 'step': 1e-05}``.
    status : str
        ``'complete'``, ``'failed'`` or ``'interrupted'``.
    folder : pathlib.Path or None
        The result folder, when one was written.
    metadata : dict
        Everything ``metadata.json`` holds.
    """

    def __init__(self, result, metadata: dict, folder=None):
        self._result = result
        self.metadata = metadata
        self.folder = Path(folder) if folder is not None else None
        self.time = result.time
        self.names = list(result.signals)
        self.units = {n: result.units.get(n, "") for n in self.names}
        self.metrics = dict(metadata.get("metrics") or {})
        self.parameters = {c: dict(v["parameters"]) for c, v in (metadata.get("parameters") or {}).items()}
        sc = metadata.get("scenario") or {}
        self.scenario = sc.get("name", "")
        self.based_on = sc.get("based_on", self.scenario)
        self.changes = dict(sc.get("changes") or {})
        self.status = result.status

    def __getitem__(self, name: str) -> np.ndarray:
        """The samples of signal ``name`` (``'time'``: the communication points [s])."""
        if name == "time":
            return self.time
        if name not in self._result.signals:
            raise KeyError(f"no signal {name!r}; recorded: {', '.join(self.names)}")
        return self._result.signals[name]

    def __contains__(self, name: str) -> bool:
        return name == "time" or name in self._result.signals

    def __repr__(self) -> str:
        return (f"<SimulationResult {self.scenario}: {self.status}, {len(self.time)} samples of {len(self.names)} "
                f"signals{', in ' + str(self.folder) if self.folder else ''}>")

    def unit(self, name: str) -> str:
        """The unit of signal ``name`` (``'s'`` for ``'time'``, ``''`` for none)."""
        if name == "time":
            return "s"
        self[name]
        return self.units[name]

    def to_structured(self) -> np.ndarray:
        """The signals as a structured array with ``time`` first: the form of fmpy's results, for
        ``fmpy.util.plot_result`` or ``fmpy.util.write_csv``."""
        out = np.zeros(len(self.time), dtype=[("time", float)] + [(n, float) for n in self.names])
        out["time"] = self.time
        for n in self.names:
            out[n] = self[n]
        return out

    def to_csv(self, path) -> Path:
        """Write the signals as CSV: names, then units, on the first two lines
        (:func:`camless_fmu.cosim.result.write_csv`); returns the path."""
        from camless_fmu.cosim.result import write_csv

        return write_csv(path, self._result)

    def to_mat(self, path) -> Path:
        """Write the signals as a MATLAB 5 file (``scipy.io.loadmat`` reads it: ``time``, one
        variable per signal, the cell arrays ``names``, ``variables`` and ``units``;
        :func:`camless_fmu.cosim.result.write_mat`); returns the path."""
        from camless_fmu.cosim.result import write_mat

        return write_mat(path, self._result)

    def save(self, folder) -> Path:
        """Write a result folder (``signals.csv``, ``signals.mat``, ``signals.npz``,
        ``metadata.json`` and the PNG plots) into ``folder``; returns it."""
        from camless_fmu.analysis.plots import plot_result
        from camless_fmu.cosim.result import write_result

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        write_result(folder, self._result, self.metadata)
        if len(self.time) > 1:
            plot_result(folder, self._result, self.metadata.get("scenario", {}).get("plots") or _plots(), self.scenario)
        self.folder = self.folder or folder
        return folder

    def plot(self, path=None, plots=None):
        """Draw the overview of the run: valve position and velocity against the reference,
        voltages, servo position, forces and tracking error over the time [ms], each axis with
        its unit.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            Write the figure there (PNG, or any format matplotlib knows by the suffix).
        plots : list of str, optional
            Which panels (``position``, ``velocity``, ``voltage``, ``servo``, ``forces``,
            ``error``); default all.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from camless_fmu.analysis.plots import result_figure

        fig = result_figure(self._result, plots, self.scenario)
        if path is not None:
            fig.savefig(path, dpi=100)
        return fig

    def summary(self) -> str:
        """What ``camless-fmu run`` prints of the run: the run, the tracking error [µm and % of
        the lift], the landing [m/s], the drive [V] (flagged when it sat at its limit) and the
        folder."""
        m, meta = self.metrics, self.metadata
        step = float(meta.get("step") or 0.0)
        scheme = meta.get("engine") or meta.get("scheme", "")
        based = f", from {self.based_on}" if self.based_on != self.scenario else ""
        lines = [f"scenario   {self.scenario} ({self.status}, {meta.get('steps_done', len(self.time) - 1)} steps of "
                 f"{step * 1e6:g} µs, {scheme}, {meta.get('wall_time', 0.0):.2f} s wall{based})"]
        if "max_position_error" in m:
            if not m.get("landed", True):
                landing = f"not landed (residual lift {m['residual_lift'] * 1e6:.1f} µm)"
            elif "lift.x_v_ref" in self and len(self.time) and self["lift.x_v_ref"][-1] > 0.0:
                landing = "the run ends before the valve lands"     # no seating velocity to give
            else:
                landing = f"seating velocity {m['seating_velocity']:.3f} m/s"
            lines.append(f"position   max error {m['max_position_error'] * 1e6:.1f} µm = "
                         f"{100 * m['max_position_error_rel']:.2f} % of the lift "
                         f"({100 * m['max_position_error_in_flight_rel']:.2f} % while the reference is above 2 % "
                         f"of it); {landing}")
        if "V_in_max" in m:
            limit = ""
            if m.get("drive_at_limit_time"):
                n = round(m["drive_at_limit_time"] / step) if step else 0
                limit = (f", SATURATED at its {m['drive_limit']:g} V limit for "
                         f"{m['drive_at_limit_time'] * 1e6:.0f} µs ({n} step{'' if n == 1 else 's'})")
            lines.append(f"drive      V_in {m['V_in_min']:.1f} .. {m['V_in_max']:.1f} V{limit}; force at the piezo "
                         f"up to {m.get('F_load_peak') or float('nan'):.1f} N with "
                         f"{m.get('F_gas_peak') or float('nan'):.0f} N gas force")
        if meta.get("fmu_dir"):
            built = meta.get("fmus_built") or []
            lines.append(f"fmus       {meta['fmu_dir']}" + (f" ({len(built)} built for this run)" if built else ""))
        if self.folder is not None:
            lines.append(f"results    {self.folder}")
            if (self.folder / "overview.png").exists():
                lines.append(f"plot       {self.folder / 'overview.png'}")
        return "\n".join(lines)


def _plots():
    from camless_fmu.studies.scenario import PLOTS

    return list(PLOTS)


@dataclasses.dataclass
class SweepResult:
    """The points of a sweep or a Monte-Carlo run.

    Attributes
    ----------
    rows : list of dict
        One per point, in the order of the points: its parameters, ``status``
        (``'complete'`` or ``'failed'``), ``error``, and the figures ``max_position_error`` [m],
        ``max_position_error_rel``, ``seating_velocity`` [m/s], ``landed``, ``V_in_min``,
        ``V_in_max`` [V], ``drive_at_extreme_time`` [s].
    keys : list of str
        The parameters that vary (``component.parameter``).
    units : dict
        Parameter -> unit.
    folder : pathlib.Path
        The folder of ``sweep.csv``, ``sweep.json``, ``points.jsonl`` and the plots.
    statistics : dict
        Monte-Carlo only: the distribution over the plants (``error_p95`` [% of the lift],
        ``landing_p95`` [m/s], ...); empty for a sweep.
    """

    rows: list
    keys: list
    units: dict
    folder: Path
    statistics: dict = dataclasses.field(default_factory=dict)

    @property
    def failed(self) -> list:
        """The rows of the points that did not complete."""
        return [r for r in self.rows if r.get("status") != "complete"]

    def column(self, name: str) -> np.ndarray:
        """One column of the table as floats (NaN where a point has no value)."""
        return np.array([np.nan if r.get(name) is None else float(r[name]) for r in self.rows])

    def plot(self, folder=None) -> list:
        """Write the plots of the maximum position error against each swept parameter
        (``error_vs_<parameter>.png``) into ``folder`` (default: the sweep's); returns the paths."""
        from camless_fmu.analysis.plots import plot_sweep

        return plot_sweep(self.rows, self.keys, Path(folder or self.folder), units=self.units)
