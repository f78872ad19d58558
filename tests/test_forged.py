"""Received run folders: forged or foreign records are refused before anything is truncated, a folder
that points outside itself is never written through, and nothing a folder holds makes a command hang.

Every case names what is wrong and what mends it; where a trusted checkpoint is left, resume recovers
the original run bit for bit (checked against the same run, uninterrupted)."""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import chunks, disk_full_at_frame, invoke

from powdercloud import runs
from powdercloud.config import ConfigError
from powdercloud.runs import RunFolderError
from powdercloud.runs import checkpoint as rc
from powdercloud.runs import files as rf

pytestmark = pytest.mark.timeout(300)

OVERRIDES = {"setup.n": 30, "run.t_end_ms": 0.05, "run.frame_interval_ms": 0.005}
"""A run of 11 frames."""


ARGV = ["powdercloud", "run", "circle"]
"""The command line the manifests record, the same however pytest was called (the property test's
edits pick manifest fields by index)."""


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("forged") / "reference"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys, "argv", ARGV)
        runs.start("circle", out, overrides=OVERRIDES, checkpoint_every=0)
    return out


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory) -> Path:
    """The reference run stopped by a full disk at frame 7, checkpoints at frames 7 and 6 (counts)."""
    out = tmp_path_factory.mktemp("forged") / "interrupted"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys, "argv", ARGV)
        disk_full_at_frame(mp, 8)
        with pytest.raises(runs.RunError, match="no space left"):
            runs.start("circle", out, overrides=OVERRIDES, checkpoint_every=0)
    assert rc.read_checkpoint(out / rf.CHECKPOINT).progress.frames == 7
    return out


@pytest.fixture
def run_dir(interrupted, tmp_path) -> Path:
    target = tmp_path / "run"
    shutil.copytree(interrupted, target)
    return target


def forge(path: Path, **edit) -> None:
    """Rewrite a checkpoint with fields changed, its checksum valid."""
    payload = rc.read_payload(path)
    for key, value in edit.items():
        payload[key] = value(payload[key]) if callable(value) else value
    rc.write_checkpoint(path, payload)


def snapshot(run_dir: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(run_dir.iterdir()) if p.is_file() and not p.is_symlink() and p.name != rf.LOCK}


def assert_recovers(run_dir: Path, reference: Path) -> None:
    """resume continues from the other checkpoint and gives the uninterrupted run, bit for bit."""
    resumed = runs.resume(run_dir)
    assert resumed.state == "finished" and resumed.problems == []
    assert chunks(run_dir / rf.TRAJECTORY) == chunks(reference / rf.TRAJECTORY)


FORGERIES = {
    "frames = -5": ({"frames": -5}, "frames = -5 is out of range"),
    "frames past the end": ({"frames": 40}, "after the run's last"),
    "time = 1e9": ({"time": 1e9, "front_time": 1e9}, "is not that of its frame 6"),
    "positions shifted by 1 a_p": ({"positions": lambda p: p + np.array([1.0, 0.0])}, "front at x ="),
    "positions shifted across": ({"positions": lambda p: p + np.array([0.0, 1.0])}, "differ from the trajectory's frame 6"),
    "radii x 100": ({"radii": lambda a: 100 * a}, "radii differ from the trajectory's diameters"),
    "step": ({"step": lambda s: s + 1}, "differ from the table's row 6"),
    "another run's id": ({"run_id": "0" * 32}, "belongs to another run"),
    "RKC step NaN": ({"integrator": lambda d: {**d, "h": float("nan")}}, "integrator's state is not one a run reaches (its step h = nan)"),
    "RKC step 0": ({"integrator": lambda d: {**d, "h": 0.0}}, "integrator's state is not one a run reaches (its step h = 0.0)"),
    "RKC vector of another shape": ({"integrator": lambda d: {**d, "u": d["u"][:-1]}}, "its power-iteration vector (shape (29, 2))"),
    "N changed": ({"positions": lambda p: p[:-1], "radii": lambda a: a[:-1]}, "holds 29 particles"),
}


