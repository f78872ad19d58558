"""Many replicas advanced together in one compiled JAX program: a 20-replica case as one job on one GPU.

Each replica's velocities are the model's (gravity, particle and slope contacts with the engine's
spring formula :func:`powdercloud.forces.spring`, the mobility product of
:func:`powdercloud.mobility.jaxback.pair_velocities`), written as pure JAX functions
and ``vmap``-ed over replicas; whole frame intervals of explicit-Euler steps run inside one
``jit``-compiled ``lax.fori_loop``.  Contacts are found among all pairs, tile by tile (no
N × N arrays), so the cost is that of the mobility product, O(N^2) per step.

Explicit Euler at its stable step batches exactly: every replica takes the same steps.  The
default adaptive integrator (RKC) does not: its step sequence depends on each replica's flow, so
it runs replica by replica on the CPU engine (:mod:`powdercloud.simulation`).

A :class:`ReplicaBatch` holds one :class:`Replica` per slot and advances them frame by frame,
handing each replica's :class:`~powdercloud.simulation.Frame` to that replica's writers; a replica
offers its writers what a :class:`~powdercloud.simulation.Simulation` does (configuration,
parameters, integrator counters, :meth:`Replica.state`, time, step), so a run's recorder writes it
as any run (the batched executor, :mod:`powdercloud.ensemble.batched`).  A slot's arithmetic does
not depend on the other slots: a replica restored from its :meth:`Replica.state` goes on bit for
bit, whatever the others hold.  :func:`simulate_batched` takes and returns SI, like
:func:`powdercloud.simulation.simulate`; its results agree with the CPU engine's explicit Euler to
rounding (tests/test_backends.py).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import lru_cache, partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .forces import gravity_forces, spring
from .integrators import MAX_OVERLAP, ExplicitEuler, SimulationError
from .integrators.base import StepCounters
from .method import Method
from .mobility.jaxback import default_tile, pair_velocities, require_jax
from .params import PhysicalParams
from .simulation import Frame, Trajectory, Writer, frame_count
from .state import Configuration

__all__ = ["BATCHED_KERNELS", "contact_forces", "velocities", "Replica", "ReplicaBatch", "simulate_batched"]

BATCHED_KERNELS = ("paper", "rpy", "none")
"""The kernels the batched engine evaluates (those of the separation alone; not ``rpy-wall``)."""


def contact_forces(positions, radii, *, wall: bool, tile: int):
    """Linear-spring repulsion (Eq. 10) among all pairs and with the slope, and the largest overlap (JAX).

    The pair spring is the engine's, :func:`powdercloud.forces.spring`, applied to a tile of pairs.

    Parameters
    ----------
    positions : jax array, shape (N, D)
        [a_p]
    radii : jax array, shape (N,)
    wall : bool
        Whether the last coordinate's zero plane repels.
    tile : int
        Rows per tile.
    """
    jax = require_jax()
    jnp = jax.numpy
    n, dim = positions.shape
    n_tiles = -(-n // tile)
    pad = n_tiles * tile - n
    rows = jnp.arange(n_tiles * tile).reshape(n_tiles, tile)
    x_pad = jnp.concatenate([positions, jnp.zeros((pad, dim))])  # padded rows are computed, then dropped
    a_pad = jnp.concatenate([radii, jnp.ones(pad)])

    def block(idx):
        d = x_pad[idx][:, None, :] - positions[None, :, :]  # r_i - r_j
        r2 = jnp.sum(d * d, axis=-1)
        reach = a_pad[idx][:, None] + radii[None, :]
        touch = (r2 < reach * reach) & (idx[:, None] != jnp.arange(n)[None, :])
        delta, ratio = spring(jnp.sqrt(jnp.where(touch, r2, 1.0)), reach)
        delta, ratio = jnp.where(touch, delta, 0.0), jnp.where(touch, ratio, 0.0)
        return jnp.sum(ratio[..., None] * d, axis=1), jnp.max(delta, axis=1)

    f, ov = jax.lax.map(block, rows)
    f = f.reshape(n_tiles * tile, dim)[:n]
    overlap = jnp.max(ov.reshape(-1)[:n])
    if wall:
        below = jnp.maximum(radii - positions[:, -1], 0.0)
        f = f.at[:, -1].add(below)
        overlap = jnp.maximum(overlap, jnp.max(below))
    return f, overlap


def velocities(positions, radii, gravity, *, kernel: str, wall: bool, tile: int):
    """The model's velocities (Eq. 8) and the largest overlap, for one replica (JAX)."""
    f, overlap = contact_forces(positions, radii, wall=wall, tile=tile)
    return pair_velocities(positions, radii, f + gravity, kernel=kernel, tile=tile), overlap


