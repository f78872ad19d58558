"""The checks that cannot fail, kept apart from the paper's claims: consistency, not agreement.

A :class:`Check` is something that holds by construction (γ is arithmetic; without drag each particle
moves alone; at γ ≪ 1 the three sizes are nearly one dimensionless run), measured to show that the
runs are consistent with it.  The report lists them apart and never counts them as agreement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import facts
from .cases import Case

__all__ = ["Check", "NO_DRAG_CHANGE", "checks"]


@dataclass(frozen=True)
class Check:
    """A consistency check: something that holds by construction, measured to show that it does."""

    key: str
    what: str
    value: str
    consistent: bool
    why: str


def _gyration_change(case: Case) -> float:
    def g(p):
        d = p - p.mean(axis=0)
        return float(np.sqrt(np.trace(d.T @ d) / len(d)))

    return float(np.mean([abs(g(s.positions[-1]) / g(s.positions[0]) - 1) for s in case.summaries]))


NO_DRAG_CHANGE = 0.05
"""Without drag "the initial pattern was maintained" (§3.1): the radius of gyration within this of its start."""


def checks(cases: dict[str, Case]) -> list[Check]:
    """The consistency checks the cases allow."""
    out: list[Check] = []
    for c in cases.values():
        if c.paper and c.setup == "circle":
            gamma = c.summaries[0].params.gamma
            paper = facts.REPORTED["gamma"].at(c.a_p_mm)
            if isinstance(paper, float):
                out.append(
                    Check(
                        f"gamma-{c.a_p_mm:g}",
                        f"γ (Eq. 11), a_p = {c.a_p_mm:g} mm",
                        f"{gamma:.3g} (paper {paper:.2g})",
                        abs(gamma / paper - 1) < 0.05,
                        "arithmetic of the parameters",
                    )
                )
        if c.kernel == "none":
            change = _gyration_change(c)
            out.append(
                Check(
                    f"{c.setup}-no-drag",
                    f"{c.setup} without drag: the initial pattern is kept",
                    f"radius of gyration changes {100 * change:.1f} % (consistent below {NO_DRAG_CHANGE:.0%})",
                    change < NO_DRAG_CHANGE,
                    "without drag each particle moves alone at its own speed; in the cross-section the particles "
                    "in the air also settle onto the slope, measured by the same rule",
                )
            )
    rect = [c for c in cases.values() if c.paper and c.setup == "rectangle"]
    if len(rect) >= 2:
        means = {c.a_p_mm: float(np.nanmean(np.concatenate([r.final_heads.w_h for r in c.slope_measured()]))) for c in rect}
        spread = float(np.ptp(list(means.values())) / np.mean(list(means.values())))
        out.append(
            Check(
                "rectangle-width-prop",
                "w_h ∝ a_p (Fig. 9c)",
                "w_h/a_p = " + ", ".join(f"{v:.1f}" for v in means.values()) + f" at a_p = {', '.join(f'{a:g}' for a in means)} mm",
                spread < 0.2,
                "at γ ≪ 1 the three sizes are nearly one dimensionless run, so w_h/a_p barely depends on a_p",
            )
        )
    return out
