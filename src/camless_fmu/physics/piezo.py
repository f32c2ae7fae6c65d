"""Piezo stack, electrical stage: the sandwich model of eqs. (1)-(5) and a Preisach alternative.

Sandwich model (Fig. 4). The source V_in drives, through the contact resistance R_0, the
I-layer (C_a parallel to the nonlinear resistance R_a) in series with the P-layer capacitance
C_z::

    i       = (V_in - V_a - V_z) / R_0                                   (5)
    C_a dV_a/dt = i - g(V_a)                                             (1)
    C_z dV_z/dt = i + dQ_b/dt,      Q_b = D_y F_z                        (2)
    dx_p    = D_x V_z                                                    (4)

The I-layer resistance is large (R_a_high, creep) while |V_a| < V_h and small above V_h
(hysteresis). It is written as a continuous, monotone current law::

    g(V_a) = V_a / R_a_high + sign(V_a) max(|V_a| - V_h, 0) / R_a_low

so R_a_low is the incremental resistance above V_h. (A literal switch of R_a at V_h makes the
current jump from V_h/R_a_high to V_h/R_a_low at the threshold and the trajectory chatter on
it; the continuous law clamps V_a at V_h in the same way and is well posed.) With V_h = 0 the
hysteresis disappears, with R_a_high -> infinity the creep does, as the paper states.

The model is piecewise affine in three regions (V_a < -V_h, |V_a| <= V_h, V_a > V_h). Each
region is integrated exactly (matrix exponential, precomputed per step size); a region change
inside a step is located on the exact solution and the step is continued in the new region.
The back charge enters as an impulse: F_z is held over each communication step, so dQ_b/dt is
a Dirac at the step start and V_z jumps by D_y dF_z / C_z. This is exact for the held input
and stable for any step; the loop V_z -> F_z -> V_z has the gain k^2 = D_x D_y K_x / C_z per
step, which is why k^2 < 1 is required.

Preisach alternative (``hysteresis_model = 1``): the I-layer is removed (R_0 C_z charging only)
and the stroke is ``dx_p = D_x P[V_z]`` with P a discrete Preisach operator: relays with up
thresholds alpha >= down thresholds beta on a grid over [0, V_max], weights decaying with
alpha - beta on the scale 2 V_h, normalised so the major loop spans [0, V_max].
"""

from __future__ import annotations

import math

import numpy as np

from camless_fmu.physics.linear import AffineFlow, bisect_event
from camless_fmu.physics.params import PiezoElectricalParams
from camless_fmu.physics.params.views import PiezoView

__all__ = ["PiezoElectrical", "PreisachOperator"]


class PreisachOperator:
    """Discrete Preisach operator on ``[0, V_max]`` with relays (alpha >= beta).

    The output is in volts: 0 with every relay down, ``V_max`` with every relay up.
    """

    def __init__(self, V_max: float, band: float, cells: int):
        dv = V_max / cells
        centres = (np.arange(cells) + 0.5) * dv
        a, b = np.meshgrid(centres, centres, indexing="ij")
        keep = a >= b
        self.alpha = a[keep]
        self.beta = b[keep]
        width = self.alpha - self.beta
        weight = np.exp(-width / max(band, 1e-12))
        self.weight = weight / weight.sum()
        self.V_max = V_max
        self.state = np.zeros(self.alpha.shape, dtype=bool)
        self.last_input = 0.0

    def reset(self):
        self.state[:] = False
        self.last_input = 0.0

    def __call__(self, u: float) -> float:
        if u > self.last_input:
            self.state |= self.alpha <= u
        elif u < self.last_input:
            self.state &= ~(self.beta >= u)
        self.last_input = u
        return float(self.V_max * np.dot(self.weight, self.state))

    def output(self) -> float:
        return float(self.V_max * np.dot(self.weight, self.state))


