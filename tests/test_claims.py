"""Every rule of the report can say agree, differ and inconclusive: synthetic replicas made for each
word, measured by the claim's own function; the grid of readings, the tolerance scales and the
replicas-needed estimate do what they say."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import norm

from powdercloud.analysis import verdicts as V
from powdercloud.analysis.readings import DEFAULT, HEAD_OPTIONS, SPEED_OPTIONS, Readings
from powdercloud.analysis.series import AngleSeries, FinalHeads, FrontSeries, HeadSeries, RunMeasurements, ThicknessSeries
from powdercloud.campaign import claims as C
from powdercloud.campaign import outcomes as O
from powdercloud.campaign.cases import Case

T = np.linspace(0.0, 5e-3, 101)  # frame times [s]
S = T[5::5]  # the 20 sample times
HEAD_KEY = DEFAULT.only((*HEAD_OPTIONS, "sizes"))


def replica(v=None, heads=None, final=None, phi=None, chain=None, ratio=None) -> RunMeasurements:
    """One replica's measurements under the default readings (what is not given: plausible constants)."""
    v = np.full(len(T), 30.0) if v is None else np.asarray(v, float)
    fronts = {DEFAULT.only(SPEED_OPTIONS): FrontSeries(T, np.cumsum(v), v, 1)}
    out = RunMeasurements(fronts, S, np.arange(5, 101, 5))
    if heads is not None:
        count, w, aspect = heads
        f = final if final is not None else np.full(15, 12.0)
        out.heads[HEAD_KEY] = (
            HeadSeries(
                np.asarray(count, np.int64),
                np.asarray(count, np.int64) * 100,
                np.asarray(w, float),
                np.asarray(w, float) / np.asarray(aspect, float),
                np.asarray(aspect, float),
            ),
            FinalHeads(len(f), np.asarray(f, float), np.asarray(f, float) / 4, np.full(len(f), 20)),
        )
    if phi is not None:
        at = np.concatenate([[0.0], S])
        length = np.full(len(at), 5) if chain is None else np.asarray(chain)
        out.angles[Readings()] = (AngleSeries(at, np.asarray(phi, float), length), AngleSeries(T[1:6], np.full(5, 80.0), np.full(5, 5)))
        r = np.full(len(S), 3.0) if ratio is None else np.asarray(ratio, float)
        object.__setattr__(out, "thickness", ThicknessSeries(r, np.ones(len(S)), r))
    return out


def case(setup: str, runs: list[RunMeasurements], a_p_mm: float = 5.0) -> Case:
    summaries = [SimpleNamespace(key=f"{setup}/r{k:02d}") for k in range(len(runs))]
    return Case(f"{setup}-{a_p_mm:g}mm", setup, a_p_mm, "paper", "rkc", summaries, list(runs))  # type: ignore[arg-type]


def word(key: str, c: Case) -> str:
    return next(x for x in C.CLAIMS if x.key == key).measure(c, DEFAULT).verdict()


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


# ----------------------------------------------------------------------------- the front speed


def speeds(start: float, peak: float, end: float, spread: float, n: int = 20, seed: int = 0, noise: float = 0.2):
    """Replicas rising from ``start`` at frame 1 to ``peak`` at 1 ms, then falling to ``end``, each scaled by 1 + N(0, spread)."""
    g = rng(seed)
    shape = np.where(T < 1e-3, start + (peak - start) * np.clip((T - T[1]) / (1e-3 - T[1]), 0, 1), peak + (end - peak) * (T - 1e-3) / 4e-3)
    return [replica(v=shape * (1 + g.normal(0, spread)) + g.normal(0, noise, len(T))) for _ in range(n)]


@pytest.mark.parametrize(
    "peak, end, spread, n, expected", [(70, 30, 0.02, 20, V.AGREE), (45, 30, 0.02, 20, V.DIFFER), (59.5, 30, 0.2, 5, V.INCONCLUSIVE)]
)
def test_the_circles_speed_range(peak, end, spread, n, expected):
    assert word("circle-vf-range", case("circle", speeds(50, peak, end, spread, n))) == expected


@pytest.mark.parametrize("start, peak, end, n, expected", [(50, 70, 30, 20, V.AGREE), (70, 70, 30, 20, V.DIFFER), (50, 55, 30, 4, V.INCONCLUSIVE)])
def test_rise_then_fall_needs_a_rise_beyond_the_margin(start, peak, end, n, expected):
    """A curve whose peak is its earliest resolvable speed (no rise) is differ, not agree: the rise
    arm compares with that speed by a margin, so it can fail."""
    runs = speeds(start, peak, end, 0.05 if expected == V.INCONCLUSIVE else 0.01, n, noise=0.0)
    assert word("circle-vf-trend", case("circle", runs)) == expected


