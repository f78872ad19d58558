"""Run-folder files: checkpoints (atomic, checksummed), GSD layout and truncation, observables, read_run."""

from __future__ import annotations

import errno
import io
import logging
import math
import os
import re

import gsd.fl
import gsd.hoomd
import numpy as np
import pytest

from powdercloud.params import PhysicalParams
from powdercloud.runs import checkpoint as rc
from powdercloud.runs import errors as re_
from powdercloud.runs import files as rf
from powdercloud.runs import manifest as rm
from powdercloud.runs import observables as ro
from powdercloud.runs import trajectory as rt
from powdercloud.simulation import Frame
from powdercloud.state import Configuration

# ----------------------------------------------------------------------------- checkpoints


def sample_state():
    return {
        "positions": np.arange(12, dtype=np.float64).reshape(6, 2) / 7,
        "time": 123.456,
        "step": 42,
        "frames": 5,
        "front_x": float("nan"),
        "front_time": 123.456,
        "wall_s": 1.5,
        "progress_steps": 40,
        "progress_stages": 400,
        "radii": np.linspace(0.8, 1.2, 6),
        "written": "2026-12-23T00:00:00+00:00",
        "run_id": "abc",
        "integrator": {"n_far": 17, "since": 0.25, "u_far": np.ones((6, 2)) / 3},
    }


def test_checkpoint_round_trip_is_exact(tmp_path):
    path = tmp_path / "c.ckpt"
    state = sample_state()
    rc.write_checkpoint(path, state)
    back = rc.read_payload(path)
    assert back["positions"].tobytes() == state["positions"].tobytes()
    assert back["time"] == state["time"] and back["step"] == 42 and isinstance(back["step"], int)
    assert np.isnan(back["front_x"])
    assert back["integrator"]["n_far"] == 17
    assert back["integrator"]["u_far"].tobytes() == state["integrator"]["u_far"].tobytes()
    assert [p.name for p in tmp_path.iterdir()] == ["c.ckpt"]  # no temporary left


@pytest.mark.parametrize("damage", ["flip", "truncate", "header"])
def test_damaged_checkpoint_is_detected(tmp_path, damage):
    path = tmp_path / "c.ckpt"
    rc.write_checkpoint(path, sample_state())
    data = bytearray(path.read_bytes())
    if damage == "flip":
        data[-20] ^= 0x01
    elif damage == "truncate":
        data = data[:-10]
    else:
        data[:5] = b"XXXXX"
    path.write_bytes(bytes(data))
    with pytest.raises(rc.CheckpointError, match="damaged"):
        rc.read_payload(path)


def test_a_checkpoint_reads_as_its_record_and_back(tmp_path):
    path = tmp_path / "c.ckpt"
    rc.write_checkpoint(path, sample_state())
    ckpt = rc.read_checkpoint(path)
    assert ckpt.run_id == "abc" and ckpt.progress == rc.Progress(5, 1.5, ckpt.progress.front_x, 123.456, 40, 400)
    assert ckpt.time == 123.456 and ckpt.step == 42 and ckpt.positions.shape == (6, 2)
    assert set(ckpt.simulation) == {"positions", "time", "step", "integrator"}
    rc.write_checkpoint(tmp_path / "again.ckpt", ckpt.payload())
    first, again = rc.read_payload(path), rc.read_payload(tmp_path / "again.ckpt")
    assert set(first) == set(again)  # the same layout
    for key, value in first.items():
        assert repr(again[key]) == repr(value), key