def _crossing(flow, x0, w, bound: float, remaining: float) -> float:
    """When in ``[0, remaining]`` the flow's first state, from ``x0`` with forcing ``w``, reaches
    ``bound`` (the event location of :meth:`PiezoElectrical.step`)."""
    return bisect_event(flow.crossing(x0, w, bound), 0.0, remaining, tol=1e-11)


class PiezoElectrical:
    """Steppable electrical stage of the piezo stack.

    Inputs per step: ``V_in`` [V] (amplifier voltage), ``F_z`` [N] (force on the stack).
    Outputs: ``V_z`` [V], ``i`` [A], ``dx_p`` [m] (free stroke), ``V_a`` [V].
    """

    def __init__(self, params: PiezoElectricalParams | None = None):
        self.p = p = params or PiezoElectricalParams()
        self._p = PiezoView(p)   # what the step reads
        self._flows = {}
        G0 = 1.0 / p.R_a_high
        for r in (-1, 0, 1):
            G = G0 + (abs(r) / p.R_a_low)
            A = [[-(1.0 / p.R_0 + G) / p.C_a, -1.0 / (p.R_0 * p.C_a)],
                 [-1.0 / (p.R_0 * p.C_z), -1.0 / (p.R_0 * p.C_z)]]
            self._flows[r] = AffineFlow(A)
        # the forcing of region r is ((V_in / R_0 + r V_h / R_a_low) / C_a, V_in / (R_0 C_z))
        self._w_region = {r: r * p.V_h / p.R_a_low for r in (-1, 0, 1)}
        self._R0_Cz = p.R_0 * p.C_z
        # Preisach mode: R_0 C_z only.
        self._flow_rc = AffineFlow([[-1.0 / (p.R_0 * p.C_z)]])
        self.preisach = (PreisachOperator(p.V_max, 2.0 * p.V_h, p.preisach_cells)
                         if p.hysteresis_model == 1 else None)
        self.reset()

    # -- state ----------------------------------------------------------------------------
    def reset(self, V_in: float = 0.0, F_z: float = 0.0):
        """Start at rest, the back charge referred to the present force.

        ``start_charged`` (default): charged to ``V_in`` along the rising branch and at rest (no
        current): the series capacitors share the charge, C_a V_a = C_z V_z, until V_a reaches
        the band edge V_h, so V_a = min(V_in C_z / (C_a + C_z), V_h) and V_z = V_in - V_a (for
        V_in >= 0; symmetric below). That is the state a slow charge from zero leaves; creep
        (R_a_high C_a = 10 s) moves V_a from there by 0.15 % of V_h per 15 ms engine cycle. The
        Preisach operator is charged along its rising branch likewise. Otherwise both
        capacitors are uncharged (power-on).
        """
        p = self.p
        V_in = float(V_in)
        if p.start_charged and self.preisach is None:
            share = V_in * p.C_z / (p.C_a + p.C_z)
            self.V_a = math.copysign(min(abs(share), p.V_h), share)
            self.V_z = V_in - self.V_a
        else:
            self.V_a = 0.0
            self.V_z = V_in if p.start_charged else 0.0
        self.F_prev = float(F_z)
        self.V_in = V_in
        if self.preisach is not None:
            self.preisach.reset()
            if self.p.start_charged:
                self.preisach(self.V_z)
        self.switches = 0

    def get_state(self) -> dict:
        s = dict(V_a=self.V_a, V_z=self.V_z, F_prev=self.F_prev, V_in=self.V_in, switches=self.switches)
        if self.preisach is not None:
            s["preisach"] = self.preisach.state.tolist()
            s["preisach_last"] = self.preisach.last_input
        return s

    def set_state(self, s: dict):
        self.V_a, self.V_z, self.F_prev = float(s["V_a"]), float(s["V_z"]), float(s["F_prev"])
        self.V_in, self.switches = float(s["V_in"]), int(s["switches"])
        if self.preisach is not None:
            self.preisach.state[:] = np.asarray(s["preisach"], dtype=bool)
            self.preisach.last_input = float(s["preisach_last"])

    # -- outputs --------------------------------------------------------------------------
    @property
    def i(self) -> float:
        """Current drawn from the source [A]."""
        if self.preisach is not None:
            return (self.V_in - self.V_z) / self._p.R_0
        return (self.V_in - self.V_a - self.V_z) / self._p.R_0

    @property
    def dx_p(self) -> float:
        """Free stroke of the stack [m], eq. (4) (through the Preisach operator in that mode)."""
        if self.preisach is not None:
            return self._p.D_x * self.preisach.output()
        return self._p.D_x * self.V_z

    # -- stepping -------------------------------------------------------------------------
    def _region(self, V_a: float, V_z: float, V_in: float) -> int:
        V_h = self._p.V_h
        if V_a > V_h:
            return 1
        if V_a < -V_h:
            return -1
        if V_a == V_h or V_a == -V_h:
            # On a boundary the vector field is continuous: go where it points.
            dVa = ((V_in - V_a - V_z) / self._p.R_0 - V_a / self._p.R_a_high) / self._p.C_a
            if V_a == V_h and dVa > 0:
                return 1
            if V_a == -V_h and dVa < 0:
                return -1
        return 0

    def step(self, V_in: float, F_z: float, h: float):
        """Advance ``h`` seconds with ``V_in`` and ``F_z`` held (zero-order hold)."""
        p = self._p
        # Back charge: impulse from the change of the held force.
        self.V_z += p.D_y * (F_z - self.F_prev) / p.C_z
        self.F_prev = F_z
        self.V_in = V_in
        if self.preisach is not None:
            (self.V_z,) = self._flow_rc.step((self.V_z,), (V_in / (p.R_0 * p.C_z),), h)
            self.preisach(self.V_z)
            return
        x = (self.V_a, self.V_z)
        V_h = p.V_h
        V_a = x[0]
        r = 1 if V_a > V_h else (-1 if V_a < -V_h else
                                 (self._region(V_a, x[1], V_in) if V_a == V_h or V_a == -V_h else 0))
        remaining = h
        for _ in range(8):
            flow = self._flows[r]
            w = ((V_in / p.R_0 + self._w_region[r]) / p.C_a, V_in / self._R0_Cz)
            if remaining == h:
                x_end = flow.step(x, w, h)
            else:
                x_end = flow.step_uncached(x, w, remaining)
            V_a = x_end[0]
            r_end = 1 if V_a > V_h else (-1 if V_a < -V_h else 0)
            if r_end == r:
                x = x_end
                break
            # Locate the boundary crossing on the exact solution of region r.
            if r != 0:
                bound = r * V_h          # leaving a clamp region through its own edge
            else:
                bound = r_end * V_h      # entering a clamp region
            x0 = x
            t_c = _crossing(flow, x0, w, bound, remaining)
            x_c = flow.step_uncached(x0, w, t_c) if t_c > 0 else x0
            x = (bound, x_c[1])
            remaining -= t_c
            self.switches += 1
            r = self._region(x[0], x[1], V_in)
            if remaining <= 1e-15:
                break
        self.V_a, self.V_z = x

    # -- reference right-hand side (for solve_ivp checks) -----------------------------------
    def rhs(self, V_a: float, V_z: float, V_in: float, dF_dt: float = 0.0):
        """Time derivatives (dV_a/dt, dV_z/dt) of eqs. (1)-(2) with the continuous R_a law."""
        p = self.p
        i = (V_in - V_a - V_z) / p.R_0
        g = V_a / p.R_a_high + math.copysign(max(abs(V_a) - p.V_h, 0.0), V_a) / p.R_a_low
        return (i - g) / p.C_a, (i + p.D_y * dF_dt) / p.C_z

    def eigenvalues(self, region: int = 1):
        """Eigenvalues [1/s] of the electrical stage in a region (0: creep, 1: hysteresis)."""
        return np.linalg.eigvals(self._flows[region].A)
