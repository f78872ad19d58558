"""Units: the dimensionless engine (paper §4.4, Eqs. 7-11) against the model written out in SI.

* One isolated sphere moves at Eq. (5), v_s = (2/9) g (rho_p - rho_f) sin(theta) a_p^2 / mu.
* A plain explicit-Euler loop written here in SI from Eqs. (1)-(4) (forces in N, mu in Pa s, the
  paper's tensor) reproduces powdercloud.simulation.simulate, which takes and returns SI.
* Two SI parameter sets with the same gamma = g (rho_p - rho_f) a_p^2 / k_n give the same
  dimensionless trajectory: gamma is the model's only parameter.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from lattices import hex_patch

from powdercloud.method import Method
from powdercloud.model import model_velocities
from powdercloud.params import PhysicalParams
from powdercloud.simulation import Simulation, simulate
from powdercloud.state import Configuration

# --------------------------------------------------------------------------------------------------
# Eq. (5)
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("a_p", [1e-3, 2.5e-3, 5e-3, 0.02])
@pytest.mark.parametrize("theta_deg", [10.0, 30.0, 45.0, 80.0])
@pytest.mark.parametrize("kernel", ["paper", "rpy", "none"])
def test_single_particle_speed_is_eq5(a_p, theta_deg, kernel):
    """A lone sphere of radius a_p (1 dimensionless) moves at (2/9) gamma sin(theta) along x, which is
    Eq. (5) divided by the velocity unit k_n / mu; in x-z, high above the slope, it also sinks at
    (2/9) gamma cos(theta)."""
    params = PhysicalParams(a_p=a_p, theta_deg=theta_deg)
    g, drho, mu, theta = 9.81, 20.0 - 1.2, 1.82e-5, math.radians(theta_deg)
    v_s_si = 2.0 / 9.0 * g * drho * math.sin(theta) * a_p**2 / mu  # Eq. (5) [m/s]
    # Stokes drag on the buoyant weight, written from Eq. (1) and (4): V g drho / (6 pi mu a)
    stokes = (4 / 3) * math.pi * a_p**3 * g * drho / (6 * math.pi * mu * a_p)
    assert stokes * math.sin(theta) == pytest.approx(v_s_si, rel=1e-14)
    assert params.v_s == pytest.approx(v_s_si, rel=1e-14)
    gamma = g * drho * a_p**2 / 10.0
    assert params.gamma == pytest.approx(gamma, rel=1e-14)

    v_xy = model_velocities(np.array([[3.0, -2.0]]), np.array([1.0]), params, "xy", Method(kernel=kernel))
    assert v_xy[0, 0] == pytest.approx(2 / 9 * gamma * math.sin(theta), rel=1e-12)
    assert v_xy[0, 0] * params.velocity_unit == pytest.approx(v_s_si, rel=1e-12)
    assert v_xy[0, 0] == pytest.approx(params.v_s / params.velocity_unit, rel=1e-12)
    assert v_xy[0, 0] == pytest.approx(params.v_s_dimensionless, rel=1e-12)
    assert v_xy[0, 1] == 0.0

    v_xz = model_velocities(np.array([[0.0, 50.0]]), np.array([1.0]), params, "xz", Method(kernel=kernel))
    assert v_xz[0, 0] * params.velocity_unit == pytest.approx(v_s_si, rel=1e-12)
    assert v_xz[0, 1] * params.velocity_unit == pytest.approx(-stokes * math.cos(theta), rel=1e-12)


def test_units_of_the_dimensionless_form():
    """Lengths in a_p, speeds in k_n/mu, times in mu a_p/k_n, forces in k_n a_p (paper §4.4);
    and the paper's gamma values for a_p = 1, 2.5, 5 mm (Eq. 11)."""
    p = PhysicalParams(a_p=2.5e-3, mu=2e-5, k_n=8.0)
    assert p.length_unit == 2.5e-3
    assert p.velocity_unit == pytest.approx(8.0 / 2e-5)
    assert p.time_unit == pytest.approx(2e-5 * 2.5e-3 / 8.0)
    assert p.force_unit == pytest.approx(8.0 * 2.5e-3)
    assert p.length_unit / p.time_unit == pytest.approx(p.velocity_unit)
    for a_p, gamma in [(1e-3, 1.84e-5), (2.5e-3, 1.15e-4), (5e-3, 4.61e-4)]:
        assert PhysicalParams(a_p=a_p).gamma == pytest.approx(gamma, rel=3e-3)


# --------------------------------------------------------------------------------------------------
# An explicit-Euler loop in SI from Eqs. (1)-(4)
# --------------------------------------------------------------------------------------------------


