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

import cmath
import math
from functools import lru_cache

import numpy as np

__all__ = ["AffineFlow", "bisect_event", "expm"]


def expm(M) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (numpy only).

    The matrix is first balanced, ``B = D^-1 M D`` with ``D`` a diagonal of powers of two
    (Parlett-Reinsch; exact in floating point), because the cores mix units: the hydraulic
    matrix has entries from 1e-3 to 1e11. Then ``exp(B) = (exp(B / 2^s))^(2^s)`` with ``s``
    chosen so that ``||B / 2^s||_1 <= 1/2``; the series of the scaled matrix is summed until its
    terms no longer change the sum (at most 30 terms; with a norm of 1/2 the remainder after 18
    terms is below 1e-22), and ``exp(M) = D exp(B) D^-1``. For the small (2-6 state) matrices
    of the cores this matches ``scipy.linalg.expm`` to about 1e-15 of each row's largest entry
    (tested against scipy and a 40-digit reference); it keeps scipy out of the FMUs' runtime.
    """
    A = np.array(M, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"expm needs a square matrix, got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError("expm of a matrix with NaN or infinite entries")
    d = _balance(A)
    A = A * (1.0 / d)[:, None] * d[None, :]
    norm = float(np.max(np.sum(np.abs(A), axis=0))) if A.size else 0.0
    s = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = A / (2.0 ** s)
    E = np.eye(A.shape[0])
    term = np.eye(A.shape[0])
    for k in range(1, 31):
        term = term @ X / k
        E_next = E + term
        if np.array_equal(E_next, E):
            break
        E = E_next
    for _ in range(s):
        E = E @ E
    return E * d[:, None] * (1.0 / d)[None, :]


def _balance(A: np.ndarray) -> np.ndarray:
    """Diagonal ``d`` (powers of two) such that ``diag(d)^-1 A diag(d)`` has rows and columns of
    similar norms (Parlett-Reinsch balancing, as LAPACK's gebal without permutations)."""
    n = A.shape[0]
    d = np.ones(n)
    B = A.copy()
    for _ in range(100):
        done = True
        for i in range(n):
            c = float(np.sum(np.abs(B[:, i]))) - abs(B[i, i])
            r = float(np.sum(np.abs(B[i, :]))) - abs(B[i, i])
            if c == 0.0 or r == 0.0:
                continue
            f = 1.0
            while c < r / 2.0:
                c, r, f = c * 2.0, r / 2.0, f * 2.0
            while c >= r * 2.0:
                c, r, f = c / 2.0, r * 2.0, f / 2.0
            if f != 1.0 and (c + r) < 0.95 * (c / f + r * f) / 1.0:
                done = False
                d[i] *= f
                B[i, :] /= f
                B[:, i] *= f
        if done:
            break
    return d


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
        self._last_h, self._last = math.nan, None   # no step length yet (nan equals none)
        # Eigen-decomposition for steps of arbitrary length (event location): A = V diag(l) V^-1.
        # Used when V is well conditioned; defective or nearly defective matrices use expm.
        lam, V = np.linalg.eig(self.A)
        self._eig = None
        self._eig2 = None
        if np.linalg.cond(V) < 1e8:
            Vi = np.linalg.inv(V)
            self._eig = ([complex(x) for x in lam], [[complex(x) for x in row] for row in V],
                         [[complex(x) for x in row] for row in Vi])
            if self.n == 2 and np.all(np.abs(lam.imag) == 0) and np.all(lam.real != 0):
                # real, distinct, non-zero eigenvalues (an RC network): unrolled float arithmetic
                l1, l2 = float(lam[0].real), float(lam[1].real)
                V, Vi = V.real, Vi.real
                self._eig2 = (l1, l2, *map(float, V.ravel()), *map(float, Vi.ravel()))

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
        """State after ``h`` seconds from ``x`` with constant forcing ``w`` (tuples of floats).

        ``Phi x + Gamma w``, summed left to right; for two and three states unrolled in the same
        order (the same bits), with the matrices of the last step length kept at hand.
        """
        if h != self._last_h:
            self._last_h, self._last = h, self._cached(float(h))
        Phi, Gam = self._last
        n = self.n
        if n == 2:
            (a, b), (c, d) = Phi
            (e, f), (g, k) = Gam
            x0, x1 = x
            w0, w1 = w
            return (a * x0 + b * x1 + (e * w0 + f * w1), c * x0 + d * x1 + (g * w0 + k * w1))
        if n == 3:
            (a, b, c), (d, e, f), (g, k, m) = Phi
            (A, B, C), (D, E, F), (G, K, M) = Gam
            x0, x1, x2 = x
            w0, w1, w2 = w
            return (a * x0 + b * x1 + c * x2 + (A * w0 + B * w1 + C * w2),
                    d * x0 + e * x1 + f * x2 + (D * w0 + E * w1 + F * w2),
                    g * x0 + k * x1 + m * x2 + (G * w0 + K * w1 + M * w2))
        return _step_n(Phi, Gam, x, w, n)

    def first_component(self, x, w):
        """``t -> step_uncached(x, w, t)[0]`` for one start ``x`` and forcing ``w`` (the same
        bits), with what does not depend on ``t`` computed once: the scalar an event location
        evaluates many times."""
        if self._eig2 is None:
            return lambda t: self.step_uncached(x, w, t)[0]
        return _FirstComponent(self._eig2, x, w, 0.0).value_at

    def crossing(self, x, w, bound: float):
        """The event function ``g(t) = first_component(x, w)(t) - bound`` for ``t > 0`` and
        ``x[0] - bound`` at the start, for :func:`bisect_event`."""
        if self._eig2 is None:
            first = self.first_component(x, w)
            x0 = x[0]
            return lambda t: first(t) - bound if t > 0 else x0 - bound
        return _FirstComponent(self._eig2, x, w, bound)

    def _step_uncached2(self, x, w, h: float):
        """:meth:`step_uncached` of two states with real, distinct, non-zero eigenvalues."""
        l1, l2, v00, v01, v10, v11, i00, i01, i10, i11 = self._eig2
        x0, x1 = x
        w0, w1 = w
        e1, e2 = math.exp(l1 * h), math.exp(l2 * h)
        c1 = e1 * (i00 * x0 + i01 * x1) + (e1 - 1.0) / l1 * (i00 * w0 + i01 * w1)
        c2 = e2 * (i10 * x0 + i11 * x1) + (e2 - 1.0) / l2 * (i10 * w0 + i11 * w1)
        return (v00 * c1 + v01 * c2, v10 * c1 + v11 * c2)

    def step_uncached(self, x, w, h: float):
        """As :meth:`step` for a one-off ``h`` (event location), without filling the cache.

        Through the eigen-decomposition: x(h) = V (e^{l h} z0 + g(h) zw), z = V^-1 x, with
        g = (e^{l h} - 1)/l (h for l = 0), in plain complex arithmetic.
        """
        n = self.n
        if self._eig2 is not None:
            return self._step_uncached2(x, w, h)
        if self._eig is not None:
            lam, V, Vi = self._eig
            z0 = [sum(Vi[i][j] * x[j] for j in range(n)) for i in range(n)]
            zw = [sum(Vi[i][j] * w[j] for j in range(n)) for i in range(n)]
            c = []
            for i in range(n):
                li = lam[i]
                e = cmath.exp(li * h)
                g = h if abs(li * h) < 1e-12 else (e - 1.0) / li
                c.append(e * z0[i] + g * zw[i])
            return tuple(sum(V[i][j] * c[j] for j in range(n)).real for i in range(n))
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n] = self.A * h
        M[:n, n:] = np.eye(n) * h
        E = expm(M)
        return tuple(float(v) for v in E[:n, :n] @ np.asarray(x) + E[:n, n:] @ np.asarray(w))


