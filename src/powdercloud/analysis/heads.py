"""Heads in the plane of the slope: the indices n and n′ (paper Eq. 6), the head criterion, the
separate heads of a multi-head front, and their width w_h and layer thickness l_h (§4.1–4.2, Figs. 8–9).

Pure functions on arrays in units of the mean radius a_p; positions are (x, y) with x down the slope
and y across it.  The rules, with their reasons, are in docs/model.md; in short:

1. **Indices (Eq. 6).**  ``n_i`` counts the particles j with ``r_ij < 4 a_p`` *including i itself*
   (the paper's sum runs over all N particles and r_ii = 0 < 4 a_p); ``n′_i`` sums ``n_j`` over the
   same neighbourhood, again including j = i.  In a hexagonal packing at contact (spacing 2 a_p, a
   hair more) this gives n = 13 and n′ = 169 inside, n = 8 and n′ = 85 on a straight edge.
2. **Aggregation parts.**  The connected components of the neighbour graph of Eq. 6 (edges
   ``r_ij < 4 a_p``): two particles are in one aggregation if a chain of particles, each within the
   other's counting disk, links them.
3. **Head particles.**  ``n′_i / n′_max > 1/4``, n′_max being the largest n′ in i's aggregation part
   (the default reading; the other takes n′_max over the whole flow, ``aggregation="flow"``).
4. **Separate heads.**  Head particles are grouped by the same graph restricted to head particles;
   groups of one aggregation part that come closer than ``MERGE_DISTANCE`` = 8 a_p are joined (n′_i
   depends on every particle within 2 × 4 a_p of i, so a dip of n′ narrower than that does not
   resolve two clusters: it is a thin spot of one head, e.g. a crescent's horn).  Each resulting group
   is a *head candidate*.  A candidate is a head only if it is

   * *large*: at least ``MIN_HEAD_SIZE`` = 13 particles, one full counting disk of a close packing
     (a smaller group has no particle whose whole 4 a_p neighbourhood lies inside it, so it has no
     interior and cannot be a "large dense particle cluster", the paper's §1 definition of a head;
     Eq. 6 sets no size, so this is a reading, and ``min_size=1`` is the other); and
   * *at the moving front*: across at least half of its lateral extent (bins of 4 a_p in y) no
     particle outside it lies more than ``FRONT_TOLERANCE`` = 4 a_p ahead of it (in x), counting
     only particles of substantial aggregation parts (at least MIN_HEAD_SIZE particles, its own
     part included): stray single particles never hide a head.

   Tail fragments fail the second test: they lie behind the head that left them.
5. **Size (Fig. 8c).**  Four target particles: the two outermost in y (w_h is the difference of
   their y), the forefront of the outer edge (largest x) and the forefront of the inner edge.  The
   inner (upslope, concave) edge is the rearmost head particle in each lateral bin of 4 a_p; its
   forefront is the one of largest x among the bins of the central half of the head's width (the
   horn tips and rounded ends, where front and rear edges meet, are left out).  l_h is the x of the
   outer forefront minus the x of the inner forefront.  Both are distances between particle
   centres, in a_p (:mod:`~powdercloud.analysis.headshape`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from .graph import components, group_components
from .headshape import PROFILE_BIN, HeadShape, as_index, bins, head_shape, head_shapes, plane_positions

__all__ = [
    "NEIGHBOUR_RADIUS",
    "HEAD_FRACTION",
    "MIN_HEAD_SIZE",
    "FRONT_TOLERANCE",
    "FRONT_SHARE",
    "MERGE_DISTANCE",
    "PROFILE_BIN",
    "neighbour_pairs",
    "neighbour_counts",
    "quasi_local_density",
    "density_indices",
    "aggregation_parts",
    "relative_criterion",
    "group_components",
    "merge_close_groups",
    "leads_front",
    "fronting_groups",
    "HeadSettings",
    "HeadShape",
    "head_shape",
    "head_shapes",
    "HeadDetection",
    "find_heads",
    "find_heads_grid",
    "measure_heads",
]

NEIGHBOUR_RADIUS = 4.0
"""Counting radius of Eq. 6 [a_p] ("within two particles (= 4 a_p)")."""
HEAD_FRACTION = 0.25
"""A particle is in a head if its index exceeds this fraction of its aggregation part's maximum (§4.1)."""
MIN_HEAD_SIZE = 13
"""Smallest head [particles]: n of a particle inside a close (hexagonal) packing, one full counting disk."""
FRONT_TOLERANCE = 4.0
"""Material more than this far ahead (in x) of a candidate hides that part of it [a_p]."""
MERGE_DISTANCE = 8.0
"""Groups of head particles of one aggregation part closer than this are one head [a_p] (the reach of n′)."""
FRONT_SHARE = 0.5
"""A head must be unhidden over at least this share of its lateral bins."""


