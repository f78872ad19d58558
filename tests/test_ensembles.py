"""Ensembles on real Dask: seeds, skip and resume, a worker killed mid-run, an external scheduler."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pytest
from helpers import chunks

from powdercloud import runs
from powdercloud.config import RunConfig
from powdercloud.ensemble import EnsembleSpec, EnsembleSpecError, ensemble_status, load_spec, member_seed, run_ensemble, run_member
from powdercloud.runs import checkpoint as rc
from powdercloud.runs import files as rf

BASE = {"setup": {"n": 120}, "run": {"t_end_ms": 0.1, "frame_interval_ms": 0.002}}


def tiny(replicas: int = 2, **extra) -> EnsembleSpec:
    return EnsembleSpec(
        name="tiny",
        master_seed=11,
        replicas=replicas,
        base=BASE,
        sweeps=({"setup.name": ["circle", "triangle"]}, {"setup.name": ["circle"], "run.kernel": ["none"], "replicas": 1}),
        **extra,
    )


# ----------------------------------------------------------------------------- seeds and members


def test_seeds_derive_from_the_master_seed_by_spawning():
    spec = tiny()
    members = {m.key: m for m in spec.members()}
    assert list(members) == ["circle-5mm/r00", "circle-5mm/r01", "triangle-5mm/r00", "triangle-5mm/r01", "circle-5mm-kernel-none/r00"]
    seeds = [m.seed for m in members.values()]
    # replicas and set-ups are independent; a kernel variant starts from its case's packing (paired control)
    assert len({members[k].seed for k in ("circle-5mm/r00", "circle-5mm/r01", "triangle-5mm/r00", "triangle-5mm/r01")}) == 4
    assert members["circle-5mm-kernel-none/r00"].seed == members["circle-5mm/r00"].seed
    # the derivation is SeedSequence(master).spawn(R)[k], extended by a key of the packing
    config = RunConfig.model_validate({"setup": {"name": "circle", "n": 120}, "run": BASE["run"]})
    assert members["circle-5mm/r01"].seed == member_seed(11, 1, 2, config)
    child = np.random.SeedSequence(11).spawn(2)[1]
    assert child.spawn_key == (1,)
    # more replicas, or another sweep, leave the existing seeds alone; another master seed changes them
    more = EnsembleSpec(name="tiny", master_seed=11, replicas=5, base=BASE, sweeps=({"setup.name": ["circle", "triangle"]},))
    assert [m.seed for m in more.members()][:2] == seeds[:2]
    other = EnsembleSpec(name="tiny", master_seed=12, replicas=2, base=BASE, sweeps=({"setup.name": ["circle"]},))
    assert {m.seed for m in other.members()}.isdisjoint(seeds)
    # the member's run gets the seed and the replica
    m = members["triangle-5mm/r01"]
    assert m.overrides == {"setup.name": "triangle", "setup.seed": m.seed, "setup.replica": 1}


def test_spec_errors_say_what_and_how(tmp_path):
    with pytest.raises(EnsembleSpecError, match="replicas = 0: must be an integer >= 1"):
        EnsembleSpec(replicas=0)
    with pytest.raises(EnsembleSpecError, match="'a_p_mm' is not a config field"):
        EnsembleSpec(sweeps=({"a_p_mm": [1.0]},))
    with pytest.raises(EnsembleSpecError, match="setup.seed is set by the ensemble"):
        EnsembleSpec(sweeps=({"setup.seed": [1, 2]},))
    with pytest.raises(EnsembleSpecError, match="physics.a_p_mm = -1.0"):
        EnsembleSpec(sweeps=({"physics.a_p_mm": [-1.0]},))
    with pytest.raises(EnsembleSpecError, match="makes case 'circle-5mm' again"):
        EnsembleSpec(sweeps=({"setup.name": ["circle"]}, {"setup.name": ["circle"]}))
    bad = tmp_path / "bad.toml"
    bad.write_text("[ensemble]\nreplica = 3\n")
    with pytest.raises(EnsembleSpecError, match="unknown field.*replica"):
        load_spec(bad)


def test_the_example_ensemble_files_are_valid():
    root = Path(__file__).parent.parent / "examples"
    specs = [p for p in root.glob("*.toml") if "[ensemble]" in p.read_text()]
    assert len(specs) >= 3
    for path in specs:
        assert load_spec(path).members()


# ----------------------------------------------------------------------------- skip and resume


def test_run_member_starts_skips_and_resumes(tmp_path):
    spec = tiny(replicas=1)
    m = spec.members()[0]
    threads = numba.get_num_threads()
    first = run_member(str(tmp_path), m.to_dict(), spec.base, threads_per_run=1)
    assert numba.get_num_threads() == threads  # the caller's thread count is left alone
    assert (first["action"], first["state"], first["sessions"]) == ("started", "finished", 1)
    again = run_member(str(tmp_path), m.to_dict(), spec.base)
    assert (again["action"], again["sessions"]) == ("skipped", 1)
    # an interrupted member (its process killed: the manifest still says running) is resumed
    folder = tmp_path / m.key
    manifest = json.loads((folder / rf.MANIFEST).read_text())
    manifest["status"]["state"] = "running"
    (folder / rf.MANIFEST).write_text(json.dumps(manifest))
    resumed = run_member(str(tmp_path), m.to_dict(), spec.base)
    assert (resumed["action"], resumed["state"], resumed["sessions"]) == ("resumed", "finished", 2)


@pytest.mark.slow
def test_a_folder_of_another_ensemble_is_refused(tmp_path):
    run_ensemble(tiny(replicas=1), tmp_path, workers=1)
    with pytest.raises(runs.RunFolderError, match="holds another ensemble"):
        run_ensemble(tiny(replicas=2), tmp_path, workers=1)


@pytest.mark.slow
def test_members_left_to_another_machine_show_as_skipped(tmp_path):
    """With ``only`` (a campaign continued from its committed summaries) the other members are
    ``skipped``, not pending: the ensemble is done when the chosen ones are, and the ETA ignores them."""
    spec = tiny(replicas=1)
    keys = [m.key for m in spec.members()]
    final = run_ensemble(spec, tmp_path, workers=1, only=keys[:1])
    assert [m.state for m in final.members] == ["finished"] + ["skipped"] * (len(keys) - 1)
    assert final.done and final.eta_s() == 0.0
    assert f"{len(keys)} runs: 1 finished, {len(keys) - 1} skipped" in final.summary()
    again = run_ensemble(spec, tmp_path, workers=1)  # a plain run of the same ensemble does the rest
    assert [m.state for m in again.members] == ["finished"] * len(keys)


def test_chosen_members_come_in_the_order_given(tmp_path):
    """A campaign hands its members replica-major, so one stopped early has every case at about as
    many replicas as the others; ``only`` keeps that order rather than the spec's."""
    from powdercloud.ensemble.folder import members_to_do

    spec = tiny(replicas=2)
    keys = [m.key for m in spec.members()]
    want = sorted(keys, key=lambda k: (int(k.rsplit("/r", 1)[1]), keys.index(k)))
    assert want != keys
    assert [m.key for m in members_to_do(spec, tmp_path, 1, want)] == want
    assert [m.key for m in members_to_do(spec, tmp_path, 1, None)] == keys


