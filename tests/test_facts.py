"""The paper's facts are transcribed consistently, live in one module at the bottom of the house, and
nothing else writes the paper's N again."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import powdercloud
from powdercloud import facts
from powdercloud.params import PhysicalParams

ROOT = Path(powdercloud.__file__).parent


def test_the_facts_import_nothing_of_powdercloud():
    tree = ast.parse((ROOT / "facts.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert node.level == 0 and not (node.module or "").startswith("powdercloud"), ast.unparse(node)
        elif isinstance(node, ast.Import):
            assert not any(a.name.startswith("powdercloud") for a in node.names), ast.unparse(node)


def test_sizes_match_the_normalised_sizes_the_paper_states():
    # §2.3: "These sizes normalized by a_p are R = 65-68, W = 340-350, and D = 115-120"
    assert tuple(facts.SIZES) == facts.RADII_MM
    for a_mm, s in facts.SIZES.items():
        assert s.a_p == pytest.approx(a_mm * 1e-3)
        assert 65 <= s.circle_radius / s.a_p <= 68
        assert 340 <= s.rectangle_width / s.a_p <= 350
        assert 115 <= s.triangle_depth / s.a_p <= 120
    assert [facts.SIZES[a].t_end * 1e3 for a in facts.RADII_MM] == pytest.approx([20.0, 10.0, 5.0])
    # §4.2: sample intervals of 1, 0.5, 0.25 ms give the 20 samples
    assert [facts.SIZES[a].t_end / facts.SAMPLES for a in facts.RADII_MM] == pytest.approx([1e-3, 5e-4, 2.5e-4])


def test_the_default_materials_give_the_gammas_the_paper_reports():
    gamma = facts.REPORTED["gamma"]
    for a_mm in facts.RADII_MM:
        assert PhysicalParams(a_p=a_mm * 1e-3).gamma == pytest.approx(gamma.at(a_mm), rel=0.05)  # §4.4 rounds to 2 digits


def test_paper_sizes_names_the_radii_it_knows():
    assert facts.paper_sizes(2.5) is facts.SIZES[2.5]
    with pytest.raises(ValueError, match="1.0, 2.5, 5.0"):
        facts.paper_sizes(3.0)


def test_every_reported_number_says_where_and_how():
    forms = {"about": float, "above": float, "toward": float, "range": tuple, "mean ± std": tuple}
    for name, r in facts.REPORTED.items():
        assert r.where.startswith("§") and r.words, name
        values = r.value.values() if isinstance(r.value, dict) else [r.value]
        for v in values:
            assert isinstance(v, forms[r.form]), (name, v)
        if isinstance(r.value, dict):
            assert set(r.value) <= set(facts.RADII_MM) and all(isinstance(k, float) for k in r.value), name
    assert facts.REPORTED["rectangle_head_count"].at(5) == (14.85, 1.35)
    assert facts.REPORTED["circle_v_f_over_v_s"].at(1.0) == (30.0, 70.0)
    assert facts.REPORTED["gamma"].at(3.0) is None


def test_setup_order_is_fig_3s():
    assert sorted(["triangle", "cap", "circle", "rectangle"], key=facts.setup_order) == ["circle", "rectangle", "triangle", "cap"]


@pytest.mark.parametrize("path", sorted(p for p in ROOT.rglob("*.py") if p.name != "facts.py"), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_writes_the_papers_n_again(path):
    """N = 2000 is :data:`powdercloud.facts.N`; code elsewhere names it rather than writing it."""
    literals = [
        n.lineno for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.Constant) and n.value == facts.N and type(n.value) is int
    ]
    assert not literals, f"{path.relative_to(ROOT)}:{literals} writes {facts.N}; use powdercloud.facts.N"
