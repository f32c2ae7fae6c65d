"""Parameter records of the controllers and of their model of the plant."""

from __future__ import annotations

from dataclasses import dataclass

from camless_fmu.physics.params.base import P, P_default, ParameterError, _Checked
from camless_fmu.physics.params.plant import HydraulicParams, PiezoElectricalParams, ServoValveParams

__all__ = ["ControllerParams", "PIDParams", "ControllerModel"]


@dataclass(frozen=True)
class _DriveParams(_Checked):
    """Fields shared by both controllers: sampling, the drive stage, the dwell and the landing."""

    Ts: float = P(20e-6, "s", 0, 1e-2, "sampling time", "paper", lo_open=True)
    hysteresis_compensation: bool = P(True, "", 0, 1, "switching term a(-1)^q / b on or off", kind="bool")
    branch_deadband: float = P(0.2, "", 0, 10, "reversal of the demanded P-layer voltage, in units of a/b, that flips q")
    gas_feedforward: bool = P(False, "", 0, 1, "feed forward the modelled gas force, the controller's own model of "
                             "the load (the cascade by default finds the load at lift-off instead)", kind="bool")
    hold_opening: float = P(0.0075e-3, "m", 0, 1e-2,
                            "closing servo opening commanded while the reference rests at zero lift "
                            "(holds the valve on its seat)")
    seat_band: float = P(2e-6, "m", 0, 1e-3, "valve lift below which a resting valve counts as seated")
    landing_speed: float = P(0.03, "m/s", 0, 10, "speed at which a valve still open after the event is set down")
    V_min: float = P(0.0, "V", -1000, 1000, "lower drive voltage limit")
    V_max: float = P(150.0, "V", -1000, 1000, "upper drive voltage limit")
    hold_branch: int = P(2, "", 0, 3, "hysteresis branch while the seated valve is held: 1 the rising one, 0 where the "
                         "closing left it, 2 the rising one unless the host delays the inner loop by two samples "
                         "or more (Jacobi), where the hold integral would hunt through the play after the flip; "
                         "3 as 2, the flip once the valve rests on its seat or 25 samples into the hold (until then the "
                         "branch follows the play)",
                         kind="int")
    power_on_start: bool = P(False, "", 0, 1, "start from V_in = 0 (power-on) instead of the hold "
                             "voltage of the seated valve", kind="bool")
    delay_compensation: bool = P(True, "", 0, 1, "find the loop delay the host adds from the commands and the "
                                 "measured piezo state, predict over it and re-time the reference (off: the ideal "
                                 "sampled loop is assumed; docs/model.md 5.7)", kind="bool")
    reference_lead: float = P(0.0, "", -1, 1, "samples by which the reference leads the valve measurement in the "
                              "host's schedule (1: a Gauss-Seidel order that steps the lift profile before the "
                              "controller and the valve plant after it; not observable from the signals, "
                              "docs/model.md 5.7)")
    branch_from_play: bool = P(True, "", 0, 1, "hysteresis branch q from the demanded P-layer voltage against a "
                               "play operator with a deadband (off: from the direction of the reference's "
                               "motion, as the paper states; docs/model.md 5.3)", kind="bool")

    def _check(self):
        if self.V_max <= self.V_min:
            raise ParameterError(f"{type(self).__name__}: V_max = {self.V_max} V must exceed V_min = {self.V_min} V")


