"""The damped Runge–Kutta–Chebyshev integrator: its polynomial, its stage rule on a real spectrum,
convergence to explicit Euler, stability on piles against the slope, bit-identical continuation,
the damping of perturbations, and the safety net."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from lattices import pressed_cluster

from powdercloud import setups
from powdercloud.forces import contact_hessian_product
from powdercloud.integrators import RKC, SimulationError
from powdercloud.integrators.rkc import beta, damping, rkc_coefficients, stability_polynomial
from powdercloud.method import Method
from powdercloud.mobility import mobility_matrix
from powdercloud.params import PhysicalParams
from powdercloud.simulation import Simulation

pytestmark = pytest.mark.usefixtures("single_thread")

P5 = PhysicalParams(a_p=5e-3)


# ----------------------------------------------------------------------------- the polynomial


@pytest.mark.parametrize("s", [1, 2, 3, 5, 10, 40])
@pytest.mark.parametrize("eta", [0.05, 0.5, 2.0])
def test_stability_polynomial_is_first_order_and_damped_on_its_interval(s, eta):
    """P_s(0) = 1, P_s'(0) = 1, and |P_s| <= b_s = 1/T_s(w0) < 1 on [-beta, -(w0 - 1)/w1]."""
    h = 1e-6
    p0, pp, pm = stability_polynomial(np.array([0.0, h, -h]), s, eta)
    assert p0 == pytest.approx(1.0, abs=1e-12)
    assert (pp - pm) / (2 * h) == pytest.approx(1.0, rel=1e-6)
    b = beta(s, eta)
    mu, nu, _ = rkc_coefficients(s, eta)
    np.testing.assert_allclose(mu[2:] + nu[2:], 1.0, rtol=1e-13)  # consistency of every stage
    w0 = 1 + eta / s**2
    z = np.linspace(-b, -(w0 - 1) * b / (1 + w0), 4001)  # (w0 - 1)/w1 with w1 = (1 + w0)/beta
    assert np.abs(stability_polynomial(z, s, eta)).max() <= damping(s, eta) * (1 + 1e-9) + 1e-12
    assert np.abs(stability_polynomial(np.array([-1.01 * b]), s, eta))[0] > damping(s, eta)  # the interval ends there


def test_one_stage_is_explicit_euler_and_beta_grows_like_s_squared():
    z = np.linspace(-2, 0, 11)
    np.testing.assert_allclose(stability_polynomial(z, 1, 0.5), 1 + z, rtol=1e-14, atol=1e-15)
    assert beta(1, 0.5) == pytest.approx(2.0 / (1 + 0.5 / 3) * (1 + 0.25), rel=0.3)
    for eta, slope in ((0.05, 1.94), (0.5, 1.52), (2.0, 0.96)):
        assert beta(200, eta) / 200**2 == pytest.approx(slope, rel=0.01)
        assert damping(200, eta) == pytest.approx(1 / math.cosh(math.sqrt(2 * eta)), rel=0.01)


# ----------------------------------------------------------------------------- a real spectrum


