"""The manifest as typed records: one reader that validates and converts format 1, one writer, and
status changes as methods.  The committed run of format 1 (the N = 20 000 cap) must read, and a
damaged or forged manifest must be refused with a message that names the bad field."""

from __future__ import annotations

import json
from pathlib import Path

import pydantic
import pytest

from powdercloud import runs
from powdercloud.runs import manifest as rm
from powdercloud.runs.errors import RunFolderError

DOCS = Path(__file__).resolve().parents[1] / "docs"
CAP = DOCS / "beyond" / "cap20000"


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> runs.Run:
    out = tmp_path_factory.mktemp("manifest") / "run"
    return runs.start("triangle", out, overrides={"setup.n": 40, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.01})


def test_a_new_manifest_round_trips_through_its_file(small_run):
    m = small_run.manifest
    assert m.format_version == rm.MANIFEST_VERSION == 2
    again = rm.Manifest.from_dict(json.loads((small_run.path / "manifest.json").read_text()))
    assert again == m
    assert m.setup.plane == "xz" and m.setup.n == 40 and m.status.state == "finished" and m.status.frames == 3
    assert m.resolved.backend_options["precision"] == "mixed"
    assert m.environment.numba_threads >= 1
    # areas in m^2: the triangle's area in units of a_p^2 times a_p^2
    assert m.setup.info_si["area"] == pytest.approx(m.setup.info["area"] * 5e-3**2, rel=1e-12)


def test_the_committed_format_1_runs_are_read_and_converted():
    cap = runs.open_run(CAP)
    assert cap.manifest.format_version == 2  # converted on reading
    assert cap.state == "finished" and cap.setup.n == 20000 and cap.status.sessions == 7
    assert cap.resolved.backend_options == {"precision": "mixed", "tolerance": 1e-06, "crossover": 400000}
    assert len(cap.manifest.thinned) == 1 and cap.manifest.trajectory_every == 25
    # format 1 gave volumes in m (times a_p, not a_p^3); the reader gives m^3
    assert cap.setup.info_si["volume"] == pytest.approx(cap.setup.info["volume"] * 5e-3**3, rel=1e-12)
    older = cap.manifest.to_dict()  # the rule for runs from before back-end options were recorded
    older["format_version"] = 1
    del older["resolved"]["backend_options"]
    assert rm.Manifest.from_dict(older).resolved.backend_options["precision"] == "double"  # float64, the default then


def test_a_wall_run_recorded_without_a_precision_continues_in_double(small_run):
    """Before the wall sum had a precision to choose it summed in float64: a wall kernel's manifest that
    records none reads as double (not today's default), one of another kernel as it is."""
    data = small_run.manifest.to_dict()
    data["resolved"].update(kernel="rpy-wall", backend_options={})
    assert rm.Manifest.from_dict(data).resolved.backend_options == {"precision": "double"}
    data["resolved"].update(backend_options={"precision": "mixed"})
    assert rm.Manifest.from_dict(data).resolved.backend_options == {"precision": "mixed"}
    data["resolved"].update(kernel="rpy", backend_options={})
    assert rm.Manifest.from_dict(data).resolved.backend_options == {}


def _forged(run: runs.Run, change) -> dict:
    data = run.manifest.to_dict()
    change(data)
    return data


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda d: d.pop("config"), "config: missing"),
        (lambda d: d["status"].update(state="done"), "status.state"),
        (lambda d: d["setup"].update(n="40"), "setup.n"),  # a string is not a number
        (lambda d: d["setup"].update(n=True), "setup.n"),  # nor is a boolean
        (lambda d: d["resolved"].update(n_frames=0), "resolved.n_frames"),
        (lambda d: d["resolved"]["dimensionless"].update(frame_interval=-1.0), "resolved.dimensionless.frame_interval"),
        (lambda d: d["resolved"].update(t_end_s=0.0), "resolved.t_end_s"),
        (lambda d: d["environment"].update(numba_threads=0), "environment.numba_threads"),
        (lambda d: d["config"]["physics"].update(a_p_mm=-1.0), "config.physics.a_p_mm"),
        (lambda d: d.update(surprise=1), "surprise"),
    ],
)
def test_a_forged_manifest_is_refused_naming_the_field(small_run, change, words):
    with pytest.raises(RunFolderError, match="not a valid run manifest") as err:
        rm.Manifest.from_dict(_forged(small_run, change), "m.json")
    assert words in str(err.value) and "m.json" in str(err.value)


def test_a_newer_format_is_refused_with_the_way_out(small_run):
    with pytest.raises(RunFolderError, match="format 3.*upgrade powdercloud"):
        rm.Manifest.from_dict(_forged(small_run, lambda d: d.update(format_version=3)), "m.json")


def test_status_changes_are_methods_that_return_new_records():
    s = rm.Status.start()
    assert s.state == "running" and s.sessions == 1
    moved = s.progress(12, 1.5e-3, 10.0004)
    assert (moved.frames, moved.time_s, moved.wall_s, s.frames) == (12, 1.5e-3, 10.0, 0)
    stopped = moved.interrupt("stopped by the user")
    again = stopped.resume()
    assert stopped.state == "interrupted" and again.state == "running" and again.sessions == 2 and again.message is None
    assert again.finish().state == "finished" and again.fail("unstable").message == "unstable"
    with pytest.raises(pydantic.ValidationError):
        s.state = "finished"  # frozen
