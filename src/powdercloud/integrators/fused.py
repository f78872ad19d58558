"""Compiled passes of the RKC step: each does in one loop what would otherwise be several array
operations, each with its own temporary and its own call from Python.

A default run spends most of its time in the far-field products; what is left is a few
micro-seconds of work on arrays of N x D numbers between them, repeated several times a step
(docs/performance.md, "Run cost").  Each pass here computes the numbers of the array expression it
replaced with the same operations in the same order (elementwise arithmetic, and maxima, which do
not depend on the order), with one exception: a squared length is summed over its coordinates in
order, where numpy's ``einsum`` summed three as (x + z) + y.  So a run in a plane (two coordinates)
is the same to the last bit as before; in 3D the near pairs' displacement, which sets the step, can
differ in its last bit, and with it a 3D run's steps (a run still resumes bit for bit).

Each pass is an entry point that hands the number of coordinates, 2 or 3, to an inlined body as a
literal: LLVM then unrolls the loop over coordinates, which makes the passes 1.5-4x faster than the
same loops with the dimension read at run time (:func:`powdercloud.forces.contact_forces` is
written the same way).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from ..neighbors import listed_pair

__all__ = ["stage_combination", "near_pair_displacement"]


@numba.njit(cache=True)
def _stage_combination(a, y1, b, y2, c, f, out):
    dim = out.shape[1]  # a literal where it can be: the loop over coordinates unrolls (4x faster)
    if dim == 2:
        return _stage_combination_in(a, y1, b, y2, c, f, out, 2)
    if dim == 3:
        return _stage_combination_in(a, y1, b, y2, c, f, out, 3)
    return _stage_combination_in(a, y1, b, y2, c, f, out, dim)


@numba.njit(inline="always")
def _stage_combination_in(a, y1, b, y2, c, f, out, dim):
    finite = True
    for i in range(out.shape[0]):
        for k in range(dim):
            v = a * y1[i, k] + b * y2[i, k] + c * f[i, k]
            out[i, k] = v
            finite &= math.isfinite(v)
    return finite


def stage_combination(
    a: float, y1: NDArray[np.float64], b: float, y2: NDArray[np.float64], c: float, f: NDArray[np.float64]
) -> tuple[NDArray[np.float64], bool]:
    """``a y1 + b y2 + c f`` in one pass, and whether every entry of it is finite.

    The RKC stage recurrence ``Y_j = mu_j Y_{j-1} + nu_j Y_{j-2} + (mu~_j h) F(Y_{j-1})``
    (:mod:`powdercloud.integrators.rkc`), evaluated left to right as the array expression is.

    Parameters
    ----------
    a, b, c : float
        The coefficients (dimensionless; ``c`` has the unit of time [mu a_p / k_n]).
    y1, y2 : ndarray, shape (N, D)
        The two previous stages [a_p].
    f : ndarray, shape (N, D)
        The velocities at ``y1`` [k_n / mu].

    Returns
    -------
    ndarray, shape (N, D)
        The new stage [a_p], a new array.
    bool
        Whether all of it is finite.
    """
    out = np.empty_like(y1)
    finite = _stage_combination(float(a), y1, float(b), y2, float(c), f, out)
    return out, bool(finite)


@numba.njit(cache=True)
def _near_pair_displacement(at, y0, y1, pairs, reach2):
    dim = at.shape[1]  # a literal where it can be (as in _stage_combination)
    if dim == 2:
        return _near_pair_displacement_in(at, y0, y1, pairs, reach2, 2)
    if dim == 3:
        return _near_pair_displacement_in(at, y0, y1, pairs, reach2, 3)
    return _near_pair_displacement_in(at, y0, y1, pairs, reach2, dim)


@numba.njit(inline="always")
def _near_pair_displacement_in(at, y0, y1, pairs, reach2, dim):
    largest = 0.0
    for p in range(pairs.shape[0]):
        i, j, r2 = listed_pair(at, pairs, p, dim)
        if r2 >= reach2:
            continue
        s = 0.0
        for k in range(dim):
            dd = (y1[j, k] - y0[j, k]) - (y1[i, k] - y0[i, k])
            s += dd * dd
        largest = max(largest, s)
    return largest


def near_pair_displacement(
    at: NDArray[np.float64], y0: NDArray[np.float64], y1: NDArray[np.float64], pairs: NDArray[np.int64], reach: float
) -> float:
    """The largest relative displacement ``|d_j - d_i|``, ``d = y1 - y0``, of the pairs of ``pairs``
    closer than ``reach`` at the positions ``at``.

    The step rule of RKC reads it for the neighbours at the start (``at = y0``) and at the end
    (``at = y1``) of a trial step.

    Parameters
    ----------
    at, y0, y1 : ndarray, shape (N, D)
        The positions that decide which pairs are near, and the start and end of the step [a_p].
    pairs : ndarray of int, shape (P, 2)
        Candidate pairs (a Verlet list that holds every pair closer than ``reach`` at ``at``).
    reach : float
        The distance below which a pair counts [a_p].

    Returns
    -------
    float
        The displacement [a_p]; 0 if no pair is that close.
    """
    return math.sqrt(_near_pair_displacement(at, y0, y1, pairs, float(reach) ** 2))
