"""The paper's measurements of one run, in SI: what a researcher calls on a run from Python.

Each function takes a run (a :class:`~powdercloud.simulation.Trajectory`, a
:class:`~powdercloud.runs.Run` or a run folder) and returns a frozen result in SI: positions and
sizes in m, times in s, speeds in m/s, angles in degrees.  Each result has ``reduced()``, the same
result in the flow's own units, the ones the paper's figures use: lengths over a_p, speeds over v_s
(Eq. 5) and times over a_p / v_s.  The measurements are those of ``powdercloud analyze`` (the
pure functions of :mod:`.front`, :mod:`.heads` and :mod:`.angle`, in units of a_p), read as the
given :class:`~.readings.Readings` say, so that both give the same numbers.  A run folder is read
at every call: to measure many frames, read it once (:func:`powdercloud.runs.read_run`) and pass
the trajectory.

=============================  ==========================================  ======================
function                       measures                                    plane
=============================  ==========================================  ======================
:func:`front_of`               x_f and v_f at every frame                  all slope planes
:func:`heads_of`               the heads of Eq. 6, their w_h and l_h       "xy"
:func:`frontal_angle_of`       φ_f and its chain (Fig. 10)                 "xz"
:func:`thickness_of`           head and tail thickness and their ratio     "xz"
=============================  ==========================================  ======================
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple, TypeVar, Union

import numpy as np
from numpy.typing import NDArray

from . import angle as angle_mod
from . import heads
from .headshape import Targets
from .readings import DEFAULT, Readings
from .runs import forefronts, load_trajectory
from .series import front_series, head_size

__all__ = ["Measured", "Front", "Head", "Heads", "Angle", "Thickness", "front_of", "heads_of", "frontal_angle_of", "thickness_of"]

if TYPE_CHECKING:
    from ..runs import Run
    from ..simulation import Trajectory

M = TypeVar("M", bound="Measured")


@dataclass(frozen=True)
class Measured:
    """What every result holds: the units that :meth:`Measured.reduced` divides by.

    Attributes
    ----------
    a_p : float
        The unit of length of the reduced form, the mean particle radius [m] (1 once reduced).
    v_s : float
        The unit of speed of the reduced form, the Stokes speed along the slope, Eq. (5) [m s^-1]
        (1 once reduced).
    """

    a_p: float
    v_s: float

    LENGTHS: ClassVar[tuple[str, ...]] = ()
    """The fields that are lengths."""
    TIMES: ClassVar[tuple[str, ...]] = ()
    """The fields that are times."""
    SPEEDS: ClassVar[tuple[str, ...]] = ()
    """The fields that are speeds."""

    def reduced(self: M) -> M:
        """The same result in the flow's units: lengths over a_p, times over a_p / v_s, speeds over
        v_s (``a_p`` and ``v_s`` then 1); angles, counts and ratios unchanged."""
        scale = {**{f: self.a_p for f in self.LENGTHS}, **{f: self.a_p / self.v_s for f in self.TIMES}, **{f: self.v_s for f in self.SPEEDS}}
        return dataclasses.replace(self, a_p=1.0, v_s=1.0, **{f: _divide(getattr(self, f), s) for f, s in scale.items()})


def _divide(value: Any, scale: float) -> Any:
    return np.asarray(value) / scale if isinstance(value, np.ndarray) else value / scale


@dataclass(frozen=True)
class Front(Measured):
    """The front at every frame.

    Attributes
    ----------
    times : ndarray, shape (F,)
        Frame times [s].
    x : ndarray, shape (F,)
        Front position x_f [m] (the forefront particle's centre; in the cross-section that of the
        first layer, unless the readings take the whole flow's).
    speed : ndarray, shape (F,)
        Front speed v_f [m s^-1], the centred difference over the readings' window.
    """

    times: NDArray[np.float64]
    x: NDArray[np.float64]
    speed: NDArray[np.float64]

    LENGTHS: ClassVar[tuple[str, ...]] = ("x",)
    TIMES: ClassVar[tuple[str, ...]] = ("times",)
    SPEEDS: ClassVar[tuple[str, ...]] = ("speed",)

    @property
    def speed_over_v_s(self) -> NDArray[np.float64]:
        """v_f / v_s, the paper's normalised front speed (Fig. 7)."""
        return self.speed / self.v_s


@dataclass(frozen=True)
class Head:
    """One head (Fig. 8c).

    Attributes
    ----------
    particles : ndarray of int
        Its particles (indices into the run's particles).
    w_h, l_h : float
        Width and layer thickness [m], between the target particles' centres or to their edges
        as the readings say.
    targets : Targets
        The four target particles: ``"left"``, ``"right"``, ``"outer"``, ``"inner"`` (indices).
    """

    particles: NDArray[np.int64]
    w_h: float
    l_h: float
    targets: Targets

    @property
    def aspect(self) -> float:
        """w_h / l_h (NaN if l_h is 0)."""
        return self.w_h / self.l_h if self.l_h > 0 else float("nan")


@dataclass(frozen=True)
class Heads(Measured):
    """The heads of one frame, largest first.

    Attributes
    ----------
    time : float
        The frame's time [s].
    heads : tuple of Head
        Sizes in m (in a_p once reduced).
    n_head_particles : int
        Particles in any head.
    """

    time: float
    heads: tuple[Head, ...]
    n_head_particles: int

    TIMES: ClassVar[tuple[str, ...]] = ("time",)

    @property
    def count(self) -> int:
        """The number of heads."""
        return len(self.heads)

    def reduced(self) -> Heads:
        scaled = tuple(dataclasses.replace(h, w_h=h.w_h / self.a_p, l_h=h.l_h / self.a_p) for h in self.heads)
        return dataclasses.replace(super().reduced(), heads=scaled)


@dataclass(frozen=True)
class Angle(Measured):
    """The frontal angle of one frame (Fig. 10).

    Attributes
    ----------
    time : float
        The frame's time [s].
    phi_f : float
        The frontal angle [degrees]; NaN where the chain is a single particle.
    chain : ndarray of int
        The surface chain, the forefront particle first.
    centre : ndarray, shape (2,)
        A point of the fitted line, (x, z) [m].
    direction : ndarray, shape (2,)
        Its upward unit direction.
    """

    time: float
    phi_f: float
    chain: NDArray[np.int64]
    centre: NDArray[np.float64]
    direction: NDArray[np.float64]

    LENGTHS: ClassVar[tuple[str, ...]] = ("centre",)
    TIMES: ClassVar[tuple[str, ...]] = ("time",)


@dataclass(frozen=True)
class Thickness(Measured):
    """Head and tail thickness of the flow in the cross-section at one frame.

    Attributes
    ----------
    time : float
        The frame's time [s].
    head, tail : float
        The largest top height over the front half of the flow, the median top height over its
        rear half [m].
    """

    time: float
    head: float
    tail: float

    LENGTHS: ClassVar[tuple[str, ...]] = ("head", "tail")
    TIMES: ClassVar[tuple[str, ...]] = ("time",)

    @property
    def ratio(self) -> float:
        """head / tail."""
        return self.head / self.tail if self.tail > 0 else float("nan")


# ----------------------------------------------------------------------------- the measurements

Runlike = Union["Trajectory", "Run", str, "os.PathLike[str]"]
"""What the measurements take: a :class:`~powdercloud.simulation.Trajectory`, a
:class:`~powdercloud.runs.Run` or a run folder."""


def _trajectory(run: Runlike) -> Trajectory:
    if hasattr(run, "trajectory") and callable(run.trajectory):  # a Run
        traj = run.trajectory()
    elif hasattr(run, "frames") or isinstance(run, (str, os.PathLike)):
        traj, _ = load_trajectory(run)
    else:
        raise TypeError(f"expected a Trajectory, a Run or a run folder, got {type(run).__name__}")
    if not traj.frames:
        raise ValueError("the run has no frames yet")
    return traj


def _frame(run: Runlike, frame: int, plane: str) -> tuple[Trajectory, float, NDArray[np.float64], _Units]:
    """The run's trajectory, the time [s] and positions [a_p] of one of its frames (negative from
    the end), checked against the plane the measurement is made in, and its units."""
    traj = _trajectory(run)
    if traj.config.plane != plane:
        raise ValueError(f"this measurement is made in plane {plane!r}; the run is in plane {traj.config.plane!r}")
    n = len(traj.frames)
    if not -n <= frame < n:
        raise IndexError(f"frame {frame} is out of range: the run has {n} frames (0 .. {n - 1}, or -1 for the last)")
    f = traj.frames[frame % n]
    return traj, float(f.time * traj.params.time_unit), np.asarray(f.positions, dtype=np.float64), _units(traj)


class _Units(NamedTuple):
    a_p: float
    v_s: float


def _units(traj) -> _Units:
    """The run's a_p [m] and v_s [m/s] (the results' ``a_p`` and ``v_s``)."""
    return _Units(float(traj.params.a_p), float(traj.params.v_s))


def front_of(run: Runlike, *, readings: Readings = DEFAULT) -> Front:
    """The front position and speed at every frame of a run, in SI.

    Parameters
    ----------
    run : Trajectory, Run or path
        The run.
    readings : Readings
        How the open points are read (the forefront, the differencing window); the defaults of
        ``powdercloud analyze``.

    Returns
    -------
    Front
        ``times`` [s], ``x`` [m], ``speed`` [m/s]; ``speed_over_v_s``; ``reduced()`` in a_p and v_s.
    """
    traj = _trajectory(run)
    units = _units(traj)
    times = np.asarray(traj.times, dtype=np.float64)
    positions = [np.asarray(f.positions, dtype=np.float64) for f in traj.frames]
    x = forefronts(positions, np.asarray(traj.config.radii, dtype=np.float64), traj.config.plane, readings) * units.a_p
    speed = front_series(times, x, 1.0, readings)  # over a unit speed of 1 m/s: v_f [m/s]
    return Front(times=times, x=x, speed=speed, **units._asdict())


def heads_of(run: Runlike, frame: int = -1, *, readings: Readings = DEFAULT) -> Heads:
    """The heads of one frame (Eq. 6) and their sizes (Fig. 8c), in SI; plane "xy" only.

    Parameters
    ----------
    run : Trajectory, Run or path
        The run.
    frame : int
        The frame (default the last; negative from the end).
    readings : Readings
        The aggregation parts, the smallest head and whether sizes run between centres or to edges.

    Returns
    -------
    Heads
        ``heads`` largest first, ``w_h`` and ``l_h`` [m]; ``reduced()`` in a_p.
    """
    traj, time, pos, units = _frame(run, frame, "xy")
    radii = np.asarray(traj.config.radii, dtype=np.float64)
    det = heads.find_heads(pos, min_size=readings.min_head, aggregation=readings.aggregation)
    found = []
    for members, shape in zip(det.heads, heads.measure_heads(pos, det)):
        w, l_ = head_size(shape, radii, readings)
        found.append(Head(np.asarray(members, dtype=np.int64), w * units.a_p, l_ * units.a_p, shape.targets))
    found.sort(key=lambda h: -len(h.particles))
    return Heads(time=time, heads=tuple(found), n_head_particles=int(det.n_head_particles), **units._asdict())


def frontal_angle_of(run: Runlike, frame: int = -1, *, readings: Readings = DEFAULT) -> Angle:
    """The frontal angle φ_f of one frame (Fig. 10), in SI; plane "xz" only.

    Parameters
    ----------
    run : Trajectory, Run or path
        The run.
    frame : int
        The frame (default the last; negative from the end).
    readings : Readings
        The chain's next particle (outermost or nearest).

    Returns
    -------
    Angle
        ``phi_f`` [deg], the chain, the fitted line's point [m] and direction.
    """
    _, time, pos, units = _frame(run, frame, "xz")
    fa = angle_mod.frontal_angle(pos, pick=readings.chain)
    return Angle(
        time=time,
        phi_f=float(fa.phi_f),
        chain=np.asarray(fa.chain, dtype=np.int64),
        centre=np.asarray(fa.centre, dtype=np.float64) * units.a_p,
        direction=np.asarray(fa.direction),
        **units._asdict(),
    )


def thickness_of(run: Runlike, frame: int = -1) -> Thickness:
    """The head and tail thickness of the flow at one frame and their ratio, in SI; plane "xz" only.

    Parameters
    ----------
    run : Trajectory, Run or path
        The run.
    frame : int
        The frame (default the last; negative from the end).

    Returns
    -------
    Thickness
        ``head``, ``tail`` [m] and ``ratio``.
    """
    traj, time, pos, units = _frame(run, frame, "xz")
    th = angle_mod.thickness_ratio(pos, np.asarray(traj.config.radii, dtype=np.float64))
    return Thickness(time=time, head=th.head * units.a_p, tail=th.tail * units.a_p, **units._asdict())
