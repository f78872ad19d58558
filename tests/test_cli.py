"""The ``powdercloud`` command line, driven through typer's CliRunner: every set-up at small N, the run
folder's files read back, repeat from the manifest, ``info``, and every bad input a user can give."""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import gsd.fl
import gsd.hoomd
import numpy as np
import pytest
from helpers import chunks, disk_full_at_frame, invoke

from powdercloud import runs
from powdercloud.integrators import INTEGRATORS, ExplicitEuler
from powdercloud.params import PhysicalParams
from powdercloud.runs import checkpoint as rc
from powdercloud.runs import files as rf
from powdercloud.runs import observables as ro
from powdercloud.runs import trajectory as rt
from powdercloud.simulation import Trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SMALL = ["--n", "60", "--t-end-ms", "0.02", "--frame-interval-ms", "0.002", "--quiet"]  # 11 frames


def ok(*args):
    result = invoke(*args)
    assert result.exit_code == 0, (result.stdout, result.stderr, result.exception)
    return result


@pytest.fixture(scope="module")
def circle_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "circle"
    ok("run", "circle", *SMALL, "--out", out)
    return out


# ----------------------------------------------------------------------------- help


@pytest.mark.parametrize("command", [[], ["run"], ["info"], ["analyze"], ["movie"], ["thin"]])
def test_help_explains_every_option(command):
    result = ok(*command, "--help")
    text = "".join(result.stdout.split())  # help is wrapped, also at hyphens: compare without blanks
    if command == ["run"]:
        for option, unit_or_default in [
            ("--a-p-mm", "[mm]"),
            ("--n", "Default 2000"),
            ("--seed", "Default 0"),
            ("--replica", "Default 0"),
            ("--t-end-ms", "[ms]"),
            ("--dt", "[s]"),
            ("--frame-interval-ms", "t_end / 100"),
            ("--trajectory-every", "default 1"),
            ("--kernel", "Default paper"),
            ("--integrator", "Default rkc"),
            ("--integrator-option", "delta=0.05"),
            ("--backend-option", "precision=mixed"),
            ("--backend", "Default auto"),
            ("--out", "runs/<setup>-<a_p>mm-seed<seed>"),
            ("--checkpoint-every", "Default 60"),
            ("--theta-deg", "[deg]"),
            ("--resume", "bit-identical"),
            ("--overwrite", ""),
            ("--quiet", ""),
            ("--debug", ""),
            ("--force", "stability limit"),
            ("--reading", "Default half"),
            ("--aspect", "Default front"),
        ]:
            assert option in text and "".join(unit_or_default.split()) in text, option
        for name in INTEGRATORS:
            assert name in text
    elif command == ["info"]:
        assert "DIR" in text
    elif command == ["thin"]:
        assert "--every" in text and "andthelast" in text


def test_thin_then_info_and_a_run_that_keeps_every_kth_frame(circle_run, tmp_path):
    out = tmp_path / "thinned"
    shutil.copytree(circle_run, out)
    assert "keeps 4 frames (one in 4, and the last)" in ok("thin", out, "--every", "4").stdout  # 0, 4, 8, 10
    assert "11 of 11 written, the trajectory keeps 4 (one in 4)" in ok("info", out).stdout
    result = invoke("thin", out, "--every", "6")
    assert result.exit_code == 2 and "multiple of 4 only" in result.stderr
    direct = tmp_path / "direct"
    ok("run", "circle", *SMALL, "--trajectory-every", "4", "--out", direct)
    assert len(rt.read_run(direct).frames) == 4
    assert "keeps one frame in 4" in ok("run", "circle", *SMALL, "--trajectory-every", "4", "--dry-run").stdout
    result = invoke("run", "circle", *SMALL, "--trajectory-every", "0")
    assert result.exit_code == 2 and "--trajectory-every" in result.stderr


