"""The rules and readings are the frozen ones, and give the frozen verdicts on the committed discovery
summaries: a change of code may rearrange the rules, never change what they decide."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from powdercloud import facts
from powdercloud.campaign.freeze import FROZEN, VERDICTS_FILE, rules, rules_hash, verdict_table

SUMMARIES = Path(__file__).resolve().parents[1] / "docs" / "campaign"


def test_the_rules_are_the_frozen_ones():
    """A change to a rule, a tolerance, a reading or a statistic changes the hash: freeze again (a new
    tag), and say so in the report, or undo it."""
    assert rules_hash() == FROZEN.hash and FROZEN.tag and FROZEN.date
    assert json.loads(json.dumps(rules())) == rules()  # plain data: the hash is of what is written


def test_a_changed_rule_changes_the_hash(monkeypatch):
    from powdercloud.campaign import claims

    monkeypatch.setattr(claims, "RISE_MARGIN", 0.2)
    assert rules_hash() != FROZEN.hash


@pytest.mark.slow
def test_the_frozen_rules_give_the_frozen_verdicts_on_the_discovery_replicas():
    """Every combination of readings of every row, at every tolerance scale, on replicas 0-19 of the
    nine cases, from the committed summaries (about two minutes on two cores, less from the cache)."""
    from powdercloud.campaign.cache import measure_cases
    from powdercloud.campaign.cases import group_cases
    from powdercloud.campaign.claims import CLAIMS, evaluate, grid_of
    from powdercloud.campaign.summary import load_summary

    frozen = json.loads((SUMMARIES / VERDICTS_FILE).read_text())
    files = [
        f
        for s in facts.SETUPS
        for a in facts.RADII_MM
        for f in sorted((SUMMARIES / f"{s}-{a:g}mm").glob("r*.npz"))
        if int(f.stem[1:]) < facts.REPLICAS
    ]
    cases = group_cases([load_summary(f) for f in files])
    assert all(c.n == facts.REPLICAS for c in cases.values())
    measure_cases(list(cases.values()), {s: grid_of(s) for s in facts.SETUPS})
    rows = [evaluate(c, case) for c in CLAIMS for case in cases.values() if case.setup == c.setup]
    assert verdict_table(rows) == frozen
