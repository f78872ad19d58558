"""Connected components of a graph given by its edges, the particles' neighbour graphs of the
analysis (the aggregation parts and the groups of head particles of paper §4.1).

Pure functions on integer arrays: a graph of ``n`` nodes and the pairs (P, 2) that join them.  The
components are numbered 0, 1, ... in the order of each component's lowest node, as scipy's
``connected_components`` numbers them (tests/test_heads.py checks the two against each other), by a
compiled union–find: 0.09 ms for 2000 particles and 12 000 pairs against scipy's 0.73 ms with its
sparse matrix (this machine), and the report's measurements build some fifty thousand graphs.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["components", "group_components"]


@numba.njit(cache=True)
def _root(parent: NDArray[np.int64], i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]  # path halving
        i = parent[i]
    return i


@numba.njit(cache=True)
def _component_labels(n: int, a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.int64]:
    parent = np.arange(n)
    for k in range(len(a)):
        ra, rb = _root(parent, a[k]), _root(parent, b[k])
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    labels = np.empty(n, dtype=np.int64)
    label_of_root = np.full(n, -1, dtype=np.int64)
    count = 0
    for i in range(n):
        r = _root(parent, i)
        if label_of_root[r] < 0:
            label_of_root[r] = count
            count += 1
        labels[i] = label_of_root[r]
    return labels


def components(n_particles: int, pairs: ArrayLike) -> NDArray[np.int64]:
    """The connected component of each of ``n_particles`` nodes joined by ``pairs`` (P, 2), numbered
    0, 1, ... in the order of each component's lowest node (as scipy's ``connected_components``), by
    union–find."""
    pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2)
    return _component_labels(int(n_particles), np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1]))


def group_components(mask: ArrayLike, pairs: ArrayLike) -> NDArray[np.int64]:
    """Connected components of the graph restricted to ``mask``; -1 outside the mask, else 0, 1, ..."""
    m = np.asarray(mask, dtype=bool)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    idx = np.flatnonzero(m)
    out = np.full(len(m), -1, dtype=np.int64)
    if len(idx) == 0:
        return out
    local = np.full(len(m), -1, dtype=np.int64)
    local[idx] = np.arange(len(idx))
    keep = m[pairs[:, 0]] & m[pairs[:, 1]]
    out[idx] = components(len(idx), local[pairs[keep]])
    return out
