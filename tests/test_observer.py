"""The extended-state (flow disturbance) observer: its poles, and what it does for a wrong flow gain."""

import numpy as np
import pytest

from camless_fmu.studies.runner import metrics, simulate_system
from camless_fmu.cosim.system import default_system
from camless_fmu.physics.observer import FlowDisturbanceObserver, eso_gains
from camless_fmu.physics.params import ControllerModel


@pytest.mark.parametrize("omega", [3e3, 2e4])
def test_error_dynamics_have_a_triple_pole_at_minus_omega(omega):
    m = ControllerModel()
    L1, L2, L3 = eso_gains(m, omega)
    a1, a2 = 1 / m.T_M, 1 / m.T_H
    alpha, beta = m.V_M * m.A_AK / m.T_M, m.V_H / m.T_H
    M = np.array([[-(a1 + L1), alpha, 0.0], [-L2, -a2, beta], [-L3, 0.0, 0.0]])
    # the characteristic polynomial is (s + omega)^3 (a triple root is ill-conditioned to
    # compute, so compare the coefficients)
    np.testing.assert_allclose(np.poly(M), np.poly([-omega] * 3), rtol=1e-6)


def test_a_constant_flow_disturbance_is_found():
    """Free flight on the observer's own model with 10 % less flow than modelled: d_hat -> -0.1 Q."""
    m = ControllerModel()
    Ts = 20e-6
    obs = FlowDisturbanceObserver(m, 2e4, Ts, d_max=1e-2)
    Q, d_true = 2e-4, -2e-5
    v = p = 0.0
    A_e = m.A_AK + m.K2Lidx
    for _ in range(2000):
        # the "plant": the same model, integrated finely, with the true flow
        for _ in range(20):
            dt = Ts / 20
            v, p = (v + dt * (m.V_M * m.A_AK * p - v) / m.T_M,
                    p + dt * (m.V_H * (Q + d_true - A_e * v) - p) / m.T_H)
        obs.update(Q, v, 0.0, seated=False)
    assert obs.d == pytest.approx(d_true, rel=0.02)


def test_observer_cancels_a_wrong_flow_gain_in_closed_loop(fmu_dir):
    """Discharge coefficient 20 % low (the controller keeps its nominal flow gain), 8000 rpm, GS:
    the observer takes the error from several per cent of the lift to below 1 %."""
    def run(dob):
        s = default_system(fmu_dir)
        s.component("hydraulic").parameters["C_d"] = 0.61 * 0.8
        s.component("controller").parameters["disturbance_observer"] = dob
        return metrics(simulate_system(s))
    without, with_ = run(False), run(True)
    assert without["max_position_error_rel"] > 0.04
    assert with_["max_position_error_rel"] < 0.01 and with_["landed"]