@pytest.fixture(scope="module")
def developed():
    """A circle of N = 400 (a_p = 5 mm) run for 2 x 10^4 time units with the default integrator."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        sim = Simulation(setups.circle(400, params=P5, seed=2), P5)
        sim.run(20000.0, 10000.0)
    finally:
        numba.set_num_threads(before)
    return sim


def test_the_stage_rule_keeps_the_dense_spectrum_stable(developed):
    """On the eigenvalues of M K of a developed state (dense, paper kernel): the decaying modes a step
    does not resolve (|h lambda| >= 1) are damped, |P_s| <= b_s; the resolved ones follow
    exp(-h lambda) to first order; the few weakly growing modes of the flow itself (Re lambda < 0) are
    not amplified beyond their exact growth; the spectral estimate is within 2 % of the largest
    eigenvalue."""
    sim, integ = developed, developed.integrator
    x, radii = sim.positions, sim.model.radii
    n = len(x)
    pairs = integ.contacts.update(x)
    hess = np.empty((2 * n, 2 * n))
    for c in range(2 * n):
        e = np.zeros((n, 2))
        e.flat[c] = 1.0
        hess[:, c] = contact_hessian_product(x, radii, pairs, False, e).ravel()
    lam = np.linalg.eigvals(mobility_matrix(x, radii, "paper").reshape(2 * n, 2 * n) @ hess)
    assert lam.real.max() > 0.03  # a contact network: stiff modes exist
    assert integ.lambda_hat == pytest.approx(lam.real.max(), rel=0.02)
    for h in (1.0, 10.0, 100.0, 1000.0, 1e4):
        s = integ.stages_for(h)
        z = -h * lam
        p = stability_polynomial(z, s, integ.eta)
        stiff = (np.abs(z) >= 1) & (lam.real > 0)
        if stiff.any():
            assert np.abs(p[stiff]).max() <= damping(s, integ.eta) + 1e-9, (h, s)
        growing = lam.real < 0  # the flow's own weak instabilities: never amplified beyond the exact growth
        assert np.all(np.abs(p[growing]) <= np.abs(np.exp(z[growing])) * (1 + 1e-9) + 1e-12), (h, s)
        resolved = (np.abs(z) < 1) & (np.abs(z) > 0)
        assert np.all(np.abs(p[resolved] - np.exp(z[resolved])) <= np.abs(z[resolved]) ** 2 + 1e-12), h
        if s > 1:
            assert h * integ.safety * integ.lambda_hat <= beta(s, integ.eta)
            assert h * integ.safety * integ.lambda_hat > beta(s - 1, integ.eta) or h * integ.lambda_floor > beta(s - 1, integ.eta)


def test_a_perturbation_is_damped(developed):
    """A developed state kicked at random by 1e-3 a_p (its contacts' overlaps change by as much; they
    are ~5e-3): the contact network relaxes it as the physics does.  After 2000 time units the kicked
    run is as close to explicit Euler's kicked run (the judge, at its stable step) as the unkicked runs
    are to each other, and the kick's stiff part is gone from the overlaps.

    (An adaptive integrator's two runs take different step sequences, so their difference is its own
    truncation error, not the kick grown: the comparison is with Euler from the same starts.)"""
    rng = np.random.default_rng(4)
    kick = 1e-3 * rng.normal(size=developed.positions.shape)
    ends, overlaps = {}, {}
    for name in ("rkc", "euler"):
        for tag, start in (("plain", developed.positions), ("kicked", developed.positions + kick)):
            sim = Simulation(developed.config, P5, Method(integrator=name))
            sim.positions = start.copy()
            frames = []
            sim.run(2000.0, 2000.0, writers=[frames.append])
            ends[name, tag] = sim.positions
            overlaps[name, tag] = frames[-1].max_overlap
    error_plain = np.abs(ends["rkc", "plain"] - ends["euler", "plain"]).max()
    error_kicked = np.abs(ends["rkc", "kicked"] - ends["euler", "kicked"]).max()
    assert error_kicked < 2 * error_plain + 0.1 * np.abs(kick).max(), (error_plain, error_kicked)
    assert overlaps["rkc", "kicked"] == pytest.approx(overlaps["euler", "kicked"], rel=0.3), overlaps


# ----------------------------------------------------------------------------- accuracy


def final_positions(config, params, t_end, **kw):
    sim = Simulation(config, params, Method(**kw))
    sim.run(t_end, t_end)
    return sim.positions, sim.integrator


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_delta_to_zero_converges_to_euler(plane):
    """From a pressed cluster (overlaps ~0.1 a_p relaxing, then sliding; in x-z pushed onto the
    slope), RKC's end state approaches Euler's at a quarter of its stable step as delta shrinks, with
    far fewer evaluations."""
    params = PhysicalParams(a_p=1e-3)
    config = pressed_cluster(plane, 120, seed=3)
    t_end = 0.5 / (15 * params.v_s_dimensionless)
    ref, euler = final_positions(config, params, t_end, integrator="euler", dt_s=(5.0 if plane == "xy" else 2.0) / 4 * params.time_unit)
    displacement = np.abs(ref - config.positions).max()
    assert displacement > 0.3
    errors, costs = [], []
    for delta in (0.04, 0.02, 0.01, 0.005):
        pos, integ = final_positions(config, params, t_end, integrator_options={"delta": delta})
        errors.append(np.abs(pos - ref).max() / displacement)
        costs.append(integ.n_far)
    assert errors[-1] < 0.01, errors
    assert errors[-1] < errors[0] / 3, errors
    assert all(b <= a * 1.2 for a, b in zip(errors, errors[1:])), errors
    assert costs[1] * 3 < euler.n_far / 4, (costs, euler.n_far)  # delta = 0.02 vs Euler at its default step


@pytest.mark.slow
def test_stable_on_a_pile_against_the_slope():
    """A triangle at a_p = 1 mm (the slope's springs stiffen the contacts) settles and flows with
    overlaps as small as Euler's and no runaway step."""
    params = PhysicalParams(a_p=1e-3)
    config = setups.triangle(200, params=params, seed=5)
    t_end = 2e-3 / params.time_unit
    frames = {}
    for name in ("rkc", "euler"):
        sim = Simulation(config, params, Method(integrator=name))
        out = []
        sim.run(t_end, t_end / 10, writers=[out.append])
        frames[name] = out
    overlaps = {k: max(f.max_overlap for f in v[1:]) for k, v in frames.items()}
    assert overlaps["rkc"] < 0.05 and overlaps["rkc"] < 2 * overlaps["euler"] + 1e-3, overlaps
    assert np.all(frames["rkc"][-1].positions[:, 1] >= 0.5)  # nobody went through the slope
    front = {k: v[-1].positions[:, 0].max() - v[0].positions[:, 0].max() for k, v in frames.items()}
    assert front["rkc"] == pytest.approx(front["euler"], rel=0.05), front


# ----------------------------------------------------------------------------- continuation


def test_resume_mid_step_sequence_is_bit_identical():
    """state()/restore() at a frame in the middle of an adaptive step sequence (h, the spectral
    estimate and its vector carried over) continues exactly as the uninterrupted run."""
    params = PhysicalParams(a_p=2.5e-3)
    config = setups.triangle(150, params=params, seed=1)
    interval = 3000.0
    whole = Simulation(config, params)
    frames_whole = []
    whole.run(6 * interval, interval, writers=[frames_whole.append])
    first = Simulation(config, params)
    first.run(3 * interval, interval)
    state = first.state()
    assert state["integrator"]["n_steps"] > 3 and state["integrator"]["h"] != 1.0  # mid-sequence
    second = Simulation(config, params)
    second.restore(state)
    frames_second = []
    second.run(6 * interval, interval, writers=[frames_second.append])
    assert np.array_equal(second.positions, whole.positions)
    assert second.integrator.counters() == whole.integrator.counters()
    assert second.integrator.h == whole.integrator.h and np.array_equal(second.integrator.u, whole.integrator.u)
    assert [f.time for f in frames_second] == [f.time for f in frames_whole[4:]]
    for a, b in zip(frames_second, frames_whole[4:]):
        assert a.time == b.time and np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)


