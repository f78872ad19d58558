"""The measurements of a run in SI (powdercloud.analysis.trajectory).

* A packing translated at a known speed: the front moves at that speed in m/s, and reduced at
  speed / v_s, time t v_s / a_p, position x / a_p.
* The same dimensionless frames read with a_p twice as large: every length doubles, every angle,
  count and ratio stays (the measurement is in a_p underneath, SI only at the surface).
* A real run: the SI results divided by a_p (and v_s) equal what ``powdercloud analyze`` writes.
* Bad input gets an error that names what was wrong.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from powdercloud import runs, setups
from powdercloud.analysis import front_of, frontal_angle_of, heads_of, thickness_of
from powdercloud.analysis.readings import Readings
from powdercloud.analysis.runs import analyze_trajectory
from powdercloud.params import PhysicalParams
from powdercloud.simulation import Frame, Trajectory


def _translated(config, params, speed_dimless: float, times: np.ndarray) -> Trajectory:
    """The configuration moving rigidly along x at ``speed_dimless`` [k_n / mu]."""
    frames = []
    for k, t in enumerate(times):
        pos = config.positions.copy()
        pos[:, 0] += speed_dimless * t
        frames.append(Frame(k, float(t), pos, np.zeros_like(pos), 0.0))
    return Trajectory(config, params, frames)


def test_a_front_moving_rigidly_has_that_speed_in_si_and_reduced():
    params = PhysicalParams(a_p=2.5e-3)
    config = setups.circle(n=80, seed=0)
    u = 3.0 * params.v_s_dimensionless  # three Stokes speeds
    traj = _translated(config, params, u, np.linspace(0.0, 4000.0, 9))
    fr = front_of(traj)
    assert fr.speed == pytest.approx(np.full(9, 3.0 * params.v_s), rel=1e-9)
    assert fr.speed_over_v_s == pytest.approx(np.full(9, 3.0), rel=1e-9)
    assert fr.times == pytest.approx(traj.times)
    assert fr.x - fr.x[0] == pytest.approx(3.0 * params.v_s * fr.times, rel=1e-9, abs=1e-15)
    red = fr.reduced()
    assert (red.a_p, red.v_s) == (1.0, 1.0)
    assert red.speed == pytest.approx(np.full(9, 3.0), rel=1e-9)
    assert red.x == pytest.approx(fr.x / params.a_p)
    assert red.times == pytest.approx(fr.times * params.v_s / params.a_p)
    assert red.reduced().x == pytest.approx(red.x)  # reducing twice changes nothing


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("measures")
    quick = {"run.t_end_ms": 0.4, "run.frame_interval_ms": 0.04}
    circle = runs.start("circle", root / "circle", overrides={"setup.n": 120, **quick})
    triangle = runs.start("triangle", root / "triangle", overrides={"setup.n": 120, **quick})
    return circle, triangle


def test_lengths_scale_with_a_p_and_angles_do_not(two_runs):
    """The same dimensionless frames read with a_p twice as large."""
    for run in two_runs:
        a = run.trajectory()
        b = dataclasses.replace(a, params=dataclasses.replace(a.params, a_p=2.0 * a.params.a_p))
        assert front_of(b).x == pytest.approx(2.0 * front_of(a).x)
        if a.config.plane == "xy":
            ha, hb = heads_of(a), heads_of(b)
            assert ha.count == hb.count >= 1
            for x, y in zip(ha.heads, hb.heads):
                assert (y.w_h, y.l_h) == pytest.approx((2.0 * x.w_h, 2.0 * x.l_h))
                assert np.array_equal(x.particles, y.particles)
            assert [h.w_h for h in hb.reduced().heads] == pytest.approx([h.w_h for h in ha.reduced().heads])
        else:
            fa, fb = frontal_angle_of(a), frontal_angle_of(b)
            assert np.isfinite(fa.phi_f) and len(fa.chain) >= 2
            assert fb.phi_f == pytest.approx(fa.phi_f)
            assert fb.centre == pytest.approx(2.0 * fa.centre)
            ta, tb = thickness_of(a), thickness_of(b)
            assert (tb.head, tb.tail) == pytest.approx((2.0 * ta.head, 2.0 * ta.tail))
            assert tb.ratio == pytest.approx(ta.ratio)
            assert tb.reduced().head == pytest.approx(ta.reduced().head)


@pytest.mark.parametrize("readings", [Readings(), Readings(min_head=1, sizes="edges", front="flow", chain="nearest")])
def test_si_results_equal_the_analysis_of_the_run(two_runs, readings):
    circle, triangle = two_runs
    for run in two_runs:
        result = analyze_trajectory(run.trajectory(), readings=readings)
        fr = front_of(run.path, readings=readings)  # a folder, a Run and a Trajectory all work
        assert fr.x / fr.a_p == pytest.approx(result.measures.front.x_front)
        assert fr.speed_over_v_s[1:] == pytest.approx(result.measures.front.v_f_over_v_s[1:], rel=1e-9)
    final = analyze_trajectory(circle.trajectory(), readings=readings).slope.final_heads
    hs = heads_of(circle, readings=readings)
    assert hs.count == final.count
    assert sorted(h.w_h / hs.a_p for h in hs.heads) == pytest.approx(sorted(final.w_h))
    assert sorted(h.l_h / hs.a_p for h in hs.heads) == pytest.approx(sorted(final.l_h))
    angle = analyze_trajectory(triangle.trajectory(), readings=readings).section.angle
    last = frontal_angle_of(triangle.trajectory(), readings=readings)
    assert last.time == pytest.approx(angle.times[-1])
    assert last.phi_f == pytest.approx(angle.phi_f[-1], nan_ok=True)


def test_bad_input_is_named(two_runs):
    circle, triangle = two_runs
    with pytest.raises(ValueError, match="plane 'xz'.*plane 'xy'"):
        frontal_angle_of(circle)
    with pytest.raises(ValueError, match="plane 'xy'.*plane 'xz'"):
        heads_of(triangle)
    with pytest.raises(IndexError, match="frame 99 is out of range: the run has 11 frames"):
        heads_of(circle, frame=99)
    with pytest.raises(TypeError, match="a Trajectory, a Run or a run folder, got int"):
        front_of(3)
