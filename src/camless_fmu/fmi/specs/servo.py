"""The MechanicalServoValve FMU: ports and adapter onto :class:`~camless_fmu.physics.servo.ServoValve`."""

from __future__ import annotations

from camless_fmu.fmi.spec import FmuSpec, Port, StampedCore, plant_initialize, plant_read, plant_step
from camless_fmu.physics.timing import NO_STAMP
from camless_fmu.physics.params import ServoValveParams, hold_point
from camless_fmu.physics.servo import ServoValve

__all__ = ["SERVO"]

# -- mechanical servo valve ---------------------------------------------------------------------
def _sv_read(c: ServoValve, stamp: float):
    return [c.x, c.v, c.x_sk, c.F_z, c.v_sk, c.F_load, stamp]


SERVO = FmuSpec(
    model_name="MechanicalServoValve",
    description="Piezo moving mass and mechanical servo piston joined by the conic oil chamber "
                "(x_SK = W x), eqs. (6)-(10) and (16)-(22) with the lever factors W^2",
    params=[("", ServoValveParams)],
    inputs=[Port("dx_p", "m", "free stroke of the stack (start: the nominal hold point)",
                 start=hold_point()["dx_p"]),
            Port("F_sk", "N", "force of the hydraulic stage on the servo piston along +x_sk"),
            Port("t_dx_p", "s", "time stamp of dx_p (from the electrical stage)", start=NO_STAMP)],
    outputs=[Port("x_p", "m", "position x of the piezo moving mass", init_depends=("dx_p",)),
             Port("v_p", "m/s", "velocity of the piezo moving mass"),
             Port("x_sk", "m", "servo piston position W x", init_depends=("dx_p",)),
             Port("F_z", "N", "force in the stack K_x (dx_p - x)", init_depends=("dx_p",)),
             Port("v_sk", "m/s", "servo piston velocity W v"),
             Port("F_load", "N", "hydraulic force as it reaches the piezo, W F_sk", init_depends=("F_sk",)),
             Port("t_x_sk", "s", "time stamp of x_p and x_sk: the t_dx_p of the stroke they reflect",
                  init_depends=("t_dx_p",))],
    create=lambda r: StampedCore(ServoValve(r[""])),
    initialize=plant_initialize,
    step=plant_step(_sv_read), read=plant_read(_sv_read))
