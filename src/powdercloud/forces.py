"""Forces of the model in dimensionless units (paper Eqs. 1, 2 and 10-11), and the contacts' Hessian.

Units: lengths in a_p, forces in k_n a_p, so the contact spring has unit stiffness and the
repulsion on i from an overlapping j is ``-delta_ij n_ij`` (Eq. 10) with ``n_ij = (r_j - r_i)/r_ij``.

Coordinates are those of the simulated plane: ``(x, y)`` for the set-ups in the plane of the slope,
``(x, z)`` for the vertical cross-section, ``(x, y, z)`` in 3D.  ``x`` points down the slope and
``z`` away from it; the slope, when present, is the plane ``z = 0`` and is the last coordinate.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from .neighbors import listed_pair
from .state import get_plane

__all__ = ["gravity_direction", "gravity_forces", "spring", "contact_forces", "contact_hessian_product", "in_contact", "max_overlap"]


def gravity_direction(plane: str, theta: float) -> NDArray[np.float64]:
    """Unit direction of buoyant gravity in the coordinates of ``plane`` (Eq. 1); see
    :meth:`powdercloud.state.Plane.gravity_direction`.

    Parameters
    ----------
    plane : {"xy", "xz", "xyz", "free"}
        Simulated coordinates.
    theta : float
        Incline angle [rad].
    """
    return get_plane(plane).gravity_direction(theta)


def gravity_forces(radii: NDArray[np.float64], gamma: float, plane: str, theta: float) -> NDArray[np.float64]:
    """Dimensionless buoyant weight of each particle, gamma * (4/3) pi a_i^3 * direction (Eq. 11).

    Parameters
    ----------
    radii : ndarray, shape (N,)
        Radii in units of a_p.
    gamma : float
        g (rho_p - rho_f) a_p^2 / k_n.
    plane : {"xy", "xz", "xyz", "free"}
        Simulated coordinates.
    theta : float
        Incline angle [rad].

    Returns
    -------
    ndarray, shape (N, D)
        Forces in units of k_n a_p.
    """
    volume = 4.0 / 3.0 * np.pi * np.asarray(radii, dtype=np.float64) ** 3
    return gamma * volume[:, None] * gravity_direction(plane, theta)[None, :]


def spring(r, reach):
    """The linear spring of a pair at centre distance ``r`` whose radii sum to ``reach`` (Eq. 10).

    A plain function of scalars or arrays, written once: the compiled pair loops of the force and of
    its Hessian inline it, and the batched JAX engine (:mod:`powdercloud.batched`) applies it to tiles
    of pairs.

    Parameters
    ----------
    r, reach : float or array
        Centre distance and sum of the radii [a_p]; the pair touches where ``r < reach``.

    Returns
    -------
    delta : float or array
        The overlap ``reach - r`` [a_p].
    ratio : float or array
        ``delta / r``: the force on i is ``-ratio (r_j - r_i)`` [k_n a_p], and ``ratio`` is the
        transverse stiffness of the pair in its Hessian (:func:`contact_hessian_product`).
    """
    delta = reach - r
    return delta, delta / r


_spring = numba.njit(inline="always")(spring)


@numba.njit(inline="always")
def _touching(positions, radii, pairs, p, dim):
    """The pair ``(i, j)`` of row p of ``pairs``, whether it overlaps, and then its distance, overlap
    and ``overlap / distance`` (:func:`spring`).

    The pair loops take the dimension ``dim`` as an argument and are inlined into an entry point that
    passes it as a literal 2 or 3: the loops over coordinates are then unrolled, which makes a pass
    over the pairs 1.5x faster (the same numbers: the same operations in the same order)."""
    i, j, r2 = listed_pair(positions, pairs, p, dim)
    reach = radii[i] + radii[j]
    if not r2 < reach * reach:  # a distance that is not a number does not touch
        return i, j, False, 0.0, 0.0, 0.0
    r = math.sqrt(r2)
    delta, ratio = _spring(r, reach)
    return i, j, True, r, delta, ratio


@numba.njit(cache=True)
def _contact_forces(positions, radii, pairs, wall, out):
    dim = positions.shape[1]
    if dim == 2:
        return _contact_forces_in(positions, radii, pairs, wall, out, 2)
    if dim == 3:
        return _contact_forces_in(positions, radii, pairs, wall, out, 3)
    return _contact_forces_in(positions, radii, pairs, wall, out, dim)


@numba.njit(inline="always")
def _contact_forces_in(positions, radii, pairs, wall, out, dim):
    n = positions.shape[0]
    out[:] = 0.0
    max_overlap = 0.0
    for p in range(pairs.shape[0]):
        i, j, touch, r, delta, scale = _touching(positions, radii, pairs, p, dim)
        if not touch:
            continue
        max_overlap = max(max_overlap, delta)
        for d in range(dim):
            f = scale * (positions[j, d] - positions[i, d])
            out[i, d] -= f
            out[j, d] += f
    if wall:
        last = dim - 1
        for i in range(n):
            delta = radii[i] - positions[i, last]
            if delta > 0.0:
                out[i, last] += delta
                max_overlap = max(max_overlap, delta)
    return max_overlap


@numba.njit(cache=True)
def _hessian_product(positions, radii, pairs, wall, u, out):
    dim = positions.shape[1]
    if dim == 2:
        _hessian_product_in(positions, radii, pairs, wall, u, out, 2)
    elif dim == 3:
        _hessian_product_in(positions, radii, pairs, wall, u, out, 3)
    else:
        _hessian_product_in(positions, radii, pairs, wall, u, out, dim)


@numba.njit(inline="always")
def _hessian_product_in(positions, radii, pairs, wall, u, out, dim):
    n = positions.shape[0]
    out[:] = 0.0
    for p in range(pairs.shape[0]):
        i, j, touch, r, _, ratio = _touching(positions, radii, pairs, p, dim)
        if not touch:
            continue
        nu = 0.0
        for k in range(dim):
            nu += (positions[j, k] - positions[i, k]) / r * (u[j, k] - u[i, k])
        for k in range(dim):
            f = (1.0 + ratio) * nu * (positions[j, k] - positions[i, k]) / r - ratio * (u[j, k] - u[i, k])
            out[j, k] += f
            out[i, k] -= f
    if wall:
        last = dim - 1
        for i in range(n):
            if radii[i] - positions[i, last] > 0.0:
                out[i, last] += u[i, last]


def contact_forces(
    positions: NDArray[np.float64], radii: NDArray[np.float64], pairs: NDArray[np.int64], wall: bool = False, out: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], float]:
    """Linear-spring repulsion between overlapping particles and with the slope (Eqs. 2, 10).

    Parameters
    ----------
    positions : ndarray, shape (N, D)
        Centres in units of a_p.
    radii : ndarray, shape (N,)
        Radii in units of a_p.
    pairs : ndarray of int, shape (P, 2)
        Candidate pairs (a superset of the touching ones, e.g. from :func:`pairs_within`).
    wall : bool
        Whether the plane ``z = 0`` (last coordinate) repels with the same spring on
        ``delta = a_i - z_i > 0``.
    out : ndarray, optional
        Buffer of shape (N, D) to write the forces into.

    Returns
    -------
    forces : ndarray, shape (N, D)
        Repulsive forces in units of k_n a_p.
    max_overlap : float
        Largest overlap found, in units of a_p (0 if nothing touches).
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    if out is None:
        out = np.empty_like(positions)
    max_overlap = _contact_forces(positions, np.asarray(radii, dtype=np.float64), pairs, bool(wall), out)
    return out, float(max_overlap)