def test_dry_run_of_the_bare_command_is_the_papers_circle():
    result = ok("run", "--dry-run")
    text = result.stdout
    assert "circle (plane xy), N = 2000" in text
    assert "a_p = 5 mm" in text and "t_end = 5 ms" in text
    # every resolved parameter, the physics included
    for words in (
        "rho_p = 20 kg/m^3",
        "mu = 1.82e-05 Pa s",
        "k_n = 10 N/m",
        "theta = 45 deg",
        "gamma = 0.0004611",
        "precision = mixed",
        "integrator rkc",
    ):
        assert words in text
    assert "runs/circle-5mm-seed0" in text


def test_set_gives_any_field_as_its_flag_does():
    """``--set TABLE.FIELD=VALUE`` reads the value as TOML (a bare word is a string) and resolves
    exactly as the field's own flag."""
    by_flags = ok("run", "triangle", "--rho-p", "2000", "--kernel", "rpy", "--n", "300", "--backend-option", "precision=double", "--dry-run").stdout
    by_set = ok(
        "run",
        "--set",
        "setup.name=triangle",
        "--set",
        "physics.rho_p=2000",
        "--set",
        "run.kernel='rpy'",
        "--set",
        "setup.n=300",
        "--set",
        'run.backend_options={precision = "double"}',
        "--dry-run",
    ).stdout
    assert by_set == by_flags and "rho_p = 2000 kg/m^3" in by_set and "precision = double" in by_set


# ----------------------------------------------------------------------------- the set-ups


@pytest.mark.parametrize(
    "setup, extra, plane", [("circle", [], "xy"), ("rectangle", ["--reading", "full"], "xy"), ("triangle", ["--aspect", "front"], "xz")]
)
def test_each_setup_runs_and_reads_back(tmp_path, setup, extra, plane):
    out = tmp_path / setup
    result = ok("run", setup, *SMALL, *extra, "--out", out)
    assert "finished" in result.stdout and "powdercloud info" in result.stdout
    manifest = json.loads((out / rf.MANIFEST).read_text())
    assert manifest["status"]["state"] == "finished"
    assert manifest["setup"]["plane"] == plane and manifest["setup"]["n"] == 60
    res = manifest["resolved"]
    for key in ("gamma", "v_s_m_s", "time_unit_s", "t_end_s", "frame_interval_s"):
        assert res[key] > 0
    assert res["integrator"] == "rkc" and res["dt_s"] is None  # the default: an adaptive step
    assert res["dimensionless"]["t_end"] == pytest.approx(res["t_end_s"] / res["time_unit_s"])
    assert res["physics_si"]["a_p"] == 5e-3
    env = manifest["environment"]
    for key in ("numpy", "numba", "gsd", "python"):
        assert env[key]
    assert "run" in manifest["command"]
    assert manifest["config"]["setup"]["name"] == setup

    a_p = 5e-3
    with gsd.hoomd.open(str(out / rf.TRAJECTORY), "r") as traj:
        assert len(traj) == 11
        times = []
        for g in traj:
            pos = g.particles.position
            assert pos.shape == (60, 3) and pos.dtype == np.float64
            np.testing.assert_array_equal(pos[:, 2 if plane == "xy" else 1], 0.0)
            assert g.particles.velocity.shape == (60, 3) and g.particles.velocity.dtype == np.float64
            d = g.particles.diameter
            assert np.all((d > 2 * 0.95 * a_p - 1e-12) & (d < 2 * 1.05 * a_p + 1e-12))
            if plane == "xz":
                assert np.all(pos[:, 2] >= d / 2 * (1 - 0.5))  # on or above the slope
            times.append(g.log["powdercloud/time"][0])
            assert g.log["powdercloud/max_overlap"][0] >= 0
        np.testing.assert_allclose(times, np.arange(11) * 2e-6, rtol=1e-12, atol=1e-18)
        assert traj[-1].configuration.step > traj[0].configuration.step == 0

    rows = ro.read_observables(out / rf.OBSERVABLES)
    assert len(rows) == 11
    assert rows[0]["front_speed_m_s"] is None and rows[1]["front_speed_m_s"] is not None
    assert [r["time_s"] for r in rows] == pytest.approx(times, rel=1e-12, abs=1e-18)
    assert rows[-1]["front_x_m"] > rows[0]["front_x_m"]  # the front moves down the slope
    assert rows[-1]["front_speed_over_v_s"] == pytest.approx(rows[-1]["front_speed_m_s"] / res["v_s_m_s"])
    assert rows[-1]["n_far"] >= rows[-1]["step"]

    traj = rt.read_run(out)
    assert isinstance(traj, Trajectory)
    assert len(traj.frames) == 11 and traj.config.n == 60 and traj.config.plane == plane
    assert traj.frames[0].positions.shape == (60, 2)
    assert traj.times[-1] == pytest.approx(2e-5)
    np.testing.assert_allclose(traj.radii * 2, d, rtol=1e-14)

    info = ok("info", out).stdout
    for text in (
        f"{setup} (plane {plane}), N = 60",
        "a_p        5 mm",
        "gamma = 0.0004611",
        "status     finished",
        "11 of 11 written",
        "t = 0.02 / 0.02 ms (100%)",
        "v_f =",
        "wall time",
    ):
        assert text in info, text


