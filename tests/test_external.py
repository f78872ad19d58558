"""External forces (powdercloud.external): each built-in force against an independent result, the
seam through the model and the integrators (time, stiffness), and a run with forces end to end
(TOML, manifest, resume bit for bit, one-line errors, the batched executor's refusal)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import chunks, disk_full_at_frame

from powdercloud import runs
from powdercloud.config import ConfigError, RunConfig, dump_config, load_config
from powdercloud.ensemble import EnsembleSpec, EnsembleSpecError
from powdercloud.external import ExternalForces, Force, ForceParams, cylinder, cylinder_touching, slope_change
from powdercloud.integrators.rkc import RKC, rkc_coefficients, stability_polynomial, stage_times
from powdercloud.method import Method
from powdercloud.model import model_velocities
from powdercloud.params import PhysicalParams
from powdercloud.runs import files as rf
from powdercloud.simulation import Simulation, simulate
from powdercloud.state import Configuration

P = PhysicalParams()  # a_p = 5 mm, theta = 45 deg, k_n = 10 N/m
A = P.a_p
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
CYLINDER = {"centre_mm": [20.0, 5.0], "radius_mm": 15.0}


def wrong_shape(positions_m, radii_m, time_s, params):
    """A broken force: two components instead of three."""
    return np.zeros((len(radii_m), 2))


def ramp(positions_m, radii_m, time_s, params):
    """A uniform push down the slope that grows linearly in time: ``rate_N_s * t`` [N]."""
    out = np.zeros((len(radii_m), 3))
    out[:, 0] = params["rate_N_s"] * time_s
    return out


# ----------------------------------------------------------------------------- the forces alone


def test_the_cylinder_pushes_each_overlapping_particle_straight_out_with_the_spring_force():
    rng = np.random.default_rng(1)
    centre, radius = np.array([20e-3, 5e-3]), 15e-3
    positions = np.column_stack([centre + rng.uniform(-30e-3, 30e-3, (200, 2)), np.zeros(200)])
    radii = rng.uniform(4.5e-3, 5.5e-3, 200)
    params = ForceParams(CYLINDER, P)
    f = cylinder(positions, radii, 0.0, params)
    offset = positions[:, :2] - centre
    rho = np.linalg.norm(offset, axis=1)
    overlap = radius + radii - rho
    inside = overlap > 0
    assert 20 < inside.sum() < 180  # both kinds are tested
    np.testing.assert_array_equal(f[~inside], 0.0)  # zero outside
    np.testing.assert_array_equal(f[:, 2], 0.0)  # in the slope's plane
    np.testing.assert_allclose(np.linalg.norm(f[inside], axis=1), P.k_n * overlap[inside], rtol=1e-12)  # k_n delta
    np.testing.assert_allclose(np.einsum("ij,ij->i", f[inside, :2], offset[inside]), P.k_n * overlap[inside] * rho[inside], rtol=1e-12)
    np.testing.assert_array_equal(cylinder_touching(positions, radii, 0.0, params), inside)
    stiffer = cylinder(positions, radii, 0.0, ForceParams({**CYLINDER, "stiffness_N_m": 25.0}, P))
    np.testing.assert_allclose(stiffer, f * 25.0 / P.k_n, rtol=1e-12)
    # mirror symmetry about the axis' y: the mirrored particles feel the mirrored forces
    mirrored = positions * [1, -1, 1] + [0, 2 * centre[1], 0]
    np.testing.assert_allclose(cylinder(mirrored, radii, 0.0, params), f * [1, -1, 1], rtol=1e-12, atol=1e-18)


def test_the_stiffness_of_the_cylinder_from_its_finite_difference_is_its_hessian():
    """K = k [n n - (delta / rho)(I - n n)] on each pushed particle (the pair spring's form), zero elsewhere."""
    rng = np.random.default_rng(2)
    positions = rng.uniform(-10, 10, (60, 2)) + [4.0, 1.0]  # units of a_p, around the axis at (4, 1)
    radii = rng.uniform(0.95, 1.05, 60)
    ext = ExternalForces([Force(cylinder, {"centre_mm": [20.0, 5.0], "radius_mm": 15.0})], P, "xy")
    u = rng.normal(size=positions.shape)
    ku = ext.stiffness_product(positions, radii, 0.0, u)
    offset = positions - [4.0, 1.0]
    rho = np.linalg.norm(offset, axis=1)
    delta = 3.0 + radii - rho
    n = offset / rho[:, None]
    un = np.einsum("ij,ij->i", u, n)
    expected = np.where((delta > 0)[:, None], un[:, None] * n - (delta / rho)[:, None] * (u - un[:, None] * n), 0.0)
    assert (delta > 0).sum() >= 5
    np.testing.assert_allclose(ku, expected, rtol=1e-4, atol=1e-9)


def test_slope_change_gives_an_isolated_sphere_the_terminal_velocity_of_the_new_angle():
    """Kernel none: v = w sin(theta) / (6 pi mu a) on the slope before x0 and w sin(theta_2) / (6 pi mu a) beyond."""
    theta2 = 10.0
    forces = [Force(slope_change, {"x0_mm": 100.0, "theta2_deg": theta2})]
    positions = np.array([[0.0, 0.0], [40.0, 0.0]])  # a_p: x = 0 and 200 mm
    radii = np.array([1.0, 1.0])
    v = model_velocities(positions, radii, P, "xy", Method(kernel="none"), forces) * P.velocity_unit
    w = (P.rho_p - P.rho_f) * P.g * 4 / 3 * math.pi * A**3
    drag = 6 * math.pi * P.mu * A
    np.testing.assert_allclose(v[:, 0], [w * math.sin(P.theta) / drag, w * math.sin(math.radians(theta2)) / drag], rtol=1e-12)
    np.testing.assert_allclose(v[:, 1], 0.0, atol=1e-15)
    assert v[1, 0] / v[0, 0] == pytest.approx(math.sin(math.radians(theta2)) / math.sin(P.theta), rel=1e-12)
    # in 3D the normal part turns too: gravity beyond x0 is w (sin theta_2, 0, -cos theta_2)
    f = slope_change(np.array([[0.2, 0.0, A]]), np.array([A]), 0.0, ForceParams(forces[0].params, P))
    full = f[0] + w * np.array([math.sin(P.theta), 0.0, -math.cos(P.theta)])
    np.testing.assert_allclose(full, w * np.array([math.sin(math.radians(theta2)), 0.0, -math.cos(math.radians(theta2))]), rtol=1e-12)


# ----------------------------------------------------------------------------- through the engine


def test_a_sphere_comes_to_rest_against_the_cylinder_and_the_rkc_sees_its_stiffness(single_thread):
    """Straight upstream of the axis, gravity presses one sphere (kernel none) into the cylinder: it stops
    at the overlap w sin(theta) / k_n, and the RKC's spectral estimate is the spring's rate k_n / (6 pi mu a)."""
    config = Configuration(np.array([[-4.0, 0.0]]), np.array([1.0]), "xy")  # touching the cylinder R = 3 a_p at 0
    sim = Simulation(config, P, Method(kernel="none"), [Force(cylinder, {"centre_mm": [0.0, 0.0], "radius_mm": 15.0})])
    sim.run(400.0, 40.0)  # ~20 relaxation times 6 pi
    overlap = 4.0 - (-sim.positions[0, 0])
    assert overlap == pytest.approx(P.gamma * 4 / 3 * math.pi * math.sin(P.theta), rel=1e-6)
    assert sim.positions[0, 1] == 0.0
    assert sim.integrator.lambda_hat == pytest.approx(1 / (6 * math.pi), rel=1e-3)


@pytest.mark.parametrize("s", [2, 3, 7, 40])
def test_each_rkc_stage_is_evaluated_at_its_own_time(s):
    """On y' = f constant the stage recurrence gives Y_j = y_0 + c_j h f: c from the recurrence equals
    the closed form w1 T_j'(w0) / T_j(w0), with c_s = 1."""
    mu, nu, mut = rkc_coefficients(s, 0.5)
    c = [0.0, mut[1]]
    for j in range(2, s + 1):
        c.append(mu[j] * c[j - 1] + nu[j] * c[j - 2] + mut[j])
    np.testing.assert_allclose(stage_times(s, 0.5), c, rtol=1e-10, atol=1e-14)
    assert stage_times(s, 0.5)[-1] == pytest.approx(1.0, rel=1e-12)


class Clock:
    """A :class:`~powdercloud.integrators.dynamics.Dynamics` whose velocity is the time: dr/dt = t."""

    shape, contact_range, max_weight = (3, 2), 1.0, 0.0

    def velocities(self, positions, pairs, time=0.0):
        return np.full(positions.shape, time), np.zeros(positions.shape), 0.0

    def max_overlap(self, positions, pairs):
        return 0.0

    def in_contact(self, positions, pairs, time=0.0):
        return np.zeros(len(positions), dtype=bool)

    def slope_gaps(self, positions):
        return None

    def stiffness_product(self, positions, pairs, u, subset=None, time=0.0):
        return np.zeros_like(u)


def test_the_rkc_evaluates_each_stage_at_its_own_time():
    """On dr/dt = t, from r = 0 at t = 0, one RKC step of s stages gives beta_2 h^2, beta_2 the z^2
    coefficient of its stability polynomial (the system (r, t, 1) is linear and nilpotent); stages all
    evaluated at the step's start would give 0."""
    integ = RKC(Clock(), h0=1.0)
    h = integ._h_for(3)  # the longest step of 3 stages: taken as it is
    integ.h = h
    r = integ.advance(np.zeros((3, 2)), 0.0, h)
    assert integ.n_steps == 1 and integ.n_stages == 3
    z = np.linspace(-1.0, 0.0, 4)
    beta2 = np.polyfit(z, stability_polynomial(z, 3, integ.eta), 3)[1]
    np.testing.assert_allclose(r, beta2 * h**2, rtol=1e-9)


@pytest.mark.parametrize("integrator", ["rkc", "euler"])
def test_a_force_that_grows_in_time_is_felt_at_the_time_of_each_evaluation(integrator, single_thread):
    """F = c t [N] on an isolated sphere (kernel none): each frame's velocity is that of its time, and
    Euler's n steps of h travel v_g T + c h^2 n (n - 1) / 2 / (6 pi mu a) (its left sum), to rounding."""
    rate = 1e-3 / 1e-5  # 1 mN after 10 us
    config = Configuration(np.array([[0.0, 0.0]]), np.array([1.0]), "xy")
    traj = simulate(config, P, 1e-5, 1e-6, Method(kernel="none", integrator=integrator), [Force(ramp, {"rate_N_s": rate})])
    drag = 6 * math.pi * P.mu * A
    v_g = (P.rho_p - P.rho_f) * P.g * 4 / 3 * math.pi * A**3 * math.sin(P.theta) / drag
    t = traj.times
    np.testing.assert_allclose(traj.velocities[:, 0, 0], v_g + rate * t / drag, rtol=1e-12)
    assert traj.forces == ({"function": "test_external:ramp", "params": {"rate_N_s": rate}},)
    if integrator == "euler":
        n = traj.frames[-1].step
        h = t[-1] / n
        np.testing.assert_allclose(traj.positions[-1, 0, 0], v_g * t[-1] + rate * h**2 * n * (n - 1) / 2 / drag, rtol=1e-9)


# ----------------------------------------------------------------------------- runs


OBSTACLE_RUN = {
    "setup": {"name": "circle", "n": 60},
    "run": {"t_end_ms": 0.04, "frame_interval_ms": 0.004},
    "forces": [{"function": "powdercloud.external:cylinder", "params": {"centre_mm": [72.0, 0.0], "radius_mm": 12.0}}],
}


def test_a_run_with_forces_records_them_and_resumes_bit_for_bit(tmp_path, monkeypatch, single_thread):
    reference = runs.start(OBSTACLE_RUN, tmp_path / "reference")
    manifest = reference.manifest
    record = manifest.resolved.forces[0]
    assert record.function == "powdercloud.external:cylinder" and record.params["radius_mm"] == 12.0
    assert record.source_sha256 and len(record.source_sha256) == 64
    assert load_config(tmp_path / "reference" / rf.CONFIG).forces == RunConfig.model_validate(OBSTACLE_RUN).forces
    assert reference.trajectory().forces == tuple(OBSTACLE_RUN["forces"])
    assert 'forces     powdercloud.external:cylinder {"centre_mm": [72.0, 0.0], "radius_mm": 12.0}' in reference.describe()
    disk_full_at_frame(monkeypatch, 6)
    with pytest.raises(runs.RunError, match="no space left"):
        runs.start(OBSTACLE_RUN, tmp_path / "resumed", checkpoint_every=0)
    monkeypatch.undo()
    runs.resume(tmp_path / "resumed")
    assert chunks(tmp_path / "resumed" / rf.TRAJECTORY) == chunks(tmp_path / "reference" / rf.TRAJECTORY)
    # the obstacle acted: a particle overlapped it at some frame
    traj = reference.trajectory()
    rho = np.linalg.norm(traj.positions - [72e-3, 0.0], axis=2)
    assert np.any(rho < 12e-3 + traj.radii)


def test_the_example_configs_round_trip_through_toml(tmp_path):
    for name in ("obstacle", "runout"):
        config = load_config(EXAMPLES / f"{name}.toml")
        assert config.forces and config.forces[0].function.startswith("powdercloud.external:")
        (tmp_path / f"{name}.toml").write_text(dump_config(config))
        assert load_config(tmp_path / f"{name}.toml") == config
        assert f"forces     {config.forces[0].function}" in runs.plan(config).settings_text("x")


@pytest.mark.parametrize(
    "function, params, words",
    [
        ("nosuchmodule:force", {}, "cannot import module 'nosuchmodule' (ModuleNotFoundError"),
        ("powdercloud.external:nothing", {}, "module 'powdercloud.external' defines no function 'nothing'"),
        ("powdercloud.external.cylinder", {}, "give the force as module:function"),
        ("test_external:wrong_shape", {}, "returned an array of shape (60, 2); a force returns newtons of shape (N, 3) = (60, 3)"),
        ("powdercloud.external:cylinder", {"centre_mm": [72.0, 0.0]}, "params.radius_mm is missing: give the cylinder's radius in mm"),
        ("powdercloud.external:slope_change", {"x0_mm": 1.0, "theta2_deg": 95}, "theta2_deg = 95.0: give the slope angle"),
    ],
)
def test_a_bad_force_is_refused_before_the_run_on_one_line_that_says_what_to_do(function, params, words):
    spec = {**OBSTACLE_RUN, "forces": [{"function": function, "params": params}]}
    with pytest.raises(ConfigError) as err:
        runs.plan(spec, allow_code=("nosuchmodule", "test_external", "powdercloud.external"))
    assert words in str(err.value) and "\n" not in str(err.value)


def test_a_force_from_python_is_named_by_its_import_path():
    assert RunConfig.model_validate({"forces": [{"function": cylinder}]}).forces[0].function == "powdercloud.external:cylinder"
    with pytest.raises(ConfigError, match="cannot be found again by its import path"):
        runs.plan({"forces": [{"function": lambda r, a, t, p: 0 * r}]})


def test_the_batched_executor_refuses_forces():
    base = {"run": {"integrator": "euler", "backend": "jax"}, "forces": OBSTACLE_RUN["forces"]}
    with pytest.raises(EnsembleSpecError, match="computes gravity and contacts only, but case 'circle-5mm' has external forces"):
        EnsembleSpec(base=base, sweeps=({},), executor="batched")
    EnsembleSpec(base=base, sweeps=({},))  # the same runs on dask
