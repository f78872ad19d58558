"""The paper's claims, each tested as it is stated under every combination of the readings it depends
on, and the checks that cannot fail, kept apart.

A :class:`Claim` names a statement of the paper (its words, section and figure), the readings it
depends on, and a small function that measures it on a :class:`~powdercloud.campaign.cases.Case` under one
:class:`~powdercloud.analysis.readings.Readings`: an :class:`Outcome`, made of :class:`Test` s (a
statistic of our replicas with its 95 % interval, against what the paper states, with a stated
tolerance).  :func:`evaluate` takes a claim under **every combination** of its readings
(:func:`~powdercloud.analysis.readings.combinations`) and at the tolerance scaled by each of
:data:`TOLERANCE_SCALES`, giving a :class:`Row`: agree or differ only where every combination says
so, reading-dependent where they disagree, inconclusive where none decides.

Tolerances come from how the paper states a number (a range read off a figure: 15 %; "≈": 20 %; an
angle or a count quoted to a digit more: 10 %), never from our results; each rule's verdict is also
given at half and one and a half times its tolerance (robust to the tolerance or not).

Chronology.  The readings and the rules were written in three steps, and only the last was written
before the data that test it were seen.  (1) The readings ``aggregation``, ``min_head``, ``chain``,
``speed_window``, ``front`` and ``sizes`` and the first rules were written with the 5-replica report
in hand, then revised (this module) after the 20-replica discovery campaign had been seen.  (2) On
2026-12-23, still after seeing the discovery replicas, the rules that could not fail were made able
to (the rise arm, the no-drag check, the Gaussian rule's critical value and resampling, the "from
above" arm of the approach to 60°), the fixed choices of the head detection became readings
(``front_test``, ``merge_distance``, ``self_count``), and the robust φ_f(0) statistic (the median with
the share of one-particle chains) was added.  (3) These rules and readings were then frozen
(:mod:`.freeze`: a content hash and a git tag) before the confirmation replicas, 20 more per case with
seeds disjoint from the first 20, were run; the report gives discovery, confirmation and pooled
verdicts side by side.  The checks that cannot fail are apart, in :mod:`~powdercloud.campaign.checks`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .. import facts
from ..analysis import verdicts as V
from ..analysis.readings import DEFAULT, HEAD_OPTIONS, Readings, combinations
from ..analysis.series import RunMeasures, SectionMeasures
from ..analysis.stats import lilliefors_critical, pooled_normality
from .cases import Case
from .outcomes import TOLERANCE_SCALES, GridPoint, Outcome, Row, Test, replicas_needed

__all__ = ["Claim", "CLAIMS", "evaluate", "grid_of"]

RANGE_TOLERANCE = 0.15
"""Of a value read off one of the paper's curves (a range's ends)."""
APPROX_TOLERANCE = 0.20
"""Of a value the paper states as "≈"."""
QUOTED_TOLERANCE = 0.10
"""Of an angle or a count the paper quotes (90°, 60°, heads ± std)."""
RISE_MARGIN = 0.10
""""Increases significantly" (§3.1): the peak at least this fraction above the earliest resolvable speed."""
ONE_HEAD_TOLERANCE = 0.10
""""A single head": one head at all but this share of the samples."""
SKEW_TOLERANCE = 0.5
""""Distributed symmetrically": a sample skewness within ± this."""
GAUSS_LEVEL = 0.05
""""Fitted well by a Gaussian": the distance to the fitted Gaussian below Lilliefors' critical value at this level."""


@dataclass(frozen=True)
class Claim:
    """A statement of the paper and how it is tested.

    Attributes
    ----------
    key : str
        ``<set-up>-<what>`` (``-<a_p>`` is added per case).
    setup : str
        The set-up it is about.
    quantity, paper, rule : str
        What is compared, the paper's value and where it says it, the rule in words.
    readings : tuple of str
        The reading options the measurement depends on (every combination is measured).
    measure : callable
        ``measure(case, readings) -> Outcome``.
    """

    key: str
    setup: str
    quantity: str
    paper: str
    rule: str
    readings: tuple[str, ...]
    measure: Callable[[Case, Readings], Outcome]


