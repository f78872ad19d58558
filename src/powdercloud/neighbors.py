"""Pairs of particles closer than a cutoff, by a sorted cell list (O(N log N), any dimension).

Particles are binned into cubic cells of edge ``cutoff``; the cells are identified by a linear key
and the particles sorted by it, so memory stays O(N) however far the flow spreads (a run's tail can
be thousands of radii long).  Each particle then looks at the ``3**D`` neighbouring cells.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["pairs_within", "VerletList"]


@numba.njit(cache=True)
def _cell_keys(positions, cutoff):
    n, dim = positions.shape
    lo = np.empty(dim)
    ncell = np.empty(dim, dtype=np.int64)
    for d in range(dim):
        lo[d] = positions[:, d].min()
        ncell[d] = int((positions[:, d].max() - lo[d]) / cutoff) + 3
    cells = np.empty((n, dim), dtype=np.int64)
    keys = np.zeros(n, dtype=np.int64)
    for i in range(n):
        stride = 1
        for d in range(dim):
            c = int((positions[i, d] - lo[d]) / cutoff) + 1
            cells[i, d] = c
            keys[i] += c * stride
            stride *= ncell[d]
    return cells, keys, ncell


@numba.njit(cache=True)
def _pairs_within(positions, cutoff):
    n, dim = positions.shape
    cells, keys, ncell = _cell_keys(positions, cutoff)
    order = np.argsort(keys)
    sorted_keys = keys[order]
    noff = 3**dim
    offsets = np.zeros(noff, dtype=np.int64)
    for k in range(noff):
        rem = k
        stride = 1
        for d in range(dim):
            offsets[k] += (rem % 3 - 1) * stride
            rem //= 3
            stride *= ncell[d]
    cut2 = cutoff * cutoff
    out = np.empty((0, 2), dtype=np.int64)
    for sweep in range(2):  # first count, then fill
        count = 0
        for i in range(n):
            for k in range(noff):
                key = keys[i] + offsets[k]
                start = np.searchsorted(sorted_keys, key)
                for s in range(start, n):
                    if sorted_keys[s] != key:
                        break
                    j = order[s]
                    if j <= i:
                        continue
                    r2 = 0.0
                    for d in range(dim):
                        dd = positions[j, d] - positions[i, d]
                        r2 += dd * dd
                    if r2 < cut2:
                        if sweep == 1:
                            out[count, 0] = i
                            out[count, 1] = j
                        count += 1
        if sweep == 0:
            out = np.empty((count, 2), dtype=np.int64)
    return out


def pairs_within(positions: NDArray[np.floating], cutoff: float) -> NDArray[np.int64]:
    """All pairs ``(i, j)``, ``i < j``, with ``|r_j - r_i| < cutoff``.

    Parameters
    ----------
    positions : ndarray, shape (N, D)
        Particle centres (any length unit).
    cutoff : float
        Pair distance bound, same unit as ``positions``; must be positive.

    Returns
    -------
    ndarray of int64, shape (P, 2)
        The pairs in lexicographic order.  The order depends only on which pairs are listed, so
        sums over touching pairs are bit-identical whatever positions the list was built at
        (restarts rely on this).
    """
    if not cutoff > 0:
        raise ValueError(f"cutoff must be positive, got {cutoff!r}")
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    if len(positions) < 2:
        return np.empty((0, 2), dtype=np.int64)
    pairs = _pairs_within(positions, float(cutoff))
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


@numba.njit(cache=True)
def _max_displacement2(a, b):
    best = 0.0
    for i in range(a.shape[0]):
        s = 0.0
        for d in range(a.shape[1]):
            dd = a[i, d] - b[i, d]
            s += dd * dd
        best = max(best, s)
    return best


class VerletList:
    """A pair list with a skin, rebuilt only when some particle has moved more than skin / 2.

    Every pair closer than ``cutoff`` is guaranteed to be in :attr:`pairs` after :meth:`update`.

    Parameters
    ----------
    cutoff : float
        Interaction range that must be covered (dimensionless, in units of a_p).
    skin : float
        Extra range kept in the list, so that it stays valid while particles move up to skin / 2.
    """

    def __init__(self, cutoff: float, skin: float) -> None:
        if not (cutoff > 0 and skin > 0):
            raise ValueError(f"cutoff and skin must be positive, got cutoff={cutoff!r}, skin={skin!r}")
        self.cutoff = float(cutoff)
        self.skin = float(skin)
        self.pairs: NDArray[np.int64] = np.empty((0, 2), dtype=np.int64)
        self.n_builds = 0
        self._reference: NDArray[np.float64] | None = None

    def update(self, positions: NDArray[np.float64]) -> NDArray[np.int64]:
        """Return pairs valid for ``positions``, rebuilding the list if needed."""
        ref = self._reference
        if (
            ref is None
            or ref.shape != positions.shape
            or _max_displacement2(positions, ref) > (0.5 * self.skin) ** 2
        ):
            self.pairs = pairs_within(positions, self.cutoff + self.skin)
            self._reference = positions.copy()
            self.n_builds += 1
        return self.pairs
