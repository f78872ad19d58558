"""Statistics across replicas: mean and standard deviation at matching times (paper: "the mean and
standard deviation of 20 simulations", Figs. 5a, 6d, 7d, 9a, 10c).

Rules (docs/model.md):

* Replicas written with the same frame times are compared frame by frame.  Otherwise each series is
  interpolated linearly onto a common grid: the first replica's times inside the span that every
  replica covers.
* Missing values (NaN: no head found, a one-particle chain) are left out of that time's statistics;
  ``count`` says how many replicas contributed.
* The standard deviation is the sample one (``ddof=1``) unless told otherwise; with one replica it is 0.
* The sample times of the head-size and angle series are ``t_k = k t_end / 20``, k = 1..20 (§4.2:
  Δt = 1, 0.5, 0.25 ms for t_end = 20, 10, 5 ms, "the number of data is fixed as 20").
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..facts import SAMPLES
from .record import Record

__all__ = ["sample_times", "nearest_frames", "mean_std", "common_grid", "Band", "ensemble_band", "pooled"]


def sample_times(t_end: float, count: int = SAMPLES) -> NDArray[np.float64]:
    """``k t_end / count`` for k = 1..count, in the units of ``t_end``; by default the paper's 20
    (:data:`powdercloud.facts.SAMPLES`)."""
    if not (t_end > 0 and count >= 1):
        raise ValueError(f"need t_end > 0 and count >= 1, got {t_end!r}, {count!r}")
    return t_end * np.arange(1, count + 1) / count


def nearest_frames(times: ArrayLike, targets: ArrayLike) -> NDArray[np.int64]:
    """Index of the frame nearest to each target time (``times`` increasing)."""
    t = np.asarray(times, dtype=np.float64)
    q = np.asarray(targets, dtype=np.float64)
    hi = np.clip(np.searchsorted(t, q), 1, len(t) - 1) if len(t) > 1 else np.zeros(len(q), dtype=np.int64)
    if len(t) <= 1:
        return hi.astype(np.int64)
    lo = hi - 1
    return np.where(np.abs(t[lo] - q) <= np.abs(t[hi] - q), lo, hi).astype(np.int64)


def mean_std(values: ArrayLike, ddof: int = 1) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Mean, standard deviation and count over axis 0 (replicas), ignoring NaN.

    Parameters
    ----------
    values : array_like, shape (R, ...)
        One row per replica.
    ddof : int
        Delta degrees of freedom of the standard deviation (1: sample standard deviation).

    Returns
    -------
    mean, std, count : ndarrays of shape values.shape[1:]
        NaN mean where no replica has a value; std 0 where only one has.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 0 or v.shape[0] == 0:
        raise ValueError("need at least one replica")
    count = np.sum(np.isfinite(v), axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(v, axis=0)
        std = np.where(count > ddof, np.nanstd(v, axis=0, ddof=ddof), 0.0) if v.shape[0] > 0 else np.zeros_like(mean)
    std = np.where(count > 0, std, np.nan)
    return mean, std, count.astype(np.int64)


def common_grid(times_list: Sequence[ArrayLike]) -> NDArray[np.float64]:
    """The first replica's times within the span all replicas cover."""
    if not times_list:
        raise ValueError("need at least one replica")
    ts = [np.asarray(t, dtype=np.float64) for t in times_list]
    lo = max(t[0] for t in ts)
    hi = min(t[-1] for t in ts)
    t0 = ts[0]
    eps = 1e-9 * max(abs(hi), 1e-300)
    return t0[(t0 >= lo - eps) & (t0 <= hi + eps)]


@dataclass(frozen=True)
class Band(Record):
    """Mean ± standard deviation of a quantity across replicas on a common time grid (``count``: the
    replicas with a finite value at each time)."""

    times: NDArray[np.float64]
    mean: NDArray[np.float64]
    std: NDArray[np.float64]
    count: NDArray[np.int64]

    INTS: ClassVar[tuple[str, ...]] = ("count",)


def ensemble_band(times_list: list[ArrayLike], values_list: list[ArrayLike], ddof: int = 1) -> Band:
    """Mean and standard deviation of replicas' series ``values_list[r](times_list[r])`` at matching times.

    Series on identical times are compared frame by frame; others are interpolated linearly onto
    :func:`common_grid` (NaN values stay NaN: interpolation uses the finite points around them only
    where both neighbours are finite).
    """
    if len(times_list) != len(values_list) or not times_list:
        raise ValueError("need one time series per replica, at least one")
    ts = [np.asarray(t, dtype=np.float64) for t in times_list]
    vs = [np.asarray(v, dtype=np.float64) for v in values_list]
    for t, v in zip(ts, vs):
        if t.shape != v.shape:
            raise ValueError(f"times and values differ in shape: {t.shape} vs {v.shape}")
    same = all(len(t) == len(ts[0]) and np.allclose(t, ts[0], rtol=1e-9, atol=0) for t in ts)
    if same:
        grid = ts[0]
        rows = np.vstack(vs)
    else:
        grid = common_grid(ts)
        rows = np.vstack([_interp_nan(grid, t, v) for t, v in zip(ts, vs)])
    mean, std, count = mean_std(rows, ddof)
    return Band(grid, mean, std, count)


def _interp_nan(grid: NDArray, t: NDArray, v: NDArray) -> NDArray:
    out = np.interp(grid, t, np.nan_to_num(v))
    bad = ~np.isfinite(v)
    if bad.any():
        # a grid point is missing if either bracketing sample is
        hi = np.clip(np.searchsorted(t, grid), 0, len(t) - 1)
        lo = np.clip(hi - 1, 0, len(t) - 1)
        exact = np.isclose(t[hi], grid)
        miss = np.where(exact, bad[hi], bad[hi] | bad[lo])
        out[miss] = np.nan
    return out


def pooled(values_list: list[ArrayLike]) -> NDArray[np.float64]:
    """All finite values of all replicas in one array (e.g. every head width at the final time, Fig. 9b)."""
    parts = [np.asarray(v, dtype=np.float64).ravel() for v in values_list]
    if not parts:
        return np.zeros(0)
    allv = np.concatenate(parts)
    return allv[np.isfinite(allv)]