@pytest.mark.parametrize("slope2, noise, expected", [(-3.0, 0.05, V.AGREE), (2.0, 0.05, V.DIFFER), (-0.3, 3.0, V.INCONCLUSIVE)])
def test_the_rectangles_speed_falls_slowly_then_faster(slope2, noise, expected):
    g = rng(3)
    tm = T * 1e3
    shape = 25 - 0.5 * tm + np.where(tm > 2.5, slope2 * (tm - 2.5), 0.0)
    runs = [replica(v=shape + g.normal(0, noise, len(T))) for _ in range(20 if expected != V.INCONCLUSIVE else 4)]
    assert word("rectangle-vf-trend", case("rectangle", runs)) == expected


@pytest.mark.parametrize("spread, expected", [(0.01, V.AGREE), (0.3, V.DIFFER), (0.105, V.INCONCLUSIVE)])
def test_the_spread_across_replicas(spread, expected):
    g = rng(4)
    runs = [replica(v=np.full(len(T), 30.0) * (1 + g.normal(0, spread, len(T)))) for _ in range(20)]
    assert word("circle-vf-spread", case("circle", runs)) == expected


# ----------------------------------------------------------------------------- heads


def head_runs(counts, aspect=4.0, w0=60.0, n: int = 20, seed: int = 0, aspect_noise: float = 0.1, grow: bool = False, w_noise: float = 1.0):
    g = rng(seed)
    out = []
    for k in range(n):
        w = w0 * (1 - 0.5 * np.sqrt(S / S[-1])) + g.normal(0, w_noise, len(S))
        c = np.full(len(S), counts) if np.isscalar(counts) else np.asarray(counts[k % len(counts)])
        a = np.full(len(S), aspect) + g.normal(0, aspect_noise, len(S))
        out.append(replica(heads=(c, w[::-1] if grow else w, a)))
    return out


@pytest.mark.parametrize(
    "counts, n, expected", [(1, 20, V.AGREE), (2, 20, V.DIFFER), ([[1] * 17 + [2] * 3, [1] * 20, [1] * 20, [1] * 15 + [2] * 5], 4, V.INCONCLUSIVE)]
)
def test_one_head(counts, n, expected):
    assert word("circle-one-head", case("circle", head_runs(counts, n=n))) == expected


@pytest.mark.parametrize("aspect, noise, n, expected", [(4.0, 0.1, 20, V.AGREE), (8.0, 0.1, 20, V.DIFFER), (4.8, 3.0, 5, V.INCONCLUSIVE)])
def test_the_head_aspect(aspect, noise, n, expected):
    assert word("circle-w-over-l", case("circle", head_runs(1, aspect, n=n, aspect_noise=noise))) == expected


@pytest.mark.parametrize("grow, w0, noise, expected", [(False, 60.0, 1.0, V.AGREE), (True, 60.0, 1.0, V.DIFFER), (False, 0.5, 20.0, V.INCONCLUSIVE)])
def test_the_heads_shrink_or_not(grow, w0, noise, expected):
    assert word("circle-shrinks", case("circle", head_runs(1, w0=w0, grow=grow, w_noise=noise, n=20 if noise < 5 else 4))) == expected


def final_runs(counts: list[int], widths) -> list[RunMeasurements]:
    return [replica(heads=(np.ones(len(S)), np.full(len(S), 10.0), np.full(len(S), 4.0)), final=widths(k, c)) for k, c in enumerate(counts)]


@pytest.mark.parametrize("mean, spread, n, expected", [(14.85, 0.5, 20, V.AGREE), (30.0, 0.5, 20, V.DIFFER), (14.85, 6.0, 3, V.INCONCLUSIVE)])
def test_the_rectangles_head_count(mean, spread, n, expected):
    counts = [max(1, int(round(mean + d))) for d in rng(3).normal(0, spread, n)]
    assert word("rectangle-heads", case("rectangle", final_runs(counts, lambda k, c: np.full(c, 12.0)))) == expected