def test_default_output_folder_and_refusal_to_overwrite(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ok("run", "rectangle", *SMALL, "--kernel", "none", "--seed", "3", "--replica", "1")
    out = tmp_path / "runs" / "rectangle-5mm-seed3-r1"
    before = (out / rf.TRAJECTORY).read_bytes()
    result = invoke("run", "rectangle", *SMALL, "--kernel", "none", "--seed", "3", "--replica", "1")
    assert result.exit_code == 2
    assert "already holds a finished run" in result.stderr and "--overwrite" in result.stderr
    assert (out / rf.TRAJECTORY).read_bytes() == before
    # --overwrite with a bad option fails before anything is removed
    result = invoke("run", "rectangle", *SMALL, "--seed", "3", "--replica", "1", "--kernel", "bogus", "--overwrite")
    assert result.exit_code == 2 and (out / rf.TRAJECTORY).read_bytes() == before
    (out / "notes.txt").write_text("mine")
    ok("run", "rectangle", *SMALL, "--kernel", "none", "--seed", "3", "--replica", "1", "--overwrite")
    assert (out / "notes.txt").read_text() == "mine"  # only the run's own files are replaced
    assert json.loads((out / rf.MANIFEST).read_text())["status"]["state"] == "finished"


def test_config_file_with_overrides(tmp_path):
    out = tmp_path / "tri"
    ok("run", EXAMPLES / "triangle.toml", *SMALL, "--kernel", "none", "--out", out)
    manifest = json.loads((out / rf.MANIFEST).read_text())
    assert manifest["config"]["setup"]["n"] == 60 and manifest["config"]["run"]["kernel"] == "none"
    assert manifest["setup"]["plane"] == "xz"


def test_initial_state_file(tmp_path):
    out = tmp_path / "pile"
    ok("run", EXAMPLES / "from_file.toml", "--t-end-ms", "0.01", "--quiet", "--out", out)
    assert (out / "initial_state.txt").read_bytes() == (EXAMPLES / "pile.txt").read_bytes()
    manifest = json.loads((out / rf.MANIFEST).read_text())
    assert manifest["setup"]["n"] == 18 and manifest["config"]["setup"]["path"] == "initial_state.txt"
    out2 = tmp_path / "pile2"
    ok("run", EXAMPLES / "pile.txt", "--plane", "xz", "--t-end-ms", "0.01", "--quiet", "--out", out2)
    assert chunks(out2 / rf.TRAJECTORY) == chunks(out / rf.TRAJECTORY)


# ----------------------------------------------------------------------------- repeat from the manifest


def test_manifest_and_config_repeat_the_run_bit_for_bit(circle_run, tmp_path):
    ok("run", circle_run / rf.MANIFEST, "--quiet", "--out", tmp_path / "again")
    reference = chunks(circle_run / rf.TRAJECTORY)
    assert len(reference) == 11
    assert chunks(tmp_path / "again" / rf.TRAJECTORY) == reference
    ok("run", circle_run / rf.CONFIG, "--quiet", "--out", tmp_path / "again2")
    assert chunks(tmp_path / "again2" / rf.TRAJECTORY) == reference
    repeat = json.loads((tmp_path / "again" / rf.MANIFEST).read_text())
    original = json.loads((circle_run / rf.MANIFEST).read_text())
    assert repeat["config"] == original["config"]
    assert repeat["repeats"]["run_id"] == original["run_id"]


def test_resume_of_a_finished_run_does_nothing(circle_run):
    before = chunks(circle_run / rf.TRAJECTORY)
    result = ok("run", "--resume", circle_run)
    assert "already finished" in result.stdout
    assert chunks(circle_run / rf.TRAJECTORY) == before


# ----------------------------------------------------------------------------- failures during a run


def test_disk_full_loses_nothing_and_resumes_bit_for_bit(circle_run, tmp_path, monkeypatch):
    out = tmp_path / "full"
    disk_full_at_frame(monkeypatch, 7)
    result = invoke("run", "circle", *SMALL, "--checkpoint-every", "0", "--out", out)
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no space left on device")
    assert f"--resume {out}" in lines[0]
    state = rc.read_checkpoint(out / rf.CHECKPOINT)
    assert state.progress.frames == 6 and rt.gsd_frame_count(out / rf.TRAJECTORY) == 6
    assert json.loads((out / rf.MANIFEST).read_text())["status"]["state"] == "interrupted"
    assert "interrupted" in ok("info", out).stdout
    monkeypatch.undo()  # the disk has space again
    ok("run", "--resume", out, "--quiet")
    assert chunks(out / rf.TRAJECTORY) == chunks(circle_run / rf.TRAJECTORY)
    rows, ref = ro.read_observables(out / rf.OBSERVABLES), ro.read_observables(circle_run / rf.OBSERVABLES)
    strip = lambda rs: [{k: v for k, v in r.items() if k != "wall_s"} for r in rs]  # noqa: E731
    assert strip(rows) == strip(ref)


def test_unstable_run_fails_with_status_1(tmp_path):
    out = tmp_path / "unstable"
    result = invoke(
        "run",
        "triangle",
        "--n",
        "60",
        "--t-end-ms",
        "0.05",
        "--frame-interval-ms",
        "0.05",
        "--integrator",
        "euler",
        "--dt",
        "5e-6",
        "--force",
        "--quiet",
        "--out",
        out,
    )
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: the run failed") and "lower it" in lines[0]
    assert "Traceback" not in result.stderr
    manifest = json.loads((out / rf.MANIFEST).read_text())
    assert manifest["status"]["state"] == "failed"
    assert "failed" in ok("info", out).stdout
    result = invoke("run", "--resume", out)
    assert result.exit_code == 2 and "would fail the same way" in result.stderr


# ----------------------------------------------------------------------------- bad input


def overlapping_file(tmp_path: Path) -> Path:
    p = tmp_path / "overlap.txt"
    p.write_text("0 0 0.005\n0.006 0 0.005\n")
    return p


def malformed_file(tmp_path: Path) -> Path:
    p = tmp_path / "bad.txt"
    p.write_text("0 0 0.005\n0.02 zero 0.005\n")
    return p


def bad_toml(tmp_path: Path) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text("[setup\nname = 'circle'\n")
    return p


def invalid_toml(tmp_path: Path) -> Path:
    p = tmp_path / "invalid.toml"
    p.write_text("[physics]\na_p_mm = -2.0\n")
    return p


def under_a_file(tmp_path: Path) -> Path:
    (tmp_path / "afile").write_text("x")
    return tmp_path / "afile" / "run"


DT_LIMIT_S = 2 * ExplicitEuler.default_dt("xy") * PhysicalParams(a_p=5e-3).time_unit


BAD_INPUTS = [
    (["--n", "0"], "--n = 0", ">= 1"),
    (["--n", "-5"], "--n = -5", ">= 1"),
    (["--a-p-mm", "0"], "--a-p-mm = 0.0", "> 0"),
    (["--a-p-mm", "-1"], "--a-p-mm = -1.0", "> 0"),
    (["--size-mm", "0"], "--size-mm = 0.0", "> 0"),
    (["--t-end-ms", "-1"], "--t-end-ms = -1.0", "> 0"),
    (["--frame-interval-ms", "0"], "--frame-interval-ms = 0.0", "> 0"),
    (["--t-end-ms", "1", "--frame-interval-ms", "2"], "exceeds", "no longer than the run"),
    (["--dt", "0"], "--dt = 0.0", "> 0"),
    (["--theta-deg", "0"], "--theta-deg = 0.0", "(0, 90)"),
    (["--theta-deg", "90"], "--theta-deg = 90.0", "(0, 90)"),
    (["--theta-deg", "120"], "--theta-deg = 120.0", "(0, 90)"),
    (["--kernel", "stokes"], "--kernel = 'stokes'", "choose one of paper"),
    (["--integrator", "rk99"], "--integrator = 'rk99'", "choose one of rkc, euler"),
    (["--integrator-option", "delta"], "--integrator-option 'delta'", "KEY=VALUE"),
    (["--backend-option", "accuracy=high"], "has no option accuracy", "its options: precision"),
    (["--backend-option", "precision=quad"], "precision must be 'double' or 'mixed'", "check the method"),
    (["--integrator-option", "gamma=2"], "has no option gamma", "its options: delta"),
    (["blob"], "unknown set-up 'blob'", "choose one of circle, rectangle, triangle"),
    (["--integrator", "euler", "--dt", f"{1.5 * DT_LIMIT_S}"], "above the stability limit", "--force"),
    (["--reading", "full"], "--reading applies to rectangle only", "leave it out"),
    (["rectangle", "--reading", "quarter"], "--reading = 'quarter'", "'half' or 'full'"),
    (["--checkpoint-every", "-1"], "--checkpoint-every", ">= 0"),
    ([overlapping_file], "overlap", "no overlaps"),
    ([malformed_file], "not a number", "bad.txt:2"),
    ([bad_toml], "malformed TOML", "fix the syntax"),
    ([invalid_toml], "physics.a_p_mm = -2.0", "> 0"),
    (["--n", "10", "--t-end-ms", "0.01", "--out", under_a_file], "not writable", "--out"),
    (["--set", "physics.rhop=2000"], "--set physics.rhop: not a config field", "physics.rho_p"),
    (["--set", "setup.n"], "--set 'setup.n'", "TABLE.FIELD=VALUE"),
    (["--set", "setup.n=abc"], "--set setup.n = 'abc'", ">= 1"),
    (["--set", "setup.n=30", "--n", "40"], "also given as --n", "give it once"),
    (["--resume", "nowhere"], "no such folder", "interrupted run"),
    (["--resume", "."], "not a powdercloud run folder", "manifest.json"),
]


@pytest.mark.parametrize("args, what, fix", BAD_INPUTS, ids=[" ".join(map(str, a[0])) for a in BAD_INPUTS])
def test_bad_input_gives_one_line_and_status_2(tmp_path, monkeypatch, args, what, fix):
    monkeypatch.chdir(tmp_path)
    args = [a(tmp_path) if callable(a) else a for a in args]
    result = invoke("run", *args, "--quiet")
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    assert what in lines[0] and fix in lines[0], lines[0]
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "runs").exists()  # nothing written


