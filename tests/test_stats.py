"""The statistics of the report's rules against independent results: scipy's skewness and
Kolmogorov–Smirnov test, and the critical values of Lilliefors' test as published."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from powdercloud.analysis.stats import lilliefors_critical, normal_distance, pooled_normality, skewness


def test_skewness_and_distance_match_scipy_row_by_row_with_padding():
    rng = np.random.default_rng(0)
    x = rng.gamma(3.0, 2.0, (6, 50))
    x[1, 30:] = np.nan
    x[4, 2:] = np.nan  # two values: too few
    for row, g1, d in zip(x, skewness(x), normal_distance(x)):
        v = row[np.isfinite(row)]
        if len(v) < 3:
            assert math.isnan(g1) and math.isnan(d)
            continue
        assert g1 == pytest.approx(stats.skew(v), rel=1e-12)
        assert d == pytest.approx(stats.kstest(v, "norm", args=(v.mean(), v.std(ddof=1))).statistic, rel=1e-12)


# Lilliefors (1967), J. Am. Stat. Assoc. 62, 399, Table 1, the 5 % column; for n > 30, 0.886 / sqrt(n)
LILLIEFORS_1967 = {5: 0.337, 8: 0.285, 10: 0.258, 15: 0.220, 20: 0.190, 25: 0.173, 30: 0.161}


@pytest.mark.parametrize("n, published", sorted(LILLIEFORS_1967.items()))
def test_the_critical_value_against_lilliefors_table(n, published):
    """Within 3 %: Lilliefors' own values came from 1000 simulated samples (Dallal & Wilkinson 1986
    found them a little low); ours from 20 000."""
    assert float(lilliefors_critical(n)) == pytest.approx(published, rel=0.03)


@pytest.mark.parametrize("n", [50, 100, 213, 280, 1000, 5000])
def test_the_critical_value_for_large_samples(n):
    """0.886/sqrt(n) (Lilliefors) to 0.895/sqrt(n) (Dallal & Wilkinson's asymptote), within 2 %."""
    c = float(lilliefors_critical(n)) * math.sqrt(n)
    assert 0.886 * 0.98 < c < 0.895 * 1.02


@pytest.mark.slow
def test_the_table_of_5_percent_values_is_the_simulation():
    """The values read for the 5 % level are those the simulation gives (to rounding: ndtr may differ
    in the last bits between machines), and another level is simulated."""
    from powdercloud.analysis import stats as S

    assert set(S.LILLIEFORS_5_PERCENT) == set(S.LILLIEFORS_SIZES)
    for n, value in S.LILLIEFORS_5_PERCENT.items():
        assert S._simulated_critical(n, 0.05) == pytest.approx(value, rel=1e-9), n
    assert float(lilliefors_critical(20, level=0.01)) == pytest.approx(S._simulated_critical(20, 0.01), rel=1e-12)
    assert float(lilliefors_critical(20, level=0.01)) > float(lilliefors_critical(20))


def test_the_critical_value_holds_its_level():
    """A Gaussian sample exceeds it about 5 % of the time, an exponential one nearly always."""
    rng = np.random.default_rng(7)
    n = 60
    crit = float(lilliefors_critical(n))
    assert 0.03 < np.mean(normal_distance(rng.standard_normal((4000, n))) > crit) < 0.07
    assert np.mean(normal_distance(rng.exponential(1.0, (500, n))) > crit) > 0.95
    with pytest.raises(ValueError, match="level"):
        lilliefors_critical(10, level=1.5)
    assert math.isnan(float(lilliefors_critical(3)))


def test_pools_of_whole_blocks_equal_the_pooled_samples():
    """With ties (widths are multiples of a quantum) and repeated blocks, the counts give the sorted pool's numbers."""
    rng = np.random.default_rng(1)
    blocks = [np.round(rng.exponential(10, rng.integers(5, 30)), 1) for _ in range(12)]
    blocks[3] = np.zeros(0)
    m = np.zeros((40, 12))
    for d in range(40):
        np.add.at(m[d], rng.integers(0, 12, 12), 1)
    m[0] = 0
    m[0, 3] = 1  # a pool of nothing
    got = pooled_normality(blocks, m, chunk=7)
    for d in range(1, 40):
        pool = np.concatenate([np.repeat(blocks[r], int(m[d, r])) for r in range(12)])
        assert got[d, 0] == pytest.approx(stats.skew(pool), rel=1e-9, abs=1e-12)
        assert got[d, 1] == pytest.approx(stats.kstest(pool, "norm", args=(pool.mean(), pool.std(ddof=1))).statistic, rel=1e-9)
    assert np.isnan(got[0]).all()
