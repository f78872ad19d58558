"""Every verdict rule says agree, differ and inconclusive on inputs made for it, so that no row of the
report is a rule that cannot fail; the bootstrap interval covers a known mean about as often as it says."""

from __future__ import annotations

import numpy as np
import pytest

from powdercloud.analysis import verdicts as V


def est(values, seed: int = 0) -> V.Estimate:
    return V.bootstrap(list(values), lambda xs: float(np.mean(xs)), seed=seed)


def replicas(mean: float, std: float, n: int = 20, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).normal(mean, std, n)


def test_the_interval_covers_the_mean_at_its_level_and_narrows_with_replicas():
    rng = np.random.default_rng(5)
    hits = 0
    for k in range(200):
        e = V.bootstrap(list(rng.normal(3.0, 1.0, 20)), np.mean, draws=1000, seed=k)
        hits += e.low <= 3.0 <= e.high
    assert 0.88 <= hits / 200 <= 0.99  # a percentile bootstrap of 20 undercovers a little
    wide, narrow = est(replicas(0, 1, 5)), est(replicas(0, 1, 80))
    assert (narrow.high - narrow.low) < 0.5 * (wide.high - wide.low)
    one = est([2.0])
    assert one.value == 2.0 and not one.finite and V.near(one, 2.0, 1.0) == V.INCONCLUSIVE


@pytest.mark.parametrize("mean, std, expected", [(60.0, 2.0, V.AGREE), (40.0, 2.0, V.DIFFER), (54.5, 4.0, V.INCONCLUSIVE)])
def test_near_says_each_word(mean, std, expected):
    assert V.near(est(replicas(mean, std)), 60.0, 6.0) == expected


@pytest.mark.parametrize("mean, expected", [(25.0, V.AGREE), (35.0, V.DIFFER), (28.2, V.INCONCLUSIVE)])
def test_within_says_each_word(mean, expected):
    assert V.within(est(replicas(mean, 1.0)), 20.0, 28.0) == expected


@pytest.mark.parametrize("mean, expected", [(3.0, V.AGREE), (1.0, V.DIFFER), (2.0, V.INCONCLUSIVE)])
def test_exceeds_says_each_word(mean, expected):
    assert V.exceeds(est(replicas(mean, 0.5)), 2.0) == expected


@pytest.mark.parametrize("slope, expected", [(-1.0, V.AGREE), (1.0, V.DIFFER), (0.0, V.INCONCLUSIVE)])
def test_a_trend_says_each_word(slope, expected):
    assert V.has_sign(est(replicas(slope, 0.3)), -1) == expected
    with pytest.raises(ValueError):
        V.has_sign(est(replicas(slope, 0.3)), 0)


def test_a_range_is_two_claims_and_readings_are_combined():
    assert V.both(V.AGREE, V.AGREE) == V.AGREE
    assert V.both(V.AGREE, V.INCONCLUSIVE) == V.INCONCLUSIVE
    assert V.both(V.INCONCLUSIVE, V.DIFFER) == V.DIFFER
    assert V.across_readings({"a": V.AGREE, "b": V.AGREE}) == V.AGREE
    assert V.across_readings({"a": V.AGREE, "b": V.DIFFER}) == V.READING_DEPENDENT
    with pytest.raises(ValueError):
        V.across_readings({})


def test_the_interval_is_reproducible_and_resamples_replicas_not_their_parts():
    runs = [np.full(10, k, dtype=float) for k in range(6)]  # six replicas of ten correlated heads each
    per_replica = V.bootstrap(runs, lambda rs: float(np.mean(np.concatenate(rs))))
    assert per_replica == V.bootstrap(runs, lambda rs: float(np.mean(np.concatenate(rs))))
    pooled = V.bootstrap(list(np.concatenate(runs)), np.mean)  # treating the 60 heads as independent
    assert (pooled.high - pooled.low) < 0.6 * (per_replica.high - per_replica.low)


def test_resample_draws_what_bootstrap_draws_all_at_once():
    """The stacked resampling gives the bootstrap's interval for the same statistic, for one statistic or several."""
    runs = np.random.default_rng(3).normal(5.0, 2.0, (12, 7))
    loop = V.bootstrap(list(runs), lambda rs: float(np.mean(np.stack(rs)[:, 2])))
    stacked = V.resample(runs, lambda x: x[:, :, 2].mean(axis=1))
    assert (stacked.value, stacked.n) == (loop.value, loop.n)
    assert stacked.low == pytest.approx(loop.low, rel=1e-12) and stacked.high == pytest.approx(loop.high, rel=1e-12)
    a, b = V.resample_many(runs, lambda x: np.column_stack([x[:, :, 2].mean(axis=1), x[:, :, 2].max(axis=1)]))
    assert (a.low, a.high) == (stacked.low, stacked.high) and b.value == runs[:, 2].max()
    one = V.resample(runs[:1], lambda x: x[:, :, 0].mean(axis=1))
    assert not one.finite and one.value == runs[0, 0]


def test_half_samples_draw_half_the_replicas_without_repeats():
    picks = V._picks(9, 300, 1, "half")
    assert picks.shape == (300, 4) and all(len(set(row)) == 4 for row in picks)
    with pytest.raises(ValueError, match="scheme"):
        V._picks(9, 10, 0, "jackknife")
    e = V.resample(np.arange(10.0)[:, None], lambda x: x[:, :, 0].mean(axis=1), scheme="half")
    assert e.value == 4.5 and 2.0 < e.low < 3.5 and 5.5 < e.high < 7.0  # the mean of 0..9 amid the spread of half-sample means


@pytest.mark.parametrize("mean, expected", [(5.0, V.AGREE), (1.0, V.DIFFER), (3.0, V.INCONCLUSIVE)])
def test_at_least_and_at_most_say_each_word(mean, expected):
    e = est(replicas(mean, 0.5))
    assert V.at_least(e, 3.0) == expected
    assert V.at_most(est(replicas(-mean, 0.5)), -3.0) == expected
