"""The analysis of 3D clouds on the slope (plane "xyz"): heads, the front's lobes and clefts, and the
frontal angle in vertical slices across the front.

Pure functions on arrays (positions (N, 3) in units of a_p, x down the slope, y across, z up from
it).  The rules carry the paper's over to 3D (docs/model.md, Analysis §8):

* **Heads.**  Eq. 6 in 3D: n_i counts the particles within 4 a_p (a sphere), n′_i sums n_j over
  them; a particle is a head particle if n′_i / n′_max > 1/4 in its aggregation part (the connected
  components of the 4 a_p neighbour graph); heads are the connected groups of head particles with at
  least :data:`MIN_HEAD_SIZE_3D` members (one counting sphere of a close packing, 43 particles) that
  reach the front: some member within :data:`~powdercloud.analysis.heads.FRONT_TOLERANCE` of the
  front profile over its y-range.  Each head's width (y extent), length (x extent) and height (z top).
* **Front profile.**  In bins of 4 a_p across the slope, the largest x of the particles there (in
  the first layer, z - a < 0.5 a_p, where the bin has any; else of all).
* **Lobes and clefts.**  The peaks and troughs of that profile, smoothed over three bins, whose
  prominence exceeds ``prominence`` (2 a_p; scipy's ``find_peaks``); their number and the mean
  spacing of the lobes.
* **Slices.**  Bins of ``width`` (6 a_p) across the slope; in each with at least 10 particles, the
  frontal angle of §4.3 (:func:`~powdercloud.analysis.angle.frontal_angle`) of its (x, z) projection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import find_peaks

from . import angle as angle_mod
from .front import FIRST_LAYER_GAP
from .heads import FRONT_TOLERANCE, HEAD_FRACTION, NEIGHBOUR_RADIUS, aggregation_parts, density_indices, group_components, relative_criterion

__all__ = ["MIN_HEAD_SIZE_3D", "PROFILE_BIN_3D", "Head3D", "find_heads_3d", "front_profile", "LobesClefts", "lobes_and_clefts", "slice_angles"]

MIN_HEAD_SIZE_3D = 43
"""Smallest 3D head: the particles within 4 a_p of one in a close packing at contact (1 + 12 + 6 + 24)."""
PROFILE_BIN_3D = 4.0
"""Bin across the slope of the front profile [a_p] (the counting radius, as in the plane)."""


def _cloud(positions: ArrayLike) -> NDArray[np.float64]:
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"positions must have shape (N, 3) (x, y, z) [a_p], got {pos.shape}")
    return pos


def front_profile(positions: ArrayLike, radii: ArrayLike, bin_width: float = PROFILE_BIN_3D) -> tuple[NDArray, NDArray]:
    """(bin centres in y, front x) over the occupied bins across the slope [a_p]."""
    pos = _cloud(positions)
    a = np.asarray(radii, dtype=np.float64)
    y0 = pos[:, 1].min()
    b = np.floor((pos[:, 1] - y0) / bin_width).astype(np.int64)
    layer = pos[:, 2] - a < FIRST_LAYER_GAP
    nb = int(b.max()) + 1
    front_all = np.full(nb, -np.inf)
    front_layer = np.full(nb, -np.inf)
    np.maximum.at(front_all, b, pos[:, 0])
    np.maximum.at(front_layer, b[layer], pos[layer, 0])
    x = np.where(np.isfinite(front_layer), front_layer, front_all)
    occ = np.isfinite(x)
    return (y0 + (np.arange(nb) + 0.5) * bin_width)[occ], x[occ]


@dataclass(frozen=True)
class Head3D:
    """One head of a 3D cloud: its particles and size [a_p]."""

    members: NDArray[np.int64]
    width: float
    length: float
    height: float

    @property
    def n_particles(self) -> int:
        return int(len(self.members))


def find_heads_3d(
    positions: ArrayLike, radii: ArrayLike, *, cutoff: float = NEIGHBOUR_RADIUS, fraction: float = HEAD_FRACTION, min_size: int = MIN_HEAD_SIZE_3D
) -> list[Head3D]:
    """The heads of a 3D cloud (module docstring), ordered across the slope."""
    pos = _cloud(positions)
    a = np.asarray(radii, dtype=np.float64)
    _, n_prime, pairs = density_indices(pos, cutoff)
    parts = aggregation_parts(len(pos), pairs)
    groups = group_components(relative_criterion(n_prime, parts, fraction), pairs)
    yc, xf = front_profile(pos, a)
    heads = []
    for g in range(int(groups.max()) + 1 if groups.size and groups.max() >= 0 else 0):
        mem = np.flatnonzero(groups == g)
        if len(mem) < min_size:
            continue
        y_lo, y_hi = pos[mem, 1].min(), pos[mem, 1].max()
        span = (yc >= y_lo - PROFILE_BIN_3D) & (yc <= y_hi + PROFILE_BIN_3D)
        if not span.any() or pos[mem, 0].max() < xf[span].max() - FRONT_TOLERANCE:
            continue
        heads.append(Head3D(mem, float(y_hi - y_lo), float(np.ptp(pos[mem, 0])), float((pos[mem, 2] + a[mem]).max())))
    return sorted(heads, key=lambda h: float(pos[h.members, 1].mean()))


@dataclass(frozen=True)
class LobesClefts:
    """The front's lobes (maxima) and clefts (minima) across the slope."""

    lobes: NDArray[np.float64]
    clefts: NDArray[np.float64]

    @property
    def spacing(self) -> float:
        """Mean distance between neighbouring lobes [a_p]; NaN with fewer than two."""
        return float(np.mean(np.diff(np.sort(self.lobes)))) if len(self.lobes) > 1 else float("nan")


def lobes_and_clefts(positions: ArrayLike, radii: ArrayLike, prominence: float = 2.0) -> LobesClefts:
    """The lobes and clefts of the front profile (module docstring) [a_p]."""
    yc, xf = front_profile(positions, radii)
    if len(xf) < 3:
        return LobesClefts(np.zeros(0), np.zeros(0))
    smooth = np.convolve(np.pad(xf, 1, mode="edge"), np.ones(3) / 3, mode="valid")
    lobes = yc[find_peaks(smooth, prominence=prominence)[0]]
    clefts = yc[find_peaks(-smooth, prominence=prominence)[0]]
    return LobesClefts(np.array(lobes), np.array(clefts))


def slice_angles(positions: ArrayLike, width: float = 6.0, min_particles: int = 10) -> tuple[NDArray, NDArray]:
    """(slice centres in y, frontal angle φ_f [deg]) of every vertical slice across the front."""
    pos = _cloud(positions)
    y0 = pos[:, 1].min()
    b = np.floor((pos[:, 1] - y0) / width).astype(np.int64)
    centres, angles = [], []
    for k in range(int(b.max()) + 1):
        sel = b == k
        if sel.sum() < min_particles:
            continue
        centres.append(y0 + (k + 0.5) * width)
        angles.append(angle_mod.frontal_angle(pos[sel][:, [0, 2]]).phi_f)
    return np.array(centres), np.array(angles)
