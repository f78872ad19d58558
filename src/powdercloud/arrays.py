"""Compiled helpers for arrays of one row per particle, shared by the model and the integrators."""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["rows_at"]


@numba.njit(cache=True)
def _rows_at(values, indices, out):
    for r in range(indices.shape[0]):
        for k in range(values.shape[1]):
            out[indices[r], k] = values[r, k]


def rows_at(values: NDArray[np.float64], indices: NDArray[np.intp], n: int) -> NDArray[np.float64]:
    """An (n, D) array of zeros with row ``indices[r]`` set to ``values[r]``: ``out[indices] = values``
    without numpy's general fancy assignment (several times slower for a few thousand rows).

    The spectral estimate of the RKC step puts a vector on the particles in contact this way, and the
    model puts the product of the mobility of those particles back among all of them.

    Parameters
    ----------
    values : ndarray, shape (R, D)
        The rows to place (any unit; the result has it).
    indices : ndarray of int, shape (R,)
        Where they go, each once.
    n : int
        Rows of the result.

    Returns
    -------
    ndarray, shape (n, D)
        Zero but at ``indices``.
    """
    out = np.zeros((n, values.shape[1]))
    _rows_at(np.asarray(values, dtype=np.float64), np.asarray(indices, dtype=np.int64), out)
    return out
