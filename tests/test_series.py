"""A run measured under many readings at once: each reading's measurements equal those of measuring
under that reading alone, the records survive JSON, and a reading not measured is named."""

from __future__ import annotations

import json

import numpy as np
import pytest

from powdercloud import setups, simulation
from powdercloud.analysis.readings import DEFAULT, Readings
from powdercloud.analysis.runs import trajectory_frames
from powdercloud.analysis.series import RunMeasurements, measure_run
from powdercloud.params import PhysicalParams


@pytest.fixture(scope="module")
def runs():
    p = PhysicalParams(a_p=5e-3)
    circle = simulation.simulate(setups.circle(n=150, params=p, seed=3), p, 400 * 10 * p.time_unit, 4 * 10 * p.time_unit)
    triangle = simulation.simulate(setups.triangle(n=150, params=p, seed=3), p, 400 * 10 * p.time_unit, 4 * 10 * p.time_unit)
    return circle, triangle


GRID = [
    DEFAULT,
    Readings(min_head=1, front_test="off"),
    Readings(sizes="edges", self_count="excluded"),
    Readings(chain="nearest"),
    Readings(speed_window="sample", front="flow"),
    Readings(aggregation="flow", merge_distance=0.0),
]


def test_the_grid_equals_each_reading_alone(runs):
    for traj in runs:
        together = measure_run(trajectory_frames(traj, GRID), GRID)
        for r in GRID:
            alone = measure_run(trajectory_frames(traj, [r]), [r]).under(r)
            both = together.under(r)
            for name in ("front", "heads", "final_heads", "angle", "early_angle", "thickness"):
                a, b = getattr(alone, name, None), getattr(both, name, None)
                assert (a is None) == (b is None), name
                if a is not None:
                    assert json.dumps(a.to_dict()) == json.dumps(b.to_dict()), (traj.config.name, r.label, name)


def test_the_early_frames_of_the_angle(runs):
    m = measure_run(trajectory_frames(runs[1])).under()
    assert len(m.early_angle.times) == 5 and np.all(m.early_angle.times <= 0.05 * m.front.times[-1] * (1 + 1e-9))
    assert m.angle.times[0] == 0.0 and len(m.angle.times) == 21


def test_the_records_survive_json(runs):
    for traj in runs:
        m = measure_run(trajectory_frames(traj, GRID), GRID)
        back = RunMeasurements.from_dict(json.loads(json.dumps(m.to_dict())))
        for r in GRID:
            a, b = m.under(r), back.under(r)
            for name in ("front", "heads", "final_heads", "angle", "thickness"):
                if getattr(a, name, None) is not None:
                    for key, value in getattr(a, name).to_dict().items():
                        np.testing.assert_array_equal(np.asarray(value, float), np.asarray(getattr(getattr(b, name), key), float))


def test_a_reading_not_measured_is_named(runs):
    m = measure_run(trajectory_frames(runs[0]))
    with pytest.raises(KeyError, match="min_head=1"):
        m.under(Readings(min_head=1))
    frames = trajectory_frames(runs[0])
    kept = {k: v for k, v in frames.positions.items() if k % 5}
    with pytest.raises(ValueError, match="lack sample frames"):
        measure_run(type(frames)(frames.times, kept, frames.radii, frames.plane, frames.fronts, frames.speed_units))