def test_a_gaussian_width_distribution_or_not():
    """Quantile-exact Gaussians agree; exponential widths differ; a few heads of a mildly skewed law are
    inconclusive.  The distance is against Lilliefors' critical value at the pooled size."""
    exact = final_runs([15] * 20, lambda k, c: 20.0 + 3.0 * norm.ppf((np.arange(c) + 0.5 + 0.03 * k) / 15.6))
    assert word("rectangle-gauss", case("rectangle", exact)) == V.AGREE
    skewed = final_runs([15] * 20, lambda k, c: rng(k).exponential(10.0, c))
    assert word("rectangle-gauss", case("rectangle", skewed)) == V.DIFFER
    few = final_runs([4] * 6, lambda k, c: rng(10 + k).gamma(4.0, 1.0, c))
    assert word("rectangle-gauss", case("rectangle", few)) == V.INCONCLUSIVE


def test_the_gaussian_rule_never_pools_a_width_twice():
    """Its intervals come from half-samples of the replicas, drawn without replacement."""
    picks = V._picks(20, 500, 0, "half")
    assert picks.shape == (500, 10) and all(len(set(row)) == 10 for row in picks)


# ----------------------------------------------------------------------------- the cross-section


def angle_runs(start, end, late_std, early_std=6.0, n: int = 20, seed: int = 0, ratio=3.0, ratio_noise=0.1, single=0):
    g = rng(seed)
    times = np.concatenate([[0.0], S])
    mean = end + (start - end) * np.exp(-times / 1e-3)
    std = np.where(np.arange(len(times)) < 6, early_std, late_std)
    out = []
    for k in range(n):
        phi = mean + g.normal(0, 1, len(times)) * std
        chain = np.full(len(times), 5)
        if k < single:
            phi[0], chain[0] = np.nan, 1
        out.append(replica(phi=phi, chain=chain, ratio=np.full(len(S), ratio) + g.normal(0, ratio_noise, len(S))))
    return out


@pytest.mark.parametrize("start, early, n, expected", [(90.0, 1.0, 20, V.AGREE), (120.0, 1.0, 20, V.DIFFER), (81.0, 8.0, 6, V.INCONCLUSIVE)])
@pytest.mark.parametrize("key", ["triangle-phi-start", "triangle-phi-start-median"])
def test_the_initial_angle(key, start, early, n, expected):
    assert word(key, case("triangle", angle_runs(start, 60.0, 2.0, early_std=early, n=n))) == expected


def test_the_median_initial_angle_resists_outlying_chains():
    """Four replicas with a near-horizontal initial chain pull the mean out of 90 ± 9° but not the median."""
    runs = angle_runs(90.0, 60.0, 2.0, early_std=1.0)
    for r in runs[:4]:
        r.angles[Readings()][0].phi_f[0] = 25.0
    c = case("triangle", runs)
    assert word("triangle-phi-start", c) != V.AGREE and word("triangle-phi-start-median", c) == V.AGREE


@pytest.mark.parametrize(
    "start, end, late, n, expected",
    [(90.0, 60.0, 1.0, 20, V.AGREE), (90.0, 80.0, 1.0, 20, V.DIFFER), (50.0, 60.0, 1.0, 20, V.DIFFER), (90.0, 66.0, 10.0, 5, V.INCONCLUSIVE)],
)
def test_the_angle_approaches_sixty_from_above(start, end, late, n, expected):
    """From below (50° rising to 60°) is differ: the rule tests the approach from above, not only the level."""
    assert word("triangle-phi-end", case("triangle", angle_runs(start, end, late, n=n))) == expected


@pytest.mark.parametrize("late, n, expected", [(1.0, 20, V.AGREE), (12.0, 20, V.DIFFER), (6.0, 5, V.INCONCLUSIVE)])
def test_the_angles_spread(late, n, expected):
    assert word("triangle-phi-spread", case("triangle", angle_runs(90.0, 60.0, late, n=n))) == expected


@pytest.mark.parametrize("ratio, noise, n, expected", [(3.0, 0.1, 20, V.AGREE), (1.5, 0.1, 20, V.DIFFER), (2.05, 0.5, 4, V.INCONCLUSIVE)])
def test_head_and_tail(ratio, noise, n, expected):
    assert word("triangle-head-tail", case("triangle", angle_runs(90.0, 60.0, 1.0, n=n, ratio=ratio, ratio_noise=noise))) == expected


