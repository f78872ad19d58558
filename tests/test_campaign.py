"""The campaign: summaries that keep what the report needs, a campaign that picks up from them, and
the report against the paper (on a campaign small enough for a test)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from lattices import hex_patch

from powdercloud import runs
from powdercloud.analysis.order import mean_psi6, psi6
from powdercloud.analysis.record import json_ready
from powdercloud.analysis.runs import analyze_trajectory
from powdercloud.campaign import reproduce
from powdercloud.campaign.summary import load_summary, summary_path, write_summary

SMALL = {"setup": {"n": 150}, "run": {"t_end_ms": 0.3, "frame_interval_ms": 0.003}}


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """Two sizes x three set-ups x (2 discovery + 1 confirmation replicas), plus the no-drag controls and explicit
    Euler, N = 150, 0.3 ms."""
    root = tmp_path_factory.mktemp("campaign")
    result = reproduce(
        replicas=2,
        confirmation=1,
        diagnostics=False,
        sizes=[2.5, 5.0],
        base=SMALL,
        runs_dir=root / "runs",
        summaries_dir=root / "summaries",
        report_dir=root / "docs",
        workers=2,
    )
    return root, result


def test_summary_keeps_what_any_reading_needs(tmp_path):
    """Every replica's summary keeps t = 0, the 20 sample times and the snapshot instants, positions to
    the stated quantum and velocities to a relative 5e-4, with the observables and the manifest."""
    from powdercloud.campaign.summary import POSITION_QUANTUM

    run = runs.start("circle", tmp_path / "case" / "r03", overrides={"setup.n": 120, "run.t_end_ms": 0.3, "run.frame_interval_ms": 0.003})
    path = write_summary(run, root=tmp_path / "summaries")
    s = load_summary(path)
    traj = run.trajectory()
    assert s.key == "case/r03" and path.endswith(".npz")
    full = analyze_trajectory(traj)
    assert s.analysis.measures.front.v_f_over_v_s == pytest.approx(list(full.measures.front.v_f_over_v_s), nan_ok=True)
    assert list(s.frames) == sorted({0, 1, 2, 3, 4, 20, 40, 49, *range(5, 101, 5)})  # t = 0, the early frames, the samples, the snapshots
    scale = max(np.abs(f.velocities).max() for f in traj.frames)
    for i, k in enumerate(s.frames):
        assert np.abs(s.positions[i] - traj.frames[k].positions).max() <= 0.5 * POSITION_QUANTUM * (1 + 1e-9)
        assert np.abs(s.velocities[i] - traj.frames[k].velocities).max() <= 5e-4 * scale
        assert s.times_s[i] == pytest.approx(traj.times[k])
    np.testing.assert_allclose(s.radii, traj.config.radii, rtol=1e-7)
    np.testing.assert_array_equal(s.observables["time_s"], run.observables()["time_s"])
    np.testing.assert_array_equal(s.flow_front_x, [f.positions[:, 0].max() for f in traj.frames])
    assert s.manifest == run.manifest
    assert len(s.extras["w_h"]) == 20 and len(s.extras["psi6_head"]) == 20 and s.extras["gyration"]["start"] > 0
    assert len(s.trajectory().frames) == len(s.frames) and s.frame(49) == list(s.frames).index(49)
    with pytest.raises(KeyError, match="keeps frames"):
        s.frame(6)


def test_a_summary_of_another_format_is_refused(tmp_path):
    path = tmp_path / "r00.npz"
    np.savez(path, meta=np.frombuffer(json.dumps({"key": "c/r00", "manifest": {}}).encode(), dtype=np.uint8))
    with pytest.raises(ValueError, match="format 1, not 2"):
        load_summary(path)


@pytest.mark.slow
def test_campaign_runs_each_member_once_and_picks_up_from_summaries(campaign):
    root, result = campaign
    members = result.spec.members()
    # cases x (discovery + confirmation) replicas, the no-drag controls of the three set-ups, explicit Euler for two of them
    assert len(members) == 2 * 3 * 3 + 3 * 2 + 2 * 2 and result.ran == len(members) and not result.failed
    for m in members:
        assert summary_path(root / "summaries", m.key).exists()
    again = reproduce(
        replicas=2,
        confirmation=1,
        diagnostics=False,
        sizes=[2.5, 5.0],
        base=SMALL,
        runs_dir=root / "runs2",
        summaries_dir=root / "summaries",
        report_dir=root / "docs2",
        workers=1,
    )
    assert again.ran == 0 and again.summarised == len(members)
    assert not (root / "runs2").exists()  # nothing was run: every member had its summary
    controls = [m for m in members if m.overrides.get("run.kernel") == "none"]
    twin = {m.key: m for m in members}
    for c in controls:  # a control starts from the packing of its drag run
        assert c.seed == twin[c.key.replace("-kernel-none", "")].seed
    euler = [m for m in members if m.overrides.get("run.integrator") == "euler"]
    assert {m.case for m in euler} == {"rectangle-5mm-integrator-euler", "triangle-5mm-integrator-euler"}
    for m in euler:  # and so does a run with the other integrator
        assert m.seed == twin[m.key.replace("-integrator-euler", "")].seed


@pytest.mark.slow
def test_the_report_tests_every_claim_under_every_combination_of_readings_and_embeds_its_figures(campaign):
    root, result = campaign
    docs = root / "docs"
    md, page, grid = (docs / "report.md").read_text(), (docs / "report.html").read_text(), (docs / "report_grid.md").read_text()
    data = json.loads((docs / "report.json").read_text())
    keys = {r["key"] for r in data["rows"]}
    for key in (
        "circle-vf-range-5",
        "rectangle-heads-2.5",
        "triangle-phi-end-5",
        "circle-w-over-l-5",
        "triangle-head-tail-2.5",
        "circle-one-head-2.5",
        "rectangle-gauss-5",
        "triangle-phi-spread-5",
        "triangle-phi-start-median-5",
    ):
        assert key in keys, key
    words = {"agree", "differ", "inconclusive", "reading-dependent"}
    for row in data["rows"]:
        assert row["verdict"] in words and {p["verdict"] for p in row["grid"]} <= words - {"reading-dependent"}
        assert row["grid"][0]["readings"] == {} and sum(row["counts"].values()) == len(row["grid"])
        assert set(row["by_scale"]) == {"0.5", "1", "1.5"} and row["tolerance"] in ("robust", "not robust", "none")
    heads = next(r for r in data["rows"] if r["key"] == "rectangle-heads-5")
    assert len(heads["grid"]) == 32  # every combination of the five head readings, aggregation = flow with min_head = 1 among them
    assert {"aggregation": "flow", "min_head": 1} in [p["readings"] for p in heads["grid"]]
    gauss = next(r for r in data["rows"] if r["key"] == "rectangle-gauss-5")
    assert len(gauss["grid"]) == 64
    angle = next(r for r in data["rows"] if r["key"] == "triangle-phi-end-5")
    assert [p["readings"] for p in angle["grid"]] == [{}, {"chain": "nearest"}]
    for est in angle["estimates"].values():  # every number has its interval over replicas
        assert {"value", "low", "high", "n"} <= set(est) and est["n"] == 3
    sets = data["sets"]
    assert {r["n"] for r in sets["discovery"]} == {2} and {r["n"] for r in sets["confirmation"]} == {1} and {r["n"] for r in sets["pooled"]} == {3}
    assert data["rules"]["hash"] and data["discovery_replicas"] == 2
    checks = {c["key"] for c in data["checks"]}
    assert {"gamma-5", "circle-no-drag", "triangle-no-drag", "rectangle-width-prop"} <= checks  # apart from the claims
    assert not checks & keys
    assert {d["quantity"] for d in data["integrator_effect"]} >= {"heads at t_end", "φ_f over the last quarter [°]"}
    assert all(d["pairs"] == 2 for d in data["integrator_effect"])
    assert {v["claim"] for vs in data["step_verdicts"].values() for v in vs} >= {"rectangle-heads", "triangle-phi-end"}
    meaning = {m["a_p_mm"]: m for m in data["physical_meaning"]}
    assert (
        meaning[5.0]["re_s"] > 1e4 and meaning[5.0]["tau_p"] > 1.0 and meaning[5.0]["st_f"] > 1.0
    )  # Stokes drag and no inertia are far from true here
    for section in (
        "## The paper's claims",
        "## Checks that cannot fail",
        "## Does the method shape the head?",
        "## What the confirmation changed",
        "## What the numbers mean physically",
        "## The readings of the paper's words",
        "## Rows the replicas do not resolve",
        "Rules and readings: hash",
    ):
        assert section in md
    assert "## heads at t_end (5 mm)" in grid and "aggregation=flow, min_head=1" in grid
    assert page.count("data:image/png;base64,") >= 10 and "<img" in page and 'src="report_figures' not in page
    for name in ("psi6_heads.png", "speed_scaled_circle.png", "fig05a_front_speed_circle.png", "fig10_frontal_angle.png", "early_phi.png"):
        assert (docs / "report_figures" / name).stat().st_size > 1000
    assert "*Fig. 4: the circle" in md and "<figcaption>Fig. 10: (a)" in page  # every figure has its caption
    assert "we have no data" in md  # Fig. 9c's: the experiments it is compared with are not drawn


@pytest.mark.slow
def test_the_report_is_rebuilt_from_the_summaries_under_other_base_readings(campaign):
    """--report-only with a reading: the ours column is that reading's, the grid the same combinations, nothing is run."""
    from powdercloud.analysis.readings import Readings

    root, _ = campaign
    again = reproduce(
        replicas=2,
        confirmation=1,
        diagnostics=False,
        sizes=[2.5, 5.0],
        base=SMALL,
        runs_dir=root / "runs3",
        summaries_dir=root / "summaries",
        report_dir=root / "docs3",
        run=False,
        readings=Readings(min_head=1),
    )
    assert again.ran == 0 and not (root / "runs3").exists()
    heads = next(r for r in again.report["rows"] if r["key"] == "rectangle-heads-5")
    assert heads["grid"][0]["readings"] == {"min_head": 1} and len(heads["grid"]) == 32
    assert again.report["readings"]["min_head"] == 1


