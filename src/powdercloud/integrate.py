"""Time integrators for the overdamped equations dr/dt = v(r) (paper Eq. 4b), dimensionless.

An integrator owns its workspace (neighbour list, cached velocities) and counts the O(N^2)
far-field mobility evaluations it makes, the cost measure of docs/performance.md.  All integrators
share :meth:`Integrator.velocities`, the model's exact velocity at a state, used for frames.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .model import Model
from .neighbors import VerletList

__all__ = ["SimulationError", "Integrator", "ExplicitEuler", "MAX_OVERLAP"]

MAX_OVERLAP = 0.5
"""Largest overlap, in units of a_p, a run tolerates before it stops (the model assumes small overlaps)."""


class SimulationError(RuntimeError):
    """A run became unphysical (non-finite positions, overlaps beyond :data:`MAX_OVERLAP`)."""


class Integrator:
    """Base of the time steppers: the velocity evaluation, its checks and its bookkeeping.

    Parameters
    ----------
    model : Model
        What is integrated.
    dt : float
        Time step in units of mu a_p / k_n.
    skin : float
        Verlet skin of the contact neighbour list [a_p].
    """

    name = "base"

    def __init__(self, model: Model, dt: float, skin: float = 0.5) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"time step must be positive and finite, got dt={dt!r}")
        self.model = model
        self.dt = float(dt)
        self.contacts = VerletList(model.contact_range, skin)
        self.n_far = 0  # O(N^2) mobility products made
        self.max_overlap = 0.0  # largest overlap seen at the last evaluation [a_p]
        self._cached: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    def velocities(self, positions: NDArray[np.float64], time: float = math.nan) -> NDArray[np.float64]:
        """Exact model velocities at ``positions`` (checked and cached).

        Raises
        ------
        SimulationError
            If the velocities are not finite or an overlap exceeds :data:`MAX_OVERLAP`.
        """
        cached = self._cached
        if cached is not None and np.array_equal(cached[0], positions):
            return cached[1]
        v, _, overlap = self.model.velocities(positions, self.contacts.update(positions))
        self.n_far += 1
        self.check(v, overlap, time)
        self._cached = (positions.copy(), v)
        return v

    def check(self, v: NDArray[np.float64], overlap: float, time: float) -> None:
        """Stop the run with a remedy when the state is no longer physical."""
        self.max_overlap = overlap
        if not np.all(np.isfinite(v)):
            raise SimulationError(
                f"velocities became non-finite at t = {time:.6g} (dimensionless) with dt = {self.dt:.4g}: "
                "the run is unstable; lower the time step"
            )
        if overlap > MAX_OVERLAP:
            raise SimulationError(
                f"an overlap of {overlap:.3g} a_p (limit {MAX_OVERLAP}) appeared at t = {time:.6g} with "
                f"dt = {self.dt:.4g}: the time step is too large for the contact springs; lower it"
            )

    def step(self, positions: NDArray[np.float64], time: float) -> NDArray[np.float64]:
        """Advance by one step of :attr:`dt`; return the new positions."""
        raise NotImplementedError

    def state(self) -> dict:
        """Counters to keep in a checkpoint."""
        return {"n_far": self.n_far}

    def restore(self, state: dict) -> None:
        """Restore counters from :meth:`state`."""
        self.n_far = int(state.get("n_far", 0))


class ExplicitEuler(Integrator):
    """r(t + dt) = r(t) + dt v(r(t)): the simplest reading of the paper's scheme.

    Stable for ``dt < 2 / lambda_max(M K)`` (see :mod:`powdercloud.stability`).
    """

    name = "euler"

    def step(self, positions: NDArray[np.float64], time: float) -> NDArray[np.float64]:
        return positions + self.dt * self.velocities(positions, time)