def _interval(x, v, ov, radii, gravity, *, h: float, steps: int, kernel: str, wall: bool, tile: int):
    """``steps`` Euler steps of length h for one replica, from positions x where the velocities are v and
    the largest overlap ov: the positions, velocities and overlap at the end, and the largest overlap
    at any of the evaluations, that at the start included (as the CPU engine's ``peak_overlap``)."""
    jax = require_jax()
    vel = partial(velocities, kernel=kernel, wall=wall, tile=tile)

    def body(_, carry):
        x, v, _, peak = carry
        x = x + h * v
        v, ov = vel(x, radii, gravity)
        return x, v, ov, jax.numpy.maximum(peak, ov)

    return jax.lax.fori_loop(0, steps, body, (x, v, ov, ov))


@lru_cache(maxsize=16)
def _programs(h: float, steps: int, kernel: str, wall: bool, tile: int) -> tuple[Callable, Callable]:
    """The compiled programs of a batch, vmapped over the slots: the velocities and overlap at given
    positions, and one frame interval (cached, so that batches of one set-up compile once)."""
    jax = require_jax()
    evaluate = jax.jit(jax.vmap(partial(velocities, kernel=kernel, wall=wall, tile=tile)))
    advance = jax.jit(jax.vmap(partial(_interval, h=h, steps=steps, kernel=kernel, wall=wall, tile=tile)))
    return evaluate, advance


class EulerCounters(StepCounters):
    """A replica's integrator counters, what a run's recorder reads of an integrator: steps, stages (one
    a step), far-field evaluations (one a step, and one at t = 0) and :attr:`peak_overlap`, the
    largest overlap of the last frame interval [a_p]; they, and their form in a checkpoint, are the
    CPU engine's own (:class:`~powdercloud.integrators.base.StepCounters`)."""


