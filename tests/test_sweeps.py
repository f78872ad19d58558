"""Sweeps are analysed as sweeps: runs pool only as replicas (everything the same but the seed), so
two points of a sweep are never averaged together, and each group names what differs."""

from __future__ import annotations

import numpy as np
import pytest

from powdercloud import setups, simulation
from powdercloud.analysis import series as S
from powdercloud.analysis.readings import Readings
from powdercloud.analysis.results import RunAnalysis, group_analysis
from powdercloud.analysis.runs import analyze_runs, run_parameters
from powdercloud.analysis.sweep import as_table, format_table, run_observables, sweep_rows
from powdercloud.method import Method
from powdercloud.params import PhysicalParams


def short(config, params, method=None):
    unit = params.time_unit
    return simulation.simulate(config, params, 300 * 10 * unit, 100 * 10 * unit, method)


def test_two_points_of_a_theta_sweep_are_never_pooled():
    runs = []
    for theta in (30.0, 60.0):
        p = PhysicalParams(a_p=5e-3, theta_deg=theta)
        runs += [short(setups.circle(n=60, params=p, seed=s), p) for s in (1, 2)]
    result = analyze_runs(runs)
    assert [g.n_replicas for g in result.groups] == [2, 2]
    assert result.differing_parameters == ["physics.theta_deg"]
    assert sorted(g.parameters["physics.theta_deg"] for g in result.groups) == [30.0, 60.0]


def test_the_method_separates_groups_and_the_seed_does_not():
    p = PhysicalParams(a_p=5e-3)
    a, b = (short(setups.circle(n=60, params=p, seed=s), p) for s in (1, 2))
    euler = short(setups.circle(n=60, params=p, seed=3), p, Method(integrator="euler"))
    assert run_parameters(a) == run_parameters(b) != run_parameters(euler)
    result = analyze_runs([a, b, euler])
    assert sorted(g.n_replicas for g in result.groups) == [1, 2]
    assert "method.integrator" in result.differing_parameters


def test_an_ensemble_folder_is_found_member_by_member(tmp_path):
    """``analyze ENSEMBLE_DIR``: the members of an ensemble are run folders two levels down."""
    from powdercloud import runs

    for case, theta in (("circle-theta-30", 30.0), ("circle-theta-60", 60.0)):
        runs.start(
            "circle",
            tmp_path / "ens" / case / "r00",
            overrides={"setup.n": 40, "physics.theta_deg": theta, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.01},
        )
    found = runs.find_run_folders([tmp_path / "ens"])
    assert [f.relative_to(tmp_path / "ens").parts for f in found] == [("circle-theta-30", "r00"), ("circle-theta-60", "r00")]
    result = analyze_runs(found)
    assert len(result.groups) == 2 and result.differing_parameters == ["physics.theta_deg"]


@pytest.mark.slow
def test_analyze_on_an_ensemble_folder_tables_and_draws_each_sweep_point(tmp_path):
    """``powdercloud analyze ENSEMBLE_DIR``: one row per θ in the printed table and sweep.csv, and a
    figure of each observable against θ."""
    import csv

    from typer.testing import CliRunner

    from powdercloud import runs
    from powdercloud.cli import app

    for case, theta in (("circle-theta-30", 30.0), ("circle-theta-60", 60.0)):
        for r in (0, 1):
            runs.start(
                "circle",
                tmp_path / "ens" / case / f"r{r:02d}",
                overrides={"setup.n": 40, "setup.seed": r, "physics.theta_deg": theta, "run.t_end_ms": 0.05, "run.frame_interval_ms": 0.01},
            )
    res = CliRunner().invoke(app, ["analyze", str(tmp_path / "ens"), "--out", str(tmp_path / "an")])
    assert res.exit_code == 0, res.output
    assert "physics.theta_deg" in res.output and "peak v_f/v_s" in res.output
    with open(tmp_path / "an" / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["physics.theta_deg"]) for r in rows] == [30.0, 60.0]
    assert [r["n_replicas"] for r in rows] == ["2", "2"]
    assert all(r["v_f_peak_low"] == r["v_f_peak_high"] == "" and float(r["v_f_peak_sd"]) >= 0 for r in rows)  # no interval from 2
    assert "±" in res.output and "no interval" in res.output
    assert (tmp_path / "an" / "sweep.png").stat().st_size > 0
    # steeper slope, faster front: the two points are not one pooled case
    assert float(rows[1]["front_travel"]) > float(rows[0]["front_travel"])


def synthetic(v_f, x_front, heads_end=None, w_h=(), aspect=(), phi=None, ratio=None) -> RunAnalysis:
    v_f, x_front = np.asarray(v_f, float), np.asarray(x_front, float)
    front = S.FrontSeries(np.arange(len(v_f), dtype=float), x_front, v_f, 1)
    common = (Readings(), front, np.zeros(0), np.zeros(0, dtype=np.int64))
    if heads_end is not None:
        none = np.zeros(len(aspect))
        heads = S.HeadSeries(none.astype(np.int64), none.astype(np.int64), none, none, np.asarray(aspect, float))
        w = np.asarray(w_h, float)
        measures: S.RunMeasures = S.SlopeMeasures(*common, heads, S.FinalHeads(heads_end, w, w, np.ones(len(w), dtype=np.int64)))
    elif phi is not None:
        phi, ratio = np.asarray(phi, float), np.asarray(ratio, float)
        angle = S.AngleSeries(np.arange(len(phi), dtype=float), phi, np.full(len(phi), 5))
        measures = S.SectionMeasures(*common, angle, angle, S.ThicknessSeries(ratio, ratio, ratio))
    else:
        measures = S.RunMeasures(*common)
    return RunAnalysis("circle", "xy", 5e-3, "paper", 1, 1.0, 1.0, {}, None, measures)


