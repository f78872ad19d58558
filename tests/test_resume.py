"""Checkpoint and restart: a real ``powdercloud run`` killed with SIGKILL (and one stopped with Ctrl-C)
is resumed, and its trajectory is compared bit for bit with an uninterrupted run; damaged
checkpoints are detected and never used."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numba
import pytest
from helpers import chunks, disk_full_at_frame, invoke

from powdercloud.runs import checkpoint as rc
from powdercloud.runs import files as rf
from powdercloud.runs import observables as ro
from powdercloud.runs import trajectory as rt

# circle, N = 300: 100 frames of 44 steps (about a second idle), long enough to be stopped part-way
RUN = ["circle", "--n", "300", "--t-end-ms", "0.4", "--frame-interval-ms", "0.004"]
N_FRAMES = 101


def command() -> list[str]:
    exe = Path(sys.executable).with_name("powdercloud")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "powdercloud.cli"]


def without_wall(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The same run, never interrupted."""
    out = tmp_path_factory.mktemp("reference") / "run"
    # the subprocesses use numba's default thread count; the far-field sums depend on it in the last bits
    before = numba.get_num_threads()
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    try:
        result = invoke("run", *RUN, "--quiet", "--out", out)
    finally:
        numba.set_num_threads(before)
    assert result.exit_code == 0, result.stderr
    assert rt.gsd_frame_count(out / rf.TRAJECTORY) == N_FRAMES
    return out


def start_and_wait_for_checkpoint(out: Path, min_frames: int = 5) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen(
        [*command(), "run", *RUN, "--checkpoint-every", "0.05", "--quiet", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            frames = rc.read_checkpoint(out / rf.CHECKPOINT).progress.frames
        except rc.CheckpointError:
            frames = 0
        if frames >= min_frames:
            return proc, frames
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    proc.kill()
    out_, err = proc.communicate()
    pytest.fail(f"the run ended (rc {proc.returncode}) before a checkpoint part-way; stderr: {err}")


@pytest.mark.slow
def test_kill_9_then_resume_is_bit_identical(reference, tmp_path):
    out = tmp_path / "killed"
    proc, _ = start_and_wait_for_checkpoint(out)
    time.sleep(0.05)  # let it write frames past the checkpoint, which the resume must drop and recompute
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    state = rc.read_checkpoint(out / rf.CHECKPOINT)
    assert 0 < state.progress.frames < N_FRAMES, "killed too late: the run had finished"
    assert json.loads((out / rf.MANIFEST).read_text())["status"]["state"] == "running"  # as the kill left it

    info = invoke("info", out)
    assert info.exit_code == 0 and "interrupted (the process stopped without finishing)" in info.stdout

    resumed = subprocess.run([*command(), "run", "--resume", str(out), "--quiet"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert chunks(out / rf.TRAJECTORY) == chunks(reference / rf.TRAJECTORY)
    rows = ro.read_observables(out / rf.OBSERVABLES)
    assert without_wall(rows) == without_wall(ro.read_observables(reference / rf.OBSERVABLES))
    manifest = json.loads((out / rf.MANIFEST).read_text())
    assert manifest["status"]["state"] == "finished" and manifest["status"]["sessions"] == 2


@pytest.mark.slow
def test_ctrl_c_stops_cleanly_and_resumes_bit_identical(reference, tmp_path):
    out = tmp_path / "stopped"
    proc, _ = start_and_wait_for_checkpoint(out)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the run finished before the signal arrived")
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert lines[-1].startswith("error: interrupted at t = ") and f"--resume {out}" in lines[-1]
    state = rc.read_checkpoint(out / rf.CHECKPOINT)
    # the stop comes at a frame, with a checkpoint of exactly what was written
    assert state.progress.frames == rt.gsd_frame_count(out / rf.TRAJECTORY)
    assert state.progress.frames == len(ro.read_observables(out / rf.OBSERVABLES))
    assert json.loads((out / rf.MANIFEST).read_text())["status"]["state"] == "interrupted"
    result = invoke("run", "--resume", out, "--quiet")
    assert result.exit_code == 0, result.stderr
    assert chunks(out / rf.TRAJECTORY) == chunks(reference / rf.TRAJECTORY)


@pytest.fixture
def interrupted(tmp_path, monkeypatch) -> Path:
    """A run stopped at frame 7 (disk full), with checkpoints at every frame so far."""
    out = tmp_path / "interrupted"
    disk_full_at_frame(monkeypatch, 8)
    result = invoke("run", *RUN, "--checkpoint-every", "0", "--quiet", "--out", out)
    monkeypatch.undo()  # the disk has space again
    assert result.exit_code == 2 and "no space left" in result.stderr
    assert rc.read_checkpoint(out / rf.CHECKPOINT).progress.frames == 7
    assert rc.read_checkpoint(out / rf.CHECKPOINT_PREV).progress.frames == 6
    return out


def test_damaged_checkpoint_is_reported_and_the_previous_one_used(interrupted, reference):
    ckpt = interrupted / rf.CHECKPOINT
    data = bytearray(ckpt.read_bytes())
    data[len(data) // 2] ^= 0xFF
    ckpt.write_bytes(bytes(data))
    info = invoke("info", interrupted)
    assert "problem" in info.stdout and "damaged" in info.stdout
    result = invoke("run", "--resume", interrupted, "--quiet")
    assert result.exit_code == 0, result.stderr
    assert "damaged" in result.stderr and "not used" in result.stderr
    assert chunks(interrupted / rf.TRAJECTORY) == chunks(reference / rf.TRAJECTORY)


def test_no_intact_checkpoint_is_an_error_not_a_silent_restart(interrupted):
    for name in (rf.CHECKPOINT, rf.CHECKPOINT_PREV):
        p = interrupted / name
        p.write_bytes(p.read_bytes()[:-3])
    before = chunks(interrupted / rf.TRAJECTORY)
    result = invoke("run", "--resume", interrupted, "--quiet")
    assert result.exit_code == 2
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and "damaged" in last and "--overwrite" in last
    assert chunks(interrupted / rf.TRAJECTORY) == before  # nothing touched


def test_a_second_process_cannot_write_the_same_run(interrupted):
    lock = rf.RunLock(interrupted)
    assert lock.acquire()
    try:
        proc = subprocess.run([*command(), "run", "--resume", str(interrupted)], capture_output=True, text=True, timeout=120)
    finally:
        lock.release()
    assert proc.returncode == 2 and "in use by another powdercloud process" in proc.stderr