# ----------------------------------------------------------------------------- real Dask


# members long enough to be killed part-way: circle N = 300, 100 frames of 44 steps
LONG = EnsembleSpec(
    name="long", master_seed=3, replicas=3, base={"setup": {"name": "circle", "n": 300}, "run": {"t_end_ms": 0.4, "frame_interval_ms": 0.004}}
)


def alone(member, tmp_path) -> Path:
    """The same run made alone, with one thread (as the ensemble's members)."""
    out = tmp_path / "alone" / member.key
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        runs.start(dict(LONG.base), out, overrides=member.overrides)
    finally:
        numba.set_num_threads(before)
    return out


def kill_a_running_member(root: Path, deadline_s: float = 120) -> str:
    """SIGKILL the worker process of the first member seen running with a few checkpointed frames."""
    deadline = time.monotonic() + deadline_s
    while time.monotonic() < deadline:
        for folder in sorted(root.glob("*/r*")):
            try:
                manifest = json.loads((folder / rf.MANIFEST).read_text())
                frames = rc.read_checkpoint(folder / rf.CHECKPOINT).progress.frames
            except (OSError, ValueError, rc.CheckpointError):
                continue
            if manifest["status"]["state"] == "running" and 3 <= frames < 90:
                os.kill(int(manifest["status"]["pid"]), signal.SIGKILL)
                return f"{folder.parent.name}/{folder.name}"
        time.sleep(0.02)
    pytest.fail("no member was seen running part-way")


@pytest.mark.slow
def test_a_worker_killed_mid_run_and_the_ensemble_still_finishes_once(tmp_path):
    import threading

    root = tmp_path / "ens"
    killed: list[str] = []
    killer = threading.Thread(target=lambda: killed.append(kill_a_running_member(root)))
    killer.start()
    final = run_ensemble(LONG, root, workers=2, checkpoint_every=0.05, poll_s=0.2)
    killer.join()
    assert final.done and final.count("finished") == 3, final.table()
    (victim,) = killed
    for m in LONG.members():
        run = runs.open_run(root / m.key)
        assert run.state == "finished"
        assert run.status.sessions == (2 if m.key == victim else 1)  # resumed once, never run twice
        assert chunks(root / m.key / rf.TRAJECTORY) == chunks(alone(m, tmp_path) / rf.TRAJECTORY)


