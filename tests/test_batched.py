"""The batched executor end to end: replicas of a case in one JAX program, each an ordinary run folder
equal to the same run made alone on the CPU engine; an interrupted ensemble resumes bit for bit (its
members at one frame, or at different ones); a specification that cannot batch is refused with what
to set; a replica that becomes unphysical fails alone while its neighbours finish, undisturbed."""

from __future__ import annotations

import dataclasses
import os
import signal
from pathlib import Path

import numpy as np
import pytest
from helpers import chunks, invoke

from powdercloud import runs, setups
from powdercloud.batched import Replica, ReplicaBatch
from powdercloud.ensemble import EnsembleSpec, EnsembleSpecError, ensemble_status, load_spec, prepare_folder, run_ensemble
from powdercloud.method import Method
from powdercloud.params import PhysicalParams
from powdercloud.runs import checkpoint as rc
from powdercloud.runs import files as rf
from powdercloud.runs.trajectory import GsdWriter
from powdercloud.simulation import Simulation, Trajectory

# two cases of three replicas: circle (plane xy, 4 Euler steps a frame) and triangle (xz, 9 a frame), 10 frames
SPEC_TOML = """
[ensemble]
name = "batched"
master_seed = 7
replicas = 3

[base.setup]
n = 60

[base.run]
integrator = "euler"
backend = "jax"
t_end_ms = 0.003
frame_interval_ms = 0.0003

[[sweep]]
"setup.name" = ["circle", "triangle"]
"""
CIRCLE = [f"circle-5mm/r{k:02d}" for k in range(3)]
TRIANGLE = [f"triangle-5mm/r{k:02d}" for k in range(3)]  # on the slope: its particles touch it


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    """The ensemble file, without an executor (the dask default): ``--executor batched`` chooses."""
    path = tmp_path_factory.mktemp("spec") / "batched.toml"
    path.write_text(SPEC_TOML)
    return path


@pytest.fixture(scope="module")
def spec(spec_file) -> EnsembleSpec:
    return dataclasses.replace(load_spec(spec_file), executor="batched")


@pytest.fixture(scope="module")
def reference(spec, tmp_path_factory) -> Path:
    """The ensemble run without interruption (checkpoints on the default schedule: only at the end)."""
    root = tmp_path_factory.mktemp("reference") / "ens"
    final = run_ensemble(spec, root)
    assert final.done and final.count("finished") == 6, final.table()
    return root


def interrupt_at_append(monkeypatch, k: int, hard: bool) -> None:
    """At the k-th frame written to any trajectory: a first Ctrl-C (SIGINT: stop after the frame), or
    with ``hard`` a second one (KeyboardInterrupt: stop at once, before this member's frame is written)."""
    real = GsdWriter.append
    count = {"n": 0}

    def append(self, frame):
        count["n"] += 1
        if count["n"] == k:
            if hard:
                raise KeyboardInterrupt
            os.kill(os.getpid(), signal.SIGINT)
        real(self, frame)

    monkeypatch.setattr(GsdWriter, "append", append)


def checkpoint_frames(root: Path, keys, name: str = rf.CHECKPOINT) -> list[int]:
    return [int(rc.read_checkpoint(root / key / name).progress.frames) for key in keys]


def same_observables(a: runs.Run, b: runs.Run) -> None:
    """The observables tables of two runs agree in every column but the wall time, exactly."""
    ta, tb = a.observables(), b.observables()
    assert set(ta) == set(tb)
    for key in set(ta) - {"wall_s"}:
        np.testing.assert_array_equal(ta[key], tb[key], err_msg=key)


# ----------------------------------------------------------------------------- the engine's slots


