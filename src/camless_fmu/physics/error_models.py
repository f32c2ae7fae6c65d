"""The paper's discrete error models of the sliding variable, eqs. (37)-(41)."""

from __future__ import annotations

__all__ = ["error_recursion"]


def error_recursion(method: str, eta: float, Ts: float, delta, e0: float = 0.0):
    """The discrete error models of the paper for a scalar error, returned as a list.

    ``method`` 'forward': e(k) = (1 - Ts eta) e(k-1) + Ts Delta(k-1)          eq. (39)
    ``method`` 'backward': e(k) = (e(k-1) + Ts Delta(k)) / (1 + Ts eta)       eqs. (40)-(41)

    ``delta`` is a sequence of cancellation errors Delta(k). (Eq. (41) as printed evaluates
    Delta at k-1; solving eq. (40) for e(k) gives Delta(k), used here.)
    """
    e = [float(e0)]
    delta = [float(d) for d in delta]
    if method == "forward":
        for k in range(1, len(delta)):
            e.append((1.0 - Ts * eta) * e[-1] + Ts * delta[k - 1])
    elif method == "backward":
        for k in range(1, len(delta)):
            e.append((e[-1] + Ts * delta[k]) / (1.0 + Ts * eta))
    else:
        raise ValueError(f"method must be 'forward' or 'backward', not {method!r}")
    return e
