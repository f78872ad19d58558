"""Statistics of the paper's fits: a Gaussian for the head widths (Fig. 9b), a line for w_h against
a_p (Fig. 9c), and the tests of the report's rules: the sample skewness and the Kolmogorov distance to
the fitted Gaussian of many samples at once, and the Lilliefors critical value of that distance.

Lilliefors' test (Lilliefors 1967, J. Am. Stat. Assoc. 62, 399): the Kolmogorov–Smirnov distance D
between a sample's empirical distribution and the Gaussian of the sample's own mean and standard
deviation is smaller than against a Gaussian fixed in advance, so its critical values are smaller
than Kolmogorov's (about 0.886/√n at the 5 % level for n > 30, against 1.36/√n).  They have no
closed form: :func:`lilliefors_critical` computes them by Monte Carlo, on a grid of sample sizes
interpolated in log n (√n D_crit varies slowly), with a fixed seed.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from .record import Record

__all__ = [
    "GaussianFit",
    "LinearFit",
    "gaussian_fit",
    "linear_fit",
    "skewness",
    "normal_distance",
    "pooled_normality",
    "lilliefors_critical",
    "LILLIEFORS_SIZES",
]

LILLIEFORS_SIZES = (4, 5, 6, 8, 10, 13, 16, 20, 25, 30, 40, 50, 70, 100, 140, 200, 280, 400, 560, 800, 1000)
"""The sample sizes at which :func:`lilliefors_critical` simulates, interpolating between them."""
LILLIEFORS_DRAWS = 20_000
"""Simulated Gaussian samples per size."""
LILLIEFORS_5_PERCENT = {
    4: 0.3756356752252649, 5: 0.3445843235048282, 6: 0.32545900433266955, 8: 0.28746789569966086,
    10: 0.26114113458438065, 13: 0.23372144999791536, 16: 0.21257045388447512, 20: 0.19323868060862612,
    25: 0.17373027522154189, 30: 0.15866906702701297, 40: 0.13835873906778345, 50: 0.12488685882926703,
    70: 0.10625016035362402, 100: 0.08908457974210907, 140: 0.07525220071293409, 200: 0.06314837594967351,
    280: 0.05373100361576481, 400: 0.044971981441258364, 560: 0.03815758903663118, 800: 0.0319651270914665,
    1000: 0.028709418703540594,
}  # fmt: skip
"""The simulation's critical values at the 5 % level, by size (what :func:`lilliefors_critical` reads
for that level instead of simulating, 5 s a process; tests/test_stats.py simulates them again)."""


@dataclass(frozen=True)
class GaussianFit(Record):
    """A Gaussian fitted to values: their mean and sample standard deviation, and their number."""

    mean: float
    std: float
    n: int


@dataclass(frozen=True)
class LinearFit(Record):
    """A least-squares line y = slope x + intercept, and the slope of the line through the origin."""

    slope: float
    intercept: float
    slope_through_origin: float
    n: int


def gaussian_fit(values: ArrayLike) -> GaussianFit:
    """Maximum-likelihood Gaussian (mean, sample standard deviation) of the finite ``values``."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return GaussianFit(math.nan, math.nan, 0)
    return GaussianFit(float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0, int(len(v)))


def linear_fit(x: ArrayLike, y: ArrayLike) -> LinearFit:
    """Least-squares line y = slope x + intercept (slope through the origin too), of the finite pairs."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    through = float(np.dot(x, y) / np.dot(x, x)) if len(x) >= 1 and np.any(x != 0) else math.nan
    slope = intercept = math.nan
    if len(x) >= 2 and np.ptp(x) > 0:
        slope, intercept = (float(v) for v in np.polyfit(x, y, 1))
    return LinearFit(slope, intercept, through, int(len(x)))


def _rows(samples: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]]:
    """Samples as rows (NaN padding ignored): the values, their mask and each row's size."""
    x = np.atleast_2d(np.asarray(samples, dtype=np.float64))
    ok = np.isfinite(x)
    return x, ok, ok.sum(axis=-1).astype(np.float64)


def skewness(samples: ArrayLike) -> NDArray[np.float64]:
    """The sample skewness g1 = m3 / m2^(3/2) (biased moments, as :func:`scipy.stats.skew`) of each row of
    ``samples`` (shape (..., M), NaN entries left out); NaN for rows of fewer than 3 values."""
    x, ok, n = _rows(samples)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(ok, x, 0.0).sum(axis=-1) / n
        d = np.where(ok, x - mean[..., None], 0.0)
        m2, m3 = (d**2).sum(axis=-1) / n, (d**3).sum(axis=-1) / n
        g1 = m3 / m2**1.5
    return np.where(n >= 3, g1, np.nan)


