"""Parameter records: the one place where the nominal actuator is defined.

Every quantity is SI. Each field carries its unit, its valid range and its source in the field
metadata; :func:`describe` turns a record into rows for the documentation, and the FMU wrappers
turn the same metadata into parameters with ``unit``, ``min`` and ``max`` in their model
descriptions. A record checks its ranges when it is built (``ParameterError`` names the field,
the value and the range) and is frozen afterwards; :func:`dataclasses.replace` makes a variant.

The paper gives no numbers. Sources used below:

* ``stack``: a commercial 150 V co-fired piezo stack datasheet (10 uF, 51 N/um, 70 um free
  stroke at 150 V).
* ``paper``: Mercorelli & Werner, text of section II (R_a > 1 MOhm below V_h, < 1 kOhm above)
  and section V (700 N peak gas force, Ts = 20 us).
* ``oil``: standard mineral hydraulic oil.
* ``estimate``: chosen here; the reason is given in the field description and in
  ``docs/model.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields

__all__ = [
    "ParameterError",
    "PiezoElectricalParams",
    "ServoValveParams",
    "HydraulicParams",
    "LiftProfileParams",
    "ControllerParams",
    "PIDParams",
    "ControllerModel",
    "SensorParams",
    "describe",
    "with_overrides",
]


class ParameterError(ValueError):
    """A parameter value outside its valid range (the message names field, value and range)."""


def P(default, unit: str, lo: float, hi: float, description: str, source: str = "estimate",
      lo_open: bool = False, kind: str = "real"):
    """A parameter field with its unit, valid range ``[lo, hi]`` (or ``(lo, hi]``) and source."""
    return field(default=default, metadata=dict(unit=unit, min=lo, max=hi, lo_open=lo_open,
                                                description=description, source=source,
                                                kind=kind))


class _Checked:
    """Range check of every field at construction; a NaN or infinite value is always refused."""

    def __post_init__(self):
        for f in fields(self):
            m = f.metadata
            v = getattr(self, f.name)
            if m.get("kind") == "int":
                if isinstance(v, bool) or not isinstance(v, int):
                    if isinstance(v, float) and v.is_integer():
                        object.__setattr__(self, f.name, int(v))
                        v = int(v)
                    else:
                        raise ParameterError(
                            f"{type(self).__name__}.{f.name} = {v!r}: must be an integer")
            elif m.get("kind") == "bool":
                if v not in (0, 1, True, False):
                    raise ParameterError(f"{type(self).__name__}.{f.name} = {v!r}: must be a boolean")
                object.__setattr__(self, f.name, bool(v))
                continue
            try:
                x = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"{type(self).__name__}.{f.name} = {v!r}: not a number") from None
            if not math.isfinite(x):
                raise ParameterError(f"{type(self).__name__}.{f.name} = {v!r}: must be finite")
            lo, hi = m["min"], m["max"]
            below = x <= lo if m.get("lo_open") else x < lo
            if below or x > hi:
                bracket = "(" if m.get("lo_open") else "["
                raise ParameterError(
                    f"{type(self).__name__}.{f.name} = {v!r} {m['unit']}: outside the valid range "
                    f"{bracket}{lo:g}, {hi:g}]")
        self._check()

    def _check(self):
        """Cross-field checks of a record (overridden where needed)."""


@dataclass(frozen=True)
class PiezoElectricalParams(_Checked):
    """Piezo stack, electrical stage: the sandwich model of eqs. (1)-(5), or a Preisach operator."""

    C_z: float = P(10e-6, "F", 0, 1e-3, "P-layer (internal) capacitance", "stack", lo_open=True)
    C_a: float = P(1e-6, "F", 0, 1e-3,
                   "I-layer capacitance; C_a = C_z/10 makes V_a reach V_h after a 1 V change of V_z, "
                   "so the band is a play of width 2 V_h", lo_open=True)
    R_a_high: float = P(1e7, "Ohm", 1.0, 1e12, "I-layer resistance for |V_a| < V_h (creep, R_a_high C_a = 10 s)",
                        "paper (> 1 MOhm)")
    R_a_low: float = P(0.25, "Ohm", 0, 1e3,
                       "incremental I-layer resistance above V_h (hysteresis); small so V_a stays near V_h",
                       "paper (< 1 kOhm)", lo_open=True)
    V_h: float = P(10.0, "V", 0, 100, "hysteresis voltage: band 2 V_h D_x = 9.3 um, 13 % of the stroke",
                   "estimate from datasheet band 10-15 %")
    R_0: float = P(0.25, "Ohm", 0, 1e3,
                   "contact and source resistance; (R_0 + R_a_low) C_z = 5 us keeps the stage > 10x faster "
                   "than the mechanics", lo_open=True)
    D_x: float = P(70e-6 / 150.0, "m/V", 0, 1e-5, "free stroke per volt of V_z (70 um at 150 V), eq. (4)",
                   "stack", lo_open=True)
    D_y: float = P(0.5 * 10e-6 / (70e-6 / 150.0 * 5.1e7), "C/N", 0, 1e-5,
                   "back-charge coefficient Q_b = D_y F_z; chosen for k^2 = D_x D_y K_x / C_z = 0.5 "
                   "(the small-signal coupling of PZT stacks)", "estimate")
    K_x: float = P(5.1e7, "N/m", 0, 1e10, "stack stiffness, used for the coupling factor only", "stack",
                   lo_open=True)
    hysteresis_model: int = P(0, "", 0, 1, "0: sandwich model (R_a/C_a I-layer), 1: discrete Preisach operator",
                              kind="int")
    preisach_cells: int = P(24, "", 2, 200, "Preisach grid: relays per side of the threshold triangle",
                            kind="int")
    V_max: float = P(150.0, "V", 1, 1000, "top of the drive voltage range (Preisach input range)", "stack")
    start_charged: bool = P(True, "", 0, 1, "start in the steady state of the initial V_in (charged, I-layer "
                            "crept to 0) instead of uncharged (power-on)", kind="bool")

    @property
    def coupling_k2(self) -> float:
        """Electromechanical coupling factor squared, k^2 = D_x D_y K_x / C_z (must be < 1)."""
        return self.D_x * self.D_y * self.K_x / self.C_z

    def _check(self):
        if self.coupling_k2 >= 1.0:
            raise ParameterError(
                f"PiezoElectricalParams: coupling k^2 = D_x D_y K_x / C_z = {self.coupling_k2:.3g} >= 1; "
                "the back charge would make the clamped capacitance C_z (1 - k^2) negative and the "
                "stage would create energy (use small-signal D_y)")


@dataclass(frozen=True)
class ServoValveParams(_Checked):
    """Piezo mass and mechanical servo piston joined by the oil in the conic chamber, eqs. (6)-(22)."""

    M_p: float = P(0.015, "kg", 0, 10, "piezo mass; M_p/3 moves", lo_open=True)
    K_x: float = P(5.1e7, "N/m", 0, 1e10, "piezo stiffness acting on (x - dx_p)", "stack", lo_open=True)
    K: float = P(1.0e6, "N/m", 0, 1e9, "preload spring of the stack (2 % of K_x)")
    D: float = P(20.0, "N s/m", 0, 1e6, "damping of the stack and its preload spring")
    W: float = P(10.0, "", 0, 1000, "stroke ratio x_SK = W x of the conic chamber (servo stroke 0.66 mm)",
                 lo_open=True)
    M_SK: float = P(2e-3, "kg", 0, 10, "servo piston with its oil", lo_open=True)
    K_SK: float = P(2e4, "N/m", 0, 1e9, "servo piston return spring")
    D_SK: float = P(10.0, "N s/m", 0, 1e6, "servo piston damping")
    D_oil: float = P(30.0, "N s/m", 0, 1e6, "viscous damping of the oil on the servo piston")

    @property
    def a_n(self) -> float:
        """Generalised mass on x [kg], eq. (19) with the lever W^2: M_p/3 + W^2 M_SK."""
        return self.M_p / 3.0 + self.W ** 2 * self.M_SK

    @property
    def b_n(self) -> float:
        """Generalised damping [N s/m], eq. (20) with D_oil and W^2: D + W^2 (D_SK + D_oil)."""
        return self.D + self.W ** 2 * (self.D_SK + self.D_oil)

    @property
    def c_n(self) -> float:
        """Generalised stiffness [N/m], eq. (21) with W^2: K_x + K + W^2 K_SK."""
        return self.K_x + self.K + self.W ** 2 * self.K_SK


@dataclass(frozen=True)
class HydraulicParams(_Checked):
    """Hydraulic valve plant: servo-valve flow law, the linear model of Fig. 7, seat and gas force."""

    m_v: float = P(0.08, "kg", 0, 10, "moving mass: valve 50 g, piston and retainer", lo_open=True)
    T_M: float = P(2e-3, "s", 0, 10, "mechanical time constant T_M = m_v / d_v of (44)", lo_open=True)
    V_chamber: float = P(2e-6, "m3", 0, 1e-2, "oil volume of the opening chamber", lo_open=True)
    bulk_modulus: float = P(1.4e9, "Pa", 0, 1e11, "oil bulk modulus", "oil", lo_open=True)
    G_p: float = P(2e-6 / 1.4e9 / 0.2e-3, "m3/(s Pa)", 0, 1e-6,
                   "pressure conductance: leakage plus the servo valve's flow-pressure coefficient; "
                   "sets T_H = V_chamber/(bulk_modulus G_p) = 0.2 ms and V_H = 1/G_p", lo_open=True)
    A_AK: float = P(1.13e-4, "m2", 0, 1e-1, "piston area (12 mm bore)", lo_open=True)
    K2Lidx: float = P(1e-7, "m2", 0, 1e-2, "velocity-dependent internal leakage, flow = (A_AK + K2Lidx) v")
    p_S: float = P(200e5, "Pa", 0, 1e9, "supply pressure", lo_open=True)
    C_d: float = P(0.61, "", 0, 1, "discharge coefficient of the metering edges", "oil", lo_open=True)
    w: float = P(0.035, "m", 0, 1, "metering port width (full annulus of an 11 mm spool)", lo_open=True)
    rho: float = P(850.0, "kg/m3", 1, 2e4, "oil density", "oil")
    x_sk_null: float = P(0.33e-3, "m", -0.1, 0.1,
                         "servo position of the closed middle position (Fig. 3): x_SK below it opens B, above it A")
    flow_force_compensation: float = P(0.9, "", 0, 1,
                                       "fraction of the steady flow force removed by the spool shaping")
    F_gas_peak: float = P(700.0, "N", 0, 1e5, "combustion back pressure force at opening", "paper")
    x_gas: float = P(1e-3, "m", 0, 1, "decay length of the gas force F_gas = F_peak exp(-x_v / x_gas)",
                     lo_open=True)

    @property
    def d_v(self) -> float:
        """Viscous damping of the moving mass [N s/m]: m_v / T_M."""
        return self.m_v / self.T_M

    @property
    def V_M(self) -> float:
        """Steady-state factor of the mechanical part [m/(N s)]: 1 / d_v."""
        return 1.0 / self.d_v

    @property
    def T_H(self) -> float:
        """Hydraulic time constant [s]: V_chamber / (bulk_modulus G_p)."""
        return self.V_chamber / (self.bulk_modulus * self.G_p)

    @property
    def V_H(self) -> float:
        """Steady-state factor of the hydraulic part [Pa s/m3]: 1 / G_p."""
        return 1.0 / self.G_p

    @property
    def K_q(self) -> float:
        """Flow gain of the servo valve [m2/s]: Q_th = K_q (x_SK - x_null), K_q = C_d w sqrt(p_S / rho)."""
        return self.C_d * self.w * math.sqrt(self.p_S / self.rho)

    @property
    def K_flow_force(self) -> float:
        """Steady flow-force gradient [m]: F = K (x_SK - x_null) dp, 2 C_d cos(69 deg) w (1 - compensation)."""
        return 2.0 * self.C_d * math.cos(math.radians(69.0)) * self.w * (1.0 - self.flow_force_compensation)

    def transfer_coefficients(self):
        """(a_m, b_m, c_m, d_m) of transfer function (49)-(53), V_V(s)/Q_th(s) = d_m / (a_m s^2 + b_m s + c_m)."""
        a_m = self.T_H * self.T_M
        b_m = self.T_H + self.T_M
        d_m = self.V_H * self.V_M * self.A_AK
        c_m = 1.0 + d_m * (self.A_AK + self.K2Lidx)
        return a_m, b_m, c_m, d_m


@dataclass(frozen=True)
class LiftProfileParams(_Checked):
    """Desired valve lift: a C2 bump repeating every 720 degrees of crank."""

    rpm: float = P(8000.0, "1/min", 1, 20000, "engine speed")
    lift: float = P(8e-3, "m", 0, 0.05, "maximum lift")
    opening_angle: float = P(130.0, "deg", 0, 720, "crank angle at which the valve starts to open "
                             "(exhaust: 50 deg before bottom dead centre)")
    duration: float = P(260.0, "deg", 0, 720, "opening duration in crank degrees", lo_open=True)


@dataclass(frozen=True)
class _DriveParams(_Checked):
    """Fields shared by both controllers: sampling, the drive stage, the dwell and the landing."""

    Ts: float = P(20e-6, "s", 0, 1e-2, "sampling time", "paper", lo_open=True)
    hysteresis_compensation: bool = P(True, "", 0, 1, "switching term a(-1)^q / b on or off", kind="bool")
    branch_deadband: float = P(0.2, "", 0, 10, "reversal of the demanded P-layer voltage, in units of a/b, that flips q")
    gas_feedforward: bool = P(True, "", 0, 1, "feed forward the modelled gas force", kind="bool")
    hold_opening: float = P(0.0075e-3, "m", 0, 1e-2,
                            "closing servo opening commanded while the reference rests at zero lift "
                            "(holds the valve on its seat)")
    seat_band: float = P(2e-6, "m", 0, 1e-3, "valve lift below which a resting valve counts as seated")
    landing_speed: float = P(0.04, "m/s", 0, 10, "speed at which a valve still open after the event is set down")
    V_min: float = P(0.0, "V", -1000, 1000, "lower drive voltage limit")
    V_max: float = P(150.0, "V", -1000, 1000, "upper drive voltage limit")
    hold_branch: int = P(1, "", 0, 1, "hysteresis branch while the seated valve is held: 1 the rising one, 0 where the "
                         "closing left it", kind="int")
    power_on_start: bool = P(False, "", 0, 1, "start from V_in = 0 (power-on) instead of the hold "
                             "voltage of the seated valve", kind="bool")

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
                            "1 backward difference of the measured velocity", kind="int")
    omega_observer: float = P(1.0e4, "rad/s", 0, 1e6, "poles of the (velocity, pressure) observer", lo_open=True)
    observer_flow: int = P(1, "", 0, 1, "flow driving the observer: 0 the commanded Q_th, 1 the measured servo position",
                           kind="int")
    disturbance_observer: bool = P(False, "", 0, 1, "estimate and cancel a lumped flow disturbance (flow gain, "
                                   "leakage) with an extended-state observer (off: it costs 0.16 % of the lift "
                                   "on the nominal plant; see docs/model.md 5.8)", kind="bool")
    omega_dob: float = P(2.0e4, "rad/s", 0, 5e4, "poles of the disturbance observer", lo_open=True)
    dob_in_landing: bool = P(True, "", 0, 1, "cancel the estimated disturbance in the landing too", kind="bool")
    dob_limit: float = P(0.2e-3, "m", 0, 1e-2, "bound of the estimated disturbance, as a servo opening (d_max / K_q)")
    inner_accel_ff: float = P(1.0, "", 0, 1, "weight of the differenced reference acceleration in the inner law")
    eta_hold: float = P(1.0e5, "1/s", 0, 1e9, "eta of the inner law while the seated valve is held (a quiet "
                        "drive: the hold needs no fast correction)", lo_open=True)


@dataclass(frozen=True)
class PIDParams(_DriveParams):
    """PID-PID cascade with feed-forward, the structure named in the paper's introduction."""

    kp_outer: float = P(3.0e3, "1/s", 0, 1e9, "outer P gain: velocity command per position error")
    ki_outer: float = P(0.0, "1/s2", 0, 1e12, "outer I gain")
    kd_outer: float = P(0.3, "", 0, 1e6, "outer D gain on the velocity error")
    kp_inner: float = P(1.0, "", 0, 1e6, "inner P gain: extra free stroke per piezo position error")
    ki_inner: float = P(200.0, "1/s", 0, 1e9, "inner I gain")
    kd_inner: float = P(0.0, "s", 0, 1e3, "inner D gain")
    # the PID outer law has no acceleration feedback: a shallower hold and a faster set-down
    # land it in every schedule (measured over 5000-8000 rpm, 3 cycles)
    hold_opening: float = P(0.005e-3, "m", 0, 1e-2,
                            "closing servo opening commanded while the reference rests at zero lift "
                            "(holds the valve on its seat)")
    landing_speed: float = P(0.05, "m/s", 0, 10, "speed at which a valve still open after the event is set down")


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