def test_a_slot_computes_the_same_whatever_the_other_slots_hold():
    """What resuming a member in its group rests on: a replica's frames in a batch do not depend on what
    the other slots hold (other replicas, copies standing in for members that are done, replicas at
    another frame), nor on whether it was restored from its state part-way."""
    p = PhysicalParams(a_p=5e-3)
    configs = [setups.make_setup("triangle", n=60, params=p, seed=3, replica=k) for k in range(3)]

    def run(slots, t_end):
        trajs = [None if r is None else Trajectory(r.config, p) for r in slots]
        ReplicaBatch(slots, kernel="paper", frame_interval=30.0, steps=8).run(t_end, [[] if t is None else [t] for t in trajs])
        return trajs

    def frames(traj):
        return [(f.step, f.time, f.positions.tobytes(), f.velocities.tobytes(), f.max_overlap) for f in traj.frames]

    together = run([Replica(c, p) for c in configs], 150.0)
    alone = run([None, Replica(configs[1], p), None], 150.0)[1]
    assert frames(alone) == frames(together[1])
    first = Replica(configs[1], p)
    run([None, first, None], 60.0)
    again = Replica(configs[1], p)
    again.restore(first.state())
    assert again.state().keys() == first.state().keys() and again.integrator.counters() == first.integrator.counters()
    beside = run([Replica(configs[0], p), again, Replica(configs[2], p)], 150.0)  # the others from t = 0
    assert frames(beside[1]) == frames(together[1])[3:]
    assert frames(beside[0]) == frames(together[0])
    with pytest.raises(ValueError, match="no velocities"):
        Replica(configs[0], p).restore({k: v for k, v in first.state().items() if k != "velocities"})
    with pytest.raises(ValueError, match="'rpy-wall' is not available in the batched engine"):
        ReplicaBatch([Replica(configs[0], p)], kernel="rpy-wall", frame_interval=30.0, steps=8)


# ----------------------------------------------------------------------------- end to end


def test_each_member_is_a_run_folder_equal_to_the_same_run_alone_on_the_cpu_engine(spec, reference):
    groups = spec.groups()
    assert [[m.key for m in g] for g in groups] == [CIRCLE, TRIANGLE]
    for group in groups:
        for m in group:
            folder = reference / m.key
            run = runs.open_run(folder)
            assert run.state == "finished" and run.status.sessions == 1
            assert (run.resolved.backend, run.resolved.integrator) == ("jax", "euler")
            assert run.manifest.batch is not None
            assert run.manifest.batch.group == tuple(g.key for g in group) and run.manifest.batch.slot == m.replica
            assert all((folder / name).exists() for name in (rf.CONFIG, rf.OBSERVABLES, rf.CHECKPOINT, rf.RUN_LOG))
            assert f"batched, slot {m.replica + 1} of 3" in run.describe()
            log = (folder / rf.RUN_LOG).read_text()
            assert f"running {m.key}," in log and "finished" in log
            assert all(other.key not in log for other in group if other is not m)  # each member's log is its own
            # the same member alone, on the CPU engine's explicit Euler in double precision
            the_plan = runs.plan(dict(spec.base), m.overrides)
            resolved = the_plan.resolved
            alone = Trajectory(the_plan.configuration, resolved.params)
            sim = Simulation(the_plan.configuration, resolved.params, Method(integrator="euler", backend_options={"precision": "double"}))
            sim.run(resolved.t_end, resolved.frame_interval, writers=[alone])
            ours = run.trajectory()
            assert len(ours.frames) == resolved.n_frames + 1 == 11
            assert [(f.step, f.time) for f in ours.frames] == [(f.step, f.time) for f in alone.frames]
            for a, b in zip(ours.frames, alone.frames):
                assert np.abs(a.positions - b.positions).max() < 1e-10
                assert np.abs(a.velocities - b.velocities).max() < 1e-10 * np.abs(b.velocities).max()
                assert a.max_overlap == pytest.approx(b.max_overlap, rel=1e-9, abs=1e-15)
            table = run.observables()  # the integrator's counters are the CPU engine's
            counters = sim.integrator.counters()
            assert (table["n_far"][-1], table["step"][-1]) == (counters["n_far"], counters["n_steps"])
    assert "batched: 6 runs: 6 finished" in ensemble_status(reference).summary()