def si_velocities(pos, radii, plane, *, g, rho_p, rho_f, mu, k_n, theta):
    """Eq. (4a) in SI: v_i = F_i/(6 pi mu a_i) + sum_j (1/8 pi mu) J(r_i - r_j) . F_j, with
    F = F^g (Eq. 1) + F^r (Eq. 2, and the slope z = 0 in x-z) and J the paper's Eq. (3c).

    pos [m], radii [m]; returns velocities [m/s] and forces [N]."""
    n, dim = pos.shape
    direction = np.array([math.sin(theta), 0.0]) if plane == "xy" else np.array([math.sin(theta), -math.cos(theta)])
    forces = (4.0 / 3.0 * math.pi * radii**3 * g * (rho_p - rho_f))[:, None] * direction[None, :]
    for i in range(n):
        for j in range(i + 1, n):
            rij = pos[j] - pos[i]
            dist = math.sqrt(rij @ rij)
            delta = radii[i] + radii[j] - dist
            if delta > 0:
                f_i = -k_n * delta * rij / dist  # F_i^r = -k_n delta n_ij
                forces[i] += f_i
                forces[j] -= f_i
    if plane == "xz":
        push = np.clip(radii - pos[:, 1], 0.0, None)
        forces[:, 1] += k_n * push
    v = forces / (6 * math.pi * mu * radii[:, None])
    eye = np.eye(dim)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            r = pos[i] - pos[j]
            rn = math.sqrt(r @ r)
            rr = np.outer(r, r) / rn**2
            big_j = (eye + rr + 2.0 / 3.0 * (radii[j] / rn) ** 2 * (eye - 3.0 * rr)) / rn
            v[i] += big_j @ forces[j] / (8 * math.pi * mu)
    return v, forces


def si_euler(pos, radii, plane, dt, steps, frame_every, **phys):
    frames = [pos.copy()]
    vels = [si_velocities(pos, radii, plane, **phys)[0]]
    for s in range(1, steps + 1):
        pos = pos + dt * si_velocities(pos, radii, plane, **phys)[0]
        if s % frame_every == 0:
            frames.append(pos.copy())
            vels.append(si_velocities(pos, radii, plane, **phys)[0])
    return np.array(frames), np.array(vels)


