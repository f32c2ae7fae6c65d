"""The gas force on the exhaust valve, written once for the plant, the controller and the sizing.

Combustion back pressure on the valve head at exhaust opening, closing direction::

    F_gas(x_v) = F_peak exp(-max(x_v, 0) / x_gas)

``F_peak`` [N] at the seat (the paper's ~700 N), ``x_gas`` [m] the lift over which the cylinder
pressure drops as the valve opens. When it acts (armed while seated, dropped once the valve
closes again) is decided by its users.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["gas_force", "gas_force_array"]


def gas_force(F_peak: float, x_gas: float, x_v: float) -> float:
    """F_peak exp(-max(x_v, 0) / x_gas) [N] for one lift ``x_v`` [m]."""
    return F_peak * math.exp(-max(x_v, 0.0) / x_gas)


def gas_force_array(F_peak: float, x_gas: float, x_v) -> np.ndarray:
    """The same for an array of lifts."""
    return F_peak * np.exp(-np.maximum(np.asarray(x_v, dtype=float), 0.0) / x_gas)