def test_the_thread_count_comes_from_the_checkpoint_not_the_editable_manifest(run_dir, reference):
    """The far-field sums depend on numba's thread count in the last bits: a continuation uses the count
    its checkpoint was computed with (checksummed, tied to the manifest), so a manifest edited to
    another count still gives the uninterrupted run bit for bit; a count that is none is refused."""
    import numba

    assert rc.read_checkpoint(run_dir / rf.CHECKPOINT).threads == numba.get_num_threads()
    path = run_dir / rf.MANIFEST
    data = json.loads(path.read_text())
    for wrong, outcome in ((0, "refused"), (-1, "refused"), (numba.get_num_threads() % 2 + 1, "recovered")):
        data["environment"]["numba_threads"] = wrong
        path.write_text(json.dumps(data))
        if outcome == "refused":
            with pytest.raises(RunFolderError, match="environment.numba_threads: input should be greater than or equal to 1"):
                runs.resume(run_dir)
        else:
            assert_recovers(run_dir, reference)


@pytest.mark.parametrize("forgery", FORGERIES, ids=list(FORGERIES))
def test_a_forged_checkpoint_is_named_kept_and_the_other_used(forgery, run_dir, reference):
    edit, words = FORGERIES[forgery]
    forge(run_dir / rf.CHECKPOINT, **edit)
    (problem,) = runs.open_run(run_dir).problems
    assert words in problem and "it is not used" in problem and "continues from the other checkpoint" in problem
    assert_recovers(run_dir, reference)
    assert (run_dir / (rf.CHECKPOINT + rf.REJECTED)).exists()  # set aside, not deleted


def test_with_no_trusted_checkpoint_left_nothing_is_truncated(run_dir):
    for name in (rf.CHECKPOINT, rf.CHECKPOINT_PREV):
        forge(run_dir / name, frames=-5)
    before = snapshot(run_dir)
    with pytest.raises(RunFolderError, match="no trusted checkpoint is left.*--overwrite"):
        runs.resume(run_dir)
    assert snapshot(run_dir) == before


def test_a_forged_trajectory_frame_is_dropped_and_recomputed(run_dir, reference):
    """A GSD frame at the newest checkpoint with positions that are not the checkpoint's: the previous
    checkpoint is used, and the frames after it are recomputed."""
    import gsd.fl

    path = run_dir / rf.TRAJECTORY
    with gsd.fl.open(str(path), "r") as f:
        names, header = f.find_matching_chunk_names(""), (f.application, f.schema, f.schema_version)
        frames = [{n: f.read_chunk(i, n) for n in names if f.chunk_exists(i, n)} for i in range(f.nframes)]
    frames[-1]["particles/position"] = frames[-1]["particles/position"] + np.float32(1e-3)  # 0.2 a_p
    with gsd.fl.open(str(path), "w", application=header[0], schema=header[1], schema_version=header[2]) as f:
        for frame in frames:
            for n, value in frame.items():
                f.write_chunk(n, value)
            f.end_frame()
    (problem,) = runs.open_run(run_dir).problems
    assert "differ from the trajectory's frame 6" in problem
    assert_recovers(run_dir, reference)


@pytest.fixture(scope="module")
def foreign(tmp_path_factory) -> dict[str, Path]:
    """Runs of another seed and of another N, on the same frame grid."""
    root = tmp_path_factory.mktemp("foreign")
    seed, small = root / "seed", root / "small"
    runs.start("circle", seed, overrides={**OVERRIDES, "setup.seed": 7}, checkpoint_every=0)
    runs.start("circle", small, overrides={**OVERRIDES, "setup.n": 20}, checkpoint_every=0)
    return {"seed": seed, "small": small}


@pytest.mark.parametrize(
    "name, source, words",
    [
        (rf.TRAJECTORY, "small", "is not this run's trajectory: its frame 0 holds 20 particles, the run 30"),
        (rf.OBSERVABLES, "seed", "differ from the table's row 6"),
    ],
)
def test_another_runs_file_is_found_and_nothing_is_truncated(run_dir, foreign, name, source, words):
    shutil.copy(foreign[source] / name, run_dir / name)
    problems = runs.open_run(run_dir).problems
    assert any(words in p for p in problems), problems
    before = snapshot(run_dir)
    with pytest.raises(RunFolderError, match="--overwrite"):
        runs.resume(run_dir)
    assert snapshot(run_dir) == before