@dataclass(frozen=True)
class ControllerParams(_DriveParams):
    """Discrete cascade of two Lyapunov (sliding-surface) laws, eqs. (23)-(42) and (62)."""

    method: int = P(0, "", 0, 1, "discretisation: 0 Backward Euler, 1 Forward Euler", kind="int")
    eta_outer: float = P(1.0e4, "1/s", 0, 1e9, "eta of the outer (valve) law", lo_open=True)
    lambda_outer: float = P(6.0e3, "1/s", 0, 1e9, "lambda of the outer sliding surface", lo_open=True)
    integral_outer: float = P(0.0, "", 0, 10, "integral term of the outer surface, in units of lambda^3/8 (0: none)")
    eta_inner: float = P(1.0e6, "1/s", 0, 1e9, "eta of the inner (piezo/servo) law", lo_open=True)
    lambda_inner: float = P(2.0e4, "1/s", 0, 1e9, "lambda of the inner sliding surface", lo_open=True)
    integral_inner: float = P(1.0, "", 0, 10, "integral term of the inner surface, in units of lambda^2/4 (0: none)")
    accel_estimate: int = P(1, "", 0, 1, "valve acceleration for the outer surface: 0 pressure observer, "
                            "1 backward difference of the measured velocity (with paper_law too)", kind="int")
    omega_observer: float = P(1.0e4, "rad/s", 0, 1e6, "poles of the (velocity, pressure) observer", lo_open=True)
    observer_flow: int = P(1, "", 0, 1, "flow driving the observer: 0 the commanded Q_th, 1 the measured servo position",
                           kind="int")
    disturbance_observer: bool = P(True, "", 0, 1, "estimate and cancel a lumped flow disturbance (flow gain, "
                                   "leakage) with an extended-state observer (what it buys: docs/results.md, "
                                   "ablation; docs/model.md 5.8)", kind="bool")
    omega_dob: float = P(3.0e4, "rad/s", 0, 1e5, "poles of the disturbance observer", lo_open=True)
    dob_lag_exponent: float = P(1.0, "", 0, 2, "the observer's poles slow as (1 + n_v)^-exponent with the "
                                "valve measurement's extra lag n_v (samples; docs/model.md 5.8)")
    dob_order: int = P(2, "", 1, 2, "disturbance model of the observer: 1 constant, 2 ramping (sampled design)", kind="int")
    dob_in_landing: bool = P(False, "", 0, 1, "cancel the estimated disturbance in the set-down after the event "
                             "too (the estimate is the event's; docs/model.md 5.8)", kind="bool")
    dob_limit: float = P(0.2e-3, "m", 0, 1e-2, "bound of the estimated disturbance, as a servo opening (d_max / K_q)")
    liftoff_lift: float = P(40e-6, "m", 0, 1e-2, "reference lift by which the charge of the seated valve reaches "
                            "the supply pressure, p* = p_S (x_ref / liftoff_lift)^(1/3) (0: no charge, the law's "
                            "own demand)")
    liftoff_lag_exponent: float = P(0.4, "", 0, 2, "the charge rate falls as (1 + n_v)^-exponent with the "
                                    "measurement's extra lag n_v (samples)")
    liftoff_pull: float = P(3.0, "", 0, 1e3, "samples over which the seated pressure is pulled to its rising target", lo_open=True)
    inner_ff_reference: bool = P(True, "", 0, 1, "the inner law's reference velocity and acceleration from the "
                                 "feed-forward part of its reference (the outer law along the profile, inverted); "
                                 "off: the backward differences of the whole reference, as eq. (42) prints them "
                                 "(docs/model.md 5.4)", kind="bool")
    inner_accel_ff: float = P(1.0, "", 0, 1, "weight of the differenced reference acceleration in the inner law")
    hold_integral: float = P(1.0, "", 0, 1, "rate of the inner integral while the seated valve is held and "
                             "the servo has drifted more than half the hold opening towards opening or more than "
                             "the hold opening towards closing, as a fraction of its rate in flight (0: frozen)")
    hold_settle: float = P(0.0, "s", 0, 1, "time into the hold after which the hold integral runs within its band "
                           "too (0: never): a dwell long enough then ends with the servo where the hold puts it, "
                           "the same state every cycle, which the learning needs under Jacobi (with hold_branch = "
                           "1; docs/model.md 5.11)")
    hold_ramp: float = P(0.0, "s", 0, 1, "time over which the hysteresis switching term moves to its branch "
                         "while the seated valve is held (0: at once): the flip to the rising branch at the start "
                         "of the hold, a 2 a/b voltage step, becomes a ramp (docs/model.md 5.11)")
    eta_hold: float = P(1.0e5, "1/s", 0, 1e9, "eta of the inner law while the seated valve is held (a quiet "
                        "drive: the hold needs no fast correction)", lo_open=True)
    paper_law: bool = P(False, "", 0, 1, "run eqs. (35) and (62) as printed, with only the corrections of the "
                        "deviation table of docs/model.md, and every addition off; what the printed law leaves "
                        "open still applies: method, the drive limits V_min and V_max, power_on_start and "
                        "accel_estimate", kind="bool")
    outer_surface: int = P(1, "", 0, 1, "outer sliding surface: 0 the velocity surface of (62), lambda e_v + e_a; "
                           "1 the position surface lambda^2 e_x + 2 lambda e_v + e_a (docs/model.md 5.4)", kind="int")
    hold: bool = P(True, "", 0, 1, "hold the seated valve with a closing servo opening while the reference rests "
                   "(off: the law runs in the dwell; docs/model.md 5.7)", kind="bool")
    set_down: bool = P(True, "", 0, 1, "set a valve still open after the event down along a virtual reference "
                       "(off: the law follows the resting reference; docs/model.md 5.7)", kind="bool")
    load_capture: bool = P(True, "", 0, 1, "find the load that held the valve from the pressure that lifts it "
                           "(docs/model.md 5.9)", kind="bool")
    landing_margin: float = P(10e-6, "m", 0, 1e-3, "height above the seat the end of the closing stroke aims at, so "
                              "that the set-down lands the valve (0: the reference as it is; docs/model.md 5.7)")
    landing_height: float = P(160e-6, "m", 0, 1e-2, "reference lift below which the landing margin is added on the "
                              "closing stroke", lo_open=True)
    load_model: bool = P(True, "", 0, 1, "feed the load found at lift-off forward with the gas model's decay "
                         "exp(-x_v / x_gas) (off: hand it to the disturbance observer as a flow; docs/model.md 5.9)",
                         kind="bool")
    learning: bool = P(False, "", 0, 1, "learn from the tracking error of past events a correction of the reference "
                       "the outer law tracks, indexed by the reference's progress through the event, and apply "
                       "it in the next events (docs/model.md 5.11; off: every event as the first)", kind="bool")
    learning_gain: float = P(1.0, "", 0, 2, "learning gain gamma of the update: the part of an event's error that "
                             "corrects the next event's reference")
    learning_lead: int = P(15, "", 0, 200, "lead m of the update, in samples: the error m samples later corrects "
                           "the reference of a sample (the outer loop's lag from its reference to the valve); "
                           "where the inner loop is two samples late or more it grows by the valve's measured "
                           "delay (Jacobi: 3)",
                           kind="int")
    learning_cutoff: float = P(4000.0, "Hz", 0, 1e5, "corner frequency of the zero-phase Q-filter of the update "
                               "(what is faster is learned less, and not at all far above it)", lo_open=True)
    learning_forgetting: float = P(0.02, "", 0, 1, "forgetting factor f: the part of the learned correction that "
                                   "each event drops unless its error renews it")
    learning_limit: float = P(0.2e-3, "m", 0, 1e-2, "bound of the learned correction of the reference")
    learning_landing_margin: float = P(30e-6, "m", 0, 1e-3, "height above the seat at which the learned end of "
                                       "the closing stroke leaves the valve for the set-down (the law alone aims at "
                                       "landing_margin)")
    learning_charge: float = P(0.1, "", 0, 1, "share of the learned correction, where it raises the reference, that "
                               "the lift-off charge adds to its own reference while the valve still sits (0: none): "
                               "a valve that lifts off late learns to charge sooner; not taken where the inner loop "
                               "is two samples late or more (Jacobi), where it overshoots (docs/model.md 5.11)")
    learning_settle: float = P(0.5e-3, "s", 0, 1, "with learning, from the dwell after the second learned event on: "
                               "the hold as hold_settle = this time and hold_branch = 3 set it where the inner loop "
                               "is less than two samples late, hold_branch = 1 with the flip ramped over 0.4 ms "
                               "where it is later (Jacobi), whatever they are, so that every dwell ends in one "
                               "state, the same start of each event that the learning assumes (0: hold_branch, "
                               "hold_settle and hold_ramp as set; docs/model.md 5.11)")


