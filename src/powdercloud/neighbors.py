"""Pairs of particles closer than a cutoff, by a cell list (O(N), any dimension), and Verlet lists.

Particles are binned into cubic cells of edge ``cutoff`` (cell ``int((x - lo) / cutoff) + 1`` per
axis, identified by a linear key), and each looks at the 3**D neighbouring cells.  Cells along the
first axis have consecutive keys, so a row of 3 cells is one contiguous range of the key-ordered
particles:

* when the grid is small (at most :data:`DENSE_CELLS_PER_PARTICLE` cells per particle, plus 4096)
  the particles are counting-sorted into a dense cell table and a row is a slice of it;
* otherwise (a run's tail can be thousands of radii long) they are key-sorted, memory O(N), and the
  slice of each row around each occupied cell is found by one merge walk over the occupied cells.

A counting pass, a prefix sum and a filling pass in which each particle i writes its partners j > i
to its own slice and sorts them give the pairs in lexicographic order without a global sort.  The
order depends only on which pairs are listed, so sums over touching pairs are bit-identical wherever
the list was built (restarts rely on this).  About 10x the previous search (docs/performance.md).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["pairs_within", "listed_pair", "VerletList", "DENSE_CELLS_PER_PARTICLE"]

DENSE_CELLS_PER_PARTICLE = 16
"""Use the dense cell table when it has at most this many cells per particle (plus 4096)."""


@numba.njit(cache=True)
def _cell_keys(positions, cutoff):
    n, dim = positions.shape
    lo = np.empty(dim)
    ncell = np.empty(dim, dtype=np.int64)
    for d in range(dim):
        lo[d] = positions[:, d].min()
        ncell[d] = int((positions[:, d].max() - lo[d]) / cutoff) + 3
    keys = np.zeros(n, dtype=np.int64)
    for i in range(n):
        stride = 1
        for d in range(dim):
            c = int((positions[i, d] - lo[d]) / cutoff) + 1
            keys[i] += c * stride
            stride *= ncell[d]
    return keys, ncell


@numba.njit(cache=True)
def _row_offsets(ncell, dim):
    nrow = 3 ** (dim - 1)
    off = np.zeros(nrow, dtype=np.int64)
    for k in range(nrow):
        rem = k
        stride = ncell[0]
        for d in range(1, dim):
            off[k] += (rem % 3 - 1) * stride
            rem //= 3
            stride *= ncell[d]
    return off


@numba.njit(inline="always")
def listed_pair(positions, pairs, p, dim):
    """Row p of a pair list: ``(i, j, |r_j - r_i|^2)``, for compiled pair loops to inline (``dim``
    the number of coordinates, a literal where the caller can give one)."""
    i = pairs[p, 0]
    j = pairs[p, 1]
    r2 = 0.0
    for d in range(dim):
        dd = positions[j, d] - positions[i, d]
        r2 += dd * dd
    return i, j, r2


@numba.njit(inline="always")
def _close(positions, i, j, dim, cut2):
    r2 = 0.0
    for d in range(dim):
        dd = positions[j, d] - positions[i, d]
        r2 += dd * dd
    return r2 < cut2


@numba.njit(inline="always")
def _sort_slice(out, base, m):
    if m > 32:
        out[base : base + m, 1] = np.sort(out[base : base + m, 1])
    else:  # insertion sort of the few partners
        for a in range(base + 1, base + m):
            v = out[a, 1]
            b = a - 1
            while b >= base and out[b, 1] > v:
                out[b + 1, 1] = out[b, 1]
                b -= 1
            out[b + 1, 1] = v


@numba.njit(cache=True)
def _pairs_sorted(positions, cutoff, keys, ncell):
    """Sparse path (memory O(N)): particles sorted by key; the slice of each row of 3 cells around
    every occupied cell is found by a merge walk over the occupied cells (keys + offset are monotonic
    in the key), so there is no search per particle."""
    n, dim = positions.shape
    order = np.argsort(keys)
    sorted_keys = keys[order]
    rows = _row_offsets(ncell, dim)
    nrow = rows.shape[0]
    cut2 = cutoff * cutoff
    cell_of = np.empty(n, dtype=np.int64)  # occupied-cell index of each particle
    first_of = np.empty(n, dtype=np.int64)  # sorted position where each occupied cell starts
    u = -1
    for s in range(n):
        if s == 0 or sorted_keys[s] != sorted_keys[s - 1]:
            u += 1
            first_of[u] = s
        cell_of[order[s]] = u
    n_cells = u + 1
    lo = np.empty((n_cells, nrow), dtype=np.int64)
    hi = np.empty((n_cells, nrow), dtype=np.int64)
    for k in range(nrow):
        p = 0
        q = 0
        for c in range(n_cells):
            first = sorted_keys[first_of[c]] + rows[k] - 1
            while p < n and sorted_keys[p] < first:
                p += 1
            if q < p:
                q = p
            while q < n and sorted_keys[q] <= first + 2:
                q += 1
            lo[c, k] = p
            hi[c, k] = q
    counts = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        c = 0
        ci = cell_of[i]
        for k in range(nrow):
            for s in range(lo[ci, k], hi[ci, k]):
                j = order[s]
                c += (j > i) & _close(positions, i, j, dim, cut2)
        counts[i + 1] = c
    start = np.cumsum(counts)
    out = np.empty((start[n], 2), dtype=np.int64)
    for i in range(n):
        base = start[i]
        m = 0
        ci = cell_of[i]
        for k in range(nrow):
            for s in range(lo[ci, k], hi[ci, k]):
                j = order[s]
                if (j > i) & _close(positions, i, j, dim, cut2):  # no short-circuit: one predictable branch
                    out[base + m, 0] = i
                    out[base + m, 1] = j
                    m += 1
        _sort_slice(out, base, m)
    return out


@numba.njit(cache=True)
def _pairs_dense(positions, cutoff, keys, ncell, ncells):
    """Dense path: a counting sort into all ncells cells, so a row of 3 cells is a slice (no search)."""
    n, dim = positions.shape
    cell_start = np.zeros(ncells + 1, dtype=np.int64)
    for i in range(n):
        cell_start[keys[i] + 1] += 1
    for c in range(ncells):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    members = np.empty(n, dtype=np.int64)
    for i in range(n):  # stable: ascending i within a cell
        members[fill[keys[i]]] = i
        fill[keys[i]] += 1
    rows = _row_offsets(ncell, dim)
    nrow = rows.shape[0]
    cut2 = cutoff * cutoff
    counts = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        c = 0
        for k in range(nrow):
            first = keys[i] + rows[k] - 1
            for s in range(cell_start[first], cell_start[first + 3]):
                j = members[s]
                c += (j > i) & _close(positions, i, j, dim, cut2)
        counts[i + 1] = c
    start = np.cumsum(counts)
    out = np.empty((start[n], 2), dtype=np.int64)
    for i in range(n):
        base = start[i]
        m = 0
        for k in range(nrow):
            first = keys[i] + rows[k] - 1
            for s in range(cell_start[first], cell_start[first + 3]):
                j = members[s]
                if (j > i) & _close(positions, i, j, dim, cut2):  # no short-circuit: one predictable branch
                    out[base + m, 0] = i
                    out[base + m, 1] = j
                    m += 1
        _sort_slice(out, base, m)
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
    cutoff = float(cutoff)
    keys, ncell = _cell_keys(positions, cutoff)
    ncells = float(np.prod(ncell.astype(np.float64)))  # float: no overflow for huge spreads
    if ncells <= DENSE_CELLS_PER_PARTICLE * len(positions) + 4096:
        return _pairs_dense(positions, cutoff, keys, ncell, int(np.prod(ncell)))
    return _pairs_sorted(positions, cutoff, keys, ncell)


@numba.njit(cache=True)
def _moved_beyond(a, b, limit2):
    """Whether some displacement ``a_i - b_i`` lies farther than ``sqrt(limit2)`` from the midrange of
    all of them and farther than that from zero (the Verlet list's test, :class:`VerletList`).

    The midrange c of each coordinate is found first; every displacement then lies within the
    half-ranges of c, so when the half-ranges' norm is within the limit the answer is no without the
    second pass over the displacements."""
    dim = a.shape[1]  # a literal where it can be: the loops over coordinates unroll
    if dim == 2:
        return _moved_beyond_in(a, b, limit2, 2)
    if dim == 3:
        return _moved_beyond_in(a, b, limit2, 3)
    return _moved_beyond_in(a, b, limit2, dim)


@numba.njit(inline="always")
def _moved_beyond_in(a, b, limit2, dim):
    n = a.shape[0]
    lo = np.full(dim, np.inf)
    hi = np.full(dim, -np.inf)
    for i in range(n):
        for d in range(dim):
            dd = a[i, d] - b[i, d]
            lo[d] = min(lo[d], dd)
            hi[d] = max(hi[d], dd)
    half = 0.0
    for d in range(dim):
        half += (0.5 * (hi[d] - lo[d])) ** 2
    if half <= limit2:
        return False
    centre = 0.5 * (lo + hi)
    shifted = 0.0
    plain = 0.0
    for i in range(n):
        s = 0.0
        t = 0.0
        for d in range(dim):
            dd = a[i, d] - b[i, d]
            s += (dd - centre[d]) ** 2
            t += dd * dd
        shifted = max(shifted, s)
        plain = max(plain, t)
    return min(shifted, plain) > limit2  # both shifts (the midrange and none) are valid: take the better


@numba.njit(cache=True)
def _equal(a, b):
    """Whether two arrays of one shape hold the same numbers (stops at the first that differs)."""
    for i in range(a.shape[0]):
        for d in range(a.shape[1]):
            if a[i, d] != b[i, d]:
                return False
    return True


class VerletList:
    """A pair list with a skin, rebuilt only when some particle has moved more than skin / 2 relative
    to the flow's common motion.

    Every pair closer than ``cutoff`` is guaranteed to be in :attr:`pairs` after :meth:`update`:
    a pair's distance changes by at most ``|dr_i - dr_j| <= |dr_i - c| + |dr_j - c|`` for any common
    shift c, so with c the midrange of all displacements a list built with range cutoff + skin stays
    valid while every ``|dr_i - c| <= skin / 2``.  A cloud sliding down the slope as a whole (the
    front moves ~50 a_p per 10^4 time units at a_p = 5 mm) then needs no rebuilds for its translation.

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
        self._checked: NDArray[np.float64] | None = None

    def update(self, positions: NDArray[np.float64]) -> NDArray[np.int64]:
        """Return pairs valid for ``positions``, rebuilding the list if needed."""
        ref, checked = self._reference, self._checked
        if checked is not None and checked.shape == positions.shape and _equal(checked, positions):
            return self.pairs  # the positions it was last asked about (an integrator asks several times a step)
        if ref is None or ref.shape != positions.shape or _moved_beyond(positions, ref, (0.5 * self.skin) ** 2):
            self.pairs = pairs_within(positions, self.cutoff + self.skin)
            self._reference = positions.copy()
            self.n_builds += 1
        self._checked = positions.copy()
        return self.pairs