def test_a_table_off_the_frame_grid_is_not_this_runs(run_dir):
    path = run_dir / rf.OBSERVABLES
    lines = path.read_text().splitlines()
    cells = lines[3].split(",")
    cells[0] = repr(float(cells[0]) * 1.5)
    lines[3] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    (problem,) = runs.open_run(run_dir).problems
    assert "is not this run's table: its row 2" in problem and "--overwrite" in problem


def test_a_table_with_another_header_is_named(run_dir):
    path = run_dir / rf.OBSERVABLES
    lines = path.read_text().splitlines()
    path.write_text("\n".join(["a,b,c", *lines[1:]]) + "\n")
    (problem,) = runs.open_run(run_dir).problems
    assert "is not a run's table: its header is 'a,b,c'" in problem
    result = invoke("info", run_dir)
    assert result.exit_code == 0 and "internal error" not in result.output


def test_an_edited_particle_count_is_found(run_dir):
    path = run_dir / rf.MANIFEST
    data = json.loads(path.read_text())
    data["setup"]["n"] = 20
    path.write_text(json.dumps(data))
    problems = runs.open_run(run_dir).problems
    assert any("holds 30 particles in 2 dimensions, the run 20" in p for p in problems), problems
    before = snapshot(run_dir)
    with pytest.raises(RunFolderError):
        runs.resume(run_dir)
    assert snapshot(run_dir) == before


@pytest.mark.parametrize("name", [rf.LOCK, rf.RUN_LOG, rf.CHECKPOINT, rf.OBSERVABLES])
def test_a_symlinked_member_is_refused_and_its_target_untouched(run_dir, tmp_path, name):
    target = tmp_path / "outside.txt"
    target.write_bytes(b"precious\n")
    member = run_dir / name
    if member.exists():
        member.unlink()
    member.symlink_to(target)
    (problem,) = runs.open_run(run_dir).problems
    assert f"{name} -> {target}" in problem and "symbolic links" in problem
    with pytest.raises(RunFolderError, match=f"holds symbolic links or other non-files \\({name} -> "):
        runs.resume(run_dir)
    result = invoke("run", "--resume", run_dir)
    assert result.exit_code == 2 and "symbolic links" in result.output
    assert target.read_bytes() == b"precious\n"
    assert member.is_symlink()


@pytest.mark.timeout(60)
@pytest.mark.parametrize("name", [rf.CHECKPOINT, rf.CHECKPOINT_PREV])
def test_a_fifo_in_place_of_a_checkpoint_blocks_nothing(run_dir, reference, name):
    (run_dir / name).unlink()
    os.mkfifo(run_dir / name)
    (problem,) = runs.open_run(run_dir).problems
    assert f"{name} (a FIFO)" in problem
    assert invoke("info", run_dir).exit_code == 0
    with pytest.raises(RunFolderError, match="a FIFO"):
        runs.resume(run_dir)


def test_analysis_and_thinning_refuse_a_folder_with_another_runs_trajectory(reference, foreign, tmp_path):
    from powdercloud.analysis import analyze_runs

    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    shutil.copy(foreign["small"] / rf.TRAJECTORY, run_dir / rf.TRAJECTORY)
    before = snapshot(run_dir)
    with pytest.raises(RunFolderError, match="is not analysed, since its files disagree: trajectory.gsd is not this run's trajectory"):
        analyze_runs([run_dir])
    with pytest.raises(RunFolderError, match="is not thinned"):
        runs.thin(run_dir, 2)
    result = invoke("analyze", run_dir, "--out", tmp_path / "analysis")
    assert result.exit_code == 2 and "is not analysed" in result.output
    assert snapshot(run_dir) == before


# ----------------------------------------------------------------------------- any single edit


def _leaves(data, at=()):
    """Every scalar of a JSON document with its path."""
    if isinstance(data, dict):
        return [leaf for k, v in data.items() for leaf in _leaves(v, (*at, k))]
    if isinstance(data, list):
        return [leaf for k, v in enumerate(data) for leaf in _leaves(v, (*at, k))]
    return [(at, data)]