@pytest.mark.parametrize("hard", [False, True], ids=["signal", "second-ctrl-c"])
def test_an_interrupted_ensemble_resumes_bit_for_bit(spec, reference, tmp_path, monkeypatch, hard):
    """Stopped in the triangle's third frame (the 41st frame written, after the circle's 33: the
    triangle's second member's); a signal stops the group at the end of that frame, with every member
    checkpointed there; a second Ctrl-C stops it at once, with the first member a frame ahead of the
    others.  The first member's last checkpoint is then lost (as if killed before it), so it goes on
    from the one the schedule wrote before.  Running the ensemble again resumes them, and every file
    equals the uninterrupted ensemble's (the triangle's particles touch the slope: its overlaps are
    in the files too)."""
    root = tmp_path / "ens"
    interrupt_at_append(monkeypatch, 33 + 8, hard)
    with pytest.raises(runs.RunInterrupted, match="run the same ensemble again"):
        run_ensemble(spec, root, checkpoint_every=0)
    monkeypatch.undo()
    states = {m.member.key: m.state for m in ensemble_status(root).members}
    assert [states[k] for k in CIRCLE + TRIANGLE] == ["finished"] * 3 + ["interrupted"] * 3
    assert checkpoint_frames(root, TRIANGLE) == ([3, 2, 2] if hard else [3, 3, 3])
    assert checkpoint_frames(root, TRIANGLE, rf.CHECKPOINT_PREV) == ([2, 1, 1] if hard else [2, 2, 2])  # every frame
    (root / TRIANGLE[0] / rf.CHECKPOINT).unlink()
    final = run_ensemble(spec, root, checkpoint_every=0)
    assert final.count("finished") == 6, final.table()
    for m in spec.members():
        ours, theirs = runs.open_run(root / m.key), runs.open_run(reference / m.key)
        assert ours.status.sessions == (2 if m.key in TRIANGLE else 1)
        assert chunks(root / m.key / rf.TRAJECTORY) == chunks(reference / m.key / rf.TRAJECTORY), m.key
        same_observables(ours, theirs)
    assert runs.open_run(root / TRIANGLE[0]).observables()["max_overlap_a_p"][-1] > 1e-3


# ----------------------------------------------------------------------------- refusals


@pytest.mark.parametrize(
    "run_table, sweep, words",
    [
        ({}, {}, "run.integrator = 'rkc'; set integrator = 'euler' in [base.run]"),
        ({"integrator": "euler"}, {}, "run.backend = 'auto'; set backend = 'jax'"),
        ({"integrator": "euler", "backend": "jax"}, {"run.kernel": ["paper", "rpy-wall"]}, "case 'circle-5mm-kernel-rpy-wall' has run.kernel"),
    ],
)
def test_a_spec_that_cannot_batch_is_refused_with_what_to_set(run_table, sweep, words):
    with pytest.raises(EnsembleSpecError, match="ensemble.executor = 'batched' integrates with explicit Euler in JAX") as err:
        EnsembleSpec(base={"run": run_table}, sweeps=(sweep,), executor="batched")
    assert words in str(err.value)
    EnsembleSpec(base={"run": run_table}, sweeps=(sweep,))  # the same runs on dask


def test_a_spec_with_slope_friction_is_refused_by_the_frictionless_batched_engine():
    batched = {"integrator": "euler", "backend": "jax"}
    with pytest.raises(EnsembleSpecError, match="has a frictionless slope.*physics.slope_friction = 0.5; use executor 'dask'"):
        EnsembleSpec(base={"run": batched}, sweeps=({"physics.slope_friction": [0.5]},), executor="batched")
    EnsembleSpec(base={"run": batched}, sweeps=({"physics.slope_friction": [0.5]},))


