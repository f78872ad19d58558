"""Rigid spheres near a no-slip wall resolved into many blobs: a reference for the wall kernels' pair terms.

Each sphere is a rigid shell of ``N_b`` blobs at the vertices of a subdivided icosahedron (12, 42,
162, 642 blobs at levels 0-3), as in the rigid multiblob method (Usabiaga et al., J. Chem. Phys. 139,
2013; Balboa Usabiaga et al., CAMCoS 11, 217, 2016: RigidMultiblobsWall).  The blobs interact
through the free-space RPY tensor of their radius (:func:`~powdercloud.mobility.reference.pair_coefficients`,
the NumPy transcription) plus Blake's image system of a point force above the wall (Blake, Proc.
Camb. Phil. Soc. 70, 303, 1971), written here in closed form and checked against
:func:`~powdercloud.validation.references.blake` (central differences); no line of the wall
kernels (:mod:`powdercloud.mobility.wall`) is used.  A body's velocity and rotation follow from
the rigid-body constraint on its blobs: the grand mobility of the bodies is ``(Kᵀ M⁻¹ K)⁻¹`` with
``M`` the blobs' mobility and ``K`` the map from a body's (U, Ω) to its blobs' velocities.

The blobs' image is that of point forces: it leaves out the finite size of a blob near the wall,
a relative error of order (a_b / h_b)² for a blob of radius a_b at height h_b, which vanishes as the
resolution grows at a fixed geometry (the blobs shrink).  Each resolution is calibrated so that the
shell's mobility in free space is that of a sphere of radius 1 (its hydrodynamic radius), and the
results of three resolutions are extrapolated in the blob spacing (:func:`extrapolate`).  Known
limits: near contact with the wall or between the spheres (gaps below about a_b) the resolutions
cannot resolve the lubrication layer; the module's rows stop at gaps of 0.5 a.

Lengths in units of the sphere's radius a; the blobs' mobilities with viscosity 1, the spheres'
over the free mobility 1 / (6π μ a).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize

from ..mobility.reference import pair_coefficients

__all__ = ["icosphere", "blake_image", "blob_mobility", "grand_mobility", "sphere_mobilities", "extrapolate", "LEVELS"]

LEVELS = (1, 2, 3)
"""The resolutions extrapolated (42, 162 and 642 blobs a sphere)."""


@cache
def icosphere(level: int) -> NDArray[np.float64]:
    """The unit vectors of an icosahedron subdivided ``level`` times (10·4^level + 2 of them)."""
    t = (1 + math.sqrt(5)) / 2
    v = [
        (-1, t, 0),
        (1, t, 0),
        (-1, -t, 0),
        (1, -t, 0),
        (0, -1, t),
        (0, 1, t),
        (0, -1, -t),
        (0, 1, -t),
        (t, 0, -1),
        (t, 0, 1),
        (-t, 0, -1),
        (-t, 0, 1),
    ]
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    points = [np.array(p, dtype=np.float64) / np.linalg.norm(p) for p in v]
    for _ in range(level):
        middle: dict[tuple[int, int], int] = {}
        new = []
        for a, b, c in faces:
            ab, bc, ca = (_midpoint(points, middle, u, w) for u, w in ((a, b), (b, c), (c, a)))
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(points)


def _midpoint(points: list[NDArray[np.float64]], middle: dict[tuple[int, int], int], a: int, b: int) -> int:
    """The index of the unit vector halfway between points ``a`` and ``b``, added once per edge."""
    key = (min(a, b), max(a, b))
    if key not in middle:
        p = points[a] + points[b]
        points.append(p / np.linalg.norm(p))
        middle[key] = len(points) - 1
    return middle[key]


def blake_image(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """The wall's part of Blake's Green's function: the velocity at points ``x`` (n, 3) per unit point
    force at ``y`` (m, 3), both above the wall z = 0, less the free Stokeslet; shape (n, 3, m, 3),
    viscosity 1.  In closed form: ``−S(R) + 2h D(R) diag(1, 1, −1)`` with ``R = x − ȳ`` (ȳ the
    image point), ``h`` the source's height and ``D_ik = ∂φ_i/∂R_k``,
    ``φ_i = h R_i / R³ − δ_i3 / R − R_i R_3 / R³``."""
    h = y[None, :, 2]
    big = x[:, None, :] - y[None, :, :] * np.array([1.0, 1.0, -1.0])  # (n, m, 3)
    r2 = np.einsum("nmk,nmk->nm", big, big)
    r = np.sqrt(r2)
    inv3, inv5 = 1 / (r2 * r), 1 / (r2 * r2 * r)
    eye = np.eye(3)
    rr = big[..., :, None] * big[..., None, :]  # R_i R_k
    stokeslet = eye / r[..., None, None] + rr * inv3[..., None, None]
    z = big[..., 2]
    d = h[..., None, None] * (eye * inv3[..., None, None] - 3 * rr * inv5[..., None, None])
    d = d + eye[2][None, None, :, None] * big[..., None, :] * inv3[..., None, None]  # δ_i3 R_k / R³
    d = d - (eye * z[..., None, None] + big[..., :, None] * eye[2][None, None, None, :]) * inv3[..., None, None]
    d = d + 3 * rr * (z * inv5)[..., None, None]
    image = (-stokeslet + 2 * h[..., None, None] * d * np.array([1.0, 1.0, -1.0])) / (8 * math.pi)
    return image.transpose(0, 2, 1, 3)


def blob_mobility(blobs: NDArray[np.float64], radius: float, wall: bool = True) -> NDArray[np.float64]:
    """The (3n, 3n) mobility of blobs of one radius (free-space RPY, plus Blake's image with ``wall``)."""
    n = len(blobs)
    d = blobs[:, None, :] - blobs[None, :, :]
    r = np.sqrt(np.einsum("nmk,nmk->nm", d, d))
    np.fill_diagonal(r, 1.0)
    a, b = pair_coefficients(r, np.full_like(r, radius), np.full_like(r, radius), "rpy")
    pairs = a[..., None, None] * np.eye(3) + b[..., None, None] * d[..., :, None] * d[..., None, :]  # (n, m, 3, 3)
    m = pairs.transpose(0, 2, 1, 3).copy()
    idx = np.arange(n)
    m[idx, :, idx, :] = np.eye(3) / (6 * math.pi * radius)
    if wall:
        m = m + blake_image(blobs, blobs)
    return m.reshape(3 * n, 3 * n)


@cache
def _calibration(level: int) -> tuple[float, float]:
    """(shell radius, blob radius) of a sphere of hydrodynamic radius 1 at ``level``: the blobs' radius
    half the smallest spacing of the vertices, the shell scaled so that its free-space mobility is 1/(6π)."""
    unit = icosphere(level)
    d = np.linalg.norm(unit[:, None] - unit[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    blob = 0.5 * float(d.min())
    free = grand_mobility(np.zeros((1, 3)), level, (1.0, blob), wall=False)
    scale = float(np.mean(np.diag(free)[:3]))  # the unit shell's mobility over 1/(6π): 1 / its hydrodynamic radius
    return scale, blob * scale


def grand_mobility(centres: NDArray[np.float64], level: int, geometry: tuple[float, float] | None = None, wall: bool = True) -> NDArray[np.float64]:
    """The (6B, 6B) grand mobility of B rigid spheres at ``centres`` (B, 3), over the free mobility
    1/(6π): rows (U, Ω) and columns (F, T) of each body in turn.  ``geometry`` is (shell radius, blob
    radius); default: the calibration of ``level`` to a hydrodynamic radius 1."""
    shell, blob = geometry if geometry is not None else _calibration(level)
    unit = icosphere(level) * shell
    nb = len(unit)
    blobs = np.concatenate([c + unit for c in centres])
    if wall and blobs[:, 2].min() <= blob:
        raise ValueError(f"a blob (radius {blob:.3g}) reaches the wall: the spheres are too close to it for level {level}")
    m = blob_mobility(blobs, blob, wall)
    k = np.zeros((3 * len(blobs), 6 * len(centres)))
    for b in range(len(centres)):
        for j in range(nb):
            row = 3 * (b * nb + j)
            k[row : row + 3, 6 * b : 6 * b + 3] = np.eye(3)
            x, y, z = unit[j]
            k[row : row + 3, 6 * b + 3 : 6 * b + 6] = np.array([[0, z, -y], [-z, 0, x], [y, -x, 0]])  # Ω × r
    resistance = k.T @ np.linalg.solve(m, k)
    return np.linalg.inv(resistance) * 6 * math.pi


def sphere_mobilities(centres: NDArray[np.float64], level: int) -> NDArray[np.float64]:
    """The translational blocks (B, 3, B, 3) of :func:`grand_mobility` (spheres free to rotate), over the free mobility."""
    g = grand_mobility(np.asarray(centres, dtype=np.float64), level)
    n = len(centres)
    return g.reshape(n, 2, 3, n, 2, 3)[:, 0, :, :, 0, :]


def spacing(level: int) -> float:
    """The blobs' radius at ``level`` (half their spacing), in units of the sphere's radius."""
    return _calibration(level)[1]


def _order(h: NDArray[np.float64], v: NDArray[np.float64]) -> float:
    """The power p of errors ``c h^p`` that three values ``v`` at blob radii ``h`` follow (2 where they
    do not follow one in [1, 3], e.g. where they do not change monotonically)."""
    ratio = (v[1] - v[0]) / (v[2] - v[1]) if v[2] != v[1] else math.nan
    f = lambda p: (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - ratio  # noqa: E731
    if not (math.isfinite(ratio) and ratio > 0):
        return 2.0
    for end in (1.0, 3.0):
        if abs(f(end)) < 1e-12 * ratio:
            return end
    return float(optimize.brentq(f, 1.0, 3.0, xtol=1e-12)) if f(1.0) * f(3.0) < 0 else 2.0


def extrapolate(values: ArrayLike, levels: tuple[int, ...] = LEVELS) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Richardson extrapolation to zero blob size of results at three ``levels`` (rows; columns are
    quantities): errors as ``c a_b^p`` in the blob radius with p found from the three values (in
    [1, 3]; about 2 for these spheres), and the change from the finest level (an error estimate)."""
    h = np.array([spacing(level) for level in levels])
    v = np.asarray(values, dtype=np.float64).reshape(len(levels), -1)
    limit, change = np.empty(v.shape[1]), np.empty(v.shape[1])
    for k in range(v.shape[1]):
        p = _order(h, v[:, k])
        c = (v[2, k] - v[1, k]) / (h[2] ** p - h[1] ** p)
        limit[k] = v[2, k] - c * h[2] ** p
        change[k] = abs(limit[k] - v[2, k])
    shape = np.shape(values)[1:]
    return limit.reshape(shape), change.reshape(shape)