def test_run_observables_read_what_they_say():
    xy = run_observables(synthetic([np.nan, 2.0, 5.0, 3.0, np.nan], [0.0, 1.0, 4.0, 9.0, 10.0], 3, [2.0, 4.0], [9.0, 1.0, 2.0, 3.0]))
    assert xy["v_f_peak"] == 5.0 and xy["v_f_end"] == 3.0 and xy["front_travel"] == 10.0
    assert xy["heads_end"] == 3.0 and xy["w_h_end"] == 3.0 and xy["aspect_late"] == 2.0  # the first quarter left out
    assert np.isnan(xy["phi_f_late"]) and np.isnan(xy["thickness_end"])
    xz = run_observables(synthetic([1.0], [0.0], phi=[90.0, 10.0, 20.0, 60.0, 62.0], ratio=[1.0, 2.0, np.nan]))
    assert xz["phi_f_late"] == 61.0 and xz["thickness_end"] == 2.0  # φ_f at t = 0 never counts
    assert np.isnan(xz["heads_end"])


def test_rows_have_bootstrap_intervals_over_replicas_and_load_as_a_table(monkeypatch):
    import sys

    runs_a = [synthetic([v, v], [0.0, v]) for v in (1.0, 2.0, 3.0)]
    runs_b = [synthetic([v, v], [0.0, v]) for v in (7.0, 7.0, 7.0)]
    groups = [group_analysis(runs, "paper", {"physics.theta_deg": t}) for runs, t in ((runs_a, 30.0), (runs_b, 60.0))]
    rows = sweep_rows(groups, [runs_a, runs_b], ["physics.theta_deg"])
    assert rows[0]["v_f_peak"] == 2.0 and 1.0 <= rows[0]["v_f_peak_low"] < 2.0 < rows[0]["v_f_peak_high"] <= 3.0
    assert rows[1]["v_f_peak_low"] == rows[1]["v_f_peak_high"] == 7.0  # no spread, no width
    monkeypatch.setitem(sys.modules, "pandas", None)  # the fallback without pandas
    arr = as_table(rows)
    assert arr.dtype.names[:4] == ("setup", "a_p_mm", "kernel", "n_replicas")
    assert list(arr["physics.theta_deg"]) == [30.0, 60.0] and list(arr["setup"]) == ["circle", "circle"]
    text = format_table(rows, ["physics.theta_deg"])
    assert "2 [1, 3]" in text and text.count("\n") == 2


def test_no_interval_from_fewer_than_three_replicas():
    """Two replicas give their spread, not a '95 % interval' that would only be their two values."""
    runs_two = [synthetic([v, v], [0.0, v]) for v in (1.0, 2.0)]
    (row,) = sweep_rows([group_analysis(runs_two, "paper", {})], [runs_two], [])
    assert row["v_f_peak"] == 1.5 and np.isnan(row["v_f_peak_low"]) and np.isnan(row["v_f_peak_high"])
    assert row["v_f_peak_sd"] == pytest.approx(np.std([1.0, 2.0], ddof=1))
    text = format_table([row], [])
    assert "1.5 ± 0.71" in text and "fewer than 3 replicas: mean ± sd" in text


def test_a_sweep_figure_does_not_blow_noise_up_into_a_trend():
    from powdercloud.figures.sweep import MIN_SPAN, fig_sweep

    rows = []
    for theta, v in ((30.0, 5.000), (45.0, 5.003), (60.0, 4.998)):  # 0.1 % noise
        rows.append({"setup": "circle", "a_p_mm": 5.0, "kernel": "paper", "n_replicas": 2, "physics.theta_deg": theta, "v_f_peak": v})
        rows[-1].update(v_f_peak_sd=0.002, v_f_peak_low=np.nan, v_f_peak_high=np.nan)
    from powdercloud.analysis.sweep import OBSERVABLES

    for row in rows:
        for name in OBSERVABLES:
            row.setdefault(name, np.nan)
    fig = fig_sweep(rows, ["physics.theta_deg"])
    lo, hi = fig.axes[0].get_ylim()
    assert hi - lo >= MIN_SPAN * 5.003 * 0.999


def test_rows_load_as_a_dataframe_where_pandas_is_installed():
    pd = __import__("pytest").importorskip("pandas")
    rows = [{"setup": "circle", "a_p_mm": 5.0, "n_replicas": 2, "physics.theta_deg": t, "v_f_peak": v} for t, v in ((30.0, 1.0), (60.0, 2.0))]
    frame = as_table(rows)
    assert isinstance(frame, pd.DataFrame)
    assert frame.set_index("physics.theta_deg")["v_f_peak"].to_dict() == {30.0: 1.0, 60.0: 2.0}
