"""The head in the vertical section: frontal angle φ_f (paper §4.3, Fig. 10) and head–tail thickness (§3.3).

Pure functions on arrays in units of the mean radius a_p; positions are (x, z) with x down the slope
and z the height above it (the slope is z = 0).  Rules (docs/model.md):

**Surface chain.**  Start at the forefront particle of the flow, the one of largest x over all
particles (at a raised nose it sits above the slope; the particles below it are never reached, as
the chain only climbs).  From the current particle c, the candidates are the particles j with centre
distance ``r_cj < 3 a_p`` ("three particle radiuses") that lie strictly higher, ``z_j - z_c > 0``,
i.e. at a direction angle ``ϕ = atan2(z_j - z_c, x_j - x_c)`` in the open range (0°, 180°) above
the slope direction.  The next particle is the candidate of *smallest* ϕ, measured from the downslope
direction +x: the outermost one, so the chain wraps the outside of the head like a gift-wrapping
walk (ties, which need exactly equal angles, go to the nearer particle).  That is the default reading
of "the neighbor particle is selected within 3 a_p"; the other takes the *nearest* candidate
(``pick="nearest"``, :class:`~powdercloud.analysis.readings.Readings`).  The chain stops when no
particle within 3 a_p lies higher.  It always ends, because z increases strictly at every step.

**Angle.**  A straight line is fitted to the centres of the chain by (total) least squares, i.e. the
principal axis of the points, which treats x and z alike and so handles a vertical face.  φ_f is the
angle between that line and the slope, measured inside the flow from the downslope direction:
``φ_f = atan2(d_z, -d_x)`` for the line's direction d pointing up (d_z ≥ 0), so a face leaning back
over the flow has φ_f < 90°, a vertical face 90° and an overhanging nose more than 90°.  A chain of
one particle has no angle (NaN).

**Thickness ratio.**  The flow's top profile is ``h(x) = max (z_i + a_i)`` over the particles in
bins of 2 a_p along x.  The head thickness is the largest h over the front half of the flow's
extent [x_min, x_max]; the tail thickness is the median h over the occupied bins of the rear half;
the ratio is head / tail.  The paper's head–tail structure has a ratio above 2 (§3.3).

**Head region.**  The particles ahead of the neck, the first bin behind the profile's highest one
whose top height is below half the head's (:func:`head_region`; used for the head's order ψ6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "SEARCH_RADIUS",
    "surface_chain",
    "fit_frontal_angle",
    "FrontalAngle",
    "frontal_angle",
    "top_profile",
    "Thickness",
    "thickness_ratio",
    "head_region",
]

SEARCH_RADIUS = 3.0
"""Search range of the surface chain [a_p] (§4.3: "three particle radiuses")."""
PROFILE_BIN = 2.0
"""Bin of the top-height profile along x [a_p]."""


def _section_positions(positions: ArrayLike) -> NDArray[np.float64]:
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2 or len(pos) == 0:
        raise ValueError(f"positions must have shape (N, 2) (x, z) [a_p] with N >= 1, got {pos.shape}")
    return pos


def surface_chain(
    positions: ArrayLike, start: int | None = None, radius: float = SEARCH_RADIUS, min_rise: float = 0.0, pick: str = "outermost"
) -> NDArray[np.int64]:
    """Indices of the surface chain of Fig. 10, from the forefront particle up the front of the head.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        (x, z) [a_p].
    start : int, optional
        First particle; default the one of largest x.
    radius : float
        Search range [a_p]: candidates have centre distance < radius.
    min_rise : float
        Candidates must lie higher than the current particle by more than this [a_p] (0: strictly higher).
    pick : {"outermost", "nearest"}
        The next particle: the candidate of smallest angle from the downslope direction (ties to the
        nearer), or the nearest candidate (ties to the smaller angle)
        (:class:`~powdercloud.analysis.readings.Readings`).
    """
    if pick not in ("outermost", "nearest"):
        raise ValueError(f"unknown chain pick {pick!r}; expected 'outermost' or 'nearest'")
    pos = _section_positions(positions)
    current = int(np.argmax(pos[:, 0])) if start is None else int(start)
    chain = [current]
    while True:
        d = pos - pos[current]
        r2 = np.einsum("ij,ij->i", d, d)
        cand = np.flatnonzero((r2 < radius * radius) & (d[:, 1] > min_rise))
        if len(cand) == 0:
            break
        phi = np.arctan2(d[cand, 1], d[cand, 0])
        order = np.lexsort((r2[cand], phi) if pick == "outermost" else (phi, r2[cand]))  # lexsort: last key first
        current = int(cand[order[0]])
        chain.append(current)
    return np.array(chain, dtype=np.int64)


def fit_frontal_angle(points: ArrayLike) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """φ_f [degrees] of the total-least-squares line through ``points`` (M, 2), with its centroid and
    upward unit direction.  NaN (and NaN direction) for fewer than two distinct points."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    centre = p.mean(axis=0) if len(p) else np.full(2, np.nan)
    if len(p) < 2 or np.allclose(p, p[0]):
        return float("nan"), centre, np.full(2, np.nan)
    _, _, vt = np.linalg.svd(p - centre, full_matrices=False)
    d = vt[0]
    if d[1] < 0 or (d[1] == 0 and d[0] > 0):
        d = -d
    return float(np.degrees(np.arctan2(d[1], -d[0]))), centre, d


