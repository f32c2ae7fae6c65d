"""What the nominal valve event demands of the actuator: the model inverse along the reference.

Along the lift profile (x, v, a, j), the linear model of Fig. 7 with the gas force gives the
flow (eq. 55 with the force term)::

    Q_th = (a_m j + b_m a + c_m v + V_M (F_gas + T_H dF_gas/dt)) / d_m

the servo valve the opening x_SK - x_null = Q_th / K_q, and the piezo/servo mechanics (eq. 17
corrected) the drive voltage on the hysteresis branch of the motion::

    V_in = (a_n x'' + b_n x' + c_n x) / (K_x b) -/+ a / b,      x = x_SK / W

The fractions of the available servo opening (x_null either side) and of the drive range that
this demand uses are the sizing figures of the actuator.
"""

from __future__ import annotations


import numpy as np

from camless_fmu.physics.gas import gas_force_array
from camless_fmu.physics.lift import LiftProfile
from camless_fmu.physics.params import HydraulicParams, LiftProfileParams, PiezoElectricalParams, ServoValveParams

__all__ = ["event_demand"]


def event_demand(piezo=None, servo=None, hyd=None, lift=None, V_range=(0.0, 150.0), Ts=20e-6) -> dict:
    """Demand of one valve event: flow, servo opening and drive voltage, and their range fractions.

    Evaluated on the controller's sampling grid ``Ts`` with differences, as the controller sees it:
    the C2 lift profile has jerk steps at both ends, which the five integrations between V_in and
    x_v would turn into voltage impulses in continuous time.
    """
    piezo, servo = piezo or PiezoElectricalParams(), servo or ServoValveParams()
    hyd, lift = hyd or HydraulicParams(), lift or LiftProfileParams()
    prof = LiftProfile(lift)
    t = prof.event_start + np.arange(0.0, prof.T + Ts, Ts)
    X = np.array([prof.evaluate(ti)[:4] for ti in t])
    x, v, a, j = X.T
    a_m, b_m, c_m, d_m = hyd.transfer_coefficients()
    opening = v >= 0
    F = np.where(opening, gas_force_array(hyd.F_gas_peak, hyd.x_gas, x), 0.0)
    dF = -F * v / hyd.x_gas
    Q = (a_m * j + b_m * a + c_m * v + hyd.V_M * (F + hyd.T_H * dF)) / d_m
    x_o = Q / hyd.K_q
    xp = (hyd.x_sk_null + x_o) / servo.W
    dt = t[1] - t[0]
    vp, ap = np.gradient(xp, dt), np.gradient(np.gradient(xp, dt), dt)
    rising = vp >= 0
    b, a_h = piezo.D_x, piezo.D_x * piezo.V_h
    V = (servo.a_n * ap + servo.b_n * vp + servo.c_n * xp) / (servo.K_x * b) + np.where(rising, a_h / b, -a_h / b)
    span = V_range[1] - V_range[0]
    mid = 0.5 * (V_range[0] + V_range[1])
    return dict(
        Q_max=float(np.max(np.abs(Q))),
        opening_max=float(np.max(np.abs(x_o))),
        opening_fraction=float(np.max(np.abs(x_o)) / hyd.x_sk_null),
        V_min=float(V.min()), V_max=float(V.max()),
        voltage_fraction=float(max(V.max() - mid, mid - V.min()) / (0.5 * span)),
        pressure_max=float(np.max(np.abs((hyd.T_M * a + v) / (hyd.V_M * hyd.A_AK) + F / hyd.A_AK))),
    )
