"""The actuator at rest, the seated valve held shut: the start of every FMU and its inputs.

A host that exchanges nothing during initialization starts each FMU from the start values of
its inputs; the first exchange then hands it the outputs of its sources. So that nothing moves
then, each input's start value is the value its source outputs at rest (:func:`hold_point`),
computed by the cores themselves from the same state their ``reset`` gives.
"""

from __future__ import annotations

from camless_fmu.physics.hydraulic import HydraulicPlant
from camless_fmu.physics.params import (ControllerParams, HydraulicParams, PiezoElectricalParams,
                                        ServoValveParams)
from camless_fmu.physics.piezo import PiezoElectrical
from camless_fmu.physics.servo import ServoValve

__all__ = ["hold_point"]


def hold_point(piezo: PiezoElectricalParams | None = None, servo: ServoValveParams | None = None,
               hyd: HydraulicParams | None = None, hold_opening: float | None = None) -> dict:
    """The seated valve held shut, at rest: the drive voltage and what each FMU outputs then.

    The servo at ``x_null - hold_opening`` (a small closing opening), the piezo at
    ``x_p = x_sk / W``, the free stroke ``dx_p = c_n x_p / K_x`` (statics of the mechanics), and
    the drive voltage charged along the rising branch of the band, ``V_in = dx_p / D_x + V_h``
    (the controller's hold voltage with its model equal to the plant). Then, from the cores at
    rest: the force in the stack ``F_z = K_x (dx_p - x_p)`` (servo), and the flow force on the
    servo piston ``F_sk`` at the seated steady pressure (valve plant).

    Returns V_in, dx_p, x_p, x_sk, F_z, F_sk (SI units).
    """
    piezo, servo, hyd = piezo or PiezoElectricalParams(), servo or ServoValveParams(), hyd or HydraulicParams()
    if hold_opening is None:
        hold_opening = ControllerParams().hold_opening
    x_sk = hyd.x_sk_null - hold_opening
    dx_p = servo.c_n * (x_sk / servo.W) / servo.K_x
    V_in = dx_p / piezo.D_x + piezo.V_h
    pz, sv, hy = PiezoElectrical(piezo), ServoValve(servo), HydraulicPlant(hyd)
    pz.reset(V_in=V_in)
    sv.reset(dx_p=pz.dx_p)
    hy.reset(x_sk=sv.x_sk)
    return dict(V_in=V_in, dx_p=pz.dx_p, x_p=sv.x, x_sk=sv.x_sk, F_z=sv.F_z, F_sk=hy.F_sk)
