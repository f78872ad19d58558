"""The run loop: a state advanced by an integrator, with frames handed to writers on a schedule.

Frames fall on exact multiples of the frame interval: the integrator lands on each exactly
(:meth:`~powdercloud.integrators.Integrator.advance`).  Everything inside is dimensionless (paper §4.4); :func:`simulate` takes and returns SI.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .external import Force
from .integrators import Integrator, get_integrator
from .method import Method
from .model import Model
from .params import PhysicalParams
from .progress import RunProgress
from .state import Configuration

__all__ = ["Frame", "Trajectory", "Simulation", "simulate", "GRID_TOLERANCE", "frame_count", "on_frame_grid"]

GRID_TOLERANCE = 1e-9
"""How far (relative) a time may be from a multiple of the frame interval and still be on its grid."""


def frame_count(t_end: float, interval: float) -> int:
    """The frame intervals from t = 0 to the last multiple of ``interval`` not after ``t_end`` (any
    units, the same for both), a time within :data:`GRID_TOLERANCE` of a multiple counting as on it:
    the one rule of the engines, the configuration and the run folder's checks."""
    ratio = t_end / interval
    return math.floor(ratio + GRID_TOLERANCE * max(1.0, abs(ratio)))


def on_frame_grid(t: float, interval: float) -> bool:
    """Whether ``t`` is a whole number of ``interval`` (within :data:`GRID_TOLERANCE`, as :func:`frame_count`)."""
    ratio = t / interval
    return abs(ratio - round(ratio)) <= GRID_TOLERANCE * max(1.0, abs(ratio))


@dataclass(frozen=True)
class Frame:
    """One saved instant (dimensionless).

    Attributes
    ----------
    step : int
        Number of steps taken.
    time : float
        Time in units of mu a_p / k_n.
    positions, velocities : ndarray, shape (N, D)
        In units of a_p and k_n / mu.
    max_overlap : float
        Largest overlap at this instant [a_p].
    """

    step: int
    time: float
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    max_overlap: float


@dataclass
class Trajectory:
    """Frames of a run with what is needed to read them in SI.

    Attributes
    ----------
    config : Configuration
        The initial state (radii, plane).
    params : PhysicalParams
    frames : list of Frame
    method : Method
        How the run was integrated (analyses pool only runs of one configuration and method).
    forces : tuple of dict
        The run's external forces as ``{"function": "module:function", "params": {...}}`` (the
        ``[[forces]]`` tables; :mod:`powdercloud.external`), so that analyses never pool runs with
        different forces; empty for none.
    """

    config: Configuration
    params: PhysicalParams
    frames: list[Frame] = field(default_factory=list)
    method: Method = field(default_factory=Method)
    forces: tuple[dict, ...] = ()

    @property
    def kernel(self) -> str:
        """The hydrodynamic kernel the run used."""
        return self.method.kernel

    def __call__(self, frame: Frame) -> None:  # a writer that keeps frames in memory
        self.frames.append(frame)

    @property
    def times(self) -> NDArray[np.float64]:
        """Frame times [s]."""
        return np.array([f.time for f in self.frames]) * self.params.time_unit

    @property
    def positions(self) -> NDArray[np.float64]:
        """Positions of every frame, shape (F, N, D) [m]."""
        return np.stack([f.positions for f in self.frames]) * self.params.length_unit

    @property
    def velocities(self) -> NDArray[np.float64]:
        """Velocities of every frame, shape (F, N, D) [m/s]."""
        return np.stack([f.velocities for f in self.frames]) * self.params.velocity_unit

    @property
    def radii(self) -> NDArray[np.float64]:
        """Particle radii [m]."""
        return self.config.radii * self.params.length_unit


Writer = Callable[[Frame], None]


