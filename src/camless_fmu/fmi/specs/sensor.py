"""The PositionSensor FMU (fault studies): ports and adapter onto :class:`~camless_fmu.physics.sensor.PositionSensor`."""

from __future__ import annotations

from camless_fmu.fmi.spec import FmuSpec, Port
from camless_fmu.physics.params import SensorParams
from camless_fmu.physics.sensor import PositionSensor

__all__ = ["SENSOR"]

# -- position sensor (faults) -------------------------------------------------------------------
def _sensor_step(c, u, t, h):
    c.step(u[0], t, h)
    return [c.x_out]


SENSOR = FmuSpec(
    model_name="PositionSensor",
    description="Valve position sensor with white noise and a frozen reading (fault studies); "
                "goes between HydraulicValvePlant.x_v and CascadeController.x_v",
    params=[("", SensorParams)],
    inputs=[Port("x_v_true", "m", "true valve position")],
    outputs=[Port("x_v", "m", "measured valve position", init_depends=("x_v_true",))],
    create=lambda r: PositionSensor(r[""]),
    initialize=lambda c, u, t0: c.reset(u[0], t0),
    step=_sensor_step, read=lambda c: [c.x_out])