# ----------------------------------------------------------------------------- the safety net


def test_a_runaway_step_is_rejected_and_halved():
    """A first step far too long for a pressed cluster is rejected (overlaps or displacement run away)
    and halved until it passes; the run goes on."""
    config = pressed_cluster("xz", 60, seed=2)
    sim = Simulation(config, P5, Method(integrator_options={"h0": 5000.0}))
    sim.run(6000.0, 6000.0)
    assert sim.integrator.n_rejected >= 3
    assert sim.integrator.max_overlap < 0.1


def test_a_step_that_cannot_recover_stops_with_a_clear_error():
    config = pressed_cluster("xz", 60, seed=2)
    sim = Simulation(config, P5, Method(integrator_options={"h0": 5000.0, "h_min": 1000.0}))
    with pytest.raises(SimulationError, match="RKC step fell to .* lower delta"):
        sim.run(6000.0, 6000.0)


def test_options_are_checked():
    config = pressed_cluster("xy", 20, seed=1)
    with pytest.raises(ValueError, match="delta must be positive"):
        Simulation(config, P5, Method(integrator_options={"delta": 0.0}))
    assert set(RKC.options()) >= {"delta", "eta", "safety", "lambda_floor", "skin"}


class Relaxation:
    """The smallest :class:`~powdercloud.integrators.dynamics.Dynamics`: free particles far apart, each
    pulled to the origin at rate ``lam`` (v = -lam x, so M K = lam I on every particle), no slope.
    It has no radii, mobility or wall: an integrator that reached for them would fail on it."""

    def __init__(self, n: int, dim: int, lam: float) -> None:
        self.shape, self.lam = (n, dim), lam
        self.contact_range, self.max_weight = 1.0, 0.0

    def velocities(self, positions, pairs, time=0.0):
        return -self.lam * positions, -positions, 0.0

    def max_overlap(self, positions, pairs):
        return 0.0

    def in_contact(self, positions, pairs, time=0.0):
        return np.ones(len(positions), dtype=bool)

    def slope_gaps(self, positions):
        return None

    def stiffness_product(self, positions, pairs, u, subset=None, time=0.0):
        w = self.lam * u
        if subset is not None:
            w[np.setdiff1d(np.arange(len(u)), subset)] = 0.0
        return w


