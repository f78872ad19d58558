"""Dynamics: the paper's no-drag control, and the time step (stability, convergence, failure).

Units (paper §4.4): lengths in a_p, times in mu a_p / k_n, velocities in k_n / mu.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from lattices import pressed_cluster

from powdercloud import setups
from powdercloud.forces import contact_forces
from powdercloud.integrators import ExplicitEuler, SimulationError
from powdercloud.integrators.stability import max_rate
from powdercloud.method import Method
from powdercloud.mobility import mobility_matrix
from powdercloud.neighbors import pairs_within
from powdercloud.params import PhysicalParams
from powdercloud.simulation import Simulation, simulate
from powdercloud.state import Configuration
from powdercloud.validation.references import disk_speedup

default_dt = ExplicitEuler.default_dt

pytestmark = pytest.mark.usefixtures("single_thread")


def gyration(positions: np.ndarray) -> tuple[float, float]:
    """Radius of gyration and aspect ratio sqrt(lambda_max / lambda_min) of the gyration tensor."""
    d = positions - positions.mean(axis=0)
    ev = np.linalg.eigvalsh(d.T @ d / len(d))
    return math.sqrt(ev.sum()), math.sqrt(ev[-1] / ev[0])


def run(config: Configuration, params: PhysicalParams, t_end: float, dt: float | None = None, kernel: str = "paper"):
    sim = Simulation(config, params, Method(kernel=kernel, integrator="euler", dt_s=None if dt is None else dt * params.time_unit))
    frames = []
    sim.run(t_end, t_end, writers=[frames.append])
    return frames, sim


# --------------------------------------------------------------------------------------------------
# The no-drag control (paper §3: "without drag the initial pattern does not change")
# --------------------------------------------------------------------------------------------------


def test_no_drag_keeps_pattern_drag_deforms_it():
    """A circle of N = 200 (a_p = 5 mm, paper area fraction): with kernel "none" every particle just
    slides at its own Stokes speed (2/9) gamma sin(theta) a_i^2, so the pattern keeps its radius of
    gyration and aspect ratio (to a few per cent: the +-10 % spread of a_i^2 only makes neighbours
    brush); with the paper's drag the cloud sediments collectively and deforms.

    Duration: the cloud's speed-up is S = 1 + 6(N-1)/(pi R) - (19/4) N/R^2 ~ 17 (continuum result,
    test_mobility.test_cloud_sedimentation_continuum) and the speed differs across the cloud by
    O(S v_s) (the mean 1/r is larger at the centre than at the rim), so the shape changes on the time
    the cloud takes to travel a few radii.  We run until it has travelled ~4 R at S v_s
    (~7000 default steps), where the drag run's aspect ratio has roughly doubled.
    """
    params = PhysicalParams(a_p=5e-3)
    config = setups.circle(200, params=params, seed=3)
    n, radius = config.n, config.info["R"]
    v_s = params.v_s_dimensionless
    speedup = disk_speedup(n, radius)
    t_end = default_dt("xy") * round(4 * radius / (speedup * v_s) / default_dt("xy"))
    rg0, ar0 = gyration(config.positions)

    frames, _ = run(config, params, t_end, kernel="none")
    rg, ar = gyration(frames[-1].positions)
    assert abs(rg / rg0 - 1) < 0.03, (rg0, rg)
    assert abs(ar / ar0 - 1) < 0.03, (ar0, ar)
    # free Stokes sliding: mean displacement (2/9) gamma sin(theta) <a^2> t (contacts are rare)
    drift = (frames[-1].positions - frames[0].positions).mean(axis=0)
    assert drift[0] == pytest.approx(v_s * np.mean(config.radii**2) * t_end, rel=0.01)
    assert abs(drift[1]) < 1e-3 * drift[0]

    frames, _ = run(config, params, t_end, kernel="paper")
    # the initial collective speed is the continuum one (to the few-per-cent polydispersity effects)
    assert frames[0].velocities[:, 0].mean() / v_s == pytest.approx(speedup, rel=0.05)
    rg, ar = gyration(frames[-1].positions)
    assert rg / rg0 > 1.2, (rg0, rg)
    assert ar / ar0 > 1.5, (ar0, ar)
    travelled = (frames[-1].positions - frames[0].positions)[:, 0].mean()
    assert travelled > 0.5 * speedup * v_s * t_end  # still faster than 8 single particles


# --------------------------------------------------------------------------------------------------
# The time step
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("plane", ["xy", "xz"])
@pytest.mark.parametrize("a_p", [1e-3, 2.5e-3, 5e-3])
def test_default_dt_is_stable_and_converged(plane, a_p):
    """For the three radii of the paper (gamma = 1.8e-5 ... 4.6e-4) the default step reproduces the
    runs at dt/2 and dt/4 from a pressed cluster (initial overlaps ~0.1 a_p relax, then the cluster
    slides; in x-z it is also pushed onto the slope).

    Norm: the largest difference of any particle's position between the runs at dt and dt/2, relative
    to the largest displacement of the run (run length: until gravity alone, sped up ~15x, has moved
    the cluster ~1/2 a_p, so contact relaxation and sliding both matter; gamma sets that time).
    Explicit Euler's error is O(dt), so the difference must be small (< 1 %) and shrink by ~2 when dt
    is halved again, which it does only once the step resolves the dynamics.  Also the default step is
    well inside the linear stability limit 2/lambda_max(M K) at the start and the end.
    """
    params = PhysicalParams(a_p=a_p)
    config = pressed_cluster(plane, 120, seed=3)
    dt = default_dt(plane)
    t_end = dt * round(0.5 / (15 * params.v_s_dimensionless) / dt)
    final = {}
    for k in (1, 2, 4):
        frames, sim = run(config, params, t_end, dt=dt / k)
        final[k] = frames[-1]
        assert sim.step == k * round(t_end / dt)
    assert final[1].time == final[4].time == pytest.approx(t_end)
    displacement = np.abs(final[4].positions - config.positions).max()
    e12 = np.abs(final[1].positions - final[2].positions).max() / displacement
    e24 = np.abs(final[2].positions - final[4].positions).max() / displacement
    assert displacement > 0.3
    assert e12 < 1e-2, (e12, e24)
    assert 1.4 < e12 / e24 < 4.0, (e12, e24)
    assert final[1].max_overlap < 0.05  # the pressed overlaps relaxed, contacts remain physical
    assert final[1].max_overlap == pytest.approx(final[4].max_overlap, rel=0.2, abs=1e-4)
    for positions in (config.positions, final[1].positions):
        lam = max_rate(sim.model, positions, pairs_within(positions, 3.0))
        assert dt < 0.6 * 2 / lam, (dt, 2 / lam)


def test_stability_limit_is_two_over_lambda_max():
    """Near a state pressed onto the slope by gravity (x-z, a_p = 5 mm), lambda_max(M K) from the power
    iteration equals the largest eigenvalue of the dense product of mobility_matrix and a Hessian K
    from finite differences of the contact forces; and Euler indeed damps a small perturbation for
    dt = 0.8 * 2/lambda and amplifies it for dt = 1.2 * 2/lambda (by |1 - lambda dt| = 1.4 per step)."""
    params = PhysicalParams(a_p=5e-3)
    config = pressed_cluster("xz", 30, seed=3)
    frames, sim = run(config, params, 2000.0, dt=0.5)  # settle onto the slope
    state = frames[-1].positions
    assert frames[-1].max_overlap > 1e-3  # pressed by gravity, contacts persist
    n = len(state)
    pairs = pairs_within(state, 3.0)
    radii = config.radii

    def force(x):
        return contact_forces(x.reshape(n, 2), radii, pairs, True)[0].ravel()

    h = 1e-7
    x0 = state.ravel()
    hess = np.empty((2 * n, 2 * n))
    for b in range(2 * n):
        e = np.zeros(2 * n)
        e[b] = h
        hess[:, b] = -(force(x0 + e) - force(x0 - e)) / (2 * h)
    mob = mobility_matrix(state, radii, "paper").reshape(2 * n, 2 * n)
    dense = float(np.linalg.eigvals(mob @ hess).real.max())
    lam = max_rate(sim.model, state, pairs)
    assert lam == pytest.approx(dense, rel=1e-4)
    assert default_dt("xz") < 2 / lam

    rng = np.random.default_rng(0)
    kick = 1e-8 * rng.normal(size=state.shape)
    growth = {}
    for factor in (0.8, 1.2):
        stepper = ExplicitEuler(sim.model, factor * 2 / lam)
        a, b = state.copy(), state + kick
        for _ in range(40):
            a, b = stepper.advance(a, 0.0, stepper.dt), stepper.advance(b, 0.0, stepper.dt)
        growth[factor] = np.abs(a - b).max() / np.abs(kick).max()
    assert growth[0.8] < 3.0, growth
    assert growth[1.2] > 1e2, growth


@pytest.mark.parametrize(
    "make, dt",
    [
        (lambda p: setups.circle(200, params=p, seed=1), 100 * default_dt("xy")),
        (lambda p: setups.triangle(200, params=p, seed=1), 100 * default_dt("xz")),
        (lambda p: pressed_cluster("xz", 30, seed=3), 100 * default_dt("xz")),
    ],
    ids=["circle-xy", "triangle-xz", "block-xz"],
)
def test_far_too_large_dt_raises(make, dt):
    """A step 100x the default (~50x the stability limit) drives particles into each other; the run
    stops with a SimulationError whose message says to lower the time step.

    (Only overlaps > MAX_OVERLAP and non-finite values are detected: a step a few times beyond the
    limit makes contacts chatter with small overlaps and is not reported, and a single huge step that
    throws a pressed cluster apart is not either.)"""
    params = PhysicalParams(a_p=5e-3)
    sim = Simulation(make(params), params, Method(integrator="euler", dt_s=dt * params.time_unit))
    with pytest.raises(SimulationError, match=r"time step.*lower|lower the time step"):
        sim.run(200 * dt, 10 * dt)


# --------------------------------------------------------------------------------------------------
# Frame schedule: the reported time must be the integrated time
# --------------------------------------------------------------------------------------------------


def lone_particle(params: PhysicalParams) -> tuple[Configuration, float]:
    """One sphere (kernel "none", no contacts): x(t) = x0 + (2/9) gamma sin(theta) t exactly."""
    return Configuration(np.array([[0.0, 0.0]]), np.array([1.0]), "xy"), params.v_s_dimensionless


@pytest.mark.parametrize("integrator", ["euler", "rkc"])
def test_frames_sit_at_their_times(integrator):
    """For a lone sphere every frame's position is x0 + v_s t at the frame's own time, including a
    run continued to a later end with the same frame interval."""
    params = PhysicalParams(a_p=5e-3)
    config, v = lone_particle(params)
    sim = Simulation(config, params, Method(kernel="none", integrator=integrator, dt_s=7.0 * params.time_unit))
    frames = []
    sim.run(90.0, 30.0, writers=[frames.append])
    sim.run(150.0, 30.0, writers=[frames.append])
    assert [f.time for f in frames] == [0.0, 30.0, 60.0, 90.0, 120.0, 150.0]
    for f in frames:
        assert f.positions[0, 0] == pytest.approx(v * f.time, rel=1e-12, abs=1e-15)
        assert f.velocities[0, 0] == pytest.approx(v, rel=1e-12)


@pytest.mark.parametrize("integrator", ["euler", "rkc"])
def test_continued_run_off_the_frame_grid_is_refused_and_on_it_is_exact(integrator):
    """A run continued with an interval whose grid does not contain the current time would label
    frames with times it did not integrate; it must be refused, and a continuation on the grid must
    keep positions and times consistent."""
    params = PhysicalParams(a_p=5e-3)
    config, v = lone_particle(params)
    sim = Simulation(config, params, Method(kernel="none", integrator=integrator, dt_s=7.0 * params.time_unit))
    frames = []
    sim.run(30.0, 30.0, writers=[frames.append])
    with pytest.raises(ValueError, match="frame grid"):
        sim.run(100.0, 50.0, writers=[frames.append])
    sim.run(100.0, 15.0, writers=[frames.append])
    assert frames[-1].time == pytest.approx(90.0)
    for f in frames:
        assert f.positions[0, 0] == pytest.approx(v * f.time, rel=1e-12)


def test_simulate_stops_at_t_end():
    params = PhysicalParams(a_p=5e-3)
    config, _ = lone_particle(params)
    unit = params.time_unit
    traj = simulate(config, params, t_end=100 * unit, frame_interval=30 * unit, method=Method(kernel="none"))
    assert traj.times[-1] <= 100 * unit * (1 + 1e-12)


def test_a_run_restored_at_its_first_frame_does_not_write_that_frame_again():
    """A checkpoint taken at t = 0 (checkpoint_every = 0 writes one there) continues with frame 1: the
    frame at t = 0 is in the files already."""
    params = PhysicalParams(a_p=5e-3)
    config, _ = lone_particle(params)
    first = Simulation(config, params, Method(kernel="none", integrator="euler", dt_s=7.0 * params.time_unit))
    frames = []
    first.run(0.0, 30.0, writers=[frames.append])
    state = first.state()
    again = Simulation(config, params, Method(kernel="none", integrator="euler", dt_s=7.0 * params.time_unit))
    again.restore(state)
    again.run(90.0, 30.0, writers=[frames.append])
    assert [f.time for f in frames] == [0.0, 30.0, 60.0, 90.0]
