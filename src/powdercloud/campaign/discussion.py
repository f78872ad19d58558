"""What the report adds to the paper's claims: does the method shape the head (explicit Euler, half
the step), what the set-ups' other readings change, and what the model's numbers mean physically.

:func:`paired_effect` compares a case run another way with the default on the same packings (the
campaign runs replicas 0–4 of the rectangle and the triangle at 5 mm with explicit Euler, and
replicas 0–9 with half the displacement bound of the default integrator): per quantity, each
method's mean with its interval and their paired difference (other minus default, over the replicas
both ran) with its bootstrap interval.  :func:`step_verdicts` asks whether the other method changes
a verdict: the claims of :data:`STEP_CLAIMS` on the same replicas under each.  :func:`setup_reading`
sets a set-up's other reading (the rectangle's full width, the triangle's base; their own packings)
against the default's replicas.  :func:`physical_meaning` puts the model's speeds back into SI and
sets them against the Stokes drag and the overdamping the model assumes (:mod:`powdercloud.regime`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis import verdicts as V
from ..analysis.readings import DEFAULT, Readings
from ..regime import SOUND_SPEED_AIR, regime, response_time
from .cases import Case
from .claims import CLAIMS
from .evaluate import cached_row

__all__ = ["Difference", "paired_effect", "STEP_CLAIMS", "StepVerdict", "step_verdicts", "setup_reading", "Meaning", "physical_meaning"]


@dataclass(frozen=True)
class Difference:
    """One quantity under two methods (or readings) of a case."""

    case: str
    quantity: str
    default: V.Estimate
    other: V.Estimate
    difference: V.Estimate
    pairs: int

    @property
    def resolved(self) -> bool:
        """Whether the difference's interval excludes 0."""
        return V.has_sign(self.difference, +1) == V.AGREE or V.has_sign(self.difference, -1) == V.AGREE


def _late_mean(values: np.ndarray, times: np.ndarray, after: float = 0.75) -> float:
    v, t = np.asarray(values, float), np.asarray(times, float)
    late = v[t >= after * t[-1]]
    return float(np.nanmean(late)) if np.isfinite(late).any() else math.nan


QUANTITIES: dict[str, dict[str, Callable[[Any], float]]] = {  # of SlopeMeasures or SectionMeasures, by set-up
    "rectangle": {
        "heads at t_end": lambda r: float(r.final_heads.count),
        "mean w_h at t_end [a_p]": lambda r: float(np.nanmean(r.final_heads.w_h)) if len(r.final_heads.w_h) else math.nan,
        "v_f/v_s over the last quarter": lambda r: _late_mean(r.front.v_f_over_v_s, r.front.times),
    },
    "triangle": {
        "φ_f over the last quarter [°]": lambda r: _late_mean(r.angle.phi_f, r.angle.times),
        "head / tail thickness over the last quarter": lambda r: _late_mean(r.thickness.ratio, r.sample_times),
        "v_f/v_s over the last quarter": lambda r: _late_mean(r.front.v_f_over_v_s, r.front.times),
    },
    "circle": {
        "largest v_f/v_s": lambda r: float(np.nanmax(r.front.v_f_over_v_s[1:])),
        "w_h/l_h over the last quarter": lambda r: _late_mean(r.heads.aspect, r.sample_times),
    },
}
"""What is compared per set-up, each a function of one replica's measurements."""


def _mean(values: list[float]) -> V.Estimate:
    """The mean of the replicas' values and its bootstrap interval (every draw at once)."""
    return V.resample(np.asarray(values, dtype=np.float64), lambda draws: np.nanmean(draws, axis=1))


def paired_effect(default: Case, other: Case, readings: Readings = DEFAULT) -> list[Difference]:
    """``other`` (explicit Euler, half the step) against ``default`` on the replicas both ran (same packings)."""
    mine = dict(zip(default.replicas, default.measured(readings)))
    theirs = dict(zip(other.replicas, other.measured(readings)))
    common = sorted(set(mine) & set(theirs))
    out = []
    for name, f in QUANTITIES.get(default.setup, {}).items():
        out.append(
            Difference(
                default.name,
                name,
                _mean([f(mine[k]) for k in common]),
                _mean([f(theirs[k]) for k in common]),
                _mean([f(theirs[k]) - f(mine[k]) for k in common]),
                len(common),
            )
        )
    return out


