"""End times on the frame grid: one rule (:func:`powdercloud.simulation.frame_count`) for the engines,
the configuration and the run folder, an end off the grid refused with the two nearest valid ends,
from the command line, a configuration and an extension alike."""

from __future__ import annotations

import math

import pytest
from helpers import invoke
from hypothesis import given
from hypothesis import strategies as st

from powdercloud import runs
from powdercloud.config import ConfigError, RunConfig, config_from_dict, resolve
from powdercloud.runs import RunFolderError
from powdercloud.simulation import GRID_TOLERANCE, frame_count, on_frame_grid


@given(st.integers(1, 10**6), st.floats(1e-6, 1e3), st.floats(-0.5, 0.5))
def test_an_end_within_the_tolerance_of_a_multiple_counts_its_frames(k, interval, shift):
    t = k * interval * (1 + shift * GRID_TOLERANCE)
    assert on_frame_grid(t, interval)
    assert frame_count(t, interval) == k


@given(st.integers(1, 10**5), st.floats(1e-6, 1e3), st.floats(0.01, 0.99))
def test_an_end_between_multiples_is_off_the_grid_and_counts_the_frames_before_it(k, interval, fraction):
    t = (k + fraction) * interval
    assert not on_frame_grid(t, interval)
    assert frame_count(t, interval) == k


@pytest.mark.parametrize("shift", [-0.9, 0.9])
def test_the_grid_edges(shift):
    """Just inside the tolerance on either side of 20 intervals: on the grid, 20 of them; just outside: off."""
    inside, outside = 20 * (1 + shift * GRID_TOLERANCE), 20 * (1 + shift * 3 * GRID_TOLERANCE)
    assert on_frame_grid(inside, 1.0) and frame_count(inside, 1.0) == 20
    assert not on_frame_grid(outside, 1.0)
    assert frame_count(outside, 1.0) == (20 if shift > 0 else 19)


def config(t_end_ms: float, interval_ms: float = 0.01) -> RunConfig:
    return config_from_dict({"setup": {"name": "circle", "n": 30}, "run": {"t_end_ms": t_end_ms, "frame_interval_ms": interval_ms}})


@pytest.mark.parametrize("t_end_ms", [0.105, 0.10001])
def test_an_end_off_the_grid_is_refused_with_the_two_nearest(t_end_ms):
    with pytest.raises(ConfigError, match=r"not a whole number of frame intervals .* give 0\.1 ms or 0\.11 ms"):
        resolve(config(t_end_ms))
    result = invoke("run", "circle", "--n", "30", "--t-end-ms", t_end_ms, "--frame-interval-ms", "0.01", "--dry-run")
    assert result.exit_code == 2 and "give 0.1 ms or 0.11 ms" in result.output


def test_an_end_a_rounding_away_from_the_grid_is_on_it():
    """0.2000000001 ms is 20 intervals of 0.01 ms within the tolerance: 20 intervals, 21 frames."""
    resolved = resolve(config(0.2000000001))
    assert resolved.n_frames == 20
    assert math.isclose(resolved.t_end, 20 * resolved.frame_interval, rel_tol=1e-9)


def test_an_extension_off_the_grid_is_refused_and_the_run_untouched(tmp_path):
    out = tmp_path / "run"
    runs.start("circle", out, overrides={"setup.n": 30, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.005})
    manifest = (out / "manifest.json").read_bytes()
    with pytest.raises(RunFolderError, match=r"give 0\.03 ms or 0\.035 ms"):
        runs.resume(out, t_end_ms=0.0333)
    with pytest.raises(RunFolderError, match="'abc' is not a time in ms"):
        runs.resume(out, t_end_ms="abc")  # type: ignore[arg-type]
    assert (out / "manifest.json").read_bytes() == manifest
    assert runs.resume(out, t_end_ms=0.03).frames_written == 7
