"""The size of a head in the plane of the slope (§4.1, Fig. 8c): its width w_h and layer thickness l_h
from four target particles.

Pure functions on arrays in units of the mean radius a_p; positions are (x, y) with x down the slope
and y across it.  The rule (docs/model.md, Analysis §2): the two outermost head particles in y (w_h
is the difference of their y), the forefront of the outer edge (largest x) and the forefront of the
inner edge: the inner (upslope, concave) edge is the rearmost head particle in each lateral bin of
:data:`PROFILE_BIN`, its forefront the one of largest x among the bins of the central half of the
head's width (the horn tips and rounded ends, where front and rear edges meet, are left out).
l_h is the x of the outer forefront minus the x of the inner forefront.  :func:`head_shapes` measures
every head of a configuration at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["PROFILE_BIN", "Targets", "HeadShape", "head_shape", "head_shapes", "bins", "plane_positions", "as_index"]

PROFILE_BIN = 4.0
"""Width of the lateral bins of the front and rear edges [a_p]: the counting radius of Eq. 6 (two
particle diameters), so that every bin of a packed edge holds an edge particle."""


def plane_positions(positions: ArrayLike) -> NDArray[np.float64]:
    """Positions as (N, 2) (x, y) [a_p], or a ValueError naming the shape given."""
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"positions must have shape (N, 2) (x, y) [a_p], got {pos.shape}")
    return pos


def as_index(sel: ArrayLike, n: int) -> NDArray[np.int64]:
    """Particle indices from indices or a boolean mask of ``n`` particles."""
    a = np.asarray(sel)
    if a.dtype == bool:
        if a.shape != (n,):
            raise ValueError(f"a mask must have shape ({n},), got {a.shape}")
        return np.flatnonzero(a)
    return np.asarray(a, dtype=np.int64).ravel()


def bins(y: NDArray[np.float64], origin: float | NDArray[np.float64], width: float) -> NDArray[np.int64]:
    """The lateral bin of each y, counted from ``origin`` (one, or each point's own) in bins of ``width``."""
    return np.floor((y - origin) / width).astype(np.int64)


class Targets(NamedTuple):
    """The four target particles of a head (Fig. 8c), indices into the positions."""

    left: int
    """Smallest y."""
    right: int
    """Largest y."""
    outer: int
    """The forefront of the outer edge (largest x)."""
    inner: int
    """The forefront of the inner edge."""


@dataclass(frozen=True)
class HeadShape:
    """Size of one head (Fig. 8c), distances between particle centres [a_p].

    Attributes
    ----------
    w_h : float
        Width: y of the outermost particle on one side minus that on the other.
    l_h : float
        Layer thickness: x of the outer forefront minus x of the inner forefront.
    targets : Targets
        The four target particles (indices into the positions): ``left`` (smallest y), ``right``
        (largest y), ``outer`` (forefront of the outer edge), ``inner`` (forefront of the inner edge).
    n_particles : int
        Number of particles in the head.
    """

    w_h: float
    l_h: float
    targets: Targets
    n_particles: int

    @property
    def aspect(self) -> float:
        """w_h / l_h (NaN if l_h is 0)."""
        return self.w_h / self.l_h if self.l_h > 0 else float("nan")


def head_shape(positions: ArrayLike, members: ArrayLike, bin_width: float = PROFILE_BIN) -> HeadShape:
    """Width w_h and layer thickness l_h of one head from its four target particles (Fig. 8c).

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        (x, y) of all particles [a_p].
    members : array_like of int or bool mask
        The head's particles.
    bin_width : float
        Lateral bin of the inner (rear) edge [a_p].
    """
    pos = plane_positions(positions)
    mem = as_index(members, len(pos))
    if len(mem) == 0:
        raise ValueError("a head needs at least one particle")
    labels = np.full(len(pos), -1, dtype=np.int64)
    labels[mem] = 0
    return head_shapes(pos, labels, 1, bin_width)[0]


def _first_per_group(group: NDArray[np.int64], *keys: NDArray) -> NDArray[np.int64]:
    """Index of the first element of each group in the order of ``keys`` (the first key most
    significant), ties broken by position; one per group present, in group order."""
    order = np.lexsort((np.arange(len(group)), *keys[::-1], group))
    g = group[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = g[1:] != g[:-1]
    return order[first]


def head_shapes(positions: ArrayLike, labels: ArrayLike, n_heads: int, bin_width: float = PROFILE_BIN) -> list[HeadShape]:
    """:func:`head_shape` of every head at once (``labels``: the head of each particle, -1 none;
    heads 0 .. n_heads-1, each with at least one particle); the same targets, ties between equal
    coordinates broken by the lower particle index."""
    pos = plane_positions(positions)
    lab = np.asarray(labels, dtype=np.int64)
    mem = np.flatnonzero(lab >= 0)
    if n_heads == 0:
        return []
    h = lab[mem]
    x, y = pos[mem, 0], pos[mem, 1]
    left, right, outer = (mem[_first_per_group(h, k)] for k in (y, -y, -x))
    y_lo, y_hi = y[_first_per_group(h, y)], y[_first_per_group(h, -y)]
    width = y_hi - y_lo
    b = bins(y, y_lo[h], bin_width)
    rear = _first_per_group(h * (int(b.max()) + 1) + b, x)  # the rearmost particle of each lateral bin
    rh, rb = h[rear], b[rear]
    centres = y_lo[rh] + (rb + 0.5) * bin_width
    central = (centres >= y_lo[rh] + width[rh] / 4) & (centres <= y_hi[rh] - width[rh] / 4)
    none = np.bincount(rh, weights=central, minlength=n_heads) == 0
    cand = rear[central | none[rh]]  # a head with no central bin takes all its bins
    inner = mem[cand[_first_per_group(h[cand], -x[cand], b[cand])]]
    size = np.bincount(h, minlength=n_heads)
    return [
        HeadShape(
            w_h=float(width[k]),
            l_h=float(pos[outer[k], 0] - pos[inner[k], 0]),
            targets=Targets(int(left[k]), int(right[k]), int(outer[k]), int(inner[k])),
            n_particles=int(size[k]),
        )
        for k in range(n_heads)
    ]
