"""Position sensor with faults: white measurement noise and a frozen reading.

``x_out(t + h) = x_true(t + h) + n``, ``n`` Gaussian with ``noise_rms`` (a seeded PCG64 stream, so
runs repeat bit for bit); between ``freeze_start`` and ``freeze_start + freeze_duration`` the
reading holds its last value. No dynamics: the sensor's output after a step is the input held
over it, plus the noise.
"""

from __future__ import annotations

import numpy as np

from camless_fmu.physics.params import SensorParams

__all__ = ["PositionSensor"]


class PositionSensor:
    def __init__(self, params: SensorParams | None = None):
        self.p = params or SensorParams()
        self.rng = np.random.Generator(np.random.PCG64(self.p.seed))
        self.x_out = 0.0

    def reset(self, x_true: float, t0: float):
        self.x_out = float(x_true)

    def step(self, x_true: float, t: float, h: float):
        p = self.p
        t1 = t + h
        if p.freeze_start <= t1 < p.freeze_start + p.freeze_duration:
            return
        noise = float(self.rng.normal(0.0, p.noise_rms)) if p.noise_rms > 0 else 0.0
        self.x_out = x_true + noise

    def get_state(self):
        return dict(x_out=self.x_out, rng=self.rng.bit_generator.state)

    def set_state(self, s):
        self.x_out = float(s["x_out"])
        self.rng.bit_generator.state = s["rng"]
