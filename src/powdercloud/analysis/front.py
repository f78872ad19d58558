"""The moving front: front positions over frames, front speed and velocities relative to the front (paper §3).

Pure functions on arrays.  Lengths are in units of the mean radius a_p, times and velocities in any
consistent units (the engine's dimensionless ones, or SI); the normalised speed v_f / v_s (Eq. 5) is
unit-free as long as v_f and v_s are in the same units.

Rules (docs/model.md):

* The forefront particle and the front position are those of :mod:`powdercloud.front` (largest x;
  in the vertical section over the first layer on the slope), re-exported here.
* The front speed is the centred difference of x_f over ``±half_window`` frames,
  ``v_f(t_k) = (x_f(t_{k+h}) - x_f(t_{k-h})) / (t_{k+h} - t_{k-h})``, the window being cut to the
  available frames at both ends (so the first and last values are one-sided differences).  It is
  exact for a front moving at constant speed and handles uneven frame times.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..front import FIRST_LAYER_GAP, first_layer, forefront_index, front_position

__all__ = [
    "FIRST_LAYER_GAP",
    "first_layer",
    "forefront_index",
    "front_position",
    "front_positions",
    "front_speed",
    "normalized_front_speed",
    "relative_velocities",
]


def front_positions(positions: ArrayLike, radii: ArrayLike | None = None, plane: str = "xy", gap: float = FIRST_LAYER_GAP) -> NDArray[np.float64]:
    """Front position of every frame: positions of shape (F, N, D) -> x_f of shape (F,) [a_p]."""
    frames = np.asarray(positions, dtype=np.float64)
    if frames.ndim != 3:
        raise ValueError(f"positions of frames must have shape (F, N, D), got {frames.shape}")
    return np.array([front_position(p, radii, plane, gap) for p in frames])


def front_speed(times: ArrayLike, x_front: ArrayLike, half_window: int = 1) -> NDArray[np.float64]:
    """Front speed by centred differences over ``±half_window`` frames (one-sided at the ends).

    Parameters
    ----------
    times : array_like, shape (F,)
        Strictly increasing frame times.
    x_front : array_like, shape (F,)
        Front position at each time (units of length L).
    half_window : int
        Half-width h of the difference stencil in frames, h >= 1.

    Returns
    -------
    ndarray, shape (F,)
        v_f in L per unit of ``times``; NaN everywhere if there are fewer than two frames.
    """
    t = np.asarray(times, dtype=np.float64)
    x = np.asarray(x_front, dtype=np.float64)
    if t.shape != x.shape or t.ndim != 1:
        raise ValueError(f"times and x_front must be 1-D of the same length, got {t.shape} and {x.shape}")
    if int(half_window) < 1:
        raise ValueError(f"half_window must be >= 1, got {half_window!r}")
    if len(t) < 2:
        return np.full(len(t), np.nan)
    if np.any(np.diff(t) <= 0):
        raise ValueError("frame times must be strictly increasing")
    h = int(half_window)
    k = np.arange(len(t))
    lo = np.clip(k - h, 0, len(t) - 1)
    hi = np.clip(k + h, 0, len(t) - 1)
    return (x[hi] - x[lo]) / (t[hi] - t[lo])


def normalized_front_speed(times: ArrayLike, x_front: ArrayLike, v_s: float, half_window: int = 1) -> NDArray[np.float64]:
    """v_f / v_s (paper Eq. 5 and Figs. 5a, 6d, 7d); ``v_s`` in the units of ``x_front / times``."""
    if not v_s > 0:
        raise ValueError(f"single-particle speed v_s must be positive, got {v_s!r}")
    return front_speed(times, x_front, half_window) / v_s


def relative_velocities(velocities: ArrayLike, v_f: float) -> NDArray[np.float64]:
    """Velocities seen from the front: ``(v_x - v_f, v_y)`` (paper Fig. 5b, 7b)."""
    v = np.array(velocities, dtype=np.float64)
    v[:, 0] -= v_f
    return v