def _step_n(Phi, Gam, x, w, n):
    """``Phi x + Gamma w`` for any number of states, each row summed left to right."""
    return tuple(
        sum(Phi[i][j] * x[j] for j in range(n)) + sum(Gam[i][j] * w[j] for j in range(n))
        for i in range(n)
    )


class Scalar:
    """A scalar function of time ``value(t)``: what :func:`bisect_event` evaluates."""

    def __init__(self, f):
        self.f = f

    def value(self, t: float) -> float:
        return self.f(t)


class _FirstComponent(Scalar):
    """The first state of a two-state flow with real, distinct, non-zero eigenvalues, from ``x``
    with the forcing ``w``, minus ``bound`` (:meth:`AffineFlow.crossing`)::

        x_0(t) = v00 (e1 z1 + (e1 - 1) / l1 g1) + v01 (e2 z2 + (e2 - 1) / l2 g2),  e = exp(l t)

    with the projections z = V^-1 x and g = V^-1 w computed once (the arithmetic of
    :meth:`AffineFlow.step_uncached`, so the same bits)."""

    def __init__(self, eig2, x, w, bound: float):
        self.l1, self.l2, self.v00, self.v01, _, _, i00, i01, i10, i11 = eig2
        self.z1, self.z2 = i00 * x[0] + i01 * x[1], i10 * x[0] + i11 * x[1]
        self.g1, self.g2 = i00 * w[0] + i01 * w[1], i10 * w[0] + i11 * w[1]
        self.x0, self.bound = x[0], bound

    def value_at(self, t: float) -> float:
        e1, e2 = math.exp(self.l1 * t), math.exp(self.l2 * t)
        return (self.v00 * (e1 * self.z1 + (e1 - 1.0) / self.l1 * self.g1)
                + self.v01 * (e2 * self.z2 + (e2 - 1.0) / self.l2 * self.g2))

    def value(self, t: float) -> float:
        return self.value_at(t) - self.bound if t > 0 else self.x0 - self.bound


def bisect_event(g, t_lo: float, t_hi: float, tol: float = 1e-12, max_iter: int = 60) -> float:
    """Time in ``[t_lo, t_hi]`` where the scalar ``g`` changes sign (``g(t_lo) * g(t_hi) <= 0``).

    Regula falsi with the Illinois modification, falling back on bisection; ``tol`` in seconds.
    ``g`` is a callable or a :class:`Scalar`.
    """
    return _bisect(g if isinstance(g, Scalar) else Scalar(g), t_lo, t_hi, tol, max_iter)


def _bisect(g, t_lo, t_hi, tol, max_iter):
    g_lo, g_hi = g.value(t_lo), g.value(t_hi)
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
        g_t = g.value(t)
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
