"""Parameter records of the plant FMUs: piezo stage, servo valve, hydraulic plant, lift profile, sensor."""

from __future__ import annotations

import math
from dataclasses import dataclass

from camless_fmu.physics.params.base import P, ParameterError, _Checked

__all__ = ["PiezoElectricalParams", "ServoValveParams", "HydraulicParams", "LiftProfileParams", "SensorParams"]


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
    gas_variation: float = P(0.0, "", 0, 0.9, "cycle-to-cycle variation of the gas force peak: each cycle's peak "
                             "is F_gas_peak (1 + gas_variation u), u uniform in [-1, 1]")
    gas_seed: int = P(1, "", 0, 2**31 - 1, "seed of the cycle-to-cycle gas force draw", kind="int")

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
class SensorParams(_Checked):
    """Position sensor faults: white noise and a frozen reading."""

    noise_rms: float = P(0.0, "m", 0, 1e-2, "rms of the white measurement noise")
    seed: int = P(1, "", 0, 2 ** 31 - 1, "seed of the noise stream", kind="int")
    freeze_start: float = P(1e9, "s", 0, 1e9, "time at which the reading freezes")
    freeze_duration: float = P(0.0, "s", 0, 1e9, "how long the reading stays frozen")
