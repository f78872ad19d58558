"""The integrator contract for the overdamped equations dr/dt = v(r) (paper Eq. 4b), dimensionless.

An integrator owns its step choice, its stability limit, its workspace (the contact neighbour list,
the cached velocities) and its counters, and can hand its state to a checkpoint and take it back
so that a run continues bit for bit.  The run loop (:class:`powdercloud.simulation.Simulation`)
only asks it to :meth:`Integrator.advance` the positions by one frame interval; it sees the model only
through the protocol :class:`.dynamics.Dynamics`.

Cost is counted in far-field evaluations: O(N^2) mobility products of all N particles
(``n_far``; a product over a subset of M particles counts (M/N)^2).
"""

from __future__ import annotations

import inspect
import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..neighbors import VerletList
from .dynamics import Dynamics

__all__ = ["SimulationError", "StepCounters", "Integrator", "MAX_OVERLAP", "DEFAULT_SKIN", "state_problems"]

MAX_OVERLAP = 0.5
"""Largest overlap, in units of a_p, a run tolerates before it stops (the model assumes small overlaps)."""

DEFAULT_SKIN = 0.5
"""Verlet skin of the contact neighbour list [a_p]."""


class SimulationError(RuntimeError):
    """A run became unphysical (non-finite positions, overlaps beyond :data:`MAX_OVERLAP`)."""


class StepCounters:
    """What a run's recorder and checkpoints read of an integrator: its cumulative counters and
    :attr:`peak_overlap`, with their form in a checkpoint (an :class:`Integrator`, and each replica of
    the batched engine)."""

    def __init__(self) -> None:
        self.n_far = 0.0
        """Far-field evaluations made, for steps and for anything else (e.g. spectral estimates), in
        units of one O(N^2) product of all N particles."""
        self.n_steps = 0
        """Steps taken."""
        self.n_stages = 0
        """Velocity evaluations made by steps (stages); Euler makes one per step."""
        self.peak_overlap = 0.0
        """Largest overlap at any evaluation since the last frame [a_p]."""

    def counters(self) -> dict[str, float]:
        """The cumulative counters, for observables (``n_far`` in full products; steps and stages are whole)."""
        return {"n_far": self.n_far, "n_steps": self.n_steps, "n_stages": self.n_stages}

    def state(self) -> dict[str, Any]:
        """Everything besides the positions a continuation needs (checkpoints)."""
        return dict(self.counters())

    def _vector_shape(self) -> tuple[int, ...] | None:
        """The shape a state's vector ``u`` must have (None: the stepper keeps none)."""
        return None

    def restore(self, state: dict[str, Any]) -> None:
        """Take back a :meth:`state` (ValueError for one no run reaches: ``state_problems``)."""
        wrong = state_problems(state, self._vector_shape())
        if wrong:
            raise ValueError(f"the integrator's state is not one a run reaches: {'; '.join(wrong)}")
        self.n_far = float(state.get("n_far", 0))
        self.n_steps = int(state.get("n_steps", 0))
        self.n_stages = int(state.get("n_stages", 0))


_COUNTS = ("n_far", "n_steps", "n_stages", "n_power", "n_rejected")


def state_problems(state: Any, shape: tuple[int, ...] | None = None) -> list[str]:
    """What makes an integrator's :meth:`~StepCounters.state` one that no run reaches (empty if none):
    counts that are negative or not finite, a step ``h`` that is not a positive number, a spectral
    estimate ``lambda_hat`` below zero or not finite, a vector ``u`` that is not finite or (given the
    positions' ``shape``) not of their shape.  A checkpoint edited into such a state would continue
    into another run, or stop as if the flow were too fast.
    """
    if not isinstance(state, dict):
        return ["it is not a record of an integrator's state"]

    def number(key: str) -> float:
        value = state[key]
        return float(value) if isinstance(value, (int, float, np.number)) and not isinstance(value, bool) else math.nan

    out = [f"{key} = {state[key]!r}" for key in _COUNTS if key in state and not (math.isfinite(number(key)) and number(key) >= 0)]
    if "h" in state and not (math.isfinite(number("h")) and number("h") > 0):
        out.append(f"its step h = {state['h']!r}")
    if "lambda_hat" in state and not (math.isfinite(number("lambda_hat")) and number("lambda_hat") >= 0):
        out.append(f"its spectral estimate {state['lambda_hat']!r}")
    if "u" in state:
        u = np.asarray(state["u"])
        if u.dtype.kind not in "fi" or not np.isfinite(u).all() or (shape is not None and u.shape != tuple(shape)):
            out.append(f"its power-iteration vector (shape {u.shape})")
    return out