@dataclass(frozen=True)
class PIDParams(_DriveParams):
    """PID-PID cascade with feed-forward, the structure named in the paper's introduction.

    It keeps the gas-force feed-forward on by default: it has no observer that could stand in
    for it (off, its error doubles; docs/results.md).
    """

    gas_feedforward: bool = P_default(_DriveParams, "gas_feedforward", True)
    kp_outer: float = P(3.0e3, "1/s", 0, 1e9, "outer P gain: velocity command per position error")
    ki_outer: float = P(0.0, "1/s2", 0, 1e12, "outer I gain")
    kd_outer: float = P(0.3, "", 0, 1e6, "outer D gain on the velocity error")
    kp_inner: float = P(1.0, "", 0, 1e6, "inner P gain: extra free stroke per piezo position error")
    ki_inner: float = P(200.0, "1/s", 0, 1e9, "inner I gain")
    kd_inner: float = P(0.0, "s", 0, 1e3, "inner D gain")
    # the PID outer law has no acceleration feedback: a shallower hold and a faster set-down
    # (the PID-PID rows of report hosts land under both schemes with these)
    hold_opening: float = P_default(_DriveParams, "hold_opening", 0.005e-3)
    landing_speed: float = P_default(_DriveParams, "landing_speed", 0.05)