class Replica:
    """One slot of a :class:`ReplicaBatch`, offering its writers what a
    :class:`~powdercloud.simulation.Simulation` does (a run's recorder and checkpoints read it).

    Parameters
    ----------
    config : Configuration
        Its initial state (dimensionless).
    params : PhysicalParams

    Attributes
    ----------
    config : Configuration
    params : PhysicalParams
    integrator : EulerCounters
    positions : ndarray, shape (N, D)
        At its last frame [a_p].
    velocities : ndarray, shape (N, D), or None
        At its last frame [k_n / mu]; None until the batch evaluates them at t = 0.
    max_overlap : float
        Largest overlap at its last frame [a_p].
    time : float
        Of its last frame [mu a_p / k_n].
    step : int
        Steps taken.
    """

    def __init__(self, config: Configuration, params: PhysicalParams) -> None:
        self.config = config
        self.params = params
        self.integrator = EulerCounters()
        self.positions = np.array(config.positions, dtype=np.float64)
        self.velocities: NDArray[np.float64] | None = None
        self.max_overlap = 0.0
        self.time = 0.0
        self.step = 0

    def state(self) -> dict[str, Any]:
        """Everything needed to continue this replica exactly (for checkpoints); call it after a frame.

        Returns a dict with ``positions`` and ``velocities`` (copies), ``max_overlap``, ``time``,
        ``step`` and ``integrator`` (the counters): the next frame interval starts from the
        velocities and the overlap of the frame, so they are kept rather than evaluated again.
        """
        return {
            "positions": self.positions.copy(),
            "velocities": np.array(self.velocities, dtype=np.float64),
            "max_overlap": self.max_overlap,
            "time": self.time,
            "step": self.step,
            "integrator": self.integrator.state(),
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from a :meth:`state`: the batch goes on with this replica bit for bit.

        Raises
        ------
        ValueError
            If the state has no velocities (a checkpoint of the CPU engine's loop).
        """
        if "velocities" not in state:
            raise ValueError("its checkpoint holds no velocities: it was written by the CPU engine, not the batched one")
        self.positions = np.array(state["positions"], dtype=np.float64)
        self.velocities = np.array(state["velocities"], dtype=np.float64)
        self.max_overlap = float(state["max_overlap"])
        self.time = float(state["time"])
        self.step = int(state["step"])
        self.integrator.restore(state["integrator"])
        self.integrator.peak_overlap = self.max_overlap

    def frame(self) -> Frame:
        """The last frame."""
        assert self.velocities is not None, "the batch has not evaluated this replica yet"
        return Frame(self.step, self.time, self.positions.copy(), self.velocities.copy(), self.max_overlap)


class ReplicaBatch:
    """Replicas of one set-up advanced together with explicit Euler, a slot each, in one vmapped program.

    Parameters
    ----------
    replicas : sequence of Replica or None
        One per slot, all of one plane and N.  None: a slot whose results are not wanted (its member
        is done); it computes a copy of the first replica, so the program is the same whatever the
        slots hold.
    kernel : {"paper", "rpy", "none"}
    frame_interval : float
        [mu a_p / k_n]
    steps : int
        Euler steps per frame interval, each of ``frame_interval / steps``.
    tile : int, optional
        Rows per tile (default for N).

    Raises
    ------
    ValueError
        For no replica, replicas of different planes or N, a kernel the engine does not have, or
        fewer than one step.
    """

    def __init__(self, replicas: Sequence[Replica | None], *, kernel: str, frame_interval: float, steps: int, tile: int | None = None) -> None:
        live = [r for r in replicas if r is not None]
        if not live:
            raise ValueError("give at least one replica")
        first = live[0].config
        if any(r.config.plane != first.plane or r.config.n != first.n for r in live):
            raise ValueError("every replica must have the same plane and number of particles")
        if kernel not in BATCHED_KERNELS:
            raise ValueError(f"kernel {kernel!r} is not available in the batched engine; choose one of {', '.join(BATCHED_KERNELS)}")
        if not (isinstance(steps, int) and steps >= 1):
            raise ValueError(f"steps per frame interval must be a whole number >= 1, got {steps!r}")
        self.replicas = list(replicas)
        self.interval = float(frame_interval)
        self.steps = steps
        self.h = self.interval / steps  # as the CPU engine's Euler divides the interval
        tile = default_tile(first.n) if tile is None else int(tile)
        self._evaluate, self._advance = _programs(self.h, steps, kernel, first.wall, tile)
        self.failed: set[int] = set()
        """Slots whose replica became unphysical."""

    @property
    def platform(self) -> str:
        """Where the batch computes: JAX's default back end (``cpu``, ``gpu``, ...)."""
        return require_jax().default_backend()

    def run(
        self,
        t_end: float,
        writers: Sequence[Sequence[Writer]],
        progress: Callable[[float], None] | None = None,
        failed: Callable[[int, str], None] | None = None,
    ) -> None:
        """Advance every replica, each from its own frame, to the last multiple of the frame interval not
        after ``t_end``, handing each frame to its writers (and the frame at t = 0 of a replica whose
        velocities are not known yet).  A replica at its end stops while the others go on.

        Parameters
        ----------
        t_end : float
            [mu a_p / k_n]
        writers : sequence of sequences of callables
            Per slot, the writers of its replica (ignored for an empty slot); each receives its frames.
        progress : callable, optional
            Called with the latest time of the replicas [mu a_p / k_n] after each frame interval, and
            after the frames at t = 0 (as a run's recorder considers a checkpoint after every frame).
        failed : callable, optional
            ``failed(slot, message)`` when a replica becomes unphysical (an overlap beyond
            :data:`~powdercloud.integrators.MAX_OVERLAP`, or velocities not finite); the replica
            stops at its last good frame and the others go on.  Default: raise.

        Raises
        ------
        SimulationError
            If a replica becomes unphysical and no ``failed`` is given.
        """
        jnp = require_jax().numpy
        n_frames = frame_count(t_end, self.interval)
        live = [k for k, r in enumerate(self.replicas) if r is not None]
        source = [self._slot(live[0]) if r is None else r for r in self.replicas]  # an empty slot computes a copy of the first
        x = np.stack([r.positions for r in source])
        radii = jnp.asarray(np.stack([r.config.radii for r in source]))
        gravity = jnp.asarray(np.stack([gravity_forces(r.config.radii, r.params.gamma, r.config.plane, r.params.theta) for r in source]))
        v = np.stack([np.zeros_like(r.positions) if r.velocities is None else r.velocities for r in source])
        ov = np.array([r.max_overlap for r in source])
        fresh = [k for k, r in enumerate(source) if r.velocities is None]
        if fresh:  # the first frame of replicas at t = 0
            v0, ov0 = (np.asarray(a) for a in self._evaluate(jnp.asarray(x), radii, gravity))
            v[fresh], ov[fresh] = v0[fresh], ov0[fresh]
            for k in (k for k in fresh if k in live):
                self._land(k, (x[k], v[k], ov[k], ov[k]), 0, 1, writers[k], failed)
            if progress is not None:
                progress(0.0)
        state = (jnp.asarray(x), jnp.asarray(v), jnp.asarray(ov))
        while active := [k for k in live if k not in self.failed and self._frame_of(self._slot(k)) < n_frames]:
            *state, peak = self._advance(*state, radii, gravity)
            arrays = [np.asarray(a) for a in (*state, peak)]
            for k in active:
                self._land(k, tuple(a[k] for a in arrays), self.steps, self.steps, writers[k], failed)
            if progress is not None:
                progress(max(self._slot(k).time for k in active))

    def _slot(self, k: int) -> Replica:
        """The replica in slot ``k`` (one that holds one)."""
        r = self.replicas[k]
        if r is None:
            raise ValueError(f"slot {k} of the batch is empty")
        return r

    def _frame_of(self, replica: Replica) -> int:
        return round(replica.time / self.interval)

    def _land(
        self, slot: int, arrays: tuple, steps: int, evaluations: int, writers: Sequence[Writer], failed: Callable[[int, str], None] | None
    ) -> None:
        """Take a replica to its next frame (positions, velocities, overlap, peak overlap after ``steps``
        steps and ``evaluations`` far-field evaluations) and hand the frame to its writers, or stop it
        if it became unphysical."""
        r = self._slot(slot)
        x, v, overlap, peak = arrays
        time = (self._frame_of(r) + (steps > 0)) * self.interval  # exact multiples, as the CPU engine's
        problem = None
        if not np.isfinite(v).all():
            problem = (
                f"velocities became non-finite by t = {time:.6g} (dimensionless) with dt = {self.h:.4g}: the run is unstable; lower the time step"
            )
        elif peak > MAX_OVERLAP:
            problem = (
                f"an overlap of {peak:.3g} a_p (limit {MAX_OVERLAP}) appeared by t = {time:.6g} with dt = {self.h:.4g}: "
                "the time step is too large for the contact springs; lower it"
            )
        if problem is not None:
            self.failed.add(slot)
            if failed is None:
                raise SimulationError(f"replica {slot}: {problem}")
            failed(slot, problem)
            return
        r.positions, r.velocities, r.max_overlap = x.copy(), v.copy(), float(overlap)
        r.time, r.step = time, r.step + steps
        c = r.integrator
        c.n_steps += steps
        c.n_stages += steps
        c.n_far += evaluations
        c.peak_overlap = float(peak)
        frame = r.frame()
        for w in writers:
            w(frame)


def simulate_batched(
    configs: Sequence[Configuration],
    params: PhysicalParams,
    t_end: float,
    frame_interval: float,
    *,
    kernel: str = "paper",
    dt: float | None = None,
    tile: int | None = None,
) -> list[Trajectory]:
    """Run replicas of one set-up together with explicit Euler in JAX (vmap over replicas), in memory.

    Parameters
    ----------
    configs : sequence of Configuration
        Replicas with the same N and plane (e.g. ``setups.circle(n, seed=s, replica=k)``, k = 0..R-1).
    params : PhysicalParams
    t_end, frame_interval : float
        [s]; frames at the multiples of the interval up to t_end.
    kernel : {"paper", "rpy", "none"}
    dt : float, optional
        Euler step [s]; default the stable default of the plane (shortened to divide the interval).
    tile : int, optional
        Rows per tile (default for N).

    Returns
    -------
    list of Trajectory
        One per replica, frames as the CPU engine's.

    Raises
    ------
    SimulationError
        If a replica's overlap exceeds MAX_OVERLAP or its velocities stop being finite.
    """
    if not configs:
        raise ValueError("give at least one replica")
    tu = params.time_unit
    interval = frame_interval / tu
    step = ExplicitEuler.default_dt(configs[0].plane) if dt is None else dt / tu
    steps = ExplicitEuler.steps_for(interval, step)
    steps_dt = interval / steps
    batch = ReplicaBatch([Replica(c, params) for c in configs], kernel=kernel, frame_interval=interval, steps=steps, tile=tile)
    trajs = [Trajectory(c, params, method=Method(kernel=kernel, backend="jax", integrator="euler", dt_s=steps_dt * tu)) for c in configs]
    batch.run(t_end / tu, [[traj] for traj in trajs])
    return trajs