class Integrator(StepCounters, ABC):
    """Base of the time steppers: the checked, cached velocity evaluation and the bookkeeping.

    Subclasses set :attr:`name`, implement :meth:`advance`, and say how they choose their step
    through :meth:`default_dt` and :meth:`dt_limit`; they extend :meth:`state` and :meth:`restore`
    with whatever else a continuation needs.

    Parameters
    ----------
    model : Dynamics
        What is integrated (:class:`powdercloud.model.Model`); seen only through the protocol.
    dt : float, optional
        Time step in units of mu a_p / k_n; what it means is the integrator's (the fixed step of
        explicit Euler; the bound of an adaptive step).  Default :meth:`default_dt` of the plane.
    skin : float
        Verlet skin of the contact neighbour list [a_p].
    """

    name: ClassVar[str] = "base"
    fixed_step: ClassVar[bool] = True
    """Whether ``dt`` is the step taken (shortened to divide the frame interval), so the number of
    steps of a run is known in advance."""

    def __init__(self, model: Dynamics, dt: float | None = None, *, skin: float = DEFAULT_SKIN, plane: str = "xy") -> None:
        if dt is None:
            dt = self.default_dt(plane)
        if dt is not None and not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"time step must be positive and finite, got dt={dt!r}")
        self.model = model
        self.dt = None if dt is None else float(dt)
        self.contacts = VerletList(model.contact_range, skin)
        StepCounters.__init__(self)
        self.max_overlap = 0.0
        """Largest overlap at the last evaluation [a_p]."""
        self.peak_overlap = 0.0
        """Largest overlap at any evaluation since :meth:`reset_peak` [a_p]."""
        self._cached: tuple[NDArray[np.float64], NDArray[np.float64], float, float] | None = None

    # ------------------------------------------------------------------ the step rule

    @classmethod
    def default_dt(cls, plane: str) -> float | None:
        """The ``dt`` a run in ``plane`` uses when none is given (units of mu a_p / k_n); None: no bound."""
        return None

    @classmethod
    def dt_limit(cls, plane: str) -> float | None:
        """The largest ``dt`` accepted without forcing (units of mu a_p / k_n); None: any."""
        return None

    @classmethod
    def options(cls) -> dict[str, Any]:
        """The integrator's keyword options and their defaults (``[run.integrator_options]``)."""
        params = inspect.signature(cls.__init__).parameters.values()
        return {p.name: p.default for p in params if p.kind is p.KEYWORD_ONLY and p.name != "plane"}

    @staticmethod
    def steps_for(duration: float, dt: float) -> int:
        """The fixed-step rule: the fewest equal steps of at most ``dt`` that make up ``duration``."""
        return max(1, math.ceil(duration / dt - 1e-9))

    # ------------------------------------------------------------------ evaluations

    def velocities(self, positions: NDArray[np.float64], time: float) -> NDArray[np.float64]:
        """Exact model velocities at ``positions`` and ``time`` [mu a_p / k_n] (checked and cached by both;
        a new evaluation counts in ``n_far``).

        :attr:`max_overlap` is that of ``positions`` afterwards, also on a cache hit.

        Raises
        ------
        SimulationError
            If the velocities are not finite or an overlap exceeds :data:`MAX_OVERLAP`.
        """
        cached = self._cached
        if cached is not None and cached[3] == time and np.array_equal(cached[0], positions):
            self.max_overlap = cached[2]
            return cached[1]
        v, _, overlap = self.model.velocities(positions, self.contacts.update(positions), time)
        self.n_far += 1
        self.check(v, overlap, time)
        self._cached = (positions.copy(), v, overlap, time)
        return v

    def check(self, v: NDArray[np.float64], overlap: float, time: float) -> None:
        """Stop the run with a remedy when the state is no longer physical."""
        self.max_overlap = overlap
        self.peak_overlap = max(self.peak_overlap, overlap)
        if not np.all(np.isfinite(v)):
            raise SimulationError(
                f"velocities became non-finite at t = {time:.6g} (dimensionless) with {self.describe_step()}: "
                "the run is unstable; lower the time step"
            )
        if overlap > MAX_OVERLAP:
            raise SimulationError(
                f"an overlap of {overlap:.3g} a_p (limit {MAX_OVERLAP}) appeared at t = {time:.6g} with "
                f"{self.describe_step()}: the time step is too large for the contact springs; lower it"
            )

    def describe_step(self) -> str:
        """The step setting, for error messages."""
        return f"dt = {self.dt:.4g}" if self.dt is not None else "an adaptive step"

    def reset_peak(self) -> None:
        """Start a new interval for :attr:`peak_overlap` (at the current state's overlap)."""
        self.peak_overlap = self.max_overlap

    # ------------------------------------------------------------------ stepping

    @abstractmethod
    def advance(self, positions: NDArray[np.float64], time: float, duration: float) -> NDArray[np.float64]:
        """Integrate from ``time`` over exactly ``duration`` (units of mu a_p / k_n); return the positions.

        The counters (``n_steps``, ``n_stages``,
        ``n_far``) grow by what it took.
        """
