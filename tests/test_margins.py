"""The linearised loop (analysis/linear_loop.py, linearise.py) against known answers and against the
cores themselves, and the margins report on the case the robustness report measures worst."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from camless_fmu.analysis.linear_loop import (PLANT_LINKS, Block, Loop, hydraulic_block, margins, piezo_block,
                                              servo_block)
from camless_fmu.analysis.linearise import linearise_controller
from camless_fmu.physics.hydraulic import HydraulicPlant
from camless_fmu.physics.params import HydraulicParams, PiezoElectricalParams, ServoValveParams
from camless_fmu.physics.piezo import PiezoElectrical
from camless_fmu.physics.servo import ServoValve
from camless_fmu.studies.cycles import ORDERS, CycleHost

Ts = 20e-6


def test_margins_of_a_sampled_integrator_are_the_closed_form():
    """L(z) = a / (z - 1): |L| = a / (2 sin(w Ts / 2)), arg L = -90 deg - w Ts / 2, so the crossover is
    w_c = (2 / Ts) asin(a / 2), the phase margin 90 deg - w_c Ts / 2 (in degrees), the delay margin
    that angle over w_c, and the phase reaches -180 deg only at the Nyquist frequency, where |L| = a/2."""
    a = 0.3
    m = margins(np.array([[1.0]]), np.array([1.0]), np.array([-a]), Ts, points=4000)
    wc = 2.0 / Ts * math.asin(a / 2.0)
    pm = 90.0 - math.degrees(wc * Ts / 2.0)
    assert m["wc"] == pytest.approx(wc, rel=1e-3)
    assert m["pm"] == pytest.approx(pm, abs=0.05)
    assert m["dm"] == pytest.approx(math.radians(pm) / wc, rel=1e-3)
    assert m["gm"] == math.inf          # the grid ends just below Nyquist, where the phase reaches -180


def _cores_on_a_band_edge():
    """The three plant cores in flight, the stack on its rising band edge, no gas force and no flow
    force (the blocks' linearisation points), and a ramp of the drive that keeps the edge."""
    pz, sv = PiezoElectricalParams(), ServoValveParams()
    hy = dataclasses.replace(HydraulicParams(), F_gas_peak=0.0, flow_force_compensation=1.0)
    P, S, H = PiezoElectrical(pz), ServoValve(sv), HydraulicPlant(hy)
    P.reset(V_in=84.8)
    S.reset(dx_p=P.dx_p)
    H.reset(x_sk=S.x_sk)
    H.seated, H.x_v, H.gas_armed, H.pressure = False, 2e-3, False, 0.0
    S.F_sk = H.F_sk
    P.reset(V_in=84.8, F_z=S.F_z)
    return (pz, sv, hy), (P, S, H)


def _run_cores(scheme, V):
    """The cores stepped as a host steps them, the drive an FMU output (so a step late under Jacobi)."""
    _, (P, S, H) = _cores_on_a_band_edge()
    y, out, h = dict(dx_p=P.dx_p, F_z=S.F_z, x_sk=S.x_sk, F_sk=H.F_sk), [], 20e-6
    if scheme == "jacobi":
        V = np.concatenate([[84.8], V[:-1]])
    for v in V:
        if scheme == "jacobi":
            P.step(v, y["F_z"], h), S.step(y["dx_p"], y["F_sk"], h), H.step(y["x_sk"], 0.0, h)
        else:
            P.step(v, y["F_z"], h)
            S.step(P.dx_p, y["F_sk"], h)
            H.step(S.x_sk, 0.0, h)
        y = dict(dx_p=P.dx_p, F_z=S.F_z, x_sk=S.x_sk, F_sk=H.F_sk)
        out.append((S.x, H.x_v))
    return np.array(out)


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_the_plant_blocks_are_the_cores_on_a_band_edge(scheme):
    """A step of the drive on a ramp that keeps the stack's band edge: the deviation of the cores'
    piezo and valve positions from the ramp alone equals the linear loop's response, step for step."""
    (pz, sv, hy), _ = _cores_on_a_band_edge()
    n = 300
    base = 84.8 + 0.3 * np.arange(n)
    dV = np.where(np.arange(n) >= 20, 0.5, 0.0)
    d = _run_cores(scheme, base + dV) - _run_cores(scheme, base)
    drive = Block("drive", np.zeros((1, 1)), np.zeros((1, 0)), np.zeros((1, 1)), np.zeros((1, 0)), [], ["V"])
    loop = Loop([drive, piezo_block(pz, Ts), servo_block(sv, Ts), hydraulic_block(hy, Ts)],
                PLANT_LINKS + [("drive", "V", "piezo", "V_in")], ["drive", "piezo", "servo", "hydraulic"], scheme)
    M, N, _ = loop.lifted(("drive", "V"))
    X, lin = np.zeros(loop.N), []
    for v in dV:
        X = M @ X + N * v
        lin.append((X @ loop.output_row("servo", "x_p"), X @ loop.output_row("hydraulic", "x_v")))
    lin = np.array(lin)
    assert np.max(np.abs(d[:, 0] - lin[:, 0])) < 1e-4 * np.max(np.abs(d[:, 0]))
    assert np.max(np.abs(d[:, 1] - lin[:, 1])) < 1e-4 * np.max(np.abs(d[:, 1]))


def _host_at_stroke(scheme="gauss-seidel"):
    host = CycleHost(scheme, ORDERS["controller first"])
    while not (host.k * host.h > 0.015 and host.units["lift"].y["x_v_ref"] > 1e-3):
        host.step()
    return host


def test_the_linearised_controller_predicts_the_controller_for_small_deviations():
    """From a state recorded at mid-stroke: the controller's state after two samples with the valve
    measurement offset by 10 nm, less that without, is the linear block's response within 0.1 % (its
    drive voltage and every real number of its state that is first order in the offset; the delay
    identification's squared prediction errors are second order, and their derivative at the
    operating point is zero)."""
    from camless_fmu.analysis.linearise import _listify, flatten
    host = _host_at_stroke()
    ctrl = host.controller
    u = list(host.units["controller"].u)
    block = linearise_controller(ctrl, u)
    s0 = ctrl.get_state()

    def after_two(dx):
        ctrl.set_state(s0)
        uu = u[:3] + [u[3] + dx] + u[4:]
        ctrl.sample(*uu)
        ctrl.sample(*uu)
        return flatten(_listify(ctrl.get_state()))

    (x1, paths), (x0, _) = after_two(1e-8), after_two(0.0)
    du = np.zeros(7)
    du[3] = 1e-8
    lin = block.A @ (block.B @ du) + block.B @ du
    first = [i for i, p in enumerate(paths) if p[:2] != ("timing_state", "J")]
    d = (x1 - x0)[first]
    assert np.max(np.abs(d - lin[first])) < 1e-3 * np.max(np.abs(d))
    ctrl.set_state(s0)


@pytest.mark.slow
def test_the_loop_the_table_calls_unstable_is_the_one_that_fails_in_the_host():
    """A 10 us Jacobi host with the valve 30 % lighter: the robustness report's worst single change
    (the issue's table: 2.2 % and 0.79 m/s). The linearised loop at lift-off is unstable and at the
    stroke has under 2 dB of gain margin at the drive; the nominal plant in the same host has more
    than 5 dB everywhere and tracks within 0.5 %."""
    from camless_fmu.analysis.margins_report import analyse_host
    light = analyse_host("jacobi", ORDERS["controller first"], 10e-6, {"hydraulic": {"m_v": 0.056}})
    nominal = analyse_host("jacobi", ORDERS["controller first"], 10e-6, {})
    assert light["points"]["lift-off"]["stable"] is False
    assert light["points"]["stroke"]["drive"]["gm"] < 2.0
    assert light["error"] > 0.015
    assert all(p["stable"] and p["drive"]["gm"] > 5.0 for k, p in nominal["points"].items() if k != "hold")
    assert nominal["error"] < 0.005
