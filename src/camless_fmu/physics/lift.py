"""Valve lift profile: desired lift, velocity, acceleration and jerk over the crank angle.

The crank turns at ``6 rpm`` degrees per second; the four-stroke cycle repeats every 720
degrees (t = 0 at crank angle 0). The valve event starts at ``opening_angle`` and lasts
``duration`` crank degrees, ``T = duration / (6 rpm)`` seconds. With the event phase
``tau = (theta - opening_angle) / duration`` in [0, 1]::

    u(tau) = 4 tau (1 - tau)
    s(tau) = u^3,           x_ref = lift s(tau)

so lift, velocity and acceleration are continuous (they vanish at both ends; the jerk jumps
there) and the profile is symmetric about the maximum lift at tau = 1/2. Derivatives in time::

    v = lift s'/T,   a = lift s''/T^2,   j = lift s'''/T^3
    s'  = 3 u^2 u',   s'' = 6 u u'^2 + 3 u^2 u'',   s''' = 6 u'^3 + 18 u u' u''
    u'  = 4 - 8 tau,  u'' = -8

At 8000 rpm and 260 degrees (T = 5.42 ms) with 8 mm lift: peak velocity 5.07 m/s, peak
acceleration 5.2 km/s^2, peak deceleration 6.5 km/s^2 at full lift.
"""

from __future__ import annotations

from camless_fmu.physics.params import LiftProfileParams
from camless_fmu.physics.params.views import LiftView

__all__ = ["LiftProfile"]


class LiftProfile:
    """Pure function of time; ``evaluate(t)`` returns (x, v, a, j, crank_angle)."""

    def __init__(self, params: LiftProfileParams | None = None):
        self.p = p = params or LiftProfileParams()
        self._p = LiftView(p)   # what evaluate reads
        self.deg_per_s = 6.0 * p.rpm
        self.T = p.duration / self.deg_per_s

    @property
    def cycle_time(self) -> float:
        """Duration of one engine cycle (720 crank degrees) [s]."""
        return 720.0 / self.deg_per_s

    @property
    def event_start(self) -> float:
        """Time of the first opening [s]."""
        return self.p.opening_angle / self.deg_per_s

    def crank_angle(self, t: float) -> float:
        return (self.deg_per_s * t) % 720.0

    def evaluate(self, t: float):
        p = self._p
        theta = self.deg_per_s * t
        crank = theta % 720.0
        phase = (theta - p.opening_angle) % 720.0
        if phase >= p.duration:
            return 0.0, 0.0, 0.0, 0.0, crank
        tau = phase / p.duration
        T = self.T
        u = 4.0 * tau * (1.0 - tau)
        du = 4.0 - 8.0 * tau
        ddu = -8.0
        s = u * u * u
        ds = 3.0 * u * u * du
        dds = 6.0 * u * du * du + 3.0 * u * u * ddu
        ddds = 6.0 * du ** 3 + 18.0 * u * du * ddu
        L = p.lift
        return L * s, L * ds / T, L * dds / (T * T), L * ddds / (T * T * T), crank