_PZ, _SV, _HY = PiezoElectricalParams(), ServoValveParams(), HydraulicParams()


@dataclass(frozen=True)
class ControllerModel(_Checked):
    """The controller's own model of the plant (defaults: the nominal plant's values)."""

    a_n: float = P(_SV.a_n, "kg", 0, 1e3, "generalised mass of the piezo/servo mechanics, eq. (19)",
                   "nominal plant", lo_open=True)
    b_n: float = P(_SV.b_n, "N s/m", 0, 1e9, "generalised damping, eq. (20)", "nominal plant")
    c_n: float = P(_SV.c_n, "N/m", 0, 1e11, "generalised stiffness, eq. (21)", "nominal plant", lo_open=True)
    K_x: float = P(_SV.K_x, "N/m", 0, 1e11, "piezo stiffness", "nominal plant", lo_open=True)
    W: float = P(_SV.W, "", 0, 1e3, "stroke ratio", "nominal plant", lo_open=True)
    b_hyst: float = P(_PZ.D_x, "m/V", 0, 1e-3, "slope b of the hysteresis bounds, eqs. (11)-(13)",
                      "nominal plant (D_x)", lo_open=True)
    a_hyst: float = P(_PZ.D_x * _PZ.V_h, "m", 0, 1e-3, "half band a of the hysteresis bounds",
                      "nominal plant (D_x V_h)")
    T_H: float = P(_HY.T_H, "s", 0, 1, "hydraulic time constant", "nominal plant", lo_open=True)
    T_M: float = P(_HY.T_M, "s", 0, 10, "mechanical time constant", "nominal plant", lo_open=True)
    V_H: float = P(_HY.V_H, "Pa s/m3", 0, 1e16, "hydraulic steady-state factor", "nominal plant", lo_open=True)
    V_M: float = P(_HY.V_M, "m/(N s)", 0, 1e3, "mechanical steady-state factor", "nominal plant", lo_open=True)
    A_AK: float = P(_HY.A_AK, "m2", 0, 1, "piston area", "nominal plant", lo_open=True)
    K2Lidx: float = P(_HY.K2Lidx, "m2", 0, 1, "velocity-dependent leakage", "nominal plant")
    K_q: float = P(_HY.K_q, "m2/s", 0, 1e3, "servo valve flow gain", "nominal plant", lo_open=True)
    x_sk_null: float = P(_HY.x_sk_null, "m", -0.1, 0.1, "servo middle position", "nominal plant")
    F_gas_peak: float = P(_HY.F_gas_peak, "N", 0, 1e5, "modelled gas force peak", "nominal plant")
    x_gas: float = P(_HY.x_gas, "m", 0, 1, "modelled gas force decay length", "nominal plant", lo_open=True)
    p_S: float = P(_HY.p_S, "Pa", 0, 1e9, "supply pressure (limit of the pressure estimate)", "nominal plant",
                   lo_open=True)

    @classmethod
    def from_plant(cls, piezo: PiezoElectricalParams, servo: ServoValveParams, hyd: HydraulicParams):
        return cls(a_n=servo.a_n, b_n=servo.b_n, c_n=servo.c_n, K_x=servo.K_x, W=servo.W,
                   b_hyst=piezo.D_x, a_hyst=piezo.D_x * piezo.V_h, T_H=hyd.T_H, T_M=hyd.T_M,
                   V_H=hyd.V_H, V_M=hyd.V_M, A_AK=hyd.A_AK, K2Lidx=hyd.K2Lidx, K_q=hyd.K_q,
                   x_sk_null=hyd.x_sk_null, F_gas_peak=hyd.F_gas_peak, x_gas=hyd.x_gas, p_S=hyd.p_S)

    @property
    def c_m(self) -> float:
        return 1.0 + self.V_H * self.V_M * self.A_AK * (self.A_AK + self.K2Lidx)

    @property
    def d_m(self) -> float:
        return self.V_H * self.V_M * self.A_AK