@dataclass(frozen=True)
class FrontalAngle:
    """The frontal-angle construction of one configuration.

    Attributes
    ----------
    phi_f : float
        Frontal angle [degrees]; NaN if the chain has a single particle.
    chain : ndarray of int
        Surface chain, starting with the forefront particle (green in Fig. 10) then the red ones.
    centre, direction : ndarray, shape (2,)
        A point of the fitted line and its upward unit direction [a_p].
    excluded : ndarray of int
        Particles below the forefront particle near the front (blue in Fig. 10): within
        ``radius`` in x of the forefront and lower than it.
    """

    phi_f: float
    chain: NDArray[np.int64]
    centre: NDArray[np.float64]
    direction: NDArray[np.float64]
    excluded: NDArray[np.int64]


def frontal_angle(positions: ArrayLike, radius: float = SEARCH_RADIUS, min_rise: float = 0.0, pick: str = "outermost") -> FrontalAngle:
    """Frontal angle φ_f of a configuration in the x–z plane (§4.3, Fig. 10); see the module notes
    (``pick``: :func:`surface_chain`)."""
    pos = _section_positions(positions)
    chain = surface_chain(pos, None, radius, min_rise, pick)
    phi, centre, direction = fit_frontal_angle(pos[chain])
    tip = pos[chain[0]]
    excluded = np.flatnonzero((pos[:, 1] < tip[1]) & (pos[:, 0] > tip[0] - radius))
    return FrontalAngle(phi, chain, centre, direction, excluded)


def top_profile(positions: ArrayLike, radii: ArrayLike, bin_width: float = PROFILE_BIN) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Top of the flow, ``max(z_i + a_i)`` per bin of ``bin_width`` along x: (bin centres, heights),
    occupied bins only, ordered by x [a_p]."""
    pos = _section_positions(positions)
    a = np.asarray(radii, dtype=np.float64)
    x0 = pos[:, 0].min()
    b = np.floor((pos[:, 0] - x0) / bin_width).astype(np.int64)
    h = np.full(int(b.max()) + 1, -np.inf)
    np.maximum.at(h, b, pos[:, 1] + a)
    occ = np.isfinite(h)
    centres = x0 + (np.arange(len(h)) + 0.5) * bin_width
    return centres[occ], h[occ]


@dataclass(frozen=True)
class Thickness:
    """Head and tail thickness of the flow in the x–z plane [a_p] and their ratio."""

    head: float
    tail: float

    @property
    def ratio(self) -> float:
        """head / tail."""
        return self.head / self.tail if self.tail > 0 else float("nan")


def thickness_ratio(positions: ArrayLike, radii: ArrayLike, bin_width: float = PROFILE_BIN) -> Thickness:
    """Head thickness (largest top height in the front half of the flow's x-extent) and tail thickness
    (median top height of the occupied bins in the rear half) [a_p]."""
    pos = _section_positions(positions)
    xc, h = top_profile(pos, radii, bin_width)
    mid = 0.5 * (pos[:, 0].min() + pos[:, 0].max())
    front, rear = h[xc >= mid], h[xc < mid]
    head = float(front.max()) if len(front) else float("nan")
    tail = float(np.median(rear)) if len(rear) else float("nan")
    return Thickness(head, tail)


def head_region(positions: ArrayLike, radii: ArrayLike, bin_width: float = PROFILE_BIN) -> NDArray[np.bool_]:
    """The particles of the head in the x–z plane: from the front back to the neck.

    The head's height H is the largest top height ``h(x)`` (:func:`top_profile`); walking the
    profile back from its highest bin, the neck is the first bin lower than H / 2 (or the rear end of
    the flow).  The head is every particle ahead of the neck [a_p].
    """
    pos = _section_positions(positions)
    xc, h = top_profile(pos, radii, bin_width)
    top = int(np.argmax(h))
    behind = np.flatnonzero(h[:top] < 0.5 * h[top])
    neck = xc[behind[-1]] + 0.5 * bin_width if len(behind) else -np.inf
    return pos[:, 0] >= neck
