"""Mechanical servo valve: piezo mass and servo piston joined by the conic oil chamber.

The piezo moving mass M_p/3 (position x) drives the servo piston (position x_SK) through the
incompressible oil of the conic chamber, eq. (10): ``x_SK = W x``. With that constraint the
two bodies are one degree of freedom; the kinetic, elastic and dissipated energies of the servo
piston scale with W^2 when written in x (lever argument), so eqs. (6)/(9) and (16)-(22) become::

    a_n x'' + b_n x' + c_n x = K_x dx_p + W F_sk                          (17) corrected
    a_n = M_p/3 + W^2 M_SK                                                (19) W -> W^2
    b_n = D + W^2 (D_SK + D_oil)                                          (20) W -> W^2, + D_oil
    c_n = K_x + K + W^2 K_SK                                              (21) W -> W^2

``dx_p`` is the free stroke of the stack from the electrical stage (eq. 4); the stack stiffness
K_x acts on ``x - dx_p`` (eq. 6). ``F_sk`` is the force of the hydraulic stage on the servo
piston along +x_SK (the steady flow force, from the hydraulic plant); referred to x it is
``W F_sk``. The force in the stack, which the back charge of the electrical stage needs, is::

    F_z = K_x (dx_p - x)

The system is linear with dx_p and F_sk held over the step: it is integrated exactly with a
precomputed matrix exponential, stable for any step.
"""

from __future__ import annotations

import math

import numpy as np

from camless_fmu.physics.linear import AffineFlow
from camless_fmu.physics.params import ServoValveParams
from camless_fmu.physics.params.views import ServoView

__all__ = ["ServoValve"]


class ServoValve:
    """Steppable piezo/servo-piston mechanics (one degree of freedom x).

    Inputs per step: ``dx_p`` [m] free stroke, ``F_sk`` [N] hydraulic force on the servo piston.
    Outputs: ``x_p`` [m], ``v_p`` [m/s], ``x_sk`` [m], ``v_sk`` [m/s], ``F_z`` [N],
    ``F_load`` [N] (= W F_sk, the hydraulic force as it reaches the piezo).
    """

    def __init__(self, params: ServoValveParams | None = None):
        self.p = p = params or ServoValveParams()
        self._p = ServoView(p)   # what the step and the outputs read
        self.flow = AffineFlow([[0.0, 1.0], [-p.c_n / p.a_n, -p.b_n / p.a_n]])
        self.reset()

    def reset(self, dx_p: float = 0.0, F_sk: float = 0.0):
        """Start at rest at the static equilibrium of the free stroke ``dx_p`` alone.

        The hydraulic force ``F_sk`` is stored (it acts from the first step on) but does not move
        the initial position: that keeps the initialization free of the loop x_SK -> F_sk -> x_SK.
        """
        p = self.p
        self.x = p.K_x * dx_p / p.c_n
        self.v = 0.0
        self.dx_p = float(dx_p)
        self.F_sk = float(F_sk)

    def get_state(self) -> dict:
        return dict(x=self.x, v=self.v, dx_p=self.dx_p, F_sk=self.F_sk)

    def set_state(self, s: dict):
        self.x, self.v = float(s["x"]), float(s["v"])
        self.dx_p, self.F_sk = float(s["dx_p"]), float(s["F_sk"])

    @property
    def x_sk(self) -> float:
        return self._p.W * self.x

    @property
    def v_sk(self) -> float:
        return self._p.W * self.v

    @property
    def F_z(self) -> float:
        """Force in the stack [N], K_x (dx_p - x), with the free stroke held over the last step."""
        return self._p.K_x * (self.dx_p - self.x)

    @property
    def F_load(self) -> float:
        """Hydraulic force on the servo piston referred to the piezo [N]: W F_sk."""
        return self._p.W * self.F_sk

    def step(self, dx_p: float, F_sk: float, h: float):
        """Advance ``h`` seconds with ``dx_p`` and ``F_sk`` held."""
        p = self._p
        self.dx_p, self.F_sk = dx_p, F_sk
        self.x, self.v = self.flow.step((self.x, self.v), (0.0, (p.K_x * dx_p + p.W * F_sk) / p.a_n), h)

    def rhs(self, x: float, v: float, dx_p: float, F_sk: float):
        p = self.p
        return v, (p.K_x * dx_p + p.W * F_sk - p.b_n * v - p.c_n * x) / p.a_n

    def natural_frequency(self) -> tuple[float, float]:
        """(omega_n [rad/s], damping ratio) of the mechanics."""
        p = self.p
        wn = math.sqrt(p.c_n / p.a_n)
        return wn, p.b_n / (2.0 * math.sqrt(p.a_n * p.c_n))

    def eigenvalues(self):
        return np.linalg.eigvals(self.flow.A)
