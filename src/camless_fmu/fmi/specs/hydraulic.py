"""The HydraulicValvePlant FMU: ports and adapter onto :class:`~camless_fmu.physics.hydraulic.HydraulicPlant`."""

from __future__ import annotations

from camless_fmu.fmi.spec import FmuSpec, Port, plant_initialize, plant_step
from camless_fmu.physics.hydraulic import HydraulicPlant
from camless_fmu.physics.params import HydraulicParams
from camless_fmu.physics.rest import hold_point

__all__ = ["HYDRAULIC"]

# -- hydraulic valve plant ----------------------------------------------------------------------
def _hy_read(c: HydraulicPlant):
    return [c.x_v, c.v, c.Q_th, c.F_gas, c.F_sk, c.pressure, 1.0 if c.seated else 0.0, c.v_seat]


HYDRAULIC = FmuSpec(
    model_name="HydraulicValvePlant",
    description="Servo valve flow, the linear hydraulic-mechanical model of Fig. 7 (eqs. 43-61), "
                "valve seat and the exponential gas force on the exhaust valve",
    params=[("", HydraulicParams)],
    inputs=[Port("x_sk", "m", "servo piston position (start: the nominal hold point, valve held shut)",
                 start=hold_point()["x_sk"]),
            Port("F_ext", "N", "external force on the valve along +x_v (free input)")],
    outputs=[Port("x_v", "m", "valve position (lift), >= 0"),
             Port("v_v", "m/s", "valve velocity V_V"),
             Port("Q_th", "m3/s", "theoretical flow of the servo valve", init_depends=("x_sk",)),
             Port("F_gas", "N", "gas force on the valve (closing direction)"),
             Port("F_sk", "N", "steady flow force on the servo piston along +x_sk", init_depends=("x_sk",)),
             Port("p", "Pa", "load pressure", init_depends=("x_sk",)),
             Port("seated", "", "1 while the valve rests on its seat"),
             Port("v_seat", "m/s", "speed of the last landing on the seat")],
    create=lambda r: HydraulicPlant(r[""]),
    initialize=plant_initialize,
    step=plant_step(_hy_read), read=_hy_read)