STEP_CLAIMS = ("rectangle-heads", "rectangle-gauss", "triangle-vf-trend", "triangle-head-tail", "triangle-phi-end", "triangle-phi-spread")
"""The claims whose verdicts the step could change (heads and the frontal angle), compared on the same replicas."""


@dataclass(frozen=True)
class StepVerdict:
    """A claim on the same replicas with the default method and another one."""

    claim: str
    default: str
    other: str
    changed: int
    combinations: int


def step_verdicts(default: Case, other: Case, cache: str | os.PathLike | None = None) -> list[StepVerdict]:
    """Each claim of :data:`STEP_CLAIMS` on the replicas both cases ran, with each method: the verdicts
    across the combinations of its readings, and in how many combinations the verdict changed (rows
    read from and kept in the cache of rows, :func:`~.evaluate.cached_row`)."""
    common = set(default.replicas) & set(other.replicas)
    a, b = default.subset(common.__contains__), other.subset(common.__contains__)
    out = []
    for c in CLAIMS:
        if c.key in STEP_CLAIMS and c.setup == default.setup:
            ra, rb = cached_row(c, a, cache=cache), cached_row(c, b, cache=cache)
            changed = sum(p.verdict != q.verdict for p, q in zip(ra.grid, rb.grid))
            out.append(StepVerdict(c.key, ra.verdict, rb.verdict, changed, len(ra.grid)))
    return out


def setup_reading(default: Case, other: Case, readings: Readings = DEFAULT) -> list[Difference]:
    """A set-up's other reading against the default's (independent packings: no pairs)."""
    a, b = default.measured(readings), other.measured(readings)
    out = []
    for name, f in QUANTITIES.get(default.setup, {}).items():
        x, y = [f(r) for r in a], [f(r) for r in b]
        diff = V.Estimate(float(np.nanmean(y) - np.nanmean(x)), math.nan, math.nan, len(y))
        out.append(Difference(default.name, name, _mean(x), _mean(y), diff, 0))
    return out


@dataclass(frozen=True)
class Meaning:
    """The model's numbers for one particle radius, in SI, against its assumptions.

    Attributes
    ----------
    a_p_mm : float
    v_s : float
        Single-particle speed (Eq. 5) [m/s].
    v_f_peak : float
        The largest mean front speed of the circle [m/s].
    re_s, re_f : float
        Particle Reynolds numbers ``2 a_p rho_f v / mu`` at v_s and at the peak front speed.
    st_f : float
        The Stokes number ``tau_p v / a_p`` at the peak front speed.
    mach_f : float
        The Mach number in air at the peak front speed.
    tau_p : float
        The particle's inertial response time ``2 rho_p a_p^2 / (9 mu)`` [s], which the overdamped
        model takes to be zero.
    t_end : float
        The simulated time [s].
    """

    a_p_mm: float
    v_s: float
    v_f_peak: float
    re_s: float
    re_f: float
    st_f: float
    mach_f: float
    tau_p: float
    t_end: float


def physical_meaning(circles: list[Case], readings: Readings = DEFAULT) -> list[Meaning]:
    """:class:`Meaning` for each size of the circle."""
    out = []
    for c in circles:
        p = c.summaries[0].params
        runs = c.measured(readings)
        curves = np.stack([r.front.v_f_over_v_s for r in runs])
        peak = float(np.nanmax(np.nanmean(curves, axis=0)[1:])) * p.v_s
        at_peak = regime(p, peak, SOUND_SPEED_AIR)
        out.append(
            Meaning(
                c.a_p_mm,
                p.v_s,
                peak,
                regime(p, p.v_s).reynolds,
                at_peak.reynolds,
                at_peak.stokes,
                at_peak.mach,
                response_time(p),
                float(runs[0].front.times[-1]),
            )
        )
    return out
