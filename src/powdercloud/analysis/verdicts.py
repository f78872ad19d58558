"""Verdicts that can fail: a claim of the paper tested as it is stated, on a statistic of our replicas
with its interval from a bootstrap over replicas.

The interval.  Replicas are the independent units (heads, samples and particles of one run are
correlated), so an interval resamples whole replicas: draw R of the R replicas with replacement,
compute the statistic on the draw, repeat (:data:`DRAWS` times, a fixed seed so that a report is
reproducible), and take the central 95 % of the values (:func:`bootstrap`; :func:`resample` draws
the same for replicas stacked in an array, all draws at once, and also half-samples without
replacement where a repeated replica would bias the statistic).

The verdict compares that interval with what the paper states, by one of four rules, each three-way:

==========================  ========================  ========================  ====================
rule                        agree                     differ                    inconclusive
==========================  ========================  ========================  ====================
:func:`near` (≈ x, ± tol)   interval inside x ± tol   interval outside x ± tol  it straddles an edge
:func:`within` (in [a, b])  interval inside [a, b]    interval outside [a, b]   it straddles an edge
:func:`at_least` (≥ a)      interval above a          interval below a          it contains a
:func:`at_most` (≤ b)       interval below b          interval above b          it contains b
:func:`exceeds` (> b)       interval above b          interval below b          it contains b
:func:`has_sign` (trend)    interval on the claimed   interval on the other     it contains 0
                            side of 0                 side of 0
==========================  ========================  ========================  ====================

So "inconclusive" means the interval is too wide to decide: more replicas would.  A value of the
paper stated as a range ("from 30 to 70") is two claims, one per end (:func:`both`).  Where the
paper's words allow several readings, the verdict is taken under each (:func:`across_readings`):
one word if they agree, ``reading-dependent`` if they do not.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

__all__ = [
    "AGREE",
    "DIFFER",
    "INCONCLUSIVE",
    "READING_DEPENDENT",
    "VERDICTS",
    "DRAWS",
    "Estimate",
    "SCHEMES",
    "bootstrap",
    "resample",
    "resample_many",
    "near",
    "at_least",
    "at_most",
    "within",
    "exceeds",
    "has_sign",
    "both",
    "across_readings",
]

AGREE, DIFFER, INCONCLUSIVE, READING_DEPENDENT = "agree", "differ", "inconclusive", "reading-dependent"
VERDICTS = (AGREE, DIFFER, INCONCLUSIVE, READING_DEPENDENT)
"""The verdict words."""
DRAWS = 4000
"""Bootstrap draws of an interval."""
LEVEL = 0.95
"""The interval's coverage."""

T = TypeVar("T")


@dataclass(frozen=True)
class Estimate:
    """A statistic of the replicas and its bootstrap interval.

    Attributes
    ----------
    value : float
        The statistic of all the replicas.
    low, high : float
        The 95 % bootstrap interval over replicas (NaN with fewer than 2 replicas).
    n : int
        Replicas.
    """

    value: float
    low: float
    high: float
    n: int

    @property
    def finite(self) -> bool:
        return all(math.isfinite(v) for v in (self.value, self.low, self.high))

    def text(self, digits: int = 3, unit: str = "") -> str:
        """``12.3 [11.0, 13.5]`` (with the unit after each number)."""
        f = lambda v: f"{v:.{digits}g}{unit}"  # noqa: E731
        return f"{f(self.value)} [{f(self.low)}, {f(self.high)}]" if self.finite else f(self.value)


SCHEMES = ("bootstrap", "half")
"""How replicas are resampled: with replacement, R of R (the bootstrap); or without replacement,
R // 2 of R (half-sampling, for statistics that a repeated replica would bias: a pooled sample's
distance to a fitted Gaussian counts a repeated replica's values as ties)."""