def _changed(value, pick: int):
    """Another value of the same kind."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + (1, -1, 7, -value - 1)[pick % 4]
    if isinstance(value, float):
        return value * (1.5, 0.5, 1 + 1e-6, -1.0)[pick % 4] + (pick % 4 == 3)
    if isinstance(value, str):
        return value + "x"
    if isinstance(value, np.ndarray):
        out = value.copy()
        flat = out.reshape(-1)
        if flat.size:
            flat[pick % flat.size] = flat[pick % flat.size] * 1.5 + 0.25
        return out
    return 1.0


def _edit(run_dir: Path, target: str, index: int, pick: int) -> str:
    if target == "checkpoint":
        payload = rc.read_payload(run_dir / rf.CHECKPOINT)
        keys = [k for k, v in payload.items() if not isinstance(v, dict)]
        key = keys[index % len(keys)]
        payload[key] = _changed(payload[key], pick)
        rc.write_checkpoint(run_dir / rf.CHECKPOINT, payload)
        return f"checkpoint {key}"
    if target == "table":
        path = run_dir / rf.OBSERVABLES
        lines = path.read_text().splitlines()
        row, column = 1 + index % 7, pick % len(lines[0].split(","))
        cells = lines[row].split(",")
        cells[column] = repr(float(cells[column]) * 1.5 + 1.0) if cells[column] else "1"
        lines[row] = ",".join(cells)
        path.write_text("\n".join(lines) + "\n")
        return f"table row {row - 1} column {lines[0].split(',')[column]}"
    path = run_dir / rf.MANIFEST
    data = json.loads(path.read_text())
    leaves = _leaves(data)
    where, value = leaves[index % len(leaves)]
    node = data
    for k in where[:-1]:
        node = node[k]
    node[where[-1]] = _changed(value, pick)
    path.write_text(json.dumps(data))
    return "manifest " + ".".join(map(str, where))


def _every_edit(run_dir: Path) -> list[tuple[str, int, int]]:
    """Every single edit of the interrupted run: each manifest leaf in its 4 ways, each checkpoint entry
    in 8 (elements of an array at 8 places), each cell of the table's first 7 rows."""
    leaves = len(_leaves(json.loads((run_dir / rf.MANIFEST).read_text())))
    entries = len([v for v in rc.read_payload(run_dir / rf.CHECKPOINT).values() if not isinstance(v, dict)])
    columns = len((run_dir / rf.OBSERVABLES).read_text().splitlines()[0].split(","))
    return (
        [("manifest", i, p) for i in range(leaves) for p in range(4)]
        + [("checkpoint", i, p) for i in range(entries) for p in range(8)]
        + [("table", i, p) for i in range(7) for p in range(columns)]
    )


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_every_single_edit_is_refused_or_recovered_bit_for_bit(interrupted, reference, tmp_path_factory):
    """Every edit of one field of the checkpoint, the table or the manifest of an interrupted run (about
    750): resume either refuses it with a one-line message, or gives the uninterrupted run bit for bit
    (trajectory and table, wall-clock times aside); it never continues into another run, and never
    fails with an error that is not the folder's."""
    from powdercloud.runs import observables as ro

    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    expected = (chunks(reference / rf.TRAJECTORY), strip(ro.read_observables(reference / rf.OBSERVABLES)))
    outcomes: dict[str, int] = {"refused": 0, "recovered": 0}
    wrong: list[str] = []
    for target, index, pick in _every_edit(interrupted):
        run_dir = tmp_path_factory.mktemp("edit") / "run"
        shutil.copytree(interrupted, run_dir)
        what = f"{_edit(run_dir, target, index, pick)} (way {pick})"
        try:
            runs.resume(run_dir)
        except (runs.RunError, ConfigError) as exc:
            outcomes["refused"] += 1
            if not str(exc) or "\n" in str(exc):
                wrong.append(f"{what}: refused on more than one line: {exc}")
        except Exception as exc:  # noqa: BLE001  (the test reports every way out that is not the folder's)
            wrong.append(f"{what}: {type(exc).__name__}: {exc}")
        else:
            got = (chunks(run_dir / rf.TRAJECTORY), strip(ro.read_observables(run_dir / rf.OBSERVABLES)))
            outcomes["recovered"] += 1
            if got != expected:
                wrong.append(f"{what}: continued into another run")
        shutil.rmtree(run_dir.parent)
    assert not wrong, "\n".join(wrong)
    assert min(outcomes.values()) >= 200, outcomes  # both ways out are taken: the edits reach what matters
