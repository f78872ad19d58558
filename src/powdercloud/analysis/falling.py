"""The analysis of a falling cloud in unbounded fluid (plane "free", set-up ``sphere``): its fall,
the particles it leaks, its shape, the torus and the breakup.

Pure functions on arrays: positions (N, 3) in units of a_p, z upwards (gravity along -z), R0 the
initial cloud radius [a_p].  The rules (docs/model.md, "The falling cloud"):

* **The cloud and its clusters** (a density-based clustering, as DBSCAN): the linking length is
  ``ε = LINK_SPACINGS d0`` with ``d0 = R0 N^(-1/3)`` the mean spacing of the initial cloud; a
  particle with at least :data:`CORE_NEIGHBOURS` others within ε is a core particle (a uniform
  initial cloud gives each about 8; a sparse tail far fewer); clusters are the connected groups of
  core particles linked within ε, each with the non-core particles within ε of one of its members.
  A cluster holding at least :data:`MAJOR_FRACTION` of the N particles is a *major* cluster; the
  cloud is the union of the major clusters, and every other particle has **leaked** (the tail and
  stray particles).
* **Fall**: the cloud's centroid's descent since t = 0 [R0], and its speed [v_s] by central
  differences of the centroid's height between frames; the *initial speed* is its mean over the
  first :data:`INITIAL_FALL` R0 (the cloud slows as it leaks).
* **Shape** of the largest cluster: the aspect ratio, horizontal rms extent per axis over vertical
  rms extent (1 for a ball, > 1 when it flattens), and the **axis fraction**: the share of its
  particles within ``AXIS_RADIUS R_eq`` of the vertical axis through its centroid, over the share a
  uniform ball would put there, ``1 - (1 - AXIS_RADIUS^2)^(3/2)``, with ``R_eq = sqrt(5 <ρ^2> / 2)``
  the horizontal radius of the uniform ball of the same horizontal spread.  It is 1 for a uniform
  ball (or any ellipsoid flattened along z) and falls to 0 when the axis empties: the torus.
* **Events**, each the first sample from which its condition holds at :data:`PERSIST` consecutive
  samples (one noisy sample decides nothing): the **torus** when the axis fraction is below
  :data:`TORUS_AXIS_FRACTION`; the **breakup** when there are two or more major clusters.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from .heads import group_components
from .record import Record

__all__ = [
    "ClusterRule",
    "DEFAULT_RULE",
    "LINK_SPACINGS",
    "CORE_NEIGHBOURS",
    "MAJOR_FRACTION",
    "AXIS_RADIUS",
    "TORUS_AXIS_FRACTION",
    "PERSIST",
    "initial_radius",
    "clusters",
    "major_clusters",
    "CloudShape",
    "INITIAL_FALL",
    "initial_speed",
    "cloud_shape",
    "falling_series",
    "FallingEvents",
    "FallingSeries",
    "falling_events",
]

LINK_SPACINGS = 2.0
"""Linking length of the clustering in mean spacings d0 of the initial cloud."""
CORE_NEIGHBOURS = 3
"""Neighbours within the linking length that make a core particle (of about 8 in the initial cloud)."""
MAJOR_FRACTION = 0.1
"""Smallest share of the N particles in a major cluster (a part of the cloud, not of its tail)."""
AXIS_RADIUS = 0.3
"""Radius of the axis cylinder of the axis fraction, in units of the equivalent horizontal radius R_eq."""
TORUS_AXIS_FRACTION = 0.5
"""Axis fraction below which the cloud is a torus."""
PERSIST = 3
"""Consecutive samples over which an event's condition must hold."""
INITIAL_FALL = 5.0
"""The fall [R0] over which the initial speed is taken (before the cloud has leaked much)."""

_BALL_AXIS_SHARE = 1.0 - (1.0 - AXIS_RADIUS**2) ** 1.5


@dataclass(frozen=True)
class ClusterRule:
    """The clustering's two thresholds (defaults :data:`LINK_SPACINGS` and :data:`MAJOR_FRACTION`).

    Attributes
    ----------
    link_spacings : float
        Linking length in mean spacings d0 = R0 N^(-1/3) of the initial cloud.
    major_fraction : float
        Smallest share of the N particles in a major cluster, in (0, 1].
    """

    link_spacings: float = LINK_SPACINGS
    major_fraction: float = MAJOR_FRACTION

    def __post_init__(self) -> None:
        if not (math.isfinite(self.link_spacings) and self.link_spacings > 0):
            raise ValueError(f"the linking length must be a positive number of spacings, got {self.link_spacings!r}")
        if not 0 < self.major_fraction <= 1:
            raise ValueError(f"a major cluster's share of N must lie in (0, 1], got {self.major_fraction!r}")


