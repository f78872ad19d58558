"""The vocabulary of the report's rules: a :class:`Test` (a statistic of the replicas with its interval,
against what the paper states, with a tolerance), an :class:`Outcome` (a claim's tests under one
reading), and a claim's :class:`Row` over every combination of its readings with its
:class:`GridPoint` s; :func:`replicas_needed` says how many replicas would resolve an inconclusive test.
The claims themselves are in :mod:`~powdercloud.campaign.claims`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from ..analysis import verdicts as V

__all__ = ["TOLERANCE_SCALES", "KINDS", "Test", "Outcome", "GridPoint", "Row", "replicas_needed"]

TOLERANCE_SCALES = (0.5, 1.0, 1.5)
"""Each rule's tolerance times these: a verdict robust to the tolerance is the same at all three."""

KINDS = ("near", "at least", "at most", "more", "sign")
"""How a :class:`Test` compares: ≈ target ± tol; ≥ target − tol; ≤ target + tol; > target + tol; the sign of target."""


@dataclass(frozen=True)
class Test:
    """One comparison of a rule: our statistic against what the paper states.

    Attributes
    ----------
    name : str
        What the statistic is (``largest``, ``end``, ``rise``, ...).
    estimate : Estimate
        The statistic of the replicas and its interval.
    kind : str
        One of :data:`KINDS`.
    target : float
        The paper's value (for ``sign``: +1 rises, -1 falls).
    tolerance : float
        Scaled by the verdict's scale; 0 where the paper's words give none (``sign``, "more than").
    """

    name: str
    estimate: V.Estimate
    kind: str
    target: float
    tolerance: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"test kind {self.kind!r}: choose one of {', '.join(KINDS)}")

    def edges(self, scale: float = 1.0) -> tuple[float, ...]:
        """The bounds the interval is compared with."""
        t = self.tolerance * scale
        return {
            "near": (self.target - t, self.target + t),
            "at least": (self.target - t,),
            "at most": (self.target + t,),
            "more": (self.target + t,),
            "sign": (0.0,),
        }[self.kind]

    def verdict(self, scale: float = 1.0) -> str:
        """agree, differ or inconclusive with the tolerance times ``scale``."""
        e, t = self.estimate, self.tolerance * scale
        if self.kind == "near":
            return V.near(e, self.target, t)
        if self.kind == "at least":
            return V.at_least(e, self.target - t)
        if self.kind == "at most":
            return V.at_most(e, self.target + t)
        if self.kind == "more":
            return V.exceeds(e, self.target + t)
        return V.has_sign(e, int(self.target))


@dataclass(frozen=True)
class Outcome:
    """A claim measured under one reading: our numbers in words and the tests they make."""

    ours: str
    tests: tuple[Test, ...]

    def verdict(self, scale: float = 1.0) -> str:
        """:func:`~powdercloud.analysis.verdicts.both` of the tests' verdicts."""
        return V.both(*(t.verdict(scale) for t in self.tests))

    @property
    def estimates(self) -> dict[str, V.Estimate]:
        return {t.name: t.estimate for t in self.tests}

    @property
    def scalable(self) -> bool:
        """Whether any test has a tolerance to scale."""
        return any(t.tolerance > 0 for t in self.tests)


@dataclass(frozen=True)
class GridPoint:
    """A claim on one case under one combination of its readings."""

    readings: dict
    ours: str
    verdict: str
    by_scale: dict
    estimates: dict


@dataclass(frozen=True)
class Row:
    """A claim on one case under every combination of its readings.

    Attributes
    ----------
    key, case, quantity, paper, rule : str
    n : int
        Replicas.
    ours : str
        Our numbers under the base readings.
    verdict : str
        Across the combinations at the stated tolerance.
    by_scale : dict
        The verdict across the combinations at each of :data:`TOLERANCE_SCALES`.
    tolerance : str
        ``robust`` (the same verdict at every scale), ``not robust``, or ``none`` (no tolerance to scale).
    counts : dict
        Combinations per verdict at the stated tolerance.
    grid : list of GridPoint
        Every combination (the base readings first).
    estimates : dict
        The base readings' estimates.
    needed : int or None
        Replicas that would resolve the base readings' inconclusive tests (:func:`replicas_needed`).
    """

    key: str
    case: str
    quantity: str
    paper: str
    rule: str
    n: int
    ours: str
    verdict: str
    by_scale: dict
    tolerance: str
    counts: dict
    grid: list
    estimates: dict
    needed: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (the row cache, report.json): scales as text keys."""
        data = asdict(self)
        data["by_scale"] = {f"{s:g}": v for s, v in self.by_scale.items()}
        for point in data["grid"]:
            point["by_scale"] = {f"{s:g}": v for s, v in point["by_scale"].items()}
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Row:
        """The inverse of :meth:`to_dict`."""
        scales = lambda d: {float(s): v for s, v in d.items()}  # noqa: E731
        grid = [GridPoint(**{**p, "by_scale": scales(p["by_scale"])}) for p in data["grid"]]
        return cls(**{**data, "by_scale": scales(data["by_scale"]), "grid": grid})


def replicas_needed(outcome: Outcome, n: int) -> int | None:
    """Replicas that would make the inconclusive tests of ``outcome`` decide, if the interval narrows
    as 1/√R about the same estimate: n (half-width / distance to the nearest edge)²; None if none is
    inconclusive or an estimate sits on an edge."""
    worst = 0.0
    for t in outcome.tests:
        e = t.estimate
        if t.verdict() != V.INCONCLUSIVE or not e.finite:
            continue
        gap = min(abs(e.value - edge) for edge in t.edges())
        if gap == 0:
            return None
        worst = max(worst, (0.5 * (e.high - e.low) / gap) ** 2)
    return math.ceil(n * worst) if worst > 0 else None
