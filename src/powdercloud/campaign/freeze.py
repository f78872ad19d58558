"""The rules and readings of the report, frozen before the confirmation campaign.

:func:`rules` is everything that decides a verdict, as data: each claim's words, rule and readings,
every tolerance and bound, the readings' defaults and alternatives, the analysis's fixed numbers, the
statistics (draws, level, seed, resampling) and the campaign's split into discovery and confirmation
replicas.  :func:`rules_hash` is its SHA-256.  :data:`FROZEN` records the hash and the git tag of the
commit that froze them, before the confirmation replicas were run; the report names both and says
whether the rules it applied are the frozen ones.  A change of code that keeps every rule (a
refactor) keeps the hash; the verdicts it gives are checked against those the frozen rules gave on
the committed summaries (``tests/test_freeze.py``).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

from .. import facts
from ..analysis import angle, heads, series, stats, verdicts
from ..analysis.readings import ALTERNATIVES, DEFAULT
from . import checks, claims, discussion, outcomes
from .design import CONFIRMATION_REPLICAS, MASTER_SEED

__all__ = ["Freeze", "FROZEN", "VERDICTS_FILE", "rules", "rules_hash", "verdict_table"]


@dataclass(frozen=True)
class Freeze:
    """A freeze of the rules: their hash, the git tag of the commit, and the date (UTC)."""

    hash: str
    tag: str
    date: str


def rules() -> dict[str, Any]:
    """Everything that decides a verdict, as JSON-ready data (module docstring)."""
    c = claims
    data = {
        "claims": [
            {"key": k.key, "setup": k.setup, "quantity": k.quantity, "paper": k.paper, "rule": k.rule, "readings": list(k.readings)} for k in c.CLAIMS
        ],
        "tolerances": {
            "range": c.RANGE_TOLERANCE,
            "approx": c.APPROX_TOLERANCE,
            "quoted": c.QUOTED_TOLERANCE,
            "rise_margin": c.RISE_MARGIN,
            "one_head": c.ONE_HEAD_TOLERANCE,
            "skew": c.SKEW_TOLERANCE,
            "gauss_level": c.GAUSS_LEVEL,
            "scales": list(outcomes.TOLERANCE_SCALES),
        },
        "checks": {"no_drag_change": checks.NO_DRAG_CHANGE},
        "comparisons": {"step_claims": list(discussion.STEP_CLAIMS), "quantities": {k: list(v) for k, v in discussion.QUANTITIES.items()}},
        "readings": {"default": asdict(DEFAULT), "alternatives": {k: list(v) for k, v in ALTERNATIVES.items()}},
        "analysis": {
            "neighbour_radius": heads.NEIGHBOUR_RADIUS,
            "head_fraction": heads.HEAD_FRACTION,
            "front_tolerance": heads.FRONT_TOLERANCE,
            "front_share": heads.FRONT_SHARE,
            "profile_bin": heads.PROFILE_BIN,
            "search_radius": angle.SEARCH_RADIUS,
            "samples": facts.SAMPLES,
            "early_fraction": series.EARLY_FRACTION,
        },
        "statistics": {
            "draws": verdicts.DRAWS,
            "level": verdicts.LEVEL,
            "seed": 0,
            "schemes": list(verdicts.SCHEMES),
            "lilliefors_draws": stats.LILLIEFORS_DRAWS,
            "lilliefors_sizes": list(stats.LILLIEFORS_SIZES),
        },
        "campaign": {"discovery": facts.REPLICAS, "confirmation": CONFIRMATION_REPLICAS, "master_seed": MASTER_SEED},
        "reported": {name: asdict(r) for name, r in facts.REPORTED.items()},
    }
    return json.loads(json.dumps(data))  # plain JSON types (tuples as lists): what is hashed is what is written


def verdict_table(rows: Iterable[outcomes.Row]) -> dict[str, dict[str, str]]:
    """Every row's verdict under every combination of its readings at each tolerance scale:
    ``{row key: {readings label: "verdict at x0.5 / x1 / x1.5"}}`` (what :data:`VERDICTS_FILE` keeps)."""
    label = lambda readings: ", ".join(f"{k}={v}" for k, v in sorted(readings.items())) or "default"  # noqa: E731
    return {r.key: {label(p.readings): " / ".join(p.by_scale[s] for s in outcomes.TOLERANCE_SCALES) for p in r.grid} for r in rows}


VERDICTS_FILE = "frozen_verdicts.json"
"""In the summaries folder: the discovery replicas' :func:`verdict_table` under the frozen rules."""


def rules_hash() -> str:
    """SHA-256 of :func:`rules` (canonical JSON), the first 16 hex digits."""
    return hashlib.sha256(json.dumps(rules(), sort_keys=True, ensure_ascii=True).encode()).hexdigest()[:16]


FROZEN = Freeze(hash="114390926ec605a0", tag="rules-frozen-2026-12-23", date="2026-12-23")
"""The freeze: the rules' hash and the tag of the commit that froze them, before the confirmation runs."""