@pytest.mark.slow
def test_an_external_scheduler_with_workers_in_separate_processes(tmp_path):
    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if dask is None:
        pytest.fail("the dask command (from the distributed package) is not installed")
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    procs = [
        subprocess.Popen(
            [dask, "scheduler", "--scheduler-file", str(sched_file), "--port", "0", "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(
            subprocess.Popen(
                [dask, "worker", "--scheduler-file", str(sched_file), "--nworkers", "2", "--nthreads", "1", "--no-dashboard"],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                env=env,
            )
        )
        spec = tmp_path / "tiny.toml"
        spec.write_text(
            '[ensemble]\nname = "tiny"\nmaster_seed = 11\nreplicas = 2\n[base.setup]\nn = 120\n'
            '[base.run]\nt_end_ms = 0.1\nframe_interval_ms = 0.002\n[[sweep]]\n"setup.name" = ["circle", "triangle"]\n'
        )
        out = tmp_path / "ens"
        result = subprocess.run(
            [sys.executable, "-m", "powdercloud", "ensemble", str(spec), "--out", str(out), "--scheduler", address, "--quiet"],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert result.returncode == 0, result.stderr
        assert "tiny: 4 runs: 4 finished" in result.stdout
        status = subprocess.run([sys.executable, "-m", "powdercloud", "ensemble", "--status", str(out)], capture_output=True, text=True, timeout=120)
        assert status.returncode == 0 and "circle-5mm" in status.stdout and "4 finished" in status.stdout
        pids = {runs.open_run(out / m.key).status.pid for m in load_spec(spec).members()}
        assert os.getpid() not in pids  # the runs were made by the workers
        assert ensemble_status(out).done
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_the_status_table_counts_an_interrupted_member_apart_from_the_pending(tmp_path):
    from powdercloud.ensemble.status import EnsembleStatus, MemberStatus

    spec = tiny(replicas=2)
    members = spec.members()[:3]
    status = EnsembleStatus(
        tmp_path,
        "tiny",
        (
            MemberStatus(members[0], "finished", 1.0, 2.0),
            MemberStatus(members[1], "interrupted", 0.4, 1.0),
            MemberStatus(members[2], "pending", 0.0, 0.0),
        ),
        slots=1,
    )
    header, circle, triangle = status.table().splitlines()[:3]
    assert header.split()[:8] == ["case", "runs", "finished", "skipped", "running", "interrupted", "failed", "pending"]
    assert circle.split()[1:8] == ["2", "1", "0", "0", "1", "0", "0"]
    assert triangle.split()[1:8] == ["1", "0", "0", "0", "0", "0", "1"]


# ----------------------------------------------------------------------------- ensemble.json, one record


def test_the_ensemble_manifest_is_one_record_read_and_written_in_one_place(tmp_path):
    from powdercloud.ensemble import EnsembleRecord, prepare_folder, read_ensemble
    from powdercloud.ensemble.folder import record_errors
    from powdercloud.runs import RunError

    spec = EnsembleSpec.from_dict({"ensemble": {"name": "rec", "replicas": 2}, "base": {"setup": {"n": 30}}})
    prepare_folder(spec, tmp_path, 2)
    first = read_ensemble(tmp_path)
    assert isinstance(first, EnsembleRecord) and first.members == tuple(spec.members()) and first.sessions == 1
    prepare_folder(spec, tmp_path, 2)
    record_errors(tmp_path, {"r00": "boom"})
    again = read_ensemble(tmp_path)
    assert again.sessions == 2 and again.created == first.created and again.errors == {"r00": "boom"}
    assert EnsembleRecord.from_dict(again.to_dict()) == again
    old = again.to_dict()
    del old["spec"]["executor"]  # written before the executor was a choice
    assert EnsembleRecord.from_dict(old).executor == "dask"
    path = tmp_path / "ensemble.json"
    for text, words in (
        (b"\xff\xfe not text", "not a readable ensemble manifest"),
        (b"{", "not a readable ensemble manifest"),
        (b'{"format": "x"}', "not a powdercloud ensemble"),
    ):
        path.write_bytes(text)
        with pytest.raises(RunError, match=words) as info:
            read_ensemble(tmp_path)
        assert str(path) in str(info.value)
    path.write_text(json.dumps({**again.to_dict(), "members": [{"case": "c"}]}))
    with pytest.raises(RunError, match="damaged ensemble manifest"):
        read_ensemble(tmp_path)


def test_a_member_that_failed_before_its_folder_was_written_counts_as_failed(tmp_path):
    """A member whose start was refused (its force not allowed, say) has no run folder: the status
    says it failed, with the message, not that it is pending."""
    from powdercloud.ensemble import prepare_folder
    from powdercloud.ensemble.folder import record_errors

    spec = EnsembleSpec.from_dict({"ensemble": {"name": "refused", "replicas": 2}, "base": {"setup": {"n": 30}}})
    prepare_folder(spec, tmp_path, 1)
    first = spec.members()[0].key
    record_errors(tmp_path, {first: "ConfigError: forces[0]: not allowed"})
    status = ensemble_status(tmp_path)
    assert status.count("failed") == 1 and status.count("pending") == 1
    assert f"failed: {first}: ConfigError: forces[0]: not allowed" in status.table()
