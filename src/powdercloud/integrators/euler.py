"""Explicit Euler, r(t + h) = r(t) + h v(r(t)): the simplest reading of the paper's scheme.

Stable for ``h < 2 / lambda_max(M K)`` (:func:`.stability.max_rate`); the limit was measured per
plane on developed states of the paper's set-ups (benchmarks/stability.py, docs/performance.md):
2/lambda_max ≈ 24-28 in the plane of the slope, ≈ 8.5 in the cross-section, where the slope's
springs stiffen the contacts.  The default step is half the rounded limit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .base import Integrator

__all__ = ["ExplicitEuler", "STABLE_DT", "SAFETY", "LIMIT_FACTOR"]

STABLE_DT = {"xy": 20.0, "xz": 8.0, "xyz": 8.0, "free": 8.0}
"""Largest stable step measured per plane, rounded down [mu a_p / k_n]; "free" takes the 3D value of
"xyz" (the same pair contacts, without the slope's)."""
SAFETY = 0.5
"""The default step is this fraction of :data:`STABLE_DT`."""
LIMIT_FACTOR = 2.0
"""A step above this multiple of the default (the measured stability limit) needs forcing."""


class ExplicitEuler(Integrator):
    """Explicit Euler at a fixed step: ``dt`` is shortened to the largest step that divides the
    frame interval.  One far-field evaluation per step."""

    name = "euler"
    fixed_step = True

    @classmethod
    def default_dt(cls, plane: str) -> float:
        return SAFETY * STABLE_DT[plane]

    @classmethod
    def dt_limit(cls, plane: str) -> float:
        return LIMIT_FACTOR * cls.default_dt(plane)

    def advance(self, positions: NDArray[np.float64], time: float, duration: float) -> NDArray[np.float64]:
        if self.dt is None:
            raise ValueError("explicit Euler needs a time step")
        n = self.steps_for(duration, self.dt)
        h = duration / n
        for _ in range(n):
            positions = positions + h * self.velocities(positions, time)
            time += h
        self.n_steps += n
        self.n_stages += n
        return positions
