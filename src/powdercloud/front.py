"""The flow's forefront (paper §3.1, §3.3): which particle leads, and where the front is.

The rule the run recorder writes into every run's observables and the analysis measures front
speeds with (:mod:`powdercloud.analysis.front`).  Positions are in units of a_p.

* The forefront particle is the one with the largest x (centre).  In the plane of the slope ("xy")
  it is taken over all particles; with the slope as a wall ("xz", "xyz") over the *first layer*,
  the particles touching or nearly touching the slope, ``z_i - a_i < FIRST_LAYER_GAP`` (0.5 a_p),
  as the paper measures v_f "from the particle on the slope (i.e., first layer)" (§3.3, Fig. 7).
  If no particle is that close to the slope (a cloud in the air), all particles are used.
* The front position x_f is the x of that particle's centre.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .state import get_plane

__all__ = ["FIRST_LAYER_GAP", "first_layer", "forefront_index", "front_position"]


def _positions(positions: ArrayLike) -> NDArray[np.float64]:
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3) or len(pos) == 0:
        raise ValueError(f"positions must have shape (N, 2) or (N, 3) with N >= 1, got {pos.shape}")
    return pos


FIRST_LAYER_GAP = 0.5
"""A particle is in the first layer on the slope if its gap to the slope ``z_i - a_i`` is below this [a_p]."""


def first_layer(positions: ArrayLike, radii: ArrayLike, gap: float = FIRST_LAYER_GAP) -> NDArray[np.bool_]:
    """Mask of the particles touching the slope: ``z_i - a_i < gap`` (z is the last coordinate) [a_p]."""
    pos = _positions(positions)
    a = np.asarray(radii, dtype=np.float64)
    return pos[:, -1] - a < gap


def forefront_index(positions: ArrayLike, radii: ArrayLike | None = None, plane: str = "xy", gap: float = FIRST_LAYER_GAP) -> int:
    """Index of the forefront particle: largest x, over the first layer where the slope is a wall.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Centres in the plane's coordinates, (x, y), (x, z) or (x, y, z) [a_p].
    radii : array_like, shape (N,), optional
        Radii [a_p]; needed where the slope is a wall ("xz", "xyz").
    plane : {"xy", "xz", "xyz", "free"}
    gap : float
        First-layer gap [a_p].
    """
    pos = _positions(positions)
    if not get_plane(plane).wall:
        return int(np.argmax(pos[:, 0]))
    if radii is None:
        raise ValueError("a front on the slope needs the radii to find the first layer")
    mask = first_layer(pos, radii, gap)
    if not mask.any():
        return int(np.argmax(pos[:, 0]))
    idx = np.flatnonzero(mask)
    return int(idx[np.argmax(pos[idx, 0])])


def front_position(positions: ArrayLike, radii: ArrayLike | None = None, plane: str = "xy", gap: float = FIRST_LAYER_GAP) -> float:
    """x of the forefront particle's centre [a_p] (see :func:`forefront_index`)."""
    pos = _positions(positions)
    return float(pos[forefront_index(pos, radii, plane, gap), 0])