def test_the_integrators_need_only_the_protocol():
    """RKC and Euler integrate a Dynamics that is not a Model: RKC's spectral estimate finds the rate,
    both follow exp(-lam t) to first order at a small step, and RKC stays stable at h lam = 20."""
    from powdercloud.integrators import Dynamics, ExplicitEuler

    lam, t = 0.2, 10.0
    toy = Relaxation(12, 2, lam)
    x0 = np.random.default_rng(0).uniform(-100, 100, (12, 2))
    assert isinstance(toy, Dynamics) and isinstance(Simulation(setups.circle(20, params=P5, seed=1), P5).model, Dynamics)
    for integ in (RKC(toy, dt=0.05, h0=0.05), ExplicitEuler(toy, dt=0.05)):
        x = integ.advance(x0, 0.0, t)
        np.testing.assert_allclose(x, math.exp(-lam * t) * x0, rtol=0.02)
    rkc = RKC(toy, dt=100.0)
    x = rkc.advance(x0, 0.0, 2000.0)
    assert rkc.lambda_hat == pytest.approx(lam, rel=1e-12) and rkc.n_power > 0
    assert rkc.h == 100.0 and rkc.stages_for(rkc.h) >= 4 and np.abs(x).max() < 1e-3 * np.abs(x0).max()


def test_a_state_no_run_reaches_is_refused_and_a_state_it_reaches_restores():
    """restore takes back what state gave, and refuses a step, spectral estimate, vector or count that
    no run produces (a forged checkpoint), naming what is wrong; the integrator keeps its own state."""
    toy = Relaxation(12, 2, 0.2)
    rkc = RKC(toy, dt=100.0)
    rkc.advance(np.random.default_rng(0).uniform(-1, 1, (12, 2)), 0.0, 500.0)
    good = rkc.state()
    fresh = RKC(toy, dt=100.0)
    fresh.restore(good)
    assert fresh.h == rkc.h and fresh.lambda_hat == rkc.lambda_hat and np.array_equal(fresh.u, rkc.u)
    for change, words in (
        ({"h": math.nan}, "its step h = nan"),
        ({"h": -1.0}, "its step h = -1.0"),
        ({"lambda_hat": math.inf}, "its spectral estimate inf"),
        ({"u": good["u"][:-1]}, "power-iteration vector (shape (11, 2))"),
        ({"n_steps": -3}, "n_steps = -3"),
    ):
        other = RKC(toy, dt=100.0)
        before = other.h
        with pytest.raises(ValueError, match=re.escape(words)):
            other.restore({**good, **change})
        assert other.h == before


def test_the_stability_intervals_of_every_stage_count_are_those_of_the_scalar_recurrence():
    """RKC tabulates beta(s) for s up to s_max at once; each value must be the scalar recurrence's to the
    bit (a stage count decided at a boundary must not move)."""
    from powdercloud.integrators.rkc import beta, betas

    for eta in (0.05, 0.5, 1.0):
        assert np.array_equal(betas(400, eta), np.array([beta(s, eta) for s in range(1, 401)]))


@pytest.mark.slow
def test_a_step_cut_short_to_land_on_a_frame_is_not_a_failing_flow(tmp_path):
    """The campaign's triangle at 5 mm, replica 7, once failed at its second frame: the step that lands
    on the frame was 0.0094 long, below h_min = 0.01, while the flow's own step was far above it.
    Only the flow's step is held to h_min."""
    from powdercloud import runs

    run = runs.start(
        "triangle", tmp_path / "r07", overrides={"setup.seed": 619022843, "setup.replica": 7, "run.t_end_ms": 0.1, "run.frame_interval_ms": 0.05}
    )
    assert run.state == "finished" and run.status.frames == 3
