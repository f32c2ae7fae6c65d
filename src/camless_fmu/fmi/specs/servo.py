"""The MechanicalServoValve FMU: ports and adapter onto :class:`~camless_fmu.physics.servo.ServoValve`."""

from __future__ import annotations

from camless_fmu.fmi.spec import FmuSpec, Port, plant_initialize, plant_step
from camless_fmu.physics.params import ServoValveParams
from camless_fmu.physics.rest import hold_point
from camless_fmu.physics.servo import ServoValve

__all__ = ["SERVO"]

# -- mechanical servo valve ---------------------------------------------------------------------
def _sv_read(c: ServoValve):
    return [c.x, c.v, c.x_sk, c.F_z, c.v_sk, c.F_load]


_REST = hold_point()


SERVO = FmuSpec(
    model_name="MechanicalServoValve",
    description="Piezo moving mass and mechanical servo piston joined by the conic oil chamber "
                "(x_SK = W x), eqs. (6)-(10) and (16)-(22) with the lever factors W^2",
    params=[("", ServoValveParams)],
    inputs=[Port("dx_p", "m", "free stroke of the stack (start: the nominal hold point)",
                 start=_REST["dx_p"]),
            Port("F_sk", "N", "force of the hydraulic stage on the servo piston along +x_sk (start: its value "
                 "at the nominal hold point)", start=_REST["F_sk"])],
    outputs=[Port("x_p", "m", "position x of the piezo moving mass", init_depends=("dx_p",)),
             Port("v_p", "m/s", "velocity of the piezo moving mass"),
             Port("x_sk", "m", "servo piston position W x", init_depends=("dx_p",)),
             Port("F_z", "N", "force in the stack K_x (dx_p - x)", init_depends=("dx_p",)),
             Port("v_sk", "m/s", "servo piston velocity W v"),
             Port("F_load", "N", "hydraulic force as it reaches the piezo, W F_sk", init_depends=("F_sk",))],
    create=lambda r: ServoValve(r[""]),
    initialize=plant_initialize,
    step=plant_step(_sv_read), read=_sv_read)