def normal_distance(samples: ArrayLike) -> NDArray[np.float64]:
    """The Kolmogorov distance ``sup |F_n − Φ((x − mean)/sd)|`` of each row of ``samples`` (shape (..., M),
    NaN entries left out) to the Gaussian of its own mean and standard deviation (ddof 1), as
    ``scipy.stats.kstest(row, "norm", args=(mean, sd))``; NaN for rows of fewer than 3 values."""
    x, ok, n = _rows(samples)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(ok, x, 0.0).sum(axis=-1) / n
        sd = np.sqrt(np.where(ok, (x - mean[..., None]) ** 2, 0.0).sum(axis=-1) / (n - 1))
        z = np.sort(np.where(ok, x, np.inf), axis=-1)  # padding sorts last
        cdf = special.ndtr((z - mean[..., None]) / sd[..., None])
        i = np.arange(1, x.shape[-1] + 1, dtype=np.float64)
        inside = i <= n[..., None]
        gaps = np.maximum(i / n[..., None] - cdf, cdf - (i - 1) / n[..., None])
        d = np.where(inside, gaps, -np.inf).max(axis=-1)
    return np.where(n >= 3, d, np.nan)


def pooled_normality(blocks: Sequence[ArrayLike], multiplicity: ArrayLike, chunk: int = 256) -> NDArray[np.float64]:
    """:func:`skewness` and :func:`normal_distance` of many pools of whole blocks at once.

    Pool d is block r taken ``multiplicity[d, r]`` times (the resamples of replicas, each block a
    replica's values).  Both statistics follow from each block's power sums and its cumulative counts
    at the distinct values of all blocks: a pool's empirical distribution at a value is the
    multiplicity-weighted sum of its blocks' counts, so no pool is sorted, and the cost grows with the
    number of distinct values, not of pooled ones.  The distance is the supremum over those values of
    ``F(x) − Φ`` and ``Φ − F(x⁻)``, the same as over the pool's own values (elsewhere F does not jump).

    Parameters
    ----------
    blocks : sequence of array_like
        Each block's values (NaN left out).
    multiplicity : array_like of int, shape (D, R)
    chunk : int
        Pools evaluated together.

    Returns
    -------
    ndarray, shape (D, 2)
        Skewness and distance of each pool (NaN for a pool of fewer than 3 values).
    """
    values = [np.asarray(b, dtype=np.float64) for b in blocks]
    values = [v[np.isfinite(v)] for v in values]
    m = np.asarray(multiplicity, dtype=np.float64)
    owner = np.concatenate([np.full(len(v), k) for k, v in enumerate(values)] + [np.zeros(0, dtype=np.int64)]).astype(np.int64)
    flat = np.concatenate(values + [np.zeros(0)])
    out = np.full((len(m), 2), np.nan)
    if not len(flat):
        return out
    unique, inverse = np.unique(flat, return_inverse=True)
    counts = np.zeros((len(values), len(unique)))
    np.add.at(counts, (owner, inverse), 1.0)
    below_or_at = np.cumsum(counts, axis=1)
    sums = np.stack([np.bincount(owner, weights=flat**p, minlength=len(values)) for p in (0, 1, 2, 3)], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s0, s1, s2, s3 = (m @ sums).T
        mean = s1 / s0
        m2 = s2 / s0 - mean**2
        m3 = s3 / s0 - 3 * mean * s2 / s0 + 2 * mean**3
        skew = m3 / m2**1.5
        sd = np.sqrt(m2 * s0 / (s0 - 1))
        for lo in range(0, len(m), chunk):
            rows = slice(lo, lo + chunk)
            n = s0[rows, None]
            at = m[rows] @ below_or_at / n
            before = at - m[rows] @ counts / n
            cdf = special.ndtr((unique[None, :] - mean[rows, None]) / sd[rows, None])
            out[rows, 1] = np.maximum(at - cdf, cdf - before).max(axis=1)
    out[:, 0] = skew
    out[s0 < 3] = np.nan
    return out


@functools.cache
def _simulated_critical(n: int, level: float) -> float:
    rng = np.random.default_rng(n)
    d = normal_distance(rng.standard_normal((LILLIEFORS_DRAWS, n)))
    return float(np.quantile(d, 1.0 - level))


def lilliefors_critical(n: ArrayLike, level: float = 0.05) -> NDArray[np.float64]:
    """The critical value of :func:`normal_distance` for samples of size ``n`` from a Gaussian: the
    distance exceeded with probability ``level`` (Monte Carlo at :data:`LILLIEFORS_SIZES`, √n D_crit
    interpolated linearly in log n between them, and held at its value for the largest size beyond it,
    where it has converged to within a percent; NaN below 4).

    Raises
    ------
    ValueError
        For a level outside (0, 1).
    """
    if not 0 < level < 1:
        raise ValueError(f"level = {level}: give a probability in (0, 1)")
    sizes = np.asarray(n, dtype=np.float64)
    grid = np.array(LILLIEFORS_SIZES, dtype=np.float64)
    known = LILLIEFORS_5_PERCENT if level == 0.05 else {}
    scaled = np.array([(known[m] if m in known else _simulated_critical(m, level)) * math.sqrt(m) for m in LILLIEFORS_SIZES])
    with np.errstate(invalid="ignore", divide="ignore"):
        value = np.interp(np.log(np.maximum(sizes, 1.0)), np.log(grid), scaled) / np.sqrt(sizes)
    return np.where(sizes >= LILLIEFORS_SIZES[0], value, np.nan)