class Simulation:
    """A configuration, its model and an integrator, advanced in time.

    Parameters
    ----------
    config : Configuration
        Initial state (dimensionless).
    params : PhysicalParams
        Physical parameters (give gamma and theta).
    method : Method, optional
        Kernel, mobility back end, integrator, their options and the step (default
        :class:`~powdercloud.method.Method`: the paper's kernel, the auto back end, RKC).
    forces : sequence of Force, optional
        External forces in SI (:mod:`powdercloud.external`); none by default.
    """

    def __init__(self, config: Configuration, params: PhysicalParams, method: Method | None = None, forces: Sequence[Force] = ()) -> None:
        self.method = method or Method()
        cls = get_integrator(self.method.integrator)
        self.config = config
        self.params = params
        self.forces = tuple(forces)
        self.model = Model.for_configuration(config, params, self.method, self.forces)
        self.integrator: Integrator = cls(self.model, self.method.dt(params.time_unit), plane=config.plane, **self.method.integrator_options)
        self.positions = np.array(config.positions, dtype=np.float64)
        self.time = 0.0
        self.step = 0
        self._written = False  # whether the frame at the current time was handed to writers

    def state(self) -> dict:
        """Everything needed to continue this run exactly (for checkpoints); call it between frames.

        Returns a dict with ``positions`` (copy, units of a_p), ``time`` (units of mu a_p / k_n),
        ``step`` and ``integrator`` (:meth:`Integrator.state`).
        """
        return {"positions": self.positions.copy(), "time": self.time, "step": self.step, "integrator": self.integrator.state()}

    def restore(self, state: dict) -> None:
        """Continue from a :meth:`state` taken at a frame: the next :meth:`run` goes on bit for bit.

        The velocities at the restored positions are evaluated once, as the frame written there did in
        the original run, so the integrator's cache and counters match those of an uninterrupted run.
        """
        self.positions = np.array(state["positions"], dtype=np.float64)
        self.time = float(state["time"])
        self.step = int(state["step"])
        self.integrator.velocities(self.positions, self.time)
        self.integrator.restore(state["integrator"])
        self.integrator.reset_peak()
        self._written = True  # the run it continues wrote this frame (also at t = 0)

    def frame(self) -> Frame:
        """The current state as a frame (evaluates the exact velocities)."""
        v = self.integrator.velocities(self.positions, self.time)
        return Frame(self.step, self.time, self.positions.copy(), v.copy(), self.integrator.max_overlap)

    def run(self, t_end: float, frame_interval: float, writers: Iterable[Writer] = (), progress: Callable[[float], None] | None = None) -> None:
        """Advance to the last multiple of ``frame_interval`` not after ``t_end`` (dimensionless), handing
        a frame to every writer at each multiple (and at the start, unless that frame was written: by an
        earlier :meth:`run`, or by the run a :meth:`restore` continues).  A continued run must sit on
        the grid of ``frame_interval``.

        Parameters
        ----------
        t_end, frame_interval : float
            In units of mu a_p / k_n.
        writers : iterable of callables
            Each receives every :class:`Frame`.
        progress : callable, optional
            Called with the current time after each frame.
        """
        if not (frame_interval > 0 and math.isfinite(frame_interval)):
            raise ValueError(f"frame interval must be positive, got {frame_interval!r}")
        first = round(self.time / frame_interval)
        if not on_frame_grid(self.time, frame_interval):
            raise ValueError(
                f"the run is at t = {self.time:.6g}, not on the frame grid of interval {frame_interval:.6g}; "
                "continue it with the frame interval it was started with"
            )
        writers = list(writers)
        n_frames = frame_count(t_end, frame_interval)  # the last frame is at or before t_end
        if not self._written:
            self._emit(writers)
        for k in range(first + 1, n_frames + 1):
            steps = self.integrator.n_steps
            self.positions = self.integrator.advance(self.positions, self.time, frame_interval)
            self.step += self.integrator.n_steps - steps
            self.time = k * frame_interval  # exact, free of accumulated rounding
            self._emit(writers)
            if progress is not None:
                progress(self.time)

    def _emit(self, writers: list[Writer]) -> None:
        frame = self.frame()
        for w in writers:
            w(frame)
        self.integrator.reset_peak()
        self._written = True


def simulate(
    config: Configuration,
    params: PhysicalParams,
    t_end: float,
    frame_interval: float,
    method: Method | None = None,
    forces: Sequence[Force] = (),
    *,
    progress: bool = False,
) -> Trajectory:
    """Run ``config`` to ``t_end`` and return its frames.

    Parameters
    ----------
    config : Configuration
        Initial state, e.g. from :func:`powdercloud.setups.circle`.
    params : PhysicalParams
        Physical parameters in SI.
    t_end : float
        Simulated time [s].
    frame_interval : float
        Time between frames [s].
    method : Method, optional
        Kernel, back end, integrator, options and step (``dt_s`` [s]); default
        :class:`~powdercloud.method.Method`.
    forces : sequence of Force, optional
        External forces in SI (:mod:`powdercloud.external`), e.g.
        ``[Force(cylinder, {"centre_mm": [60, 0], "radius_mm": 15})]``.
    progress : bool
        Show a progress bar (on a terminal; log lines elsewhere) with the time left.

    Returns
    -------
    Trajectory
        Frames at 0, frame_interval, ... up to t_end; read them in SI through its properties.
    """
    unit = params.time_unit
    sim = Simulation(config, params, method, forces)
    described = tuple({"function": f.path, "params": dict(f.params)} for f in sim.forces)
    traj = Trajectory(config, params, method=sim.method, forces=described)
    writers: list[Writer] = [traj]
    if progress:
        bar = RunProgress(t_end * 1e3).start(0.0, 0)
        writers.append(lambda frame: bar.update(frame.time * unit * 1e3, frame.step))
    try:
        sim.run(t_end / unit, frame_interval / unit, writers=writers)
    finally:
        if progress:
            bar.stop()
    return traj
