"""The run layer from Python: start, kill, resume and open runs without the command line, and the
same folders as the command line makes."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pytest
from helpers import chunks, disk_full_at_frame, invoke

from powdercloud import runs, setups
from powdercloud.config import ConfigError
from powdercloud.runs import checkpoint as rc
from powdercloud.runs import files as rf
from powdercloud.runs import observables as ro
from powdercloud.runs.provenance import fingerprint
from powdercloud.state import Configuration

# circle, N = 300, 100 frames, the default integrator (rkc): long enough to be killed part-way
OVERRIDES = {"setup.n": 300, "run.t_end_ms": 0.4, "run.frame_interval_ms": 0.004}
CLI = ["circle", "--n", "300", "--t-end-ms", "0.4", "--frame-interval-ms", "0.004"]

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

START = """
import sys
from powdercloud import runs
runs.start("circle", sys.argv[1], overrides={overrides!r}, checkpoint_every=0.05)
"""


def without_wall(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.fixture(scope="module")
def cli_reference(tmp_path_factory) -> Path:
    """The run made by the command line, never interrupted."""
    out = tmp_path_factory.mktemp("cli") / "run"
    before = numba.get_num_threads()
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)  # as the subprocesses below
    try:
        result = invoke("run", *CLI, "--quiet", "--out", out)
    finally:
        numba.set_num_threads(before)
    assert result.exit_code == 0, result.stderr
    return out


def _start_and_kill(out: Path, overrides: dict) -> runs.Run:
    """Start a run in a subprocess and kill it (SIGKILL) once it has checkpointed five frames."""
    proc = subprocess.Popen([sys.executable, "-c", START.format(overrides=overrides), str(out)], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    frames = 0
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            frames = rc.read_checkpoint(out / rf.CHECKPOINT).progress.frames
        except rc.CheckpointError:
            frames = 0
        if frames >= 5:
            break
        time.sleep(0.02)
    assert proc.poll() is None, f"the run ended before it could be killed: {proc.stderr.read()}"
    time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    return runs.open_run(out)


def _resume_in_subprocess(out: Path) -> None:
    resumed = subprocess.run(
        [sys.executable, "-c", f"from powdercloud import runs; runs.resume({str(out)!r})"], capture_output=True, text=True, timeout=300
    )
    assert resumed.returncode == 0, resumed.stderr


@pytest.mark.slow
def test_python_start_kill_resume_gives_the_command_lines_files(cli_reference, tmp_path):
    out = tmp_path / "py"
    killed = _start_and_kill(out, OVERRIDES)
    assert killed.state == "interrupted" and killed.status.state == "running"  # as the kill left it
    assert 5 <= killed.checkpoint()[0].progress.frames < killed.frames_expected

    _resume_in_subprocess(out)
    run = runs.open_run(out)
    assert run.state == "finished" and run.status.sessions == 2
    assert chunks(out / rf.TRAJECTORY) == chunks(cli_reference / rf.TRAJECTORY)
    assert without_wall(ro.read_observables(out / rf.OBSERVABLES)) == without_wall(ro.read_observables(cli_reference / rf.OBSERVABLES))
    ours, theirs = json.loads((out / rf.MANIFEST).read_text()), json.loads((cli_reference / rf.MANIFEST).read_text())
    assert ours["config"] == theirs["config"] and ours["resolved"] == theirs["resolved"] and ours["setup"] == theirs["setup"]
    assert ours["command"] is None and theirs["command"].startswith("powdercloud run circle")


def test_open_run_reads_status_parameters_observables_and_trajectory(cli_reference):
    run = runs.open_run(cli_reference)
    assert run.state == "finished" and not run.live and run.message is None
    assert run.params.a_p == 5e-3 and run.config.setup.n == 300
    assert run.frames_written == run.frames_expected == 101
    table = run.observables()
    assert len(table["time_s"]) == 101 and np.isnan(table["front_speed_m_s"][0]) and np.all(table["front_speed_m_s"][1:] > 0)
    steps, stages = table["steps"][1:], table["stages_per_step"][1:]
    assert np.all(steps >= 1) and np.all(stages >= 1) and stages.max() > 1  # Chebyshev stages
    np.testing.assert_allclose(table["dt_mean_s"][1:] * steps, 0.004e-3, rtol=1e-12)  # the steps fill each interval
    # every stage is a far-field evaluation (the first of a step is shared with the frame), plus the
    # spectral estimate's products
    assert table["n_far"][-1] >= np.sum(steps * stages) - 100
    assert np.all(table["peak_overlap_a_p"] >= table["max_overlap_a_p"])
    traj = run.trajectory()
    assert len(traj.frames) == 101 and traj.positions.shape == (101, 300, 2)
    assert "Run(" in repr(run)


def test_thin_keeps_every_kth_frame_bit_for_bit_and_records_the_rule(cli_reference, tmp_path):
    out = tmp_path / "thin"
    shutil.copytree(cli_reference, out)
    reference = chunks(cli_reference / rf.TRAJECTORY)
    run = runs.thin(out, 10)
    assert chunks(out / rf.TRAJECTORY) == reference[::10]  # frames 0, 10, ..., 100 (the last)
    assert run.frames_written == 11 and run.config.run.trajectory_every == 10
    assert [t.frames_before for t in run.manifest.thinned] == [101]
    text = (out / rf.CONFIG).read_text()
    assert text.startswith("# powdercloud run configuration") and "trajectory_every = 10" in text
    np.testing.assert_allclose(np.diff(run.trajectory().times), 10 * 0.004e-3, rtol=1e-9)
    assert len(run.observables()["time_s"]) == 101  # the table keeps every frame

    assert runs.thin(out, 10).frames_written == 11 and len(run.manifest.thinned) == 1  # again: nothing changes
    with pytest.raises(runs.RunFolderError, match="multiple of 10 only"):
        runs.thin(out, 15)
    assert chunks(out / rf.TRAJECTORY) == reference[::10]
    assert runs.thin(out, 30).frames_written == 5  # 0, 30, 60, 90 and the last, 100
    assert chunks(out / rf.TRAJECTORY) == [reference[i] for i in (0, 30, 60, 90, 100)]


def test_thin_refuses_a_folder_in_use_and_bad_counts(cli_reference, tmp_path):
    out = tmp_path / "busy"
    shutil.copytree(cli_reference, out)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(runs.RunFolderError, match="whole number"):
            runs.thin(out, bad)
    held = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"from powdercloud.runs.files import RunLock; import sys, time; RunLock({str(out)!r}).acquire(); "
            "print('held', flush=True); time.sleep(60)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert held.stdout.readline().strip() == "held"
        with pytest.raises(runs.RunFolderError, match="in use"):
            runs.thin(out, 2)
    finally:
        held.kill()
        held.wait()
    assert chunks(out / rf.TRAJECTORY) == chunks(cli_reference / rf.TRAJECTORY)


@pytest.mark.slow
def test_a_thinned_run_killed_and_resumed_keeps_the_frames_of_one_thinned_afterwards(cli_reference, tmp_path):
    """A run that keeps every 7th frame (100 is not a multiple: the last is kept too), killed and
    resumed, has the frames of the uninterrupted run thinned afterwards, bit for bit."""
    out = tmp_path / "every7"
    killed = _start_and_kill(out, {**OVERRIDES, "run.trajectory_every": 7})
    assert killed.frames_written < 16 and killed.config.run.trajectory_every == 7
    _resume_in_subprocess(out)
    thinned = tmp_path / "thinned"
    shutil.copytree(cli_reference, thinned)
    runs.thin(thinned, 7)
    assert chunks(out / rf.TRAJECTORY) == chunks(thinned / rf.TRAJECTORY)
    assert len(chunks(out / rf.TRAJECTORY)) == 16  # 0, 7, ..., 98 and 100
    assert without_wall(ro.read_observables(out / rf.OBSERVABLES)) == without_wall(ro.read_observables(thinned / rf.OBSERVABLES))


def test_plan_writes_nothing_and_explains(tmp_path):
    the_plan = runs.plan("triangle", {"setup.n": 50, "run.t_end_ms": 0.1})
    assert the_plan.configuration.n == 50 and the_plan.resolved.plane == "xz"
    assert "integrator rkc" in the_plan.settings_text(tmp_path / "x") and not (tmp_path / "x").exists()
    with pytest.raises(ConfigError, match="applies to rectangle only"):
        runs.plan("circle", {"setup.reading": "full"})


def test_start_refuses_a_folder_that_holds_a_run(cli_reference):
    with pytest.raises(runs.RunFolderError, match="already holds a finished run"):
        runs.start("circle", cli_reference, overrides=OVERRIDES)
    assert runs.resume(cli_reference).state == "finished"  # nothing to do


def test_the_numpy_back_end_runs_end_to_end(tmp_path):
    """A whole run on the dense NumPy reference, recorded in the manifest, agrees with the compiled sum."""
    overrides = {"setup.n": 40, "run.t_end_ms": 0.05, "run.frame_interval_ms": 0.01}
    fast = runs.start("circle", tmp_path / "numba", overrides={**overrides, "run.backend_options": {"precision": "double"}})
    slow = runs.start("circle", tmp_path / "numpy", overrides={**overrides, "run.backend": "numpy"})
    assert slow.resolved.backend == "numpy" and fast.resolved.backend == "auto"
    a, b = fast.trajectory(), slow.trajectory()
    scale = np.abs(a.positions[-1] - a.positions[0]).max()
    assert scale > 5e-3  # the particles moved more than a radius [m]
    np.testing.assert_allclose(b.positions, a.positions, rtol=0, atol=1e-9 * scale)


def test_a_running_runs_manifest_shows_its_progress_at_each_checkpoint(tmp_path, monkeypatch):
    """Watchers (``powdercloud ensemble --status``, its ETA) read a running run's progress from its
    manifest: it is brought up to date at every checkpoint, not only when the state changes."""
    from powdercloud.runs import supervise

    seen: list[tuple[int, float]] = []
    real = supervise.write_manifest

    def spy(run_dir, manifest):
        status = manifest.status
        if status.state == "running" and status.frames:
            seen.append((status.frames, status.time_s))
        real(run_dir, manifest)

    monkeypatch.setattr(supervise, "write_manifest", spy)
    runs.start("circle", tmp_path / "r", overrides={"setup.n": 40, "run.t_end_ms": 0.05, "run.frame_interval_ms": 0.005}, checkpoint_every=0)
    frames = [f for f, _ in seen]
    assert frames == sorted(frames) and len(set(frames)) >= 10  # 11 frames, a checkpoint at each
    assert seen[-1][1] == pytest.approx(0.05e-3, rel=1e-9)


def test_python_m_powdercloud_lists_every_command():
    out = subprocess.run([sys.executable, "-m", "powdercloud", "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    for command in ("run", "info", "analyze", "movie"):
        assert f" {command} " in out.stdout
    version = subprocess.run([sys.executable, "-m", "powdercloud", "--version"], capture_output=True, text=True, timeout=120)
    from importlib.metadata import version as dist_version

    assert version.stdout.strip() == f"powdercloud {dist_version('powdercloud')}"


def test_a_run_records_its_back_end_options_and_an_older_run_continues_in_float64(tmp_path):
    """The manifest records every back-end option with its default, so a later change of a default
    cannot change a run when it is continued; a manifest from before they were recorded continues in
    float64 (the default then).  The config stays as given, so a copy can change the back end."""
    from powdercloud.mobility.auto import FMM_CROSSOVER_N
    from powdercloud.runs import continuation
    from powdercloud.runs.manifest import Manifest
    from powdercloud.simulation import Simulation

    def restored(manifest):  # the simulation a resume of the run continues with
        resolved, point = continuation.resume_point(tmp_path / "run", manifest)
        return Simulation(point.configuration, resolved.params, resolved.method)

    overrides = {"setup.n": 40, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.01}
    run = runs.start("circle", tmp_path / "run", overrides=overrides)
    options = run.resolved.backend_options
    assert options["precision"] == "mixed" and options["crossover"] == FMM_CROSSOVER_N
    assert run.config.run.backend_options == {}
    assert restored(run.manifest).model.mobility.options["precision"] == "mixed"
    older = run.manifest.to_dict()  # as format 1 wrote it, before the options were recorded
    older["format_version"] = 1
    del older["resolved"]["backend_options"]
    assert restored(Manifest.from_dict(older)).model.mobility.options["precision"] == "double"
    for backend in ("numba", "fmm"):  # a copy of the run on another back end
        copy = runs.plan(tmp_path / "run" / "manifest.json", overrides={"run.backend": backend})
        assert copy.resolved.config.run.backend == backend
    wall = runs.plan("circle", overrides={**overrides, "run.kernel": "rpy-wall"})
    assert wall.resolved.backend_options == {"precision": "mixed"}  # the wall sum's one option, not auto's crossover


def test_a_configuration_built_in_python_runs_resumes_and_is_analysed(tmp_path, monkeypatch, single_thread):
    """An ellipse packed with the public helpers: its run folder keeps the state, to the last bit, so
    that a resume from a checkpoint, a restart from t = 0 and the analysis all work."""
    from powdercloud.analysis.runs import analyze_runs

    rng = np.random.default_rng(0)
    radii = setups.random_radii(40, 0.05, rng)
    inside = lambda p: (p[:, 0] / 14) ** 2 + (p[:, 1] / 7) ** 2 < 1  # noqa: E731
    positions = setups.random_packing(inside, np.array([-14.0, -7.0]), np.array([14.0, 7.0]), radii, rng)
    ellipse = Configuration(positions, radii, "xy", "ellipse")
    short = {"run.t_end_ms": 0.02, "run.frame_interval_ms": 0.002}
    reference = runs.start(ellipse, tmp_path / "reference", overrides=short)
    assert reference.setup.name == "file" and reference.setup.initial_state_sha256 == fingerprint(positions, radii)
    assert setups.from_file(tmp_path / "reference" / "initial_state.txt", "xy").positions.tobytes() == positions.tobytes()
    disk_full_at_frame(monkeypatch, 5)
    with pytest.raises(runs.RunError, match="no space left"):
        runs.start(ellipse, tmp_path / "resumed", overrides=short, checkpoint_every=0)
    monkeypatch.undo()
    shutil.copytree(tmp_path / "resumed", tmp_path / "restarted")
    for name in (rf.CHECKPOINT, rf.CHECKPOINT_PREV):  # stopped before its first checkpoint: it starts again from its copy
        (tmp_path / "restarted" / name).unlink()
    for folder in ("resumed", "restarted"):
        runs.resume(tmp_path / folder)
        assert chunks(tmp_path / folder / rf.TRAJECTORY) == chunks(tmp_path / "reference" / rf.TRAJECTORY)
    assert analyze_runs([tmp_path / "reference"]).groups[0].n_replicas == 1
    with_forces = runs.plan(EXAMPLES / "obstacle.toml", initial_state=ellipse)
    assert with_forces.config.forces and with_forces.configuration is ellipse and with_forces.config.setup.units == "a_p"
    with pytest.raises(ConfigError, match="overlap"):
        runs.plan(Configuration(np.zeros((2, 2)), np.ones(2), "xy"))


def test_a_python_built_state_keeps_its_name_and_a_plan_prints_short(tmp_path):
    from powdercloud import setups
    from powdercloud.state import Configuration

    rng = np.random.default_rng(0)
    radii = setups.random_radii(40, 0.05, rng)
    positions = setups.random_packing(
        lambda p: (p[:, 0] / 15) ** 2 + (p[:, 1] / 8) ** 2 < 1, np.array([-15.0, -8.0]), np.array([15.0, 8.0]), radii, rng
    )
    ellipse = Configuration(positions, radii, "xy", "ellipse")
    plan = runs.plan(ellipse, {"run.t_end_ms": 0.02, "run.frame_interval_ms": 0.01})
    assert repr(plan).startswith("RunPlan(ellipse, N = 40, plane xy") and len(repr(plan)) < 200
    run = runs.start(plan, tmp_path / "e")
    assert run.manifest.setup.name == "file" and run.manifest.setup.label == "ellipse"
    assert "set-up     file (ellipse)" in run.describe() and run.trajectory().config.name == "ellipse"