def test_forced_large_step_is_accepted(tmp_path):
    result = ok("run", "--integrator", "euler", "--dt", f"{1.5 * DT_LIMIT_S}", "--force", "--dry-run")
    assert "dt = " in result.stdout


def test_resume_refuses_other_options(circle_run):
    result = invoke("run", "--resume", circle_run, "--n", "10", "--kernel", "none")
    assert result.exit_code == 2 and "--n, --kernel cannot be used with --resume" in result.stderr


def test_info_errors(tmp_path):
    result = invoke("info", tmp_path)
    assert result.exit_code == 2 and result.stderr.startswith("error: ") and "not a powdercloud run folder" in result.stderr
    result = invoke("info", tmp_path / "missing")
    assert result.exit_code == 2 and "no such folder" in result.stderr


def test_debug_shows_the_traceback(tmp_path):
    result = invoke("run", overlapping_file(tmp_path), "--debug")
    assert result.exit_code != 0
    assert isinstance(result.exception, ValueError) and not isinstance(result.exception, SystemExit)
    assert "overlap" in str(result.exception)


@pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else True, reason="root can write anywhere")
def test_read_only_output_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        result = invoke("run", *SMALL, "--out", ro / "run")
        assert result.exit_code == 2 and "not writable" in result.stderr
    finally:
        ro.chmod(0o700)