def contact_hessian_product(
    positions: NDArray[np.float64], radii: NDArray[np.float64], pairs: NDArray[np.int64], wall: bool, u: NDArray
) -> NDArray[np.float64]:
    """``K u`` for the Hessian K of the contact energy sum (1/2) delta^2 (unit spring, Eq. 10): the
    derivative of :func:`contact_forces`, ``F(r + h u) = F(r) - h K u + O(h^2)``.

    Per touching pair with unit normal n, overlap delta and distance r, the block acting on the
    relative displacement is ``n n - (delta / r)(I - n n)``; the wall adds 1 on z where z < a.

    Parameters
    ----------
    positions, radii, pairs, wall
        As for :func:`contact_forces`.
    u : ndarray, shape (N, D)
        Displacement [a_p].

    Returns
    -------
    ndarray, shape (N, D)
        ``K u`` in units of k_n a_p.
    """
    out = np.empty_like(np.asarray(u, dtype=np.float64))
    positions, radii, pairs = _pair_inputs(positions, radii, pairs)
    _hessian_product(positions, radii, pairs, bool(wall), np.ascontiguousarray(u, dtype=np.float64), out)
    return out


@numba.njit(cache=True)
def _contacts(positions, radii, pairs, wall, mask):
    """The largest overlap, and (where ``mask`` has N entries) the mask of the particles that touch."""
    dim = positions.shape[1]
    if dim == 2:
        return _contacts_in(positions, radii, pairs, wall, mask, 2)
    if dim == 3:
        return _contacts_in(positions, radii, pairs, wall, mask, 3)
    return _contacts_in(positions, radii, pairs, wall, mask, dim)


@numba.njit(inline="always")
def _contacts_in(positions, radii, pairs, wall, mask, dim):
    n = positions.shape[0]
    flag = mask.shape[0] == n
    max_overlap = 0.0
    for p in range(pairs.shape[0]):
        i, j, touch, _, delta, _ = _touching(positions, radii, pairs, p, dim)
        if touch:
            max_overlap = max(max_overlap, delta)
            if flag:
                mask[i] = True
                mask[j] = True
    if wall:
        last = dim - 1
        for i in range(n):
            delta = radii[i] - positions[i, last]
            if delta > 0.0:
                max_overlap = max(max_overlap, delta)
                if flag:
                    mask[i] = True
    return max_overlap


def _pair_inputs(positions, radii, pairs):
    """The arrays the compiled pair loops take: contiguous float64 positions and radii, int64 pairs (P, 2)."""
    return (
        np.ascontiguousarray(positions, dtype=np.float64),
        np.ascontiguousarray(radii, dtype=np.float64),
        np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2),
    )


def max_overlap(positions: NDArray[np.float64], radii: NDArray[np.float64], pairs: NDArray[np.int64], wall: bool) -> float:
    """The largest overlap at ``positions``, between particles or with the slope: the second result
    of :func:`contact_forces` without its forces.

    Parameters
    ----------
    positions, radii, pairs, wall
        As for :func:`contact_forces`.

    Returns
    -------
    float
        The overlap [a_p]; 0 if nothing touches.
    """
    positions, radii, pairs = _pair_inputs(positions, radii, pairs)
    return float(_contacts(positions, radii, pairs, bool(wall), np.zeros(0, dtype=np.bool_)))


def in_contact(positions: NDArray[np.float64], radii: NDArray[np.float64], pairs: NDArray[np.int64], wall: bool) -> NDArray[np.bool_]:
    """Mask of the particles that overlap another one or (with a wall) the slope: those on which
    :func:`contact_forces` acts, the rows and columns where K is not zero.

    Parameters
    ----------
    positions, radii, pairs, wall
        As for :func:`contact_forces`.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    out = np.zeros(len(positions), dtype=np.bool_)
    positions, radii, pairs = _pair_inputs(positions, radii, pairs)
    _contacts(positions, radii, pairs, bool(wall), out)
    return out
