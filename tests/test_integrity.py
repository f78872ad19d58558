"""A run folder checked against itself: every way its files can disagree is named with the command
that mends it, resume continues what it can and refuses, with the way out, what it cannot, and the
way out (repeating the run in place) gives the original run bit for bit."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gsd.hoomd
import numpy as np
import pytest

from powdercloud import runs
from powdercloud.runs import RunFolderError


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("integrity") / "run"
    runs.start("circle", out, overrides={"setup.n": 30, "run.t_end_ms": 0.05, "run.frame_interval_ms": 0.005}, checkpoint_every=0)
    return out


def copy(finished: Path, tmp_path: Path) -> Path:
    target = tmp_path / "run"
    shutil.copytree(finished, target)
    return target


def positions(run_dir: Path) -> list[np.ndarray]:
    with gsd.hoomd.open(run_dir / "trajectory.gsd") as traj:
        return [np.array(f.particles.position) for f in traj]


def forge_status(run_dir: Path, frames: int) -> None:
    path = run_dir / "manifest.json"
    data = json.loads(path.read_text())
    data["status"]["frames"] = frames
    path.write_text(json.dumps(data))


def test_a_sound_folder_has_no_problems(finished):
    run = runs.open_run(finished)
    assert run.state == "finished" and run.problems == []
    assert "problem" not in run.describe()


DAMAGES = {
    "truncated trajectory": (lambda d: (d / "trajectory.gsd").write_bytes((d / "trajectory.gsd").read_bytes()[:3000]), "is unreadable"),
    "missing trajectory": (lambda d: (d / "trajectory.gsd").unlink(), "trajectory.gsd is missing"),
    "missing table": (lambda d: (d / "observables.csv").unlink(), "observables.csv is missing"),
    "garbage row": (
        lambda d: (d / "observables.csv").write_text(
            "\n".join(line if k != 4 else "garbage,row" for k, line in enumerate((d / "observables.csv").read_text().splitlines())) + "\n"
        ),
        "has a row that is not numbers",
    ),
    "short table": (
        lambda d: (d / "observables.csv").write_text("\n".join((d / "observables.csv").read_text().splitlines()[:4]) + "\n"),
        "3 rows, fewer than the checkpoint's 11 frames",
    ),
}


@pytest.mark.parametrize("damage", DAMAGES, ids=list(DAMAGES))
def test_lost_files_are_named_resume_refuses_and_repeating_in_place_restores_the_run(damage, finished, tmp_path):
    run_dir = copy(finished, tmp_path)
    harm, words = DAMAGES[damage]
    harm(run_dir)
    (problem,) = runs.open_run(run_dir).problems
    repeat = f"powdercloud run {run_dir / 'manifest.json'} --out {run_dir} --overwrite"
    assert words in problem and repeat in problem
    assert f"problem    {problem}" in runs.open_run(run_dir).describe()
    with pytest.raises(RunFolderError, match="repeat the run with"):
        runs.resume(run_dir)
    # the way out, as the message gives it
    runs.start(run_dir / "manifest.json", run_dir, overwrite=True)
    assert runs.open_run(run_dir).problems == []
    assert all(np.array_equal(a, b) for a, b in zip(positions(run_dir), positions(finished), strict=True))


@pytest.mark.parametrize("checkpoints", [True, False], ids=["from its checkpoint", "from t = 0"])
def test_a_status_that_claims_more_than_its_files_is_continued_by_resume(checkpoints, finished, tmp_path):
    """A status of "finished" at frame 4 of 11: resume continues from the newest checkpoint (here the
    last frame's), or, with none, runs again from t = 0, bit for bit."""
    run_dir = copy(finished, tmp_path)
    if not checkpoints:
        for name in ("checkpoint.ckpt", "checkpoint.prev.ckpt"):
            (run_dir / name).unlink()
    forge_status(run_dir, 4)
    problems = runs.open_run(run_dir).problems
    assert any("the status says finished, but it has status 4 of 11" in p and "--resume" in p for p in problems)
    resumed = runs.resume(run_dir)
    assert resumed.state == "finished" and resumed.status.frames == 11 and resumed.problems == []
    assert all(np.array_equal(a, b) for a, b in zip(positions(run_dir), positions(finished), strict=True))


def test_one_damaged_checkpoint_is_named_and_the_other_used(finished, tmp_path):
    run_dir = copy(finished, tmp_path)
    (run_dir / "checkpoint.ckpt").write_bytes(b"not a checkpoint")
    (problem,) = runs.open_run(run_dir).problems
    assert "checkpoint.ckpt" in problem and "continues from the other checkpoint" in problem


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="the path of an open folder is read from /proc")
def test_a_folder_moved_under_a_run_is_named_where_it_is_now(finished, tmp_path):
    """A run folder renamed while its run writes: the run stops, and the message gives the folder's new
    path to resume (not the old one, which no longer exists); a folder moved and another made in its
    place is still told apart."""
    from powdercloud.runs.files import FolderIdentity

    run_dir = copy(finished, tmp_path)
    identity = FolderIdentity(run_dir)
    moved = run_dir.with_name("elsewhere")
    run_dir.rename(moved)
    with pytest.raises(RunFolderError, match=f"was moved to {moved} while this run wrote it.*--resume {moved}$"):
        identity.check()
    run_dir.mkdir()  # another folder where it was: the run's own is still the moved one
    with pytest.raises(RunFolderError, match=f"moved to {moved}"):
        identity.check()
    assert runs.open_run(moved).state == "finished"  # what is there is still a run


def test_a_folder_replaced_under_a_run_is_never_written_into(finished, tmp_path):
    """Another run removed the folder and made it again: the status book (and with the same
    identity, the recorder's checkpoints) refuse to write into the new one."""
    from powdercloud.runs.files import FolderIdentity
    from powdercloud.runs.manifest import read_manifest
    from powdercloud.runs.supervise import StatusBook

    run_dir = copy(finished, tmp_path)
    book = StatusBook(run_dir, read_manifest(run_dir))
    identity = FolderIdentity(run_dir)
    identity.check()  # the same folder: fine
    shutil.rmtree(run_dir)
    run_dir.mkdir()
    (run_dir / "other.txt").write_text("another run's")
    with pytest.raises(RunFolderError, match="was removed or replaced while this run wrote it"):
        identity.check()
    with pytest.raises(RunFolderError, match="removed or replaced"):
        book.write(book.status.interrupt("stopped"))
    assert [p.name for p in run_dir.iterdir()] == ["other.txt"]