def contact_cluster(plane: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Dimensionless starting state with contacts: a lattice patch at spacing 1.9 (overlaps ~0.1 a_p),
    radii in 1 +- 0.05; in x-z a block whose bottom row presses 0.05 a_p into the slope."""
    if plane == "xy":
        pos = hex_patch(31, 1.9) + rng.uniform(-0.03, 0.03, (31, 2))
    else:
        rows, cols = 4, 7
        pos = np.array([[1.9 * c + 0.95 * (r % 2), 0.95 + 1.9 * math.sqrt(3) / 2 * r] for r in range(rows) for c in range(cols)])
        pos[:, 0] += rng.uniform(-0.03, 0.03, len(pos))
    radii = rng.uniform(0.95, 1.05, len(pos))
    return pos, radii


@pytest.mark.slow
@pytest.mark.parametrize("plane, steps_per_frame", [("xy", 40), ("xz", 40), ("xy", 37.5)])
def test_simulate_matches_si_euler(plane, steps_per_frame):
    """simulate (SI in, SI out) equals an explicit-Euler loop written in SI from Eqs. (1)-(4), frame by
    frame, to 1e-9 of the displacement; run long enough for the contacts to relax and the cluster to
    move, with parameters far from the defaults so a misplaced unit would show.  When dt does not
    divide the frame interval, the step is shortened to interval / ceil(interval / dt)."""
    rng = np.random.default_rng(7 if plane == "xy" else 8)
    params = PhysicalParams(a_p=3e-3, rho_p=35.0, rho_f=1.0, mu=2.5e-5, k_n=4.0, g=9.7, theta_deg=33.0)
    pos, radii = contact_cluster(plane, rng)
    config = Configuration(pos, radii, plane)
    dt_asked = (2.0 if plane == "xy" else 1.0) * params.time_unit  # [s]
    interval = steps_per_frame * dt_asked
    frame_every = math.ceil(steps_per_frame)
    dt = interval / frame_every  # the step simulate takes [s]
    steps = 6 * frame_every
    traj = simulate(
        config,
        params,
        t_end=6 * interval,
        frame_interval=interval,
        method=Method(kernel="paper", integrator="euler", dt_s=dt_asked, backend_options={"precision": "double"}),
    )

    phys = dict(g=params.g, rho_p=params.rho_p, rho_f=params.rho_f, mu=params.mu, k_n=params.k_n, theta=params.theta)
    ref_pos, ref_vel = si_euler(pos * params.a_p, radii * params.a_p, plane, dt, steps, frame_every, **phys)

    assert traj.positions.shape == ref_pos.shape
    np.testing.assert_allclose(traj.times, np.arange(len(ref_pos)) * frame_every * dt, rtol=1e-12)
    np.testing.assert_allclose(traj.radii, radii * params.a_p, rtol=1e-15)
    displacement = np.abs(ref_pos[-1] - ref_pos[0]).max()
    assert displacement > 0.05 * params.a_p  # the run did something
    assert np.abs(traj.positions - ref_pos).max() <= 1e-9 * displacement
    assert np.abs(traj.velocities - ref_vel).max() <= 1e-9 * np.abs(ref_vel).max()
    # the contacts were active: the initial overlaps (~0.1 a_p) relaxed
    assert traj.frames[0].max_overlap > 0.05
    assert traj.frames[-1].max_overlap < 0.5 * traj.frames[0].max_overlap


@pytest.mark.parametrize("scale", [2.0, 3.0])
def test_equal_gamma_gives_equal_dimensionless_runs(scale):
    """Scaling a_p by s and k_n by s^2 keeps gamma (and changing mu only rescales time), so the
    dimensionless trajectories coincide — bit for bit when s is a power of two (gamma is then the
    same float), to rounding otherwise — while the SI trajectories scale by s in length."""
    rng = np.random.default_rng(11)
    pos, radii = contact_cluster("xy", rng)
    config = Configuration(pos, radii, "xy")
    pa = PhysicalParams(a_p=5e-3, k_n=10.0, mu=1.82e-5)
    pb = PhysicalParams(a_p=5e-3 * scale, k_n=10.0 * scale**2, mu=7.0e-5)
    assert pa.gamma == pytest.approx(pb.gamma, rel=1e-15)
    runs = []
    for p in (pa, pb):
        sim = Simulation(config, p, Method(integrator="euler", dt_s=3.0 * p.time_unit))
        frames = []
        sim.run(300.0, 60.0, writers=[frames.append])
        runs.append(frames)
    a = np.stack([f.positions for f in runs[0]])
    b = np.stack([f.positions for f in runs[1]])
    assert np.abs(a[-1] - a[0]).max() > 0.05
    if scale == 2.0:
        assert pa.gamma == pb.gamma
        assert np.array_equal(a, b)
    else:
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())
    # in SI: lengths scale by s, times by (mu_b s / s^2) / mu_a
    ta = pa.time_unit * np.array([f.time for f in runs[0]])
    tb = pb.time_unit * np.array([f.time for f in runs[1]])
    np.testing.assert_allclose(tb[1:] / ta[1:], (7.0e-5 / 1.82e-5) / scale, rtol=1e-12)
    np.testing.assert_allclose(b * pb.a_p, a * pa.a_p * scale, rtol=0, atol=1e-12 * np.abs(a).max() * pb.a_p)


def test_the_regime_numbers_and_the_largest_stokesian_radius():
    """Re_p, St and Ma by their definitions; at the largest Stokesian radius the larger of Re_p and St
    is the limit; the paper's polystyrene in air is Stokesian only below about 16 micrometres, and
    its 5 mm beads at 60 v_s are far outside (docs/model.md, 'Where the dimensionless problem holds')."""
    import math

    from powdercloud.params import PhysicalParams
    from powdercloud.regime import SOUND_SPEED_AIR, largest_stokesian_radius, regime, response_time

    p = PhysicalParams(a_p=5e-3)
    r = regime(p, -2.0)
    assert r.reynolds == pytest.approx(2 * 5e-3 * p.rho_f * 2.0 / p.mu) and r.mach == pytest.approx(2.0 / SOUND_SPEED_AIR)
    assert r.stokes == pytest.approx(response_time(p) * 2.0 / 5e-3) and response_time(p) == pytest.approx(2 * 20 * 25e-6 / (9 * p.mu))
    assert not regime(p, 60 * p.v_s).stokesian
    for rho_p, rho_f, mu in ((20.0, 1.2, 1.82e-5), (2500.0, 1260.0, 1.41), (7800.0, 975.0, 10.0)):
        a = largest_stokesian_radius(rho_p, rho_f, mu)
        q = PhysicalParams(a_p=a, rho_p=rho_p, rho_f=rho_f, mu=mu)
        at = regime(q, 60 * q.v_s)
        assert max(at.reynolds, at.stokes) == pytest.approx(0.1, rel=1e-9)
    assert largest_stokesian_radius(20.0, 1.2, 1.82e-5) == pytest.approx(16.2e-6, rel=0.01)
    assert math.isclose(largest_stokesian_radius(2500.0, 1260.0, 1.41) * 1e3, 0.883, rel_tol=0.01)
