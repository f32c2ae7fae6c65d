"""The six FMUs: ports, parameters and the adapters onto the physics cores.

Port names are the contract between the FMUs: each input is fed by the output of the same name
of another FMU (``F_ext`` stays free). Outputs after ``doStep(t, h)`` are the values at ``t + h``;
no output depends directly on an input while stepping.
"""

from __future__ import annotations

from .controller import CascadeController, ControllerModel, PIDCascadeController
from .fmu_interface import FmuSpec, Port
from .hydraulic import HydraulicPlant
from .lift import LiftProfile
from .params import (ControllerParams, HydraulicParams, LiftProfileParams, PIDParams,
                     PiezoElectricalParams, ServoValveParams)
from .piezo import PiezoElectrical
from .sensor import PositionSensor, SensorParams
from .servo import ServoValve

__all__ = ["SPECS", "PIEZO", "SERVO", "HYDRAULIC", "LIFT", "CASCADE", "PID", "SENSOR"]


def _plant_step(read):
    """The step of a plant core with two held inputs: ``core.step(u0, u1, h)``, then its outputs."""
    def step(c, u, t, h):
        c.step(u[0], u[1], h)
        return read(c)
    return step


# -- piezo electrical stage ---------------------------------------------------------------------
def _pz_read(c: PiezoElectrical):
    return [c.V_z, c.i, c.dx_p, c.V_a]


PIEZO = FmuSpec(
    model_name="PiezoElectrical",
    description="Piezo stack electrical stage: sandwich model (R_0, I-layer R_a/C_a with hysteresis and "
                "creep, P-layer C_z, back charge D_y F_z), eqs. (1)-(5), or a discrete Preisach operator",
    params=[("", PiezoElectricalParams)],
    inputs=[Port("V_in", "V", "drive voltage of the amplifier"),
            Port("F_z", "N", "compressive force in the stack (from the mechanics)")],
    outputs=[Port("V_z", "V", "P-layer (internal) voltage"),
             Port("i", "A", "current drawn from the amplifier", init_depends=("V_in",)),
             Port("dx_p", "m", "free stroke of the stack, D_x V_z (eq. 4)"),
             Port("V_a", "V", "I-layer voltage (hysteresis state)")],
    create=lambda r: PiezoElectrical(r[""]),
    initialize=lambda c, u, t0: c.reset(V_in=u[0], F_z=u[1]),
    step=_plant_step(_pz_read), read=_pz_read)


# -- mechanical servo valve ---------------------------------------------------------------------
def _sv_read(c: ServoValve):
    return [c.x, c.v, c.x_sk, c.F_z, c.v_sk, c.F_load]


SERVO = FmuSpec(
    model_name="MechanicalServoValve",
    description="Piezo moving mass and mechanical servo piston joined by the conic oil chamber "
                "(x_SK = W x), eqs. (6)-(10) and (16)-(22) with the lever factors W^2",
    params=[("", ServoValveParams)],
    inputs=[Port("dx_p", "m", "free stroke of the stack (from the electrical stage)"),
            Port("F_sk", "N", "force of the hydraulic stage on the servo piston along +x_sk")],
    outputs=[Port("x_p", "m", "position x of the piezo moving mass", init_depends=("dx_p",)),
             Port("v_p", "m/s", "velocity of the piezo moving mass"),
             Port("x_sk", "m", "servo piston position W x", init_depends=("dx_p",)),
             Port("F_z", "N", "force in the stack K_x (dx_p - x)", init_depends=("dx_p",)),
             Port("v_sk", "m/s", "servo piston velocity W v"),
             Port("F_load", "N", "hydraulic force as it reaches the piezo, W F_sk", init_depends=("F_sk",))],
    create=lambda r: ServoValve(r[""]),
    initialize=lambda c, u, t0: c.reset(dx_p=u[0], F_sk=u[1]),
    step=_plant_step(_sv_read), read=_sv_read)


# -- hydraulic valve plant ----------------------------------------------------------------------
def _hy_read(c: HydraulicPlant):
    return [c.x_v, c.v, c.Q_th, c.F_gas, c.F_sk, c.pressure, 1.0 if c.seated else 0.0, c.v_seat]


