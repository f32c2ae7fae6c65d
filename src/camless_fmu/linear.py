"""Exact discretisation of small affine systems, and the arithmetic the cores step with.

For an affine system with an input held constant over a step (zero-order hold, the FMI
co-simulation convention)::

    dx/dt = A x + w,        w = B u + c  constant on [t, t + h]

the exact solution is::

    x(t + h) = Phi(h) x(t) + Gamma(h) w,   Phi = exp(A h),   Gamma = int_0^h exp(A s) ds

Both matrices come from one matrix exponential of the augmented matrix ``[[A, I], [0, 0]] h``
(Van Loan), which also holds for singular ``A`` (an integrator). The cores precompute
``Phi`` and ``Gamma`` once per step size and step with plain float arithmetic on tuples:
for 2 or 3 states that is several times cheaper than a NumPy call.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.linalg import expm

__all__ = ["AffineFlow", "bisect_event"]


class AffineFlow:
    """Exact flow of ``dx/dt = A x + w`` for a constant ``w``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        System matrix [1/s].
    """

    def __init__(self, A):
        self.A = np.array(A, dtype=float)
        self.n = self.A.shape[0]
        self._cached = self._make_cache()

    def _make_cache(self):
        A, n = self.A, self.n

        @lru_cache(maxsize=16)
        def discretise(h: float):
            M = np.zeros((2 * n, 2 * n))
            M[:n, :n] = A * h
            M[:n, n:] = np.eye(n) * h
            E = expm(M)
            Phi = tuple(tuple(float(v) for v in row) for row in E[:n, :n])
            Gam = tuple(tuple(float(v) for v in row) for row in E[:n, n:])
            return Phi, Gam

        return discretise

    def matrices(self, h: float):
        """``(Phi, Gamma)`` for step ``h`` [s] as nested tuples (cached per ``h``)."""
        return self._cached(float(h))

    def step(self, x, w, h: float):
        """State after ``h`` seconds from ``x`` with constant forcing ``w`` (tuples of floats)."""
        Phi, Gam = self._cached(float(h))
        n = self.n
        return tuple(
            sum(Phi[i][j] * x[j] for j in range(n)) + sum(Gam[i][j] * w[j] for j in range(n))
            for i in range(n)
        )

    def step_uncached(self, x, w, h: float):
        """As :meth:`step` for a one-off ``h`` (event location), without filling the cache."""
        n = self.n
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n] = self.A * h
        M[:n, n:] = np.eye(n) * h
        E = expm(M)
        return tuple(float(v) for v in E[:n, :n] @ np.asarray(x) + E[:n, n:] @ np.asarray(w))


def bisect_event(g, t_lo: float, t_hi: float, tol: float = 1e-12, max_iter: int = 60) -> float:
    """Time in ``[t_lo, t_hi]`` where the scalar ``g`` changes sign (``g(t_lo) * g(t_hi) <= 0``).

    Regula falsi with the Illinois modification, falling back on bisection; ``tol`` in seconds.
    """
    g_lo, g_hi = g(t_lo), g(t_hi)
    if g_lo == 0.0:
        return t_lo
    if g_hi == 0.0:
        return t_hi
    side = 0
    for _ in range(max_iter):
        if t_hi - t_lo <= tol:
            break
        t = (t_lo * g_hi - t_hi * g_lo) / (g_hi - g_lo)
        if not (t_lo < t < t_hi):
            t = 0.5 * (t_lo + t_hi)
        g_t = g(t)
        if g_t == 0.0:
            return t
        if (g_t > 0) == (g_hi > 0):
            t_hi, g_hi = t, g_t
            if side == -1:
                g_lo *= 0.5
            side = -1
        else:
            t_lo, g_lo = t, g_t
            if side == 1:
                g_hi *= 0.5
            side = 1
    return 0.5 * (t_lo + t_hi)