def test_parser_errors_are_one_line_from_the_command(tmp_path):
    import subprocess

    exe = Path(sys.executable).with_name("powdercloud")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "powdercloud.cli"]
    proc = subprocess.run([*cmd, "run", "--n", "abc"], capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "--n" in lines[0], proc.stderr


# ----------------------------------------------------------------------------- analyze and movie


@pytest.mark.slow
def test_analyze_writes_the_analysis_and_figures(circle_run, tmp_path):
    out = tmp_path / "analysis"
    result = ok("analyze", circle_run, "--out", out, "--quiet")
    assert "analysis.json" in result.stdout
    data = json.loads((out / "analysis.json").read_text())
    assert data  # measurements of the circle group
    assert list(out.glob("*.png")) and list(out.glob("*.pdf"))


def test_analyze_finds_run_folders_inside_a_folder(circle_run, tmp_path):
    out = tmp_path / "analysis"
    ok("analyze", circle_run.parent, "--out", out, "--no-figures", "--quiet")
    assert (out / "analysis.json").is_file() and not list(out.glob("*.png"))


def test_movie_writes_an_animation(circle_run, tmp_path):
    path = tmp_path / "run.gif"
    ok("movie", circle_run, "--out", path, "--quiet")
    assert path.stat().st_size > 0


@pytest.mark.parametrize("command", ["analyze", "movie"])
def test_analyze_and_movie_refuse_a_folder_that_is_not_a_run(tmp_path, command):
    result = invoke(command, tmp_path)
    assert result.exit_code == 2 and result.stderr.startswith("error: ") and "not a run folder" in result.stderr


def test_analyze_writes_beside_its_folder_and_leaves_no_figure_of_before(tmp_path):
    run_dir = tmp_path / "run"
    runs.start("circle", run_dir, overrides={"setup.n": 30, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.01})
    first = ok("analyze", run_dir, "--quiet")
    assert str(run_dir / "analysis" / "analysis.json") in first.stdout
    drawn = sorted(p.name for p in (run_dir / "analysis").iterdir())
    assert any(name.endswith(".png") for name in drawn)
    ok("analyze", run_dir, "--no-figures", "--quiet")  # again, without figures: those of before are gone
    assert sorted(p.name for p in (run_dir / "analysis").iterdir()) == ["analysis.json", "sweep.csv"]
    (tmp_path / "mine.txt").write_text("not an analysis folder")
    result = invoke("analyze", run_dir, "--out", tmp_path / "mine.txt")
    assert result.exit_code == 2 and "is a file; give a folder" in result.output
    result = invoke("analyze", run_dir, run_dir)
    assert result.exit_code == 2 and "give --out FOLDER" in result.output
