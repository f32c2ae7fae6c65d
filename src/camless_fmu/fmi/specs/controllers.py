"""The CascadeController and PIDCascadeController FMUs: the same ports, two laws."""

from __future__ import annotations

from camless_fmu.fmi.spec import FmuSpec, Port
from camless_fmu.physics.controller import CascadeController
from camless_fmu.physics.pid import PIDCascadeController
from camless_fmu.physics.params import ControllerModel, ControllerParams, PIDParams

__all__ = ["CASCADE", "PID"]

# -- controllers --------------------------------------------------------------------------------
class _CtrlCore:
    """A controller on its sampling grid t0 + k Ts, whatever the host's communication step."""

    def __init__(self, ctrl):
        self.ctrl = ctrl
        self.t0 = 0.0
        self.n = 0            # samples taken: the next one is at t0 + n Ts

    def get_state(self):
        return dict(ctrl=self.ctrl.get_state(), t0=self.t0, n=self.n)

    def set_state(self, s):
        self.ctrl.set_state(s["ctrl"])
        self.t0 = s["t0"]
        self.n = int(s["n"])


def _ctrl_read(c):
    k = c.ctrl
    return [k.V_in, k.Q_th_ref, k.x_sk_ref, k.x_p_ref, k.s_outer, k.s_inner, k.q, k.F_gas_model,
            1.0 if k.saturated else 0.0, k.p_hat]


def _ctrl_init(c, u, t0):
    c.t0 = t0
    c.n = 0
    c.ctrl.reset()


def _ctrl_step(c, u, t, h):
    """Sample at every grid instant in [t, t + h) with the inputs held (docs/model.md 5.6): none
    in a step shorter than Ts that does not reach the next instant, several in a longer one;
    the output holds the last sample's voltage. A grid instant within 1e-6 Ts of t + h belongs
    to the next step."""
    k = c.ctrl
    Ts = k.Ts
    end = (t + h - c.t0) / Ts - 1e-6
    while c.n < end:
        k.sample(u[0], u[1], u[2], u[3], u[4], u[5], u[6])
        c.n += 1
    return _ctrl_read(c)


#: the piezo position at the hold point: what the servo outputs at rest (the x_p of
#: physics.rest.hold_point, here from the records, so that this FMU carries no plant core)
X_P_REST = (ControllerModel().x_sk_null - ControllerParams().hold_opening) / ControllerModel().W

_CTRL_INPUTS = [Port("x_v_ref", "m", "desired valve lift"),
                Port("v_v_ref", "m/s", "desired valve velocity"),
                Port("a_v_ref", "m/s2", "desired valve acceleration"),
                Port("x_v", "m", "measured valve position"),
                Port("v_v", "m/s", "measured valve velocity"),
                Port("x_p", "m", "measured piezo position (start: the nominal hold point)",
                     start=X_P_REST),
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

def _controller_spec(model_name, description, params, law):
    return FmuSpec(model_name=model_name, description=description,
                   params=[("", params), ("model.", ControllerModel)],
                   inputs=_CTRL_INPUTS, outputs=_CTRL_OUTPUTS,
                   create=lambda r: _CtrlCore(law(r[""], r["model."])),
                   initialize=_ctrl_init, step=_ctrl_step, read=_ctrl_read)


CASCADE = _controller_spec(
    "CascadeController",
    "Discrete cascade of two Lyapunov (sliding-surface) laws sampled at Ts, Backward or Forward Euler, "
    "with hysteresis switching compensation (eqs. 23-42, 62, corrected)",
    ControllerParams, CascadeController)

PID = _controller_spec(
    "PIDCascadeController",
    "PID-PID cascade with feed-forward and hysteresis switching compensation, sampled at Ts "
    "(same ports as CascadeController)",
    PIDParams, PIDCascadeController)