def neighbour_pairs(positions: ArrayLike, cutoff: float = NEIGHBOUR_RADIUS) -> NDArray[np.int64]:
    """All pairs (i < j) with centre distance strictly below ``cutoff``, shape (P, 2)."""
    pos = np.asarray(positions, dtype=np.float64)
    if len(pos) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = cKDTree(pos).query_pairs(r=cutoff, output_type="ndarray").astype(np.int64)
    if len(pairs):
        d = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
        pairs = pairs[d < cutoff]
    return pairs.reshape(-1, 2)


def _counts(n_particles: int, pairs: NDArray[np.int64], include_self: bool) -> NDArray[np.int64]:
    deg = np.bincount(pairs.ravel(), minlength=n_particles) if len(pairs) else np.zeros(n_particles, dtype=np.int64)
    return deg.astype(np.int64) + (1 if include_self else 0)


def _sum_over_neighbours(values: NDArray, pairs: NDArray[np.int64], include_self: bool) -> NDArray:
    out = values.copy() if include_self else np.zeros_like(values)
    if len(pairs):
        np.add.at(out, pairs[:, 0], values[pairs[:, 1]])
        np.add.at(out, pairs[:, 1], values[pairs[:, 0]])
    return out


def neighbour_counts(positions: ArrayLike, cutoff: float = NEIGHBOUR_RADIUS, include_self: bool = True) -> NDArray[np.int64]:
    """n_i of Eq. 6a: particles with r_ij < cutoff, counting i itself unless ``include_self=False``."""
    pos = np.asarray(positions, dtype=np.float64)
    return _counts(len(pos), neighbour_pairs(pos, cutoff), include_self)


def quasi_local_density(positions: ArrayLike, cutoff: float = NEIGHBOUR_RADIUS, include_self: bool = True) -> NDArray[np.int64]:
    """n′_i of Eq. 6b: the sum of n_j over the particles j with r_ij < cutoff (j = i included by default)."""
    return density_indices(positions, cutoff, include_self)[1]