@dataclass(frozen=True)
class SensorParams(_Checked):
    """Position sensor faults: white noise and a frozen reading."""

    noise_rms: float = P(0.0, "m", 0, 1e-2, "rms of the white measurement noise")
    seed: int = P(1, "", 0, 2 ** 31 - 1, "seed of the noise stream", kind="int")
    freeze_start: float = P(1e9, "s", 0, 1e9, "time at which the reading freezes")
    freeze_duration: float = P(0.0, "s", 0, 1e9, "how long the reading stays frozen")


def describe(record_type) -> list[dict]:
    """Rows (name, default, unit, min, max, description, source) for a parameter record type."""
    rows = []
    for f in fields(record_type):
        m = f.metadata
        rows.append(dict(name=f.name, default=f.default, unit=m["unit"], min=m["min"], max=m["max"],
                         description=m["description"], source=m["source"], kind=m.get("kind", "real")))
    return rows


def with_overrides(record, overrides: dict):
    """A copy of ``record`` with ``overrides`` applied; unknown names raise ``ParameterError``."""
    names = {f.name for f in fields(record)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ParameterError(f"{type(record).__name__}: unknown parameter(s) {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(names))}")
    return dataclasses.replace(record, **overrides)


def hold_point(piezo: PiezoElectricalParams | None = None, servo: ServoValveParams | None = None,
               hyd: HydraulicParams | None = None, hold_opening: float | None = None) -> dict:
    """The seated valve held shut, at rest: the drive voltage and the positions it gives.

    The servo at ``x_null - hold_opening`` (a small closing opening), the piezo at
    ``x_p = x_sk / W``, the free stroke ``dx_p = c_n x_p / K_x`` (statics of the mechanics), and
    the drive voltage charged along the rising branch of the band, ``V_in = dx_p / D_x + V_h``.
    These are the start values of the plant FMUs' inputs, so that a host that does not propagate
    initial outputs through the connections still starts at rest.
    """
    piezo, servo, hyd = piezo or PiezoElectricalParams(), servo or ServoValveParams(), hyd or HydraulicParams()
    if hold_opening is None:
        hold_opening = ControllerParams().hold_opening
    x_sk = hyd.x_sk_null - hold_opening
    x_p = x_sk / servo.W
    dx_p = servo.c_n * x_p / servo.K_x
    return dict(V_in=dx_p / piezo.D_x + piezo.V_h, dx_p=dx_p, x_p=x_p, x_sk=x_sk)