def test_the_campaign_with_its_diagnostics():
    """The confirmation replicas come after the discovery ones with their own seeds; the convergence runs
    start from the packings of the first ten; the set-up readings are their own cases."""
    from powdercloud.campaign import paper_campaign

    spec = paper_campaign(confirmation=20, diagnostics=True)
    members = spec.members()
    seeds = {m.key: m.seed for m in members}
    circle = [m for m in members if m.case == "circle-1mm"]
    assert len(circle) == 40 and len({m.seed for m in circle}) == 40
    assert {m.key: m.seed for m in paper_campaign().members()}.items() <= seeds.items()  # the discovery campaign is unchanged
    half = [m for m in members if "integrator_options" in m.case]
    assert {m.case for m in half} == {"rectangle-5mm-integrator_options-delta-0.01", "triangle-5mm-integrator_options-delta-0.01"}
    assert all(m.seed == seeds[m.key.replace("-integrator_options-delta-0.01", "")] for m in half) and len(half) == 20
    shapes = {m.case for m in members if "reading-full" in m.case or "aspect-base" in m.case}
    assert len(shapes) == 6 and len([m for m in members if m.case == "rectangle-1mm-reading-full"]) == 2


def test_psi6_of_lattices():
    hexagonal = hex_patch(200, 2.0)
    value, count = psi6(hexagonal)
    interior = count == 6
    assert interior.sum() > 100
    np.testing.assert_allclose(np.abs(value[interior]), 1.0, atol=1e-12)
    g = np.arange(15) * 2.0
    square = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    v, c = psi6(square)
    assert np.abs(v[c == 4]).max() < 1e-12  # four bonds at right angles cancel
    rng = np.random.default_rng(1)
    gas = rng.uniform(0, 60, size=(400, 2))
    assert mean_psi6(gas) < 0.6 < mean_psi6(hexagonal)


@pytest.mark.slow
def test_a_rebuilt_report_reads_its_measurements_and_rows_back(campaign, monkeypatch):
    """From the same summaries nothing is measured or evaluated again, and the numbers are the same."""
    from powdercloud.campaign import cache, evaluate

    root, _ = campaign

    def refuse(*args, **kwargs):
        raise AssertionError("measured or evaluated again")

    monkeypatch.setattr(cache, "measure_summary", refuse)
    monkeypatch.setattr(evaluate, "evaluate", refuse)
    again = reproduce(
        replicas=2,
        confirmation=1,
        diagnostics=False,
        sizes=[2.5, 5.0],
        base=SMALL,
        runs_dir=root / "runs4",
        summaries_dir=root / "summaries",
        report_dir=root / "docs4",
        run=False,
    )
    first = json.loads((root / "docs" / "report.json").read_text())
    assert again.report is not None
    assert json.loads(json.dumps(json_ready(again.report), default=str))["rows"] == first["rows"]  # NaN written as null