DEFAULT_RULE = ClusterRule()


def _points(positions: ArrayLike) -> NDArray[np.float64]:
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"a falling cloud needs positions of shape (N, 3), got {pos.shape}")
    return pos


def initial_radius(positions: ArrayLike) -> float:
    """R0 of a cloud whose set-up does not say [a_p]: the radius of the uniform ball of the same
    spread, ``sqrt(5 <|r - c|^2> / 3)`` about the centroid c."""
    pos = _points(positions)
    return math.sqrt(5.0 / 3.0 * float(np.mean(np.sum((pos - pos.mean(axis=0)) ** 2, axis=1))))


def clusters(positions: ArrayLike, radius0: float, rule: ClusterRule = DEFAULT_RULE) -> NDArray[np.int64]:
    """The cluster of each particle (0 the largest, 1 the next, ...; -1 for none), by the module's rule.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Centres [a_p].
    radius0 : float
        The initial cloud radius R0 [a_p], which sets the linking length.
    rule : ClusterRule
        The linking length in mean spacings (its ``link_spacings``).
    """
    pos = _points(positions)
    n = len(pos)
    if not radius0 > 0:
        raise ValueError(f"the initial cloud radius must be positive [a_p], got {radius0!r}")
    eps = rule.link_spacings * radius0 * n ** (-1.0 / 3.0)
    tree = cKDTree(pos)
    pairs = tree.query_pairs(eps, output_type="ndarray")
    degree = np.bincount(pairs.ravel(), minlength=n)
    core = degree >= CORE_NEIGHBOURS
    label = group_components(core, pairs)
    # border particles: the cluster of a core particle within eps
    for a, b in ((0, 1), (1, 0)):
        border = (label[pairs[:, a]] < 0) & core[pairs[:, b]]
        label[pairs[border, a]] = label[pairs[border, b]]
    if label.max() < 0:
        return label
    sizes = np.bincount(label[label >= 0])
    rank = np.empty_like(sizes)
    rank[np.argsort(-sizes, kind="stable")] = np.arange(len(sizes))
    return np.where(label >= 0, rank[np.maximum(label, 0)], -1)


def major_clusters(positions: ArrayLike, radius0: float, rule: ClusterRule = DEFAULT_RULE) -> tuple[NDArray[np.int64], int]:
    """The major cluster of each particle (0 the largest, ...; -1 for a leaked particle) and how
    many major clusters there are: :func:`clusters` keeping those of at least ``rule.major_fraction``
    of the particles (default :data:`MAJOR_FRACTION`; the ranks put them first)."""
    label = clusters(positions, radius0, rule)
    sizes = np.bincount(label[label >= 0]) if (label >= 0).any() else np.zeros(0, dtype=np.int64)
    count = int(np.sum(sizes >= rule.major_fraction * len(label)))
    return np.where(label < count, label, -1), count


@dataclass(frozen=True)
class CloudShape:
    """The cloud at one instant (lengths in a_p).

    Attributes
    ----------
    centre : ndarray, shape (3,)
        Centroid of the cloud (the major clusters).
    leaked : float
        Share of the particles outside the major clusters.
    major : tuple of int
        Particles of each major cluster, largest first; its length is the number of clouds.
    aspect : float
        Horizontal over vertical rms extent of the largest cluster.
    axis_fraction : float
        Its share of particles near the vertical axis over a uniform ball's (1: a ball, 0: a torus).
    """

    centre: NDArray[np.float64]
    leaked: float
    major: tuple[int, ...]
    aspect: float
    axis_fraction: float


def cloud_shape(positions: ArrayLike, radius0: float, rule: ClusterRule = DEFAULT_RULE) -> CloudShape:
    """Measure the cloud at one instant by the module's rules.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Centres [a_p], z upwards.
    radius0 : float
        The initial cloud radius R0 [a_p].
    rule : ClusterRule
        The clustering's thresholds.
    """
    pos = _points(positions)
    n = len(pos)
    label, count = major_clusters(pos, radius0, rule)
    if not count:
        return CloudShape(pos.mean(axis=0), 1.0, (), math.nan, math.nan)
    major = tuple(int(s) for s in np.bincount(label[label >= 0], minlength=count))
    cloud = pos[label >= 0]
    main = pos[label == 0]
    c = main.mean(axis=0)
    rho2 = np.sum((main[:, :2] - c[:2]) ** 2, axis=1)
    dz2 = (main[:, 2] - c[2]) ** 2
    aspect = math.sqrt(rho2.mean() / 2.0) / math.sqrt(dz2.mean()) if dz2.mean() > 0 else math.nan
    r_eq = math.sqrt(2.5 * rho2.mean())
    share = float(np.mean(rho2 < (AXIS_RADIUS * r_eq) ** 2))
    return CloudShape(cloud.mean(axis=0), 1.0 - len(cloud) / n, major, aspect, share / _BALL_AXIS_SHARE)


