"""The falling cloud: the plane without a slope, the set-up ``sphere``, its analysis (each rule on
synthetic clouds whose answer is known), and its fall against the Hadamard-Rybczynski speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from powdercloud import setups
from powdercloud.analysis import falling
from powdercloud.analysis.runs import analyze_trajectory
from powdercloud.analysis.sweep import run_observables
from powdercloud.forces import gravity_forces
from powdercloud.integrators.euler import ExplicitEuler
from powdercloud.integrators.rkc import RKC
from powdercloud.method import Method
from powdercloud.mobility import make_mobility
from powdercloud.params import PhysicalParams
from powdercloud.simulation import simulate
from powdercloud.state import get_plane
from powdercloud.validation.references import ball_speedup


def _ball(n: int, radius: float, rng: np.random.Generator, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """N points uniform in a ball (overlaps allowed: the analysis reads points)."""
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    return np.asarray(centre) + v * radius * rng.uniform(size=(n, 1)) ** (1 / 3)


def _torus(n: int, ring: float, tube: float, rng: np.random.Generator) -> np.ndarray:
    """N points uniform (nearly) in a torus about the z axis."""
    phi = rng.uniform(0, 2 * np.pi, n)
    r = tube * np.sqrt(rng.uniform(size=n))
    psi = rng.uniform(0, 2 * np.pi, n)
    rho = ring + r * np.cos(psi)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), r * np.sin(psi)])


# ----------------------------------------------------------------------------- the plane and the set-up


@pytest.mark.parametrize("theta_deg", [10.0, 45.0, 80.0])
def test_free_plane_has_vertical_gravity_whatever_the_angle(theta_deg):
    plane = get_plane("free")
    assert not plane.wall and not plane.slope and plane.dim == 3 and not plane.layer
    np.testing.assert_array_equal(plane.gravity_direction(math.radians(theta_deg)), [0.0, 0.0, -1.0])
    f = gravity_forces(np.array([1.0, 2.0]), 0.5, "free", math.radians(theta_deg))
    np.testing.assert_allclose(f[:, 2], -0.5 * 4 / 3 * np.pi * np.array([1.0, 8.0]))
    np.testing.assert_array_equal(f[:, :2], 0.0)


def test_slope_planes_keep_the_incline():
    for name in ("xy", "xz", "xyz"):
        assert get_plane(name).slope
    assert get_plane("xy").layer and not get_plane("xz").layer


@pytest.mark.parametrize("kernel", ["rpy-wall", "rpy-wall-lub"])
def test_wall_kernels_refuse_unbounded_fluid(kernel):
    with pytest.raises(ValueError, match="needs the slope.*'paper' or 'rpy'"):
        make_mobility(np.ones(3), 3, kernel, plane="free")


def test_sphere_is_a_dilute_ball_of_whole_particles():
    config = setups.sphere(400, seed=3, replica=1)
    assert config.plane == "free" and config.name == "sphere" and config.n == 400
    radius = config.info["R"]
    assert config.info["volume_fraction"] == pytest.approx(setups.falling.VOLUME_FRACTION)
    reach = np.linalg.norm(config.positions, axis=1) + config.radii
    assert reach.max() <= radius + 1e-12
    setups.check_configuration(config)  # no overlaps
    again = setups.sphere(400, seed=3, replica=1)
    np.testing.assert_array_equal(config.positions, again.positions)
    assert not np.array_equal(config.positions, setups.sphere(400, seed=3, replica=2).positions)


def test_sphere_refuses_a_radius_smaller_than_a_particle():
    with pytest.raises(ValueError, match="must exceed the largest particle radius"):
        setups.sphere(10, radius=0.5)


def test_rkc_is_bounded_by_eulers_step_only_without_a_slope():
    assert RKC.default_dt("free") == ExplicitEuler.default_dt("free")
    for plane in ("xy", "xz", "xyz"):
        assert RKC.default_dt(plane) is None


# ----------------------------------------------------------------------------- the rules


def test_a_uniform_ball_is_one_round_cloud_with_almost_nothing_leaked():
    rng = np.random.default_rng(0)
    pos = _ball(3000, 30.0, rng)
    shape = falling.cloud_shape(pos, 30.0)
    assert len(shape.major) == 1 and shape.leaked < 0.01  # a few sparse points at the surface
    assert shape.aspect == pytest.approx(1.0, abs=0.05)
    assert shape.axis_fraction == pytest.approx(1.0, abs=0.12)
    assert falling.initial_radius(pos) == pytest.approx(30.0, rel=0.03)


def test_flattening_changes_the_aspect_but_not_the_axis_fraction():
    rng = np.random.default_rng(1)
    pos = _ball(3000, 30.0, rng) * [1.0, 1.0, 0.5]
    shape = falling.cloud_shape(pos, 30.0)
    assert shape.aspect == pytest.approx(2.0, rel=0.06)
    assert shape.axis_fraction == pytest.approx(1.0, abs=0.12)


def test_a_torus_has_an_empty_axis():
    rng = np.random.default_rng(2)
    shape = falling.cloud_shape(_torus(2000, 20.0, 8.0, rng), 25.0)
    assert len(shape.major) == 1
    assert shape.axis_fraction < 0.05 < falling.TORUS_AXIS_FRACTION


def test_a_sparse_tail_is_leaked_and_two_separate_clouds_are_two():
    rng = np.random.default_rng(3)
    ball = _ball(2000, 25.0, rng)
    tail = np.column_stack([np.zeros(100), np.zeros(100), np.linspace(40.0, 400.0, 100)])  # 3.6 a_p apart
    shape = falling.cloud_shape(np.vstack([ball, tail]), 25.0)
    assert len(shape.major) == 1 and shape.major[0] <= 2000
    assert shape.leaked == pytest.approx(100 / 2100, abs=0.02)  # the tail, and a few sparse surface points
    two = np.vstack([_ball(1000, 18.0, rng, (-40, 0, 0)), _ball(900, 18.0, rng, (40, 0, 0))])
    shape = falling.cloud_shape(two, 25.0)
    assert len(shape.major) == 2 and shape.major[0] > shape.major[1] and shape.leaked < 0.01


def test_the_thresholds_decide_what_is_a_cloud():
    """A cloud of 1600 and a satellite of 240 (13 % of N): two clouds with a major share of 0.05 or
    0.1, one with 0.2 (the satellite leaked); a linking length far beyond the gap joins them."""
    rng = np.random.default_rng(6)
    main, satellite = _ball(1600, 24.0, rng, (-40, 0, 0)), _ball(240, 12.0, rng, (40, 0, 0))
    pos = np.vstack([main, satellite])
    for share, clouds in ((0.05, 2), (0.1, 2), (0.2, 1)):
        shape = falling.cloud_shape(pos, 25.0, falling.ClusterRule(major_fraction=share))
        assert len(shape.major) == clouds
    assert falling.cloud_shape(pos, 25.0, falling.ClusterRule(major_fraction=0.2)).leaked == pytest.approx(240 / 1840, abs=0.02)
    d0 = 25.0 * len(pos) ** (-1 / 3)  # 2.0 a_p: the 44 a_p gap between the surfaces is 22 d0
    assert len(falling.cloud_shape(pos, 25.0, falling.ClusterRule(link_spacings=30.0)).major) == 1
    assert 44.0 / d0 < 30.0
    default, explicit = falling.cloud_shape(pos, 25.0), falling.cloud_shape(pos, 25.0, falling.ClusterRule(2.0, 0.1))
    assert default.major == explicit.major and default.leaked == explicit.leaked


@pytest.mark.parametrize("bad", [{"link_spacings": 0.0}, {"link_spacings": math.nan}, {"major_fraction": 0.0}, {"major_fraction": 1.5}])
def test_a_rule_out_of_range_is_refused(bad):
    with pytest.raises(ValueError, match="linking length|share of N"):
        falling.ClusterRule(**bad)


def test_a_dispersed_cloud_has_no_fall():
    """A ball that falls 2 R0, then lies scattered (no cluster of 10 % of N): its fall is 0, 2, then
    undefined, not the centroid of the scattered particles."""
    rng = np.random.default_rng(5)
    ball = _ball(1500, 25.0, rng)
    scattered = rng.uniform(-2000.0, 2000.0, size=(1500, 3))  # ~35 a_p apart: no core particles
    frames = [ball, ball - [0.0, 0.0, 50.0], scattered]
    series = falling.falling_series(np.arange(3.0), frames, 25.0, 1.0)
    assert series.clouds.tolist() == [1.0, 1.0, 0.0]
    assert series.fall[:2] == pytest.approx([0.0, 2.0]) and math.isnan(series.fall[2])
    assert math.isnan(series.speed[2]) and series.leaked[2] == 1.0 and series.radius0 == 25.0


def test_an_event_needs_its_condition_at_consecutive_samples():
    t = np.arange(10.0)
    clouds = np.array([1, 1, 2, 1, 1, 2, 2, 1, 2, 2.0])
    axis = np.array([1, 0.4, 1, 1, 0.4, 0.3, 0.2, 0.1, 0.1, 0.1])

    def series(clouds):
        nothing = np.zeros(10)
        return falling.FallingSeries(t, 10 * t, nothing, nothing, clouds, nothing, axis, 1.0, falling.FallingEvents(*[math.nan] * 4))

    ev = falling.falling_events(series(clouds))
    assert (ev.torus_time, ev.torus_fall) == (4.0, 40.0)  # the lone 0.4 at t = 1 decides nothing
    assert math.isnan(ev.breakup_time) and math.isnan(ev.breakup_fall)  # never 3 samples in a row
    clouds[7] = 2
    assert falling.falling_events(series(clouds)).breakup_fall == 50.0


def test_positions_must_be_3d():
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        falling.cloud_shape(np.zeros((5, 2)), 3.0)


# ----------------------------------------------------------------------------- the dynamics


@pytest.fixture(scope="module")
def fallen():
    """Equal spheres (no polydispersity) falling half a cloud radius, and the reference speed."""
    params = PhysicalParams(polydispersity=0.0)
    config = setups.sphere(200, params=params, seed=1)
    u_s = params.u_s
    reference = ball_speedup(200, config.info["R"] - 1.0)  # the centres fill R0 - a
    span = 0.5 * config.info["R"] * params.a_p / (reference * u_s)
    return simulate(config, params, span, span / 4, Method(integrator="euler")), reference


def test_a_cloud_falls_at_the_hadamard_rybczynski_speed(fallen):
    """The fall speed at every frame against the ensemble result 1 + 6 (N - 1) a / (5 R) less the
    excluded volume (an independent closed form), to the scatter of one packing."""
    traj, reference = fallen
    result = analyze_trajectory(traj)
    measured = result.falling.speed
    assert np.all(np.abs(measured / reference - 1) < 0.08)
    obs = run_observables(result)
    assert obs["fall_speed"] == pytest.approx(measured[0], rel=0.05)
    assert math.isnan(obs["v_f_peak"])  # no front down a slope


@pytest.mark.slow
def test_a_falling_cloud_is_drawn_and_animated(fallen, tmp_path):
    from powdercloud.figures import make_movie, report_runs

    traj, _ = fallen
    report_runs([traj], tmp_path)
    assert (tmp_path / "falling_sphere.png").stat().st_size > 0
    assert not list(tmp_path.glob("front_speed_*"))  # no front down a slope
    assert make_movie(traj, tmp_path / "cloud.gif", max_frames=3).stat().st_size > 0


def test_a_wall_kernel_on_the_falling_cloud_is_refused_before_anything_is_written():
    from powdercloud import runs
    from powdercloud.config import ConfigError

    with pytest.raises(ConfigError, match="needs the slope.*--kernel"):
        runs.plan({"setup": {"name": "sphere", "n": 20}, "run": {"kernel": "rpy-wall"}})