def density_indices(
    positions: ArrayLike, cutoff: float = NEIGHBOUR_RADIUS, include_self: bool = True
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """(n, n′, pairs) of Eq. 6 in one neighbour search."""
    pos = np.asarray(positions, dtype=np.float64)
    pairs = neighbour_pairs(pos, cutoff)
    n = _counts(len(pos), pairs, include_self)
    return n, _sum_over_neighbours(n, pairs, include_self), pairs


def aggregation_parts(n_particles: int, pairs: ArrayLike) -> NDArray[np.int64]:
    """Label of the aggregation part (connected component of the neighbour graph) of each particle."""
    return components(int(n_particles), pairs)


def relative_criterion(values: ArrayLike, labels: ArrayLike, fraction: float = HEAD_FRACTION) -> NDArray[np.bool_]:
    """``values_i / max(values in i's part) > fraction``, the head criterion of §4.1."""
    v = np.asarray(values, dtype=np.float64)
    lab = np.asarray(labels, dtype=np.int64)
    if v.shape != lab.shape:
        raise ValueError(f"values and labels must have the same shape, got {v.shape} and {lab.shape}")
    if len(v) == 0:
        return np.zeros(0, dtype=bool)
    vmax = np.full(lab.max() + 1, -np.inf)
    np.maximum.at(vmax, lab, v)
    return v > fraction * vmax[lab]


def merge_close_groups(positions: ArrayLike, groups: ArrayLike, parts: ArrayLike, distance: float = MERGE_DISTANCE) -> NDArray[np.int64]:
    """Join groups (labels >= 0; -1 = none) of one part whose particles come closer than ``distance``.

    Returns relabelled groups 0, 1, ... in order of first appearance of the joined groups.
    """
    pos = np.asarray(positions, dtype=np.float64)
    g = np.asarray(groups, dtype=np.int64)
    prt = np.asarray(parts, dtype=np.int64)
    idx = np.flatnonzero(g >= 0)
    out = np.full(len(g), -1, dtype=np.int64)
    if len(idx) == 0:
        return out
    n_groups = int(g.max()) + 1
    if distance > 0 and len(idx) > 1:
        pairs = cKDTree(pos[idx]).query_pairs(r=distance, output_type="ndarray")
        if len(pairs):
            a, b = idx[pairs[:, 0]], idx[pairs[:, 1]]
            d = np.linalg.norm(pos[a] - pos[b], axis=1)
            keep = (d < distance) & (g[a] != g[b]) & (prt[a] == prt[b])
            links = np.unique(np.column_stack([g[a][keep], g[b][keep]]), axis=0)
        else:
            links = np.zeros((0, 2), dtype=np.int64)
    else:
        links = np.zeros((0, 2), dtype=np.int64)
    joined = components(n_groups, links.astype(np.int64))
    _, relabel = np.unique(joined, return_inverse=True)
    out[idx] = relabel[g[idx]]
    return out


def leads_front(
    positions: ArrayLike,
    members: ArrayLike,
    others: ArrayLike,
    tolerance: float = FRONT_TOLERANCE,
    share: float = FRONT_SHARE,
    bin_width: float = PROFILE_BIN,
) -> bool:
    """Whether a group of particles is at the front: unhidden over at least ``share`` of its lateral bins.

    A lateral bin (width ``bin_width`` in y, starting at the group's smallest y) is hidden when one of
    ``others`` in that bin lies more than ``tolerance`` ahead (in x) of the group's frontmost particle
    in the bin.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        (x, y) [a_p].
    members : array_like of int or bool mask
        The group.
    others : array_like of int or bool mask
        Particles that can hide it (those of the group itself are ignored).
    """
    pos = plane_positions(positions)
    mem = as_index(members, len(pos))
    if len(mem) == 0:
        return False
    groups = np.full(len(pos), -1, dtype=np.int64)
    groups[mem] = 0
    hiders = np.zeros(len(pos), dtype=bool)
    hiders[as_index(others, len(pos))] = True
    return bool(fronting_groups(pos, groups, 1, hiders, tolerance, share, bin_width)[0])


def _range_max(values: NDArray[np.float64], lo: NDArray[np.int64], hi: NDArray[np.int64]) -> NDArray[np.float64]:
    """max(values[lo:hi]) for each pair of bounds (-inf for an empty range), by a sparse table."""
    out = np.full(len(lo), -np.inf)
    n = len(values)
    if n == 0 or len(lo) == 0:
        return out
    table = [values]
    while 2 ** len(table) <= n:
        prev, half = table[-1], 2 ** (len(table) - 1)
        table.append(np.maximum(prev[:-half], prev[half:]))
    ok = hi > lo
    span = hi[ok] - lo[ok]
    level = np.floor(np.log2(span)).astype(np.int64)
    level -= 2**level > span  # guard log2's rounding at powers of two
    level += 2 ** (level + 1) <= span
    res = np.empty(len(span))
    for k in np.unique(level):
        sel = level == k
        a, b = lo[ok][sel], hi[ok][sel] - 2**k
        res[sel] = np.maximum(table[k][a], table[k][b])
    out[ok] = res
    return out


def fronting_groups(
    positions: NDArray[np.float64],
    groups: NDArray[np.int64],
    n_groups: int,
    hiders: NDArray[np.bool_],
    tolerance: float = FRONT_TOLERANCE,
    share: float = FRONT_SHARE,
    bin_width: float = PROFILE_BIN,
) -> NDArray[np.bool_]:
    """:func:`leads_front` of every group at once: whether each of the groups 0 .. n_groups-1
    (``groups``: label per particle, -1 none) is unhidden over at least ``share`` of its bins, hidden
    by ``hiders`` (a mask; a group's own members never hide it: they lie behind its frontmost particle
    in their bin, and ``tolerance`` >= 0).

    The largest x of the hiders in each bin of each group is a range maximum over the hiders sorted by
    y, so the cost is O((N + bins) log N) for all groups together.
    """
    if tolerance < 0:
        raise ValueError(f"tolerance = {tolerance}: must be >= 0 [a_p]")
    pos = np.asarray(positions, dtype=np.float64)
    g_all = np.asarray(groups, dtype=np.int64)
    idx = np.flatnonzero(g_all >= 0)
    result = np.zeros(n_groups, dtype=bool)
    if len(idx) == 0 or n_groups == 0:
        return result
    g = g_all[idx]
    x, y = pos[idx, 0], pos[idx, 1]
    origin = np.full(n_groups, np.inf)
    np.minimum.at(origin, g, y)
    b = bins(y, origin[g], bin_width)
    nb = np.zeros(n_groups, dtype=np.int64)
    np.maximum.at(nb, g, b + 1)
    offset = np.concatenate([[0], np.cumsum(nb)[:-1]])
    key = offset[g] + b
    front = np.full(int(nb.sum()), -np.inf)
    np.maximum.at(front, key, x)
    occupied = np.isfinite(front)
    owner = np.repeat(np.arange(n_groups), nb)
    local = np.arange(len(front)) - offset[owner]
    h = np.flatnonzero(np.asarray(hiders, dtype=bool))
    order = np.argsort(pos[h, 1], kind="stable")
    hy, hx = pos[h, 1][order], pos[h, 0][order]
    lo_edge = origin[owner] + local * bin_width
    lo = np.searchsorted(hy, lo_edge, side="left")
    hi = np.searchsorted(hy, lo_edge + bin_width, side="left")
    ahead = _range_max(hx, lo, hi)
    free = occupied & ~(ahead > front + tolerance)
    n_free = np.bincount(owner, weights=free, minlength=n_groups)
    n_occupied = np.bincount(owner, weights=occupied, minlength=n_groups)
    result[:] = (n_occupied > 0) & (n_free >= share * n_occupied)
    return result


@dataclass
class HeadDetection:
    """Everything :func:`find_heads` computed for one configuration.

    Attributes
    ----------
    n, n_prime : ndarray of int, shape (N,)
        The indices of Eq. 6.
    parts : ndarray of int, shape (N,)
        Aggregation part of each particle.
    criterion : ndarray of bool, shape (N,)
        Whether the particle passes index / max-in-part > fraction (the index chosen by ``index``).
    candidates : ndarray of int, shape (N,)
        Candidate group of each passing particle (after joining close groups), -1 for the others.
    labels : ndarray of int, shape (N,)
        Head of each particle (0 .. n_heads-1, ordered by mean y), -1 if in no head.
    rejected : dict
        Candidate id -> reason ("small" or "behind") for the candidates that are not heads.
    index : str
        "n" or "n_prime".
    """

    n: NDArray[np.int64]
    n_prime: NDArray[np.int64]
    parts: NDArray[np.int64]
    criterion: NDArray[np.bool_]
    candidates: NDArray[np.int64]
    labels: NDArray[np.int64]
    rejected: dict = field(default_factory=dict)
    index: str = "n_prime"

    @property
    def n_heads(self) -> int:
        """Number of separate heads."""
        return int(self.labels.max()) + 1 if len(self.labels) and self.labels.max() >= 0 else 0

    @property
    def heads(self) -> list[NDArray[np.int64]]:
        """Particle indices of each head."""
        return [np.flatnonzero(self.labels == h) for h in range(self.n_heads)]

    @property
    def in_head(self) -> NDArray[np.bool_]:
        """Whether each particle belongs to a head."""
        return self.labels >= 0

    @property
    def n_head_particles(self) -> int:
        """Number of particles in all heads together."""
        return int(np.count_nonzero(self.labels >= 0))


class HeadSettings(NamedTuple):
    """The settings of :func:`find_heads` that the readings vary (one point of a grid).

    Attributes
    ----------
    include_self : bool
        Whether n and n′ count the particle itself.
    aggregation : {"parts", "flow"}
        Where the criterion's maximum is taken.
    merge_distance : float
        Groups of one part closer than this are one head [a_p]; 0 switches merging off.
    min_size : int
        Smallest head [particles]; 0 or 1 switches the size test off.
    front_share : float
        The front test's share of unhidden bins; 0 switches the test off.
    """

    include_self: bool = True
    aggregation: str = "parts"
    merge_distance: float = MERGE_DISTANCE
    min_size: int = MIN_HEAD_SIZE
    front_share: float = FRONT_SHARE


def find_heads(
    positions: ArrayLike,
    index: str = "n_prime",
    *,
    cutoff: float = NEIGHBOUR_RADIUS,
    fraction: float = HEAD_FRACTION,
    min_size: int = MIN_HEAD_SIZE,
    merge_distance: float = MERGE_DISTANCE,
    front_tolerance: float = FRONT_TOLERANCE,
    front_share: float = FRONT_SHARE,
    bin_width: float = PROFILE_BIN,
    include_self: bool = True,
    aggregation: str = "parts",
) -> HeadDetection:
    """Detect the heads of a configuration in the plane of the slope (§4.1, Fig. 8).

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        (x, y) [a_p].
    index : {"n_prime", "n"}
        Which index of Eq. 6 the criterion uses (the paper adopts n′; Fig. 8a shows n).
    cutoff : float
        Counting radius [a_p].
    fraction : float
        Criterion index / index_max(part) > fraction.
    min_size : int
        Smallest head [particles]; 0 or 1 switches the size test off.
    merge_distance : float
        Groups of one part closer than this are one head [a_p]; 0 switches merging off.
    front_tolerance, front_share, bin_width : float
        The front test (see :func:`leads_front`); ``front_share=0`` switches it off.
    include_self : bool
        Whether n and n′ count the particle itself (the paper's sum does).
    aggregation : {"parts", "flow"}
        Where the criterion's maximum is taken: per aggregation part (the reading of rule 2), or over
        the whole flow (:class:`~powdercloud.analysis.readings.Readings`).

    Returns
    -------
    HeadDetection
    """
    setting = HeadSettings(include_self, aggregation, merge_distance, min_size, front_share)
    return find_heads_grid(positions, [setting], index, cutoff=cutoff, fraction=fraction, front_tolerance=front_tolerance, bin_width=bin_width)[0]


def find_heads_grid(
    positions: ArrayLike,
    settings: Sequence[HeadSettings],
    index: str = "n_prime",
    *,
    cutoff: float = NEIGHBOUR_RADIUS,
    fraction: float = HEAD_FRACTION,
    front_tolerance: float = FRONT_TOLERANCE,
    bin_width: float = PROFILE_BIN,
) -> list[HeadDetection]:
    """:func:`find_heads` of one configuration under each of ``settings``, every step computed once
    for all the settings that share it (the neighbour pairs and parts once; n and n′ per
    ``include_self``; the criterion and its groups per ``aggregation``; the candidates per
    ``merge_distance``; the size and front tests per ``min_size`` and ``front_share``).

    Returns
    -------
    list of HeadDetection
        One per setting, in order; equal to :func:`find_heads` with that setting.
    """
    pos = plane_positions(positions)
    if index not in ("n_prime", "n"):
        raise ValueError(f"unknown head index {index!r}; expected 'n_prime' or 'n'")
    for s in settings:
        if s.aggregation not in ("parts", "flow"):
            raise ValueError(f"unknown aggregation {s.aggregation!r}; expected 'parts' or 'flow'")
    pairs = neighbour_pairs(pos, cutoff)
    parts = components(len(pos), pairs)
    part_size = np.bincount(parts, minlength=parts.max() + 1 if len(parts) else 0)
    indices: dict[bool, tuple[NDArray[np.int64], NDArray[np.int64]]] = {}
    criteria: dict[tuple, tuple[NDArray[np.bool_], NDArray[np.int64]]] = {}
    candidates: dict[tuple, NDArray[np.int64]] = {}
    out = []
    for s in settings:
        if s.include_self not in indices:
            n = _counts(len(pos), pairs, s.include_self)
            indices[s.include_self] = (n, _sum_over_neighbours(n, pairs, s.include_self))
        n, n_prime = indices[s.include_self]
        key = (s.include_self, s.aggregation)
        if key not in criteria:
            values = n_prime if index == "n_prime" else n
            crit = relative_criterion(values, parts if s.aggregation == "parts" else np.zeros_like(parts), fraction)
            criteria[key] = (crit, group_components(crit, pairs))
        crit, groups = criteria[key]
        merged = (*key, float(s.merge_distance))
        if merged not in candidates:
            candidates[merged] = merge_close_groups(pos, groups, parts, s.merge_distance)
        cand = candidates[merged]
        n_cand = int(cand.max()) + 1 if len(cand) and cand.max() >= 0 else 0
        size = np.bincount(cand[cand >= 0], minlength=n_cand)
        small = size < s.min_size
        if s.front_share > 0:
            substantial = part_size[parts] >= max(s.min_size, 1)
            fronting = fronting_groups(pos, cand, n_cand, substantial, front_tolerance, s.front_share, bin_width)
        else:
            fronting = np.ones(n_cand, dtype=bool)
        rejected = {int(c): ("small" if small[c] else "behind") for c in np.flatnonzero(small | ~fronting)}
        accepted = np.flatnonzero(~small & fronting)
        mean_y = np.bincount(cand[cand >= 0], weights=pos[cand >= 0, 1], minlength=n_cand) / np.maximum(size, 1)
        relabel = np.full(n_cand + 1, -1, dtype=np.int64)  # the last slot maps -1 to -1
        relabel[accepted[np.argsort(mean_y[accepted], kind="stable")]] = np.arange(len(accepted))
        labels = relabel[cand]
        out.append(HeadDetection(n, n_prime, parts, crit, cand, labels, rejected, index))
    return out


def measure_heads(positions: ArrayLike, detection: HeadDetection | None = None, **kwargs) -> list[HeadShape]:
    """:func:`head_shape` of every head (detected with :func:`find_heads` and ``kwargs`` if not given)."""
    pos = plane_positions(positions)
    det = detection if detection is not None else find_heads(pos, **kwargs)
    return head_shapes(pos, det.labels, det.n_heads)
