"""The slope's Coulomb friction: a lone sphere's speed against the inclined-plane result
1 - mu / tan(theta) (and rest at and beyond the angle of friction), the law against a scalar loop
written apart, the normal load from the weight (plane of the slope) and from the slope's spring (with
the slope as a wall), nothing on particles off the slope, and the run layer carrying the coefficient."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from powdercloud.friction import SlopeFriction
from powdercloud.method import Method
from powdercloud.model import Model, model_velocities
from powdercloud.params import PhysicalParams
from powdercloud.simulation import simulate
from powdercloud.state import Configuration


def _lone_speed(params: PhysicalParams, plane: str, kernel: str = "paper") -> float:
    second = 1.0 if plane == "xz" else 0.0  # resting on the slope: z = a, or y = 0 in its plane
    return float(model_velocities(np.array([[0.0, second]]), np.ones(1), params, plane, Method(kernel=kernel))[0, 0])


@pytest.mark.parametrize("theta", [30.0, 45.0, 60.0])
@pytest.mark.parametrize("kernel", ["paper", "rpy-wall-lub"])
def test_a_lone_sphere_on_the_slope_slides_at_one_minus_mu_over_tan_theta(theta, kernel):
    """The inclined plane: weight W, load W cos(theta), drive W sin(theta) - mu W cos(theta); rest
    from mu = tan(theta) on (the angle of friction)."""
    free = _lone_speed(PhysicalParams(theta_deg=theta), "xy", kernel)
    for mu in (0.1, 0.4, 0.9 * math.tan(math.radians(theta))):
        slid = _lone_speed(PhysicalParams(theta_deg=theta, slope_friction=mu), "xy", kernel)
        assert slid / free == pytest.approx(1 - mu / math.tan(math.radians(theta)), rel=1e-12)
    for mu in (math.tan(math.radians(theta)) * (1 + 1e-9), 2.0):
        assert _lone_speed(PhysicalParams(theta_deg=theta, slope_friction=mu), "xy", kernel) == 0.0


def test_with_the_slope_as_a_wall_the_load_is_the_slopes_spring():
    """In the cross-section the slope's spring carries the load: a sphere pressed in by its weight's
    normal part, a_i - z_i = W cos(theta) (k_n = 1), feels the inclined plane's friction; the same
    sphere off the slope feels none, and one pressed in twice as far twice as much."""
    params = PhysicalParams(slope_friction=0.3)
    config = Configuration(np.array([[0.0, 1.0]]), np.ones(1), "xz")
    model = Model.for_configuration(config, params)
    weight = params.gamma * 4 / 3 * math.pi
    theta = params.theta
    no_pairs = np.empty((0, 2), np.int64)
    for depth, expected in ((weight * math.cos(theta), weight * (math.sin(theta) - 0.3 * math.cos(theta))), (0.0, weight * math.sin(theta))):
        f, _ = model.forces(np.array([[0.0, 1.0 - depth]]), no_pairs)
        assert f[0, 0] == pytest.approx(expected, rel=1e-12)
        assert f[0, 1] == pytest.approx(depth - weight * math.cos(theta), abs=1e-15)  # the normal force untouched
    off, _ = model.forces(np.array([[0.0, 3.0]]), no_pairs)
    assert off[0, 0] == pytest.approx(weight * math.sin(theta), rel=1e-15)
    deep, _ = model.forces(np.array([[0.0, 1.0 - 2 * weight * math.cos(theta)]]), no_pairs)
    assert deep[0, 0] == pytest.approx(weight * (math.sin(theta) - 0.6 * math.cos(theta)), rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    forces=st.lists(st.tuples(*[st.floats(-3, 3, allow_nan=False)] * 3), min_size=1, max_size=12),
    mu=st.floats(0.01, 2.0),
    plane=st.sampled_from(["xy", "xz", "xyz"]),
)
def test_the_law_against_a_scalar_loop(forces, mu, plane):
    """Each particle's force along the slope keeps its direction and loses min(|F_t|, mu N); the force
    normal to the slope is not touched (a second implementation, particle by particle)."""
    dim = len(plane)
    f = np.array(forces)[:, :dim]
    n = len(f)
    rng = np.random.default_rng(n)
    radii = rng.uniform(0.95, 1.05, n)
    positions = np.column_stack([rng.normal(size=(n, dim - 1)), radii + rng.uniform(-0.2, 0.2, n)])
    weight = rng.uniform(0.5, 1.5, n)
    friction = SlopeFriction.for_plane(mu, plane, radii, weight, math.radians(40.0))
    got = friction.apply(positions, f.copy())
    along = 2 if plane in ("xy", "xyz") else 1
    for i in range(n):
        load = weight[i] * math.cos(math.radians(40.0)) if plane == "xy" else max(radii[i] - positions[i, -1], 0.0)
        t = f[i, :along]
        size = math.sqrt(sum(c * c for c in t))
        left = max(size - mu * load, 0.0)
        want = [c * left / size if size > 0 else 0.0 for c in t]
        np.testing.assert_allclose(got[i, :along], want, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(got[i, along:], f[i, along:])


def test_friction_needs_a_slope_and_a_positive_coefficient():
    with pytest.raises(ValueError, match="no slope"):
        SlopeFriction.for_plane(0.5, "free", np.ones(2), np.ones(2), 0.5)
    with pytest.raises(ValueError, match="positive"):
        SlopeFriction.for_plane(0.0, "xy", np.ones(2), np.ones(2), 0.5)
    with pytest.raises(ValueError, match="slope_friction must be"):
        PhysicalParams(slope_friction=-0.1)
    config = Configuration(np.zeros((2, 2)), np.ones(2), "xy")
    assert Model.for_configuration(config, PhysicalParams()).friction is None  # the paper's slope


def test_a_run_with_friction_records_it_and_its_sphere_slides_at_the_inclined_planes_speed(tmp_path):
    """The run layer: ``physics.slope_friction`` reaches the manifest and the model, and a resting sphere
    of a run slides at (1 - mu) of its frictionless speed on the 45-degree slope (rpy-wall-lub)."""
    from powdercloud import runs

    speeds = {}
    for mu in (None, 0.4):
        folder = tmp_path / f"mu{mu}"
        overrides = {"setup.n": 1, "run.kernel": "rpy-wall-lub", "run.t_end_ms": 0.2, "run.frame_interval_ms": 0.1, "physics.slope_friction": mu}
        runs.start("circle", folder, overrides=overrides)
        run = runs.open_run(folder)
        assert run.params.slope_friction == (mu or 0.0)
        x = run.observables()["front_x_m"]
        speeds[mu] = x[-1] - x[0]
    assert speeds[0.4] / speeds[None] == pytest.approx(0.6, rel=1e-6)


def test_simulate_takes_the_coefficient_from_the_params():
    """The Python interface: :func:`simulate` with PhysicalParams(slope_friction) agrees with the model."""
    params = PhysicalParams(slope_friction=0.25)
    config = Configuration(np.zeros((1, 2)), np.ones(1), "xy")
    unit = params.time_unit
    traj = simulate(config, params, t_end=20 * unit, frame_interval=10 * unit, method=Method(integrator="euler"))
    speed = (traj.frames[-1].positions[0, 0] - traj.frames[0].positions[0, 0]) / (traj.frames[-1].time - traj.frames[0].time)
    assert speed == pytest.approx(0.75 * params.v_s_dimensionless, rel=1e-9)