# ----------------------------------------------------------------------------- statistics of replicas


def _quiet(f: Callable) -> Callable:
    def wrapped(*args, **kwargs):
        with warnings.catch_warnings():  # all-NaN slices: NaN, which the rules read as missing
            warnings.simplefilter("ignore", RuntimeWarning)
            return f(*args, **kwargs)

    return wrapped


def _stack(rows: Sequence[np.ndarray]) -> np.ndarray:
    """Replicas' series on their common length, shape (R, F)."""
    f = min(len(r) for r in rows)
    return np.stack([np.asarray(r[:f], dtype=np.float64) for r in rows])


def _pad(rows: Sequence[np.ndarray]) -> np.ndarray:
    """Replicas' ragged samples padded with NaN, shape (R, max length)."""
    out = np.full((len(rows), max([len(r) for r in rows] + [1])), np.nan)
    for k, r in enumerate(rows):
        out[k, : len(r)] = r
    return out


@_quiet
def _mean(x: np.ndarray) -> np.ndarray:
    """The mean over replicas of each draw: (D, R, ...) -> (D, ...)."""
    return np.nanmean(x, axis=1)


@_quiet
def _slope(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares slope of each row of ``y`` (D, K) against ``t`` (K,), NaN entries left out."""
    ok = np.isfinite(y)
    w = ok.sum(axis=-1)
    tb = np.where(ok, t, 0.0).sum(axis=-1) / w
    yb = np.where(ok, y, 0.0).sum(axis=-1) / w
    dt = np.where(ok, t - tb[..., None], 0.0)
    s = (dt * np.where(ok, y - yb[..., None], 0.0)).sum(axis=-1) / (dt**2).sum(axis=-1)
    return np.where(w >= 2, s, np.nan)


def _est(values: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray], scheme: str = "bootstrap") -> V.Estimate:
    return V.resample(values, _quiet(statistic), scheme=scheme)


def _est_many(values: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray], scheme: str = "bootstrap") -> tuple[V.Estimate, ...]:
    return V.resample_many(values, _quiet(statistic), scheme=scheme)


def _late(values: np.ndarray, times: np.ndarray, after: float = 0.25) -> np.ndarray:
    return values[..., times >= after * times[-1]]


def _runs(case: Case, readings: Readings) -> list[RunMeasures]:
    return case.measured(readings)


# ----------------------------------------------------------------------------- the front speed


def _speeds(case: Case, readings: Readings) -> tuple[np.ndarray, list[RunMeasures]]:
    runs = _runs(case, readings)
    return _stack([r.front.v_f_over_v_s for r in runs]), runs


def _speed_range(paper_key: str) -> Callable[[Case, Readings], Outcome]:
    lo, hi = facts.REPORTED[paper_key].pair()

    def measure(case: Case, readings: Readings) -> Outcome:
        v, _ = _speeds(case, readings)
        top = _est(v, lambda x: np.nanmax(_mean(x)[:, 1:], axis=1))
        end = _est(v, lambda x: np.nanmean(_mean(x)[:, -5:], axis=1))
        return Outcome(
            f"largest {top.text()}, end {end.text()}",
            (Test("largest", top, "near", hi, RANGE_TOLERANCE * hi), Test("end", end, "near", lo, RANGE_TOLERANCE * lo)),
        )

    return measure


def _rise_then_fall(case: Case, readings: Readings) -> Outcome:
    v, runs = _speeds(case, readings)
    e, half = runs[0].front.half_window, v.shape[1] // 2  # frame e: the earliest centred difference, all after t = 0
    rise = _est(v, lambda x: np.nanmax(_mean(x)[:, e:half], axis=1) / _mean(x)[:, e])
    fall = _est(v, lambda x: np.nanmean(_mean(x)[:, -5:], axis=1) - np.nanmax(_mean(x)[:, e:half], axis=1))
    return Outcome(
        f"peak {rise.text()} × the speed at frame {e}, then fall {fall.text()} (v_s)",
        (Test("rise", rise, "more", 1.0, RISE_MARGIN), Test("fall", fall, "sign", -1)),
    )


def _slow_then_fast(case: Case, readings: Readings) -> Outcome:
    v, runs = _speeds(case, readings)
    half = v.shape[1] // 2
    tm = runs[0].front.times[: v.shape[1]] * 1e3
    early = _est(v, lambda x: _slope(tm[1:half], _mean(x)[:, 1:half]))
    change = _est(v, lambda x: _slope(tm[half:], _mean(x)[:, half:]) - _slope(tm[1:half], _mean(x)[:, 1:half]))
    return Outcome(
        f"slope {early.text()} per ms in the first half, {change.text()} steeper in the second",
        (Test("early_slope", early, "sign", -1), Test("steepening", change, "sign", -1)),
    )


def _spread(after: float, bound: float) -> Callable[[Case, Readings], Outcome]:
    def measure(case: Case, readings: Readings) -> Outcome:
        v, runs = _speeds(case, readings)
        t = runs[0].front.times[: v.shape[1]]
        keep = t >= after * t[-1]
        keep[0] = False
        e = _est(v[:, keep], lambda x: np.nanmean(np.nanstd(x, axis=1, ddof=1) / np.abs(np.nanmean(x, axis=1)), axis=1))
        return Outcome(f"std/mean {e.text()}", (Test("std_over_mean", e, "at most", 0.0, bound),))

    return measure


# ----------------------------------------------------------------------------- heads in the plane of the slope


def _one_head(case: Case, readings: Readings) -> Outcome:
    share = _est(np.array([np.mean(r.heads.count == 1) for r in case.slope_measured(readings)]), _mean)
    return Outcome(f"one head at {share.text()} of the samples", (Test("share", share, "at least", 1.0, ONE_HEAD_TOLERANCE),))


def _aspect(case: Case, readings: Readings) -> Outcome:
    runs = case.slope_measured(readings)
    per = np.array(
        [np.nanmean(_late(r.heads.aspect, r.sample_times)) if np.isfinite(_late(r.heads.aspect, r.sample_times)).any() else np.nan for r in runs]
    )
    slopes = np.array([_slope(r.sample_times / r.sample_times[-1], r.heads.aspect[None])[0] for r in runs])
    wl = facts.REPORTED["circle_w_h_over_l_h"].number()
    e = _est(per, _mean)
    drift = _est(slopes, lambda x: 0.75 * _mean(x))
    return Outcome(
        f"{e.text()} after the first quarter, change over the rest {drift.text()}",
        (Test("w_over_l", e, "near", wl, APPROX_TOLERANCE * wl), Test("change", drift, "near", 0.0, APPROX_TOLERANCE * wl)),
    )


def _shrinks(case: Case, readings: Readings) -> Outcome:
    runs = case.slope_measured(readings)
    t = runs[0].sample_times * 1e3
    half = len(t) // 2
    w, l_ = _stack([r.heads.w_h for r in runs]), _stack([r.heads.l_h for r in runs])
    sw = _est(w, lambda x: _slope(t, _mean(x)))
    sl = _est(l_, lambda x: _slope(t, _mean(x)))
    early = _est(w, lambda x: _slope(t[:half], _mean(x)[:, :half]) - _slope(t[half:], _mean(x)[:, half:]))
    return Outcome(
        f"dw_h/dt {sw.text()}, dl_h/dt {sl.text()} a_p/ms; first half steeper by {early.text()}",
        (Test("w_slope", sw, "sign", -1), Test("l_slope", sl, "sign", -1), Test("early_steeper", early, "sign", -1)),
    )


def _head_count(case: Case, readings: Readings) -> Outcome:
    pm, _ = facts.REPORTED["rectangle_head_count"].pair(case.a_p_mm)
    e = _est(np.array([float(r.final_heads.count) for r in case.slope_measured(readings)]), _mean)
    return Outcome(f"{e.text()} heads", (Test("count", e, "near", pm, QUOTED_TOLERANCE * pm),))


def _gaussian(case: Case, readings: Readings) -> Outcome:
    widths = [r.final_heads.w_h[np.isfinite(r.final_heads.w_h)] for r in case.slope_measured(readings)]
    sizes = np.array([len(w) for w in widths], dtype=np.float64)

    def normality(picked: np.ndarray) -> np.ndarray:  # (D, R', 1) replica indices -> (D, 2)
        idx = picked[..., 0].astype(np.int64)
        m = np.zeros((len(idx), len(widths)))
        np.add.at(m, (np.repeat(np.arange(len(idx)), idx.shape[1]), idx.ravel()), 1.0)
        out = pooled_normality(widths, m)
        out[:, 1] /= lilliefors_critical(m @ sizes, GAUSS_LEVEL)  # the distance over the critical value at the pool's size
        return out

    skew, ratio = _est_many(np.arange(len(widths), dtype=np.float64)[:, None], normality, scheme="half")
    n = int(sizes.sum())
    return Outcome(
        f"skewness {skew.text()}, distance to the fitted Gaussian over Lilliefors' 5 % value {ratio.text()} ({n} heads)",
        (Test("skewness", skew, "near", 0.0, SKEW_TOLERANCE), Test("lilliefors_ratio", ratio, "at most", 1.0)),
    )


# ----------------------------------------------------------------------------- the cross-section


def _angles(case: Case, readings: Readings) -> tuple[np.ndarray, list[SectionMeasures]]:
    runs = case.section_measured(readings)
    return _stack([r.angle.phi_f for r in runs]), runs


def _phi_start(case: Case, readings: Readings) -> Outcome:
    p0 = facts.REPORTED["triangle_phi_f_start_deg"].number()
    a, _ = _angles(case, readings)
    e = _est(a[:, 0], _mean)
    return Outcome(f"{e.text()}°", (Test("phi_0", e, "near", p0, QUOTED_TOLERANCE * p0),))


def _phi_start_median(case: Case, readings: Readings) -> Outcome:
    p0 = facts.REPORTED["triangle_phi_f_start_deg"].number()
    a, runs = _angles(case, readings)
    single = np.mean([r.angle.chain_length[0] <= 1 for r in runs])
    e = _est(a[:, 0], _quiet(lambda x: np.nanmedian(x, axis=1)))
    return Outcome(
        f"median {e.text()}° ({single:.0%} of the replicas have a one-particle chain, no angle)",
        (Test("phi_0_median", e, "near", p0, QUOTED_TOLERANCE * p0),),
    )


def _phi_end(case: Case, readings: Readings) -> Outcome:
    p1 = facts.REPORTED["triangle_phi_f_end_deg"].number()
    a, _ = _angles(case, readings)
    late = _est(a, lambda x: np.nanmean(_mean(x)[:, -4:], axis=1))
    approach = _est(a, lambda x: np.nanmean(_mean(x)[:, -4:], axis=1) - _mean(x)[:, 0])
    return Outcome(
        f"{late.text()}° over the last 4 samples, {approach.text()}° from t = 0",
        (Test("phi_late", late, "near", p1, QUOTED_TOLERANCE * p1), Test("from_above", approach, "sign", -1)),
    )


def _phi_spread(case: Case, readings: Readings) -> Outcome:
    a, _ = _angles(case, readings)
    change = _est(
        a, lambda x: np.nanmean(np.nanstd(x[:, :, -5:], axis=1, ddof=1), axis=1) - np.nanmean(np.nanstd(x[:, :, 1:6], axis=1, ddof=1), axis=1)
    )
    return Outcome(f"std over the last 5 samples minus the first 5: {change.text()}°", (Test("std_change", change, "sign", -1),))


def _head_tail(case: Case, readings: Readings) -> Outcome:
    least = facts.REPORTED["triangle_thickness_ratio"].number()
    per = np.array([np.nanmean(_late(r.thickness.ratio, r.sample_times)) for r in case.section_measured(readings)])
    e = _est(per, _mean)
    return Outcome(f"head / tail thickness {e.text()} after the first quarter", (Test("ratio", e, "more", least),))


HEADS = HEAD_OPTIONS
SIZED = (*HEAD_OPTIONS, "sizes")
SPEED = ("speed_window",)
SECTION_SPEED = ("speed_window", "front")
CLAIMS: tuple[Claim, ...] = (
    Claim(
        "circle-vf-range",
        "circle",
        "v_f/v_s ranges from 30 to 70",
        "30–70 (§3.1, Fig. 5a)",
        f"largest of the mean curve ≈ 70 and its end (last 5 frames) ≈ 30, each ± {RANGE_TOLERANCE:.0%}",
        SPEED,
        _speed_range("circle_v_f_over_v_s"),
    ),
    Claim(
        "circle-vf-trend",
        "circle",
        "v_f/v_s rises early, then falls",
        "increases significantly early, then decreases gradually (§3.1)",
        f"the mean curve's peak over the first half more than {RISE_MARGIN:.0%} above its speed at the earliest centred difference "
        "(the frame one half-window after t = 0), and its end below that peak",
        SPEED,
        _rise_then_fall,
    ),
    Claim(
        "circle-vf-spread",
        "circle",
        "spread of v_f/v_s across replicas",
        "small against the mean (§3.1)",
        "std / mean across replicas, averaged over the frames, below 0.1",
        SPEED,
        _spread(0.0, 0.1),
    ),
    Claim(
        "circle-one-head",
        "circle",
        "one crescent head",
        "a single head (§3.1, Fig. 4)",
        f"one head at {1 - ONE_HEAD_TOLERANCE:.0%} of the 20 sample times or more",
        HEADS,
        _one_head,
    ),
    Claim(
        "circle-w-over-l",
        "circle",
        "w_h/l_h while the head shrinks",
        "= 4, maintained except early (§4.2, Fig. 9a)",
        f"mean after the first quarter ≈ 4 and its change over the rest ≈ 0, each ± {APPROX_TOLERANCE:.0%} of 4",
        SIZED,
        _aspect,
    ),
    Claim(
        "circle-shrinks",
        "circle",
        "w_h and l_h shrink, fastest early",
        "both decrease, the rate high early (§4.2, Fig. 9a)",
        "slopes of the mean w_h and l_h below 0, and w_h's slope steeper in the first half",
        SIZED,
        _shrinks,
    ),
    Claim(
        "rectangle-vf-range",
        "rectangle",
        "v_f/v_s ranges from 20 to 28",
        "20–28 (§3.2, Fig. 6d)",
        f"largest of the mean curve ≈ 28 and its end ≈ 20, each ± {RANGE_TOLERANCE:.0%}",
        SPEED,
        _speed_range("rectangle_v_f_over_v_s"),
    ),
    Claim(
        "rectangle-vf-trend",
        "rectangle",
        "v_f/v_s falls slowly, then faster",
        "decreases gradually, then faster (§3.2)",
        "slope of the mean curve below 0 in the first half, and steeper in the second",
        SPEED,
        _slow_then_fast,
    ),
    Claim(
        "rectangle-heads",
        "rectangle",
        "heads at t_end",
        "17.20 ± 1.69, 13.95 ± 1.94, 14.85 ± 1.35 (§4.2)",
        f"mean count ≈ the paper's ± {QUOTED_TOLERANCE:.0%}",
        HEADS,
        _head_count,
    ),
    Claim(
        "rectangle-gauss",
        "rectangle",
        "w_h distribution",
        "symmetric, fitted well by a Gaussian (§4.2, Fig. 9b)",
        f"skewness of the pooled widths ≈ 0 ± {SKEW_TOLERANCE}, and their Kolmogorov distance to the fitted Gaussian below "
        f"Lilliefors' {GAUSS_LEVEL:.0%} critical value at the pooled size; intervals by half-samples of replicas (no width repeated)",
        SIZED,
        _gaussian,
    ),
    Claim(
        "triangle-vf-trend",
        "triangle",
        "v_f/v_s rises, then falls",
        "increases significantly with the cluster, then decreases (§3.3, Fig. 7d)",
        f"the mean curve's peak over the first half more than {RISE_MARGIN:.0%} above its speed at the earliest centred difference, "
        "and its end below that peak",
        SECTION_SPEED,
        _rise_then_fall,
    ),
    Claim(
        "triangle-vf-spread",
        "triangle",
        "spread of v_f/v_s after the head forms",
        "negligibly small (§3.3)",
        "std / mean across replicas after the first quarter below 0.05",
        SECTION_SPEED,
        _spread(0.25, 0.05),
    ),
    Claim(
        "triangle-head-tail",
        "triangle",
        "head thicker than twice the tail",
        "more than twice (§3.3, Fig. 7b)",
        "head / tail thickness after the first quarter above 2 (the paper's bound; it cannot discriminate: ours is about 10)",
        (),
        _head_tail,
    ),
    Claim(
        "triangle-phi-start",
        "triangle",
        "φ_f at t = 0 (mean)",
        "≈ 90° (§4.3)",
        f"mean over replicas ≈ 90° ± {QUOTED_TOLERANCE:.0%}",
        ("chain",),
        _phi_start,
    ),
    Claim(
        "triangle-phi-start-median",
        "triangle",
        "φ_f at t = 0 (median)",
        "≈ 90° (§4.3)",
        f"median over replicas ≈ 90° ± {QUOTED_TOLERANCE:.0%}, robust to the outlying initial chains (pre-registered before the confirmation runs)",
        ("chain",),
        _phi_start_median,
    ),
    Claim(
        "triangle-phi-end",
        "triangle",
        "φ_f approaches 60° from above",
        "→ 60° from a larger angle (§4.3, Fig. 10c)",
        f"mean of the last 4 samples ≈ 60° ± {QUOTED_TOLERANCE:.0%}, and below the mean at t = 0",
        ("chain",),
        _phi_end,
    ),
    Claim(
        "triangle-phi-spread",
        "triangle",
        "the spread of φ_f decreases",
        "decreases with time (§4.3)",
        "std across replicas over the last 5 samples minus that over the first 5, below 0",
        ("chain",),
        _phi_spread,
    ),
)
"""Every claim of the paper the report tests."""


def evaluate(claim: Claim, case: Case, base: Readings = DEFAULT) -> Row:
    """``claim`` on ``case`` under every combination of its readings (``base`` first) and at every tolerance scale."""
    outcomes = {r: claim.measure(case, r) for r in combinations(claim.readings, base)}
    first = outcomes[base]
    grid = [
        GridPoint(r.changed(), o.ours, o.verdict(), {s: o.verdict(s) for s in TOLERANCE_SCALES}, {k: vars(e) for k, e in o.estimates.items()})
        for r, o in outcomes.items()
    ]
    by_scale = {s: V.across_readings({k.label: o.verdict(s) for k, o in outcomes.items()}) for s in TOLERANCE_SCALES}
    counts = {v: sum(p.verdict == v for p in grid) for v in V.VERDICTS if any(p.verdict == v for p in grid)}
    tolerance = "none" if not first.scalable else ("robust" if len(set(by_scale.values())) == 1 else "not robust")
    return Row(
        f"{claim.key}-{case.a_p_mm:g}",
        case.name,
        f"{claim.quantity} ({case.a_p_mm:g} mm)",
        claim.paper,
        claim.rule,
        case.n,
        first.ours,
        by_scale[1.0],
        by_scale,
        tolerance,
        counts,
        grid,
        {k: vars(e) for k, e in first.estimates.items()},
        replicas_needed(first, case.n),
    )


def grid_of(setup: str, base: Readings = DEFAULT) -> list[Readings]:
    """Every reading the claims about ``setup`` are measured under (``base`` first)."""
    return list(dict.fromkeys([base, *(r for c in CLAIMS if c.setup == setup for r in combinations(c.readings, base))]))