def test_every_rule_has_a_test_here():
    """A rule added to CLAIMS without a test of its three words here fails this."""
    tested = {
        "circle-vf-range",
        "circle-vf-trend",
        "rectangle-vf-trend",
        "circle-vf-spread",
        "circle-one-head",
        "circle-w-over-l",
        "circle-shrinks",
        "rectangle-heads",
        "rectangle-gauss",
        "triangle-phi-start",
        "triangle-phi-start-median",
        "triangle-phi-end",
        "triangle-phi-spread",
        "triangle-head-tail",
    }
    rule = lambda c: c.measure.__qualname__  # noqa: E731  (the speed range and the spread are one rule each, made per set-up)
    assert {rule(c) for c in C.CLAIMS} == {rule(c) for c in C.CLAIMS if c.key in tested}


# ----------------------------------------------------------------------------- the grid, the tolerance, the replicas needed


def everywhere(runs: list[RunMeasurements], setup: str) -> list[RunMeasurements]:
    """The replicas with the same measurements under every reading the claims about ``setup`` are measured under."""
    for r in runs:
        for reading in C.grid_of(setup):
            r.fronts.setdefault(reading.only(SPEED_OPTIONS), r.fronts[DEFAULT.only(SPEED_OPTIONS)])
            if r.heads:
                r.heads.setdefault(reading.only((*HEAD_OPTIONS, "sizes")), r.heads[HEAD_KEY])
            if r.angles:
                r.angles.setdefault(reading.only(("chain",)), r.angles[Readings()])
    return runs


def test_a_row_is_reading_dependent_when_its_combinations_disagree():
    """Under min_head = 1 the count doubles: the row names how many combinations say what."""
    runs = final_runs([15] * 20, lambda k, c: np.full(c, 12.0))
    grid = list(C.combinations(C.HEADS))
    for r in runs:
        base = r.heads[HEAD_KEY]
        for reading in grid:
            key = reading.only((*HEAD_OPTIONS, "sizes"))
            doubled = FinalHeads(30, np.full(30, 12.0), np.full(30, 3.0), np.full(30, 20))
            r.heads[key] = (base[0], doubled if reading.min_head == 1 else base[1])
    row = C.evaluate(next(c for c in C.CLAIMS if c.key == "rectangle-heads"), case("rectangle", runs))
    assert row.verdict == V.READING_DEPENDENT and row.counts == {V.AGREE: 16, V.DIFFER: 16}
    assert len(row.grid) == 32 and row.grid[0].readings == {} and row.grid[0].verdict == V.AGREE
    assert all((p.verdict == V.DIFFER) == (p.readings.get("min_head") == 1) for p in row.grid)


def test_the_tolerance_column_says_whether_a_verdict_survives_half_and_one_and_a_half_tolerances():
    runs = [replica(heads=(np.ones(len(S)), np.full(len(S), 10.0), np.full(len(S), 4.0)), final=np.full(c, 12.0)) for c in [16] * 20]
    row = C.evaluate(next(c for c in C.CLAIMS if c.key == "rectangle-heads"), case("rectangle", everywhere(runs, "rectangle")))
    # 16 heads against 14.85 ± 1.485: agree at the tolerance and at 1.5x, differ at 0.5x (± 0.74)
    assert row.by_scale == {0.5: V.DIFFER, 1.0: V.AGREE, 1.5: V.AGREE} and row.tolerance == "not robust"


def test_rules_without_a_tolerance_say_so():
    row = C.evaluate(
        next(c for c in C.CLAIMS if c.key == "triangle-phi-spread"), case("triangle", everywhere(angle_runs(90.0, 60.0, 1.0), "triangle"))
    )
    assert row.tolerance == "none"


def test_the_replicas_that_would_resolve_an_inconclusive_interval():
    e = V.Estimate(value=1.0, low=0.0, high=2.0, n=10)  # half-width 1 at 10 replicas, 0.5 from the edge at 1.5
    outcome = O.Outcome("x", (O.Test("x", e, "at most", 1.5),))
    assert outcome.verdict() == V.INCONCLUSIVE and O.replicas_needed(outcome, 10) == 40
    assert O.replicas_needed(O.Outcome("x", (O.Test("x", e, "at most", 5.0),)), 10) is None  # already decided


def test_a_test_refuses_an_unknown_kind():
    with pytest.raises(ValueError, match="test kind"):
        O.Test("x", V.Estimate(1.0, 0.0, 2.0, 3), "about", 1.0)


def test_every_claim_names_its_readings_and_every_reading_exists():
    from powdercloud.analysis.readings import ALTERNATIVES

    for c in C.CLAIMS:
        assert set(c.readings) <= set(ALTERNATIVES), c.key
        assert c.rule and c.paper and "§" in c.paper
