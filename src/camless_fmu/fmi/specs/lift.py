"""The ValveLiftProfile FMU: ports and adapter onto :class:`~camless_fmu.physics.lift.LiftProfile`."""

from __future__ import annotations

from camless_fmu.fmi.spec import FmuSpec, Port
from camless_fmu.physics.lift import LiftProfile
from camless_fmu.physics.params import LiftProfileParams

__all__ = ["LIFT"]

# -- lift profile -------------------------------------------------------------------------------
class _LiftCore:
    def __init__(self, p):
        self.profile = LiftProfile(p)
        self.values = self.profile.evaluate(0.0)
        self.t = 0.0          # the time at which ``values`` hold

    def get_state(self):
        return dict(values=list(self.values), t=self.t)

    def set_state(self, s):
        self.values = tuple(s["values"])
        self.t = float(s["t"])


def _lift_read(c):
    x, v, a, j, crank = c.values
    return [x, v, a, crank, j]


def _lift_init(c, u, t0):
    c.values = c.profile.evaluate(t0)
    c.t = t0


def _lift_step(c, u, t, h):
    c.values = c.profile.evaluate(t + h)
    c.t = t + h
    return _lift_read(c)


LIFT = FmuSpec(
    model_name="ValveLiftProfile",
    description="Desired valve lift, velocity and acceleration over the crank angle: a C2 bump "
                "repeating every 720 degrees",
    params=[("", LiftProfileParams)],
    inputs=[],
    outputs=[Port("x_v_ref", "m", "desired valve lift"),
             Port("v_v_ref", "m/s", "desired valve velocity"),
             Port("a_v_ref", "m/s2", "desired valve acceleration"),
             Port("crank_angle", "deg", "crank angle in [0, 720)"),
             Port("j_v_ref", "m/s3", "desired valve jerk")],
    create=lambda r: _LiftCore(r[""]),
    initialize=_lift_init, step=_lift_step, read=_lift_read)
