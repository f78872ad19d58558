"""The study scripts beyond the paper (studies/beyond.py, external.py, falling.py, falling_rules.py,
wall.py) on tiny runs: their numbers, figures and kept summaries."""

from __future__ import annotations

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from powdercloud import runs

SHORT = {"setup.n": 80, "run.t_end_ms": 0.1, "run.frame_interval_ms": 0.01}


pytestmark = pytest.mark.slow  # the long checks: the full suite runs them, the fast tier leaves them out


@pytest.fixture(scope="module")
def beyond():
    path = Path(__file__).resolve().parent.parent / "studies" / "beyond.py"
    spec = importlib.util.spec_from_file_location("beyond", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_wall_study_compares_kernels_from_one_packing(beyond, tmp_path):
    for kernel in ("paper", "rpy-wall"):
        runs.start("circle", tmp_path / "wall" / f"circle-5mm-kernel-{kernel}" / "r00", overrides={**SHORT, "run.kernel": kernel})
    numbers = beyond.wall_study(tmp_path / "wall", tmp_path / "out")
    paper, wall = numbers["circle/paper"], numbers["circle/rpy-wall"]
    assert paper["heads_end"] >= 1 and np.isfinite(paper["w_h_end"])
    # the no-slip slope screens the collective drag and halves a resting sphere's own mobility
    assert wall["v_start"] < 0.5 * paper["v_start"]
    for stem in ("wall_front_speed_circle", "wall_snapshots_circle"):
        assert (tmp_path / "out" / f"{stem}.png").stat().st_size > 1000


def test_cloud_study_measures_3d_heads_lobes_and_angles(beyond, tmp_path):
    runs.start("cap", tmp_path / "clouds" / "cap-5mm" / "r00", overrides=SHORT)
    numbers = beyond.cloud_study(tmp_path / "clouds", tmp_path / "out")
    cap = numbers["cap"]
    assert cap["v_end"] > 1  # a cloud outruns a single sphere
    assert [s["t_ms"] for s in cap["samples"]] == pytest.approx([0.0, 0.025, 0.05, 0.1], abs=0.0051)
    first, last = cap["samples"][0], cap["samples"][-1]
    assert first["slices"] >= 1 and np.isfinite(first["phi_f_mean"])  # the front is cut into vertical slices
    assert last["height_max"] < first["height_max"]  # the cap slumps onto the slope
    assert (tmp_path / "out" / "cloud_cap.png").stat().st_size > 1000


def test_external_study_draws_the_obstacle_and_the_runout(tmp_path):
    path = Path(__file__).resolve().parent.parent / "studies" / "external.py"
    spec = importlib.util.spec_from_file_location("external_study", path)
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    study.run_missing(tmp_path / "runs", {"setup.n": 30, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.004})
    obstacle = study.obstacle_study(tmp_path / "runs" / "obstacle", tmp_path / "out")
    runout = study.runout_study(tmp_path / "runs" / "runout", tmp_path / "runs" / "plain", tmp_path / "out")
    assert obstacle["n"] == 30 and obstacle["radius_mm"] == 40.0
    assert runout["sphere_speed_ratio"] == pytest.approx(np.sin(np.radians(10)) / np.sin(np.radians(45)))
    assert runout["plain"]["x_front_end_mm"] >= runout["runout"]["x_front_end_mm"]
    for stem in ("obstacle", "runout"):
        assert (tmp_path / "out" / f"{stem}.png").stat().st_size > 1000


def _study(name: str):
    path = Path(__file__).resolve().parent.parent / "studies" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"{name}_study", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # as an import does: a dataclass there resolves its annotations through it
    spec.loader.exec_module(module)
    return module


def test_falling_step_bound_holds_neighbours_to_delta():
    """At the bound, the internal shear U/R0 moves neighbours one mean spacing apart by delta."""
    from powdercloud.integrators.rkc import DEFAULT_DELTA
    from powdercloud.params import PhysicalParams
    from powdercloud.validation.references import ball_speedup

    study, params = _study("falling"), PhysicalParams()
    n, radius0 = 1000, 27.0
    u = ball_speedup(n, radius0) * params.u_s / params.a_p  # [a_p / s]
    relative = u / radius0 * radius0 * n ** (-1 / 3) * study.step_bound(n, radius0, params)
    assert relative == pytest.approx(DEFAULT_DELTA)
    assert study.t_end(n, radius0, params) * u == pytest.approx(study.FALL * radius0)


def test_falling_study_runs_measures_and_draws(tmp_path, monkeypatch):
    study = _study("falling")
    monkeypatch.setattr(study, "ENSEMBLES", {40: 2})  # two seeds: a band over replicas
    monkeypatch.setattr(study, "CHECK", {"n": 40, "seed": 0, "step_factor": 0.5})
    monkeypatch.setattr(study, "FALL", 6.0)
    monkeypatch.setattr(study, "FRAMES", 12)
    monkeypatch.setattr(study, "SPANS", {40: 2})  # a run of two spans: the frames keep their spacing
    plan = study.plan()
    run = plan["n40-s0"]["run"]
    assert run["t_end_ms"] == pytest.approx(2 * study.FRAMES * run["frame_interval_ms"])
    assert sorted(plan) == ["n40-s0", "n40-s0-fine", "n40-s1"]
    assert plan["n40-s0-fine"]["run"]["dt_s"] == pytest.approx(0.5 * plan["n40-s0"]["run"]["dt_s"])
    kept = tmp_path / "summaries"
    study.run_missing(tmp_path / "runs", kept)
    measured = study.measure(tmp_path / "runs", kept)
    summary = study.summarise(measured)
    assert summary["per_n"]["40"]["runs"] == 2  # the convergence check is not a seed
    for row in summary["per_run"].values():
        assert row["speed_initial"] == pytest.approx(row["speed_reference"], rel=0.25)  # N = 40: a loose cloud
        assert 0 < row["fall_end"] < 2.4 * study.FALL
    study.draw(measured, tmp_path / "out")
    for stem in ("falling_shapes_n40", "falling_series"):
        assert (tmp_path / "out" / f"{stem}.png").stat().st_size > 1000

    # without the runs, the summaries give the same numbers to the last digit, and nothing is run again
    assert sorted(p.stem for p in kept.iterdir()) == sorted(plan)
    shutil.rmtree(tmp_path / "runs")
    study.run_missing(tmp_path / "runs", kept)
    assert not (tmp_path / "runs").exists()
    again = study.measure(tmp_path / "runs", kept)
    assert json.dumps(study.summarise(again)) == json.dumps(summary)
    first = measured["n40-s0"].snapshots[-1]
    assert again["n40-s0"].snapshots[-1].positions == pytest.approx(first.positions, abs=1e-4)
    assert again["n40-s0"].snapshots[-1].fall == first.fall

    # a longer plan makes its summaries stale: the runs are started again (here from nothing)
    monkeypatch.setattr(study, "SPANS", {40: 3})
    assert study.measure(tmp_path / "runs", kept) == {}
    broken = kept / "n40-s1.npz"
    np.savez(broken, meta=np.frombuffer(b'{"format": ["other", 1]}', dtype=np.uint8))
    with pytest.raises(ValueError, match="not a falling-cloud summary"):
        study.load_measured(broken)


@pytest.fixture(scope="module")
def falling_rules():
    studies = str(Path(__file__).resolve().parent.parent / "studies")
    sys.path.insert(0, studies)  # the study imports its sibling studies/falling.py
    try:
        path = Path(studies) / "falling_rules.py"
        spec = importlib.util.spec_from_file_location("falling_rules", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(studies)
    return module


def test_the_dilute_series_keeps_the_particles_and_widens_the_ball(falling_rules):
    from powdercloud import setups

    plan = falling_rules.plan()
    assert len(plan) == sum(seeds for _, _, seeds, _ in falling_rules.SERIES.values())
    dense, dilute = plan["n300-phi0.05-s1"], plan["n300-phi0.01-s1"]
    big = plan["n1000-phi0.01-s1"]
    assert big["run"]["t_end_ms"] / big["run"]["frame_interval_ms"] == pytest.approx(3 * 200)  # three spans, as its counterpart
    assert dilute["setup"]["size_mm"] / dense["setup"]["size_mm"] == pytest.approx(5 ** (1 / 3))
    cloud = setups.sphere(300, dilute["setup"]["size_mm"] / 5.0, seed=1)
    assert cloud.info["volume_fraction"] == pytest.approx(falling_rules.DILUTE, rel=1e-9)
    assert np.array_equal(cloud.radii, setups.sphere(300, seed=1).radii)  # the same particles


def test_every_rule_is_measured_on_every_run(falling_rules, tmp_path):
    config = falling_rules.plan()["n300-phi0.05-s0"]
    short = {**config, "run": {**config["run"], "t_end_ms": 0.4, "frame_interval_ms": 0.1}}
    runs.start(short, tmp_path / "n300-phi0.05-s0")
    summary = falling_rules.measure(tmp_path)
    rules = len(falling_rules.MAJOR_FRACTIONS) * len(falling_rules.LINK_SPACINGS)
    assert list(summary["per_run"]) == ["n300-phi0.05-s0"] and len(summary["per_run"]["n300-phi0.05-s0"]) == 2 + rules
    row = summary["series"]["n300-phi0.05"]["rules"]["major0.1-link2"]
    assert row["torus_fall"]["events"] == 0  # no torus within a few R0 of fall
    assert list(summary["series"]) == ["n300-phi0.05"]  # the series with no runs here are left out
    assert "| n300-phi0.05 (a/R0 = 0.055) | 0.1 | 2 |" in falling_rules.table(summary)


def test_matched_wall_study_stops_each_circle_at_two_radii_and_counts_over_replicas(tmp_path):
    """studies/wall.py on tiny runs: each circle is analysed to the first frame at which its front has
    advanced 2 R0 (here R0 of a 30-particle circle, so the short runs reach it with the paper's kernel),
    a case's replicas pool with Student's t interval, and the variants are told apart by their options."""
    path = Path(__file__).resolve().parent.parent / "studies" / "wall.py"
    spec = importlib.util.spec_from_file_location("wall_study", path)
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    tiny = {"setup.n": 30, "run.t_end_ms": 0.4, "run.frame_interval_ms": 0.02}
    for replica in (0, 1):
        runs.start("circle", tmp_path / "e" / "paper" / f"r{replica:02d}", overrides={**tiny, "setup.replica": replica})
        runs.start(
            "circle",
            tmp_path / "e" / "rough" / f"r{replica:02d}",
            overrides={
                **tiny,
                "setup.replica": replica,
                "run.kernel": "rpy-wall-lub",
                "run.backend_options": {"min_gap": 0.1},
                "physics.slope_friction": 0.2,
            },
        )
    runs.start("triangle", tmp_path / "e" / "tri" / "r00", overrides={"setup.n": 60, "run.t_end_ms": 0.1, "run.frame_interval_ms": 0.005})
    cases, drawn = study.measure(tmp_path / "e")
    assert set(cases) == {"circle/paper", "circle/rpy-wall-lub, roughness 0.1 a, friction 0.2", "triangle/paper"}
    paper = cases["circle/paper"]
    assert paper["replicas"] == 2 and paper["measures"]["reached"] == {"yes": 2, "of": 2}
    for row in paper["runs"].values():
        assert 2.0 <= row["advance_R0"] < 2.5  # the first frame past two radii, not the run's end
    t = paper["measures"]["t_match_ms"]
    values = np.array(t["values"])
    half = 12.7062047362 * values.std(ddof=1) / np.sqrt(2)  # Student's t at 95 %, one degree of freedom
    assert (t["low"], t["high"]) == pytest.approx((values.mean() - half, values.mean() + half))
    assert cases["circle/rpy-wall-lub, roughness 0.1 a, friction 0.2"]["measures"]["reached"]["yes"] == 0  # the slope holds it back
    study.extend_to_matched(tmp_path / "e")  # extended in place until its front gets there
    extended, drawn = study.measure(tmp_path / "e")
    assert extended["circle/rpy-wall-lub, roughness 0.1 a, friction 0.2"]["measures"]["reached"]["yes"] == 2
    assert extended["circle/paper"] == cases["circle/paper"]  # the runs that were there already are left alone
    cases = extended
    assert "head_tail" in cases["triangle/paper"]["runs"]["tri/r00"]
    study.paired(cases)
    slowed = cases["circle/rpy-wall-lub, roughness 0.1 a, friction 0.2"]["against_control"]["v_f_mean"]
    assert len(slowed["values"]) == 2 and max(slowed["values"]) < 0  # replica by replica, the slope is slower
    assert "against_control" not in cases["circle/paper"]
    assert "| rpy-wall-lub, roughness 0.1 a, friction 0.2 | 2 |" in study.paired_table(cases)
    with study.figure_formats(".png"):
        study.fig_advance(drawn, tmp_path / "out" / "advance")
        study.fig_cases(drawn, tmp_path / "out")
    assert (tmp_path / "out" / "matched_snapshots_circle.png").stat().st_size > 1000
    assert "| paper | 2 |" in study.table(cases, "circle")