HYDRAULIC = FmuSpec(
    model_name="HydraulicValvePlant",
    description="Servo valve flow, the linear hydraulic-mechanical model of Fig. 7 (eqs. 43-61), "
                "valve seat and the exponential gas force on the exhaust valve",
    params=[("", HydraulicParams)],
    inputs=[Port("x_sk", "m", "servo piston position (start: the servo at rest, valve held shut)"),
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
    initialize=lambda c, u, t0: c.reset(x_sk=u[0], F_ext=u[1]),
    step=_plant_step(_hy_read), read=_hy_read)


# -- lift profile -------------------------------------------------------------------------------
class _LiftCore:
    def __init__(self, p):
        self.profile = LiftProfile(p)
        self.values = self.profile.evaluate(0.0)

    def get_state(self):
        return dict(values=list(self.values))

    def set_state(self, s):
        self.values = tuple(s["values"])


def _lift_read(c):
    x, v, a, j, crank = c.values
    return [x, v, a, crank, j]


def _lift_init(c, u, t0):
    c.values = c.profile.evaluate(t0)


def _lift_step(c, u, t, h):
    c.values = c.profile.evaluate(t + h)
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


# -- controllers --------------------------------------------------------------------------------
class _CtrlCore:
    def __init__(self, ctrl):
        self.ctrl = ctrl
        self.t0 = 0.0

    def get_state(self):
        return dict(ctrl=self.ctrl.get_state(), t0=self.t0)

    def set_state(self, s):
        self.ctrl.set_state(s["ctrl"])
        self.t0 = s["t0"]


def _ctrl_read(c):
    k = c.ctrl
    return [k.V_in, k.Q_th_ref, k.x_sk_ref, k.x_p_ref, k.s_outer, k.s_inner, k.q, k.F_gas_model,
            1.0 if k.saturated else 0.0, getattr(k, "p_hat", 0.0)]


def _ctrl_init(c, u, t0):
    c.t0 = t0
    c.ctrl.reset()
    c.ctrl.V_in = min(max(0.0, c.ctrl.p.V_min), c.ctrl.p.V_max)


def _ctrl_check(c, t, h):
    c.ctrl.check_step(t - c.t0, h)


def _ctrl_step(c, u, t, h):
    if c.ctrl.on_grid(t - c.t0):
        c.ctrl.sample(*u)
    return _ctrl_read(c)


_CTRL_INPUTS = [Port("x_v_ref", "m", "desired valve lift"),
                Port("v_v_ref", "m/s", "desired valve velocity"),
                Port("a_v_ref", "m/s2", "desired valve acceleration"),
                Port("x_v", "m", "measured valve position"),
                Port("v_v", "m/s", "measured valve velocity"),
                Port("x_p", "m", "measured piezo position"),
                Port("v_p", "m/s", "measured piezo velocity")]
_CTRL_OUTPUTS = [Port("V_in", "V", "drive voltage, held over each sampling period"),
                 Port("Q_th_ref", "m3/s", "flow demanded by the outer law"),
                 Port("x_sk_ref", "m", "servo position demanded (inversion block)"),
                 Port("x_p_ref", "m", "piezo position demanded"),
                 Port("s_outer", "m/s2", "sliding variable (or error) of the outer loop"),
                 Port("s_inner", "m/s", "sliding variable (or error) of the inner loop"),
                 Port("q", "", "hysteresis branch: 1 lower (rising), 2 upper (falling)", kind="int"),
                 Port("F_gas_model", "N", "gas force assumed by the feed-forward"),
                 Port("saturated", "", "1 when V_in is at a voltage limit"),
                 Port("p_hat", "Pa", "estimated load pressure")]

CASCADE = FmuSpec(
    model_name="CascadeController",
    description="Discrete cascade of two Lyapunov (sliding-surface) laws sampled at Ts, Backward or "
                "Forward Euler, with hysteresis switching compensation (eqs. 23-42, 62, corrected)",
    params=[("", ControllerParams), ("model.", ControllerModel)],
    inputs=_CTRL_INPUTS, outputs=_CTRL_OUTPUTS,
    create=lambda r: _CtrlCore(CascadeController(r[""], r["model."])),
    initialize=_ctrl_init, step=_ctrl_step, read=_ctrl_read, check_step=_ctrl_check)

PID = FmuSpec(
    model_name="PIDCascadeController",
    description="PID-PID cascade with feed-forward and hysteresis switching compensation, sampled at Ts "
                "(same ports as CascadeController)",
    params=[("", PIDParams), ("model.", ControllerModel)],
    inputs=_CTRL_INPUTS, outputs=_CTRL_OUTPUTS,
    create=lambda r: _CtrlCore(PIDCascadeController(r[""], r["model."])),
    initialize=_ctrl_init, step=_ctrl_step, read=_ctrl_read, check_step=_ctrl_check)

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

#: model name -> spec
SPECS = {s.model_name: s for s in (PIEZO, SERVO, HYDRAULIC, LIFT, CASCADE, PID, SENSOR)}