def test_the_executor_is_checked_in_files_on_the_command_line_and_in_folders(spec, spec_file, tmp_path):
    with pytest.raises(EnsembleSpecError, match="ensemble.executor = 'gpu': choose one of dask, batched"):
        EnsembleSpec(executor="gpu")
    bad = tmp_path / "rkc.toml"
    bad.write_text('[ensemble]\nname = "rkc"\nexecutor = "batched"\n[base.setup]\nn = 60\n')
    with pytest.raises(EnsembleSpecError, match=r"rkc.toml: ensemble.executor = 'batched' .* run.integrator = 'rkc'"):
        load_spec(bad)
    plain = tmp_path / "plain.toml"
    plain.write_text('[ensemble]\nname = "plain"\n[base.setup]\nn = 60\n')
    result = invoke("ensemble", plain, "--executor", "batched", "--out", tmp_path / "never", "--quiet")
    assert result.exit_code == 2 and "set integrator = 'euler'" in result.output
    assert not (tmp_path / "never").exists()
    with pytest.raises(ValueError, match="the dask executor's"):
        run_ensemble(spec, tmp_path / "never", workers=2)
    # a folder begun by one executor is continued by it only
    prepare_folder(dataclasses.replace(spec, executor="dask"), tmp_path / "dask", 1)
    with pytest.raises(runs.RunFolderError, match="run with executor 'dask'; continue it with --executor dask"):
        run_ensemble(spec, tmp_path / "dask")
    assert load_spec(spec_file).executor == "dask" and spec.to_dict()["executor"] == "batched"


# ----------------------------------------------------------------------------- a failure


def test_a_replica_that_becomes_unphysical_fails_alone(spec, spec_file, reference, tmp_path, monkeypatch):
    """The circle's members stopped at frame 2 (3 frames written); the second member, restored from its
    checkpoint, then has a particle on top of another (put there in memory: a forged checkpoint is refused
    by the folder's own check).  Run again from the command line: that member fails at once, with the
    message and the frames before it kept; the others finish as if nothing had happened, bit for bit.
    (Before, a try while another process holds a member's folder is refused and begins nothing.)"""
    root = tmp_path / "ens"
    interrupt_at_append(monkeypatch, 8, hard=False)
    with pytest.raises(runs.RunInterrupted):
        run_ensemble(spec, root, checkpoint_every=0)
    monkeypatch.undo()
    held = rf.RunLock(root / CIRCLE[2])  # another process at work on a member: the group does not begin
    assert held.acquire()
    with pytest.raises(runs.RunFolderError, match="in use by another powdercloud process"):
        run_ensemble(spec, root)
    held.release()
    assert [runs.open_run(root / key).status.message for key in CIRCLE[:2]] == ["its group stopped before it began"] * 2
    target = rc.read_checkpoint(root / CIRCLE[1] / rf.CHECKPOINT).positions
    restore = Replica.restore

    def overlapping(self, state):
        restore(self, state)
        if np.array_equal(state["positions"], target):
            self.positions[1] = self.positions[0] + np.array([0.2, 0.0])  # an overlap of 1.8 a_p

    monkeypatch.setattr(Replica, "restore", overlapping)
    result = invoke("ensemble", spec_file, "--executor", "batched", "--out", root, "--quiet")
    assert result.exit_code == 1, result.output
    assert f"failed: {CIRCLE[1]}: an overlap of" in result.output and "5 finished" in result.output
    failed = runs.open_run(root / CIRCLE[1])
    assert failed.state == "failed" and "limit 0.5" in failed.message and "lower it" in failed.message
    assert chunks(root / CIRCLE[1] / rf.TRAJECTORY) == chunks(reference / CIRCLE[1] / rf.TRAJECTORY)[:3]
    assert "failed" in (root / CIRCLE[1] / rf.RUN_LOG).read_text()
    for m in spec.members():
        if m.key != CIRCLE[1]:
            assert runs.open_run(root / m.key).state == "finished"
            assert chunks(root / m.key / rf.TRAJECTORY) == chunks(reference / m.key / rf.TRAJECTORY), m.key
    assert "overlap" in ensemble_status(root).table()