@pytest.mark.parametrize(
    "edit, what",
    [
        ({"frames": -5}, "frames = -5 is out of range"),
        ({"frames": 0}, "frames = 0 is out of range"),
        ({"frames": True}, "is not an integer"),
        ({"frames": 2.5}, "is not an integer"),
        ({"time": float("nan")}, "time = nan is out of range"),
        ({"step": -1}, "step = -1 is out of range"),
        ({"run_id": ""}, "names no run"),
        ({"radii": np.ones(5)}, "are not N = 5 points"),
        ({"radii": -np.ones(6)}, "not positive"),
        ({"positions": np.full((6, 2), np.inf)}, "not finite"),
        ({"positions": np.zeros((6, 4))}, "not in 2 or 3 dimensions"),
        ({"wall_s": "soon"}, "is not a number"),
    ],
)
def test_a_checkpoint_of_the_wrong_shape_is_refused_by_name(tmp_path, edit, what):
    """Checksum-valid files whose fields are wrong (forged, or of another program) are refused, naming the field."""
    path = tmp_path / "c.ckpt"
    rc.write_checkpoint(path, {**sample_state(), **edit})
    with pytest.raises(rc.CheckpointError, match=re.escape(what)):
        rc.read_checkpoint(path)


def test_a_checkpoint_that_is_not_a_regular_file_is_not_opened(tmp_path):
    """A FIFO would block a reader for ever, a link points outside the folder: neither is opened."""
    fifo = tmp_path / "fifo.ckpt"
    os.mkfifo(fifo)
    with pytest.raises(rc.CheckpointError, match="is a FIFO, not a file"):
        rc.read_checkpoint(fifo)
    (tmp_path / "real.ckpt").write_bytes(b"x")
    (tmp_path / "link.ckpt").symlink_to(tmp_path / "real.ckpt")
    with pytest.raises(rc.CheckpointError, match="symbolic link"):
        rc.read_checkpoint(tmp_path / "link.ckpt")


def test_latest_checkpoint_falls_back_to_the_previous_and_reports(tmp_path):
    main, prev = tmp_path / rf.CHECKPOINT, tmp_path / rf.CHECKPOINT_PREV
    first = sample_state()
    second = dict(sample_state(), frames=9)
    rc.write_checkpoint(main, first, keep_previous=prev)
    rc.write_checkpoint(main, second, keep_previous=prev)
    assert rc.read_payload(prev)["frames"] == 5
    state, path, problems = rc.latest_checkpoint(tmp_path)
    assert state.progress.frames == 9 and path == main and problems == []
    main.write_bytes(main.read_bytes()[:-1] + b"!")
    state, path, problems = rc.latest_checkpoint(tmp_path)
    assert state.progress.frames == 5 and path == prev
    assert len(problems) == 1 and "SHA-256" in problems[0]


def test_failed_checkpoint_write_keeps_the_old_one(tmp_path, monkeypatch):
    path = tmp_path / rf.CHECKPOINT
    rc.write_checkpoint(path, sample_state())
    before = path.read_bytes()

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(rf.os, "fsync", full)
    with pytest.raises(OSError) as info:
        rc.write_checkpoint(path, dict(sample_state(), frames=99), keep_previous=tmp_path / rf.CHECKPOINT_PREV)
    assert info.value.errno == errno.ENOSPC
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [rf.CHECKPOINT]


def test_atomic_write_leaves_nothing_behind_on_error(tmp_path, monkeypatch):
    path = tmp_path / "m.json"
    rf.atomic_write(path, b"old")
    monkeypatch.setattr(rf.os, "replace", lambda *a: (_ for _ in ()).throw(OSError(errno.EIO, "I/O error")))
    with pytest.raises(OSError):
        rf.atomic_write(path, b"new")
    assert path.read_bytes() == b"old" and len(list(tmp_path.iterdir())) == 1


# ----------------------------------------------------------------------------- GSD