@dataclass(frozen=True)
class FallingEvents(Record):
    """When the torus formed and the cloud broke up (NaN: not within the run).

    Attributes
    ----------
    torus_time, breakup_time : float
        In the units of the series' times.
    torus_fall, breakup_fall : float
        The fall distance then [R0].
    """

    torus_time: float
    torus_fall: float
    breakup_time: float
    breakup_fall: float


@dataclass(frozen=True)
class FallingSeries(Record):
    """A falling cloud measured at every frame, and its events.

    Attributes
    ----------
    times : ndarray
        [s] (or the unit given)
    fall : ndarray
        The descent of the major clusters' centroid since the first frame [R0]; NaN where no major
        cluster is left (the cloud has dispersed).
    speed : ndarray
        Its rate (central differences inside, one-sided at the ends), in the speed unit given.
    leaked, clouds, aspect, axis_fraction : ndarray
        The share leaked, the number of major clusters, their aspect ratio and axis fraction.
    radius0 : float
        The initial radius R0 [a_p].
    events : FallingEvents
    """

    times: NDArray[np.float64]
    fall: NDArray[np.float64]
    speed: NDArray[np.float64]
    leaked: NDArray[np.float64]
    clouds: NDArray[np.float64]
    aspect: NDArray[np.float64]
    axis_fraction: NDArray[np.float64]
    radius0: float
    events: FallingEvents


def falling_series(times: ArrayLike, positions: Sequence[ArrayLike], radius0: float, v_s: float, rule: ClusterRule = DEFAULT_RULE) -> FallingSeries:
    """The cloud's measurements at every frame.

    Parameters
    ----------
    times : array_like, shape (F,)
        Frame times, in the units ``v_s`` is given in (a_p per that unit).
    positions : array_like, shape (F, N, 3)
        Centres at each frame [a_p].
    radius0 : float
        The initial cloud radius R0 [a_p].
    v_s : float
        The Stokes speed of a particle of radius a_p, in a_p per unit of ``times``.
    rule : ClusterRule
        The clustering's thresholds (default the module's).

    Returns
    -------
    dict
        ``times``; ``fall`` [R0] (the descent of the major clusters' centroid since the first
        frame), ``speed`` [v_s] (its rate, central differences inside, one-sided at the ends),
        ``leaked`` (share), ``clouds`` (number of major clusters), ``aspect`` and
        ``axis_fraction``.  Where no major cluster is left (the cloud has dispersed) there is no
        cloud to follow: ``fall`` and ``speed`` are NaN there, with ``aspect`` and ``axis_fraction``.
    """
    t = np.asarray(times, dtype=np.float64)
    shapes = [cloud_shape(p, radius0, rule) for p in positions]
    z = np.array([s.centre[2] if s.major else np.nan for s in shapes])
    fall = (z[0] - z) / radius0
    speed = -np.gradient(z, t) / v_s if len(t) > 1 else np.full(len(t), np.nan)
    clouds = np.array([len(s.major) for s in shapes], dtype=np.float64)
    axis = np.array([s.axis_fraction for s in shapes])
    leaked, aspect = np.array([s.leaked for s in shapes]), np.array([s.aspect for s in shapes])
    return FallingSeries(t, fall, speed, leaked, clouds, aspect, axis, float(radius0), _events(t, fall, axis, clouds))


def initial_speed(series: FallingSeries, distance: float = INITIAL_FALL) -> float:
    """The mean speed of a :func:`falling_series` over the frames within ``distance`` R0 of the start
    (at least the first two), in the series' speed unit."""
    fall, speed = series.fall, series.speed
    take = fall <= distance
    take[:2] = True
    return float(np.nanmean(speed[take]))


def _first_persistent(condition: NDArray[np.bool_]) -> int | None:
    run = 0
    for k, c in enumerate(condition):
        run = run + 1 if c else 0
        if run >= PERSIST:
            return k - PERSIST + 1
    return None


def _events(t: NDArray[np.float64], fall: NDArray[np.float64], axis_fraction: NDArray[np.float64], clouds: NDArray[np.float64]) -> FallingEvents:
    out: list[float] = []
    for condition in (axis_fraction < TORUS_AXIS_FRACTION, clouds >= 2):
        k = _first_persistent(condition)
        out += [math.nan, math.nan] if k is None else [float(t[k]), float(fall[k])]
    return FallingEvents(*out)


def falling_events(series: FallingSeries) -> FallingEvents:
    """The torus and the breakup of a :func:`falling_series`, by the module's rules."""
    return _events(series.times, series.fall, series.axis_fraction, series.clouds)
