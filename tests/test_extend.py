"""Extending a run to a later end (``runs.resume(DIR, t_end_ms=...)``, ``powdercloud run --resume DIR
--t-end-ms T``): the extended run is, frame for frame, the run started with the later end; its
manifest says so; shortening, and runs that cannot be continued frame for frame, are refused."""

from __future__ import annotations

import json

import pytest
import tomllib
from helpers import chunks, invoke

from powdercloud import runs
from powdercloud.runs import files as rf
from powdercloud.runs import observables as ro
from powdercloud.runs.errors import RunFolderError

BASE = {"setup.n": 60, "run.frame_interval_ms": 0.005}


def _without_wall(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.mark.parametrize("every", [1, 3])
def test_an_extended_run_is_the_longer_run_frame_for_frame(tmp_path, every):
    config = {**BASE, "run.trajectory_every": every}
    direct = runs.start("circle", tmp_path / "direct", overrides={**config, "run.t_end_ms": 0.06})
    short = runs.start("circle", tmp_path / "short", overrides={**config, "run.t_end_ms": 0.03})
    assert short.state == "finished"
    extended = runs.resume(short.path, t_end_ms=0.06)
    assert extended.state == "finished"
    assert chunks(extended.path / rf.TRAJECTORY) == chunks(direct.path / rf.TRAJECTORY)
    assert _without_wall(ro.read_observables(extended.path / rf.OBSERVABLES)) == _without_wall(ro.read_observables(direct.path / rf.OBSERVABLES))
    m_ext, m_dir = (json.loads((r.path / rf.MANIFEST).read_text()) for r in (extended, direct))
    assert m_ext["resolved"] == m_dir["resolved"]  # the later end, its frame count and nothing else changed
    assert m_ext["config"]["run"]["t_end_ms"] == 0.06 and m_ext["status"]["sessions"] == 2
    assert [(e["from_t_end_ms"], e["to_t_end_ms"]) for e in m_ext["extended"]] == [(0.03, 0.06)] and m_dir["extended"] == []
    assert tomllib.loads((extended.path / rf.CONFIG).read_text())["run"]["t_end_ms"] == 0.06
    assert runs.resume(extended.path, t_end_ms=0.06).state == "finished"  # its own end: nothing to do


def test_the_command_line_extends_and_refuses_what_it_cannot_do(tmp_path):
    out = tmp_path / "run"
    runs.start("circle", out, overrides={**BASE, "run.t_end_ms": 0.02})
    done = invoke("run", "--resume", out, "--t-end-ms", "0.02", "--quiet")
    assert done.exit_code == 0 and "already finished" in done.stdout
    shorter = invoke("run", "--resume", out, "--t-end-ms", "0.01", "--quiet")
    assert shorter.exit_code != 0 and "not later than the run's end (0.02 ms)" in shorter.stderr
    other = invoke("run", "--resume", out, "--n", "80", "--quiet")
    assert other.exit_code != 0 and "--n cannot be used with --resume" in other.stderr and "--t-end-ms extends it" in other.stderr
    longer = invoke("run", "--resume", out, "--t-end-ms", "0.03", "--quiet")
    assert longer.exit_code == 0, longer.stderr
    run = runs.open_run(out)
    assert run.state == "finished" and run.config.run.t_end_ms == 0.03
    assert len(run.trajectory().frames) == 7
    assert "t = 0.03 / 0.03 ms (100%)" in run.describe() and "extended from 0.02 ms" in run.describe()


def test_a_thinned_run_is_not_extended(tmp_path):
    out = tmp_path / "run"
    runs.start("circle", out, overrides={**BASE, "run.t_end_ms": 0.02})
    thin = invoke("thin", out, "--every", "2")
    assert thin.exit_code == 0, thin.stderr
    with pytest.raises(RunFolderError, match="had its trajectory thinned.*--t-end-ms 0.04 --out NEW_DIR"):
        runs.resume(out, t_end_ms=0.04)