def fake_frames(plane: str, n: int = 5, count: int = 4):
    rng = np.random.default_rng(0)
    for k in range(count):
        pos = rng.uniform(1, 10, size=(n, 2))
        yield Frame(k * 10, k * 100.0, pos, rng.normal(size=(n, 2)), 0.01 * k)


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_gsd_layout(tmp_path, plane):
    params = PhysicalParams(a_p=2.5e-3)
    radii = np.linspace(0.95, 1.05, 5)
    config = Configuration(np.zeros((5, 2)), radii, plane)
    path = tmp_path / "t.gsd"
    w = rt.GsdWriter(path, config, params)
    frames = list(fake_frames(plane))
    for f in frames:
        w.append(f)
    w.close()
    with gsd.hoomd.open(str(path), "r") as traj:
        assert len(traj) == len(frames)
        for f, g in zip(frames, traj):
            pos = g.particles.position
            assert pos.dtype == np.float64 and pos.shape == (5, 3)
            other = 2 if plane == "xy" else 1  # the coordinate that is not simulated
            kept = [0, 1] if plane == "xy" else [0, 2]
            np.testing.assert_array_equal(pos[:, other], 0.0)
            np.testing.assert_allclose(pos[:, kept], f.positions * params.a_p, rtol=1e-15)
            np.testing.assert_allclose(g.particles.velocity[:, kept], f.velocities * params.velocity_unit, rtol=1e-15)
            np.testing.assert_allclose(g.particles.diameter, 2 * radii * params.a_p, rtol=1e-15)
            assert g.configuration.step == f.step
            assert g.log["powdercloud/time"][0] == pytest.approx(f.time * params.time_unit, rel=1e-15)
            assert g.log["powdercloud/time_reduced"][0] == f.time
            assert g.log["powdercloud/max_overlap"][0] == pytest.approx(f.max_overlap * params.a_p)
            box = g.configuration.box
            half = np.array(box[:3]) / 2
            for d in kept:
                assert np.all(np.abs(pos[:, d]) + g.particles.diameter / 2 <= half[d])
            assert g.configuration.dimensions == (2 if plane == "xy" else 3)


def test_truncate_gsd_keeps_frames_bit_for_bit(tmp_path):
    params = PhysicalParams()
    config = Configuration(np.zeros((5, 2)), np.ones(5), "xy")
    path = tmp_path / "t.gsd"
    w = rt.GsdWriter(path, config, params)
    for f in fake_frames("xy", count=6):
        w.append(f)
    w.close()

    def chunks(p, frames):
        with gsd.fl.open(str(p), "r") as f:
            names = f.find_matching_chunk_names("")
            return [{n: f.read_chunk(frame=i, name=n).tobytes() for n in names if f.chunk_exists(frame=i, name=n)} for i in range(frames)]

    before = chunks(path, 3)
    rt.truncate_gsd(path, 3)
    assert rt.gsd_frame_count(path) == 3
    assert chunks(path, 3) == before
    with pytest.raises(re_.RunFolderError, match="fewer"):
        rt.truncate_gsd(path, 4)


# ----------------------------------------------------------------------------- observables


def test_observables_write_read_truncate(tmp_path):
    path = tmp_path / "o.csv"
    w = ro.ObservablesWriter(path)
    w.write([0.0, 0, 0.1, None, None, 0.0, 0.0, 1, None, None, None, 0.5])
    w.write([1e-6, 10, 0.2, 2.0, 0.05, 0.01, 0.02, 11, 10, 1.0, 1e-7, 0.7])
    w.write([2e-6, 20, 0.3, 2.0, 0.05, 0.01, 0.02, 21, 10, 1.0, 1e-7, 0.9])
    with pytest.raises(ValueError, match="12 columns"):
        w.write([0.0, 1])
    w.close()
    rows = ro.read_observables(path)
    assert [r["step"] for r in rows] == [0, 10, 20] and [r["steps"] for r in rows] == [None, 10, 10]
    assert rows[0]["front_speed_m_s"] is None and rows[1]["front_speed_m_s"] == 2.0
    with open(path, "a") as fh:
        fh.write("3e-6,30,0.4")  # a torn row, as a killed run leaves it
    ro.truncate_observables(path, 2)
    assert len(ro.read_observables(path)) == 2
    assert path.read_text().splitlines()[0] == ",".join(ro.OBSERVABLE_COLUMNS)