def _picks(n: int, draws: int, seed: int, scheme: str) -> np.ndarray:
    """Replica indices of each draw, shape (draws, n) for the bootstrap, (draws, n // 2) for half-sampling."""
    rng = np.random.default_rng(seed)
    if scheme == "bootstrap":
        return rng.integers(0, n, size=(draws, n))
    if scheme == "half":
        return np.argsort(rng.random((draws, n)), axis=1)[:, : n // 2]
    raise ValueError(f"unknown resampling scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")


def _estimate(value: float, values: np.ndarray, n: int) -> Estimate:
    values = values[np.isfinite(values)]
    if not len(values):
        return Estimate(value, math.nan, math.nan, n)
    low, high = np.quantile(values, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    return Estimate(value, float(low), float(high), n)


def bootstrap(replicas: Sequence[T], statistic: Callable[[Sequence[T]], float], draws: int = DRAWS, seed: int = 0) -> Estimate:
    """``statistic`` of the replicas and its percentile bootstrap interval over replicas.

    Parameters
    ----------
    replicas : sequence
        One item per replica (a number, an array, a run's measurements).
    statistic : callable
        Maps a sequence of replicas (a resample, with repeats) to a number; NaN draws are left out.
    draws : int
    seed : int
        Of the resampling (fixed: a report gives the same intervals every time).
    """
    items = list(replicas)
    value = float(statistic(items))
    if len(items) < 2:
        return Estimate(value, math.nan, math.nan, len(items))
    with warnings.catch_warnings():  # a draw of repeated replicas has no spread: its NaN is left out below
        warnings.simplefilter("ignore", RuntimeWarning)
        values = np.array([statistic([items[i] for i in row]) for row in _picks(len(items), draws, seed, "bootstrap")], dtype=np.float64)
    return _estimate(value, values, len(items))


def resample_many(
    values: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray], draws: int = DRAWS, seed: int = 0, scheme: str = "bootstrap"
) -> tuple[Estimate, ...]:
    """:func:`bootstrap` of replicas stacked in one array, every draw at once, for k statistics of the
    same draws.

    Parameters
    ----------
    values : ndarray, shape (R, ...)
        One row per replica (pad ragged rows with NaN).
    statistic : callable
        Maps an array of draws, shape (D, R', ...), to an array of shape (D, k), or (D,) for one
        statistic (NaN draws are left out); applied to ``values[None]`` for the value of all the replicas.
    draws, seed : int
        As for :func:`bootstrap`; the bootstrap's draws are the same as there, so both give the same
        interval for the same statistic.
    scheme : {"bootstrap", "half"}
        :data:`SCHEMES`.
    """
    x = np.asarray(values, dtype=np.float64)
    n = len(x)
    with warnings.catch_warnings():  # all-NaN slices of a draw: NaN, left out
        warnings.simplefilter("ignore", RuntimeWarning)
        value = np.asarray(statistic(x[None]), dtype=np.float64).reshape(1, -1)
        if n < 2:
            return tuple(Estimate(float(v), math.nan, math.nan, n) for v in value[0])
        drawn = np.asarray(statistic(x[_picks(n, draws, seed, scheme)]), dtype=np.float64).reshape(draws, -1)
    return tuple(_estimate(float(value[0, j]), drawn[:, j], n) for j in range(value.shape[1]))


def resample(
    values: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray], draws: int = DRAWS, seed: int = 0, scheme: str = "bootstrap"
) -> Estimate:
    """:func:`resample_many` of one statistic (``statistic`` maps the draws, shape (D, R', ...), to D numbers)."""
    return resample_many(values, statistic, draws, seed, scheme)[0]


def _interval(est: Estimate) -> tuple[float, float] | None:
    return (est.low, est.high) if est.finite else None


def within(est: Estimate, low: float, high: float) -> str:
    """The paper's value lies in [low, high]: agree if our interval does, differ if it lies outside."""
    iv = _interval(est)
    if iv is None:
        return INCONCLUSIVE
    if low <= iv[0] and iv[1] <= high:
        return AGREE
    if iv[1] < low or iv[0] > high:
        return DIFFER
    return INCONCLUSIVE


def near(est: Estimate, target: float, tolerance: float) -> str:
    """The paper's "≈ target": :func:`within` target ± tolerance."""
    return within(est, target - tolerance, target + tolerance)


def at_least(est: Estimate, bound: float) -> str:
    """The paper's "at least bound": :func:`within` [bound, inf)."""
    return within(est, bound, math.inf)


def at_most(est: Estimate, bound: float) -> str:
    """The paper's "at most bound" (a spread that is "small"): :func:`within` (-inf, bound]."""
    return within(est, -math.inf, bound)


def exceeds(est: Estimate, bound: float) -> str:
    """The paper's "more than bound": agree if our interval lies above it, differ if below."""
    iv = _interval(est)
    if iv is None:
        return INCONCLUSIVE
    if iv[0] > bound:
        return AGREE
    if iv[1] < bound:
        return DIFFER
    return INCONCLUSIVE


def has_sign(est: Estimate, sign: int) -> str:
    """A trend of the paper (``sign`` +1: rises, -1: falls) tested on a slope or a difference: agree if
    our interval lies on that side of 0, differ if on the other, inconclusive if it holds 0."""
    if sign not in (1, -1):
        raise ValueError(f"sign must be +1 or -1, got {sign!r}")
    iv = _interval(est)
    if iv is None:
        return INCONCLUSIVE
    if sign * iv[0] > 0 and sign * iv[1] > 0:
        return AGREE
    if sign * iv[0] < 0 and sign * iv[1] < 0:
        return DIFFER
    return INCONCLUSIVE


def both(*verdicts: str) -> str:
    """The verdict of a claim made of parts (the two ends of a range): differ if any part differs,
    agree if all agree, else inconclusive."""
    if DIFFER in verdicts:
        return DIFFER
    return AGREE if all(v == AGREE for v in verdicts) else INCONCLUSIVE


def across_readings(verdicts: Mapping[str, str]) -> str:
    """One word for a claim measured under several readings: theirs if they all say the same,
    ``reading-dependent`` if not."""
    words = set(verdicts.values())
    if not words:
        raise ValueError("no verdicts to combine")
    return words.pop() if len(words) == 1 else READING_DEPENDENT