def test_read_manifest_errors(tmp_path):
    with pytest.raises(re_.RunFolderError, match="not a powdercloud run folder"):
        rm.read_manifest(tmp_path)
    (tmp_path / rf.MANIFEST).write_text("{not json")
    with pytest.raises(re_.RunFolderError, match="malformed"):
        rm.read_manifest(tmp_path)
    (tmp_path / rf.MANIFEST).write_text('{"format": "other"}')
    with pytest.raises(re_.RunFolderError, match="not a powdercloud manifest"):
        rm.read_manifest(tmp_path)


def test_environment_has_versions():
    env = rm.environment()
    for key in ("python", "numpy", "numba", "gsd", "numba_threads", "source_sha256"):
        assert getattr(env, key)


def test_run_lock(tmp_path):
    a, b = rf.RunLock(tmp_path), rf.RunLock(tmp_path)
    assert a.acquire()
    # flock locks belong to the open file description: a second one in this process conflicts too
    assert not b.acquire()
    a.release()
    assert b.acquire()
    b.release()
    assert not rf.RunLock(tmp_path).held_elsewhere()


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_the_time_left_leaves_out_the_compilation_and_follows_the_pace():
    """A run that spends 40 s compiling in its first frame, then 1 s per 0.05 ms frame, to t_end = 5 ms,
    must not be told 'several minutes left' at 10 %: after the first interval the estimate is the
    pace's, and it reaches exactly 'done' at the end, never a negative time."""
    from powdercloud.progress import RunProgress, TimeLeft

    clock = _Clock()
    left = TimeLeft(5.0, clock=clock)
    left.start(0.0)
    clock.t = 40.0  # frame 1: the compilation and one frame
    assert math.isnan(left.frame(0.05))
    estimates = []
    for k in range(2, 101):
        clock.t += 1.0
        estimates.append(left.frame(0.05 * k))
    assert estimates[8] == pytest.approx(90.0, rel=1e-9)  # at 10 %: 90 frames of 1 s left
    assert estimates[-1] == 0.0 and min(estimates) >= 0.0
    assert RunProgress.left_text(0.0) == "done" and RunProgress.left_text(math.nan) == "estimating the time left"
    # a pace that doubles after 100 frames (the step grew) is followed, not averaged with the old one
    left = TimeLeft(10.0, memory_s=5.0, clock=clock)
    left.start(0.0)
    for k in range(1, 161):
        clock.t += 1.0 if k <= 100 else 0.5
        est = left.frame(0.05 * k)
    assert est == pytest.approx(40 * 0.5, rel=0.02)  # 40 frames of 0.5 s left, not of 1 s


def test_track_logs_each_tenth_off_a_terminal_and_yields_every_item(caplog):
    from rich.console import Console

    from powdercloud.progress import track

    quiet_console = Console(file=io.StringIO())  # not a terminal
    with caplog.at_level(logging.INFO, logger="powdercloud"):
        assert list(track(range(20), "counting", console=quiet_console)) == list(range(20))
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("counting")]
    assert lines == [f"counting: {k} of 20" for k in range(2, 21, 2)]
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="powdercloud"):
        assert list(track(iter(range(3)), "silent", enabled=False)) == [0, 1, 2]
    assert not caplog.records


def test_simulate_with_progress_gives_the_same_trajectory(caplog):
    from powdercloud import setups
    from powdercloud.simulation import simulate

    p = PhysicalParams(a_p=5e-3)
    config = setups.circle(n=40, params=p, seed=1)
    unit = p.time_unit
    plain = simulate(config, p, 200 * unit, 20 * unit)
    with caplog.at_level(logging.INFO, logger="powdercloud"):
        shown = simulate(config, p, 200 * unit, 20 * unit, progress=True)
    assert all(np.array_equal(a.positions, b.positions) for a, b in zip(plain.frames, shown.frames))
    assert any("steps/s" in r.getMessage() for r in caplog.records)  # log lines off a terminal
