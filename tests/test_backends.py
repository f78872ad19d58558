"""The fast back ends against the direct float64 sum: the FMM within its requested tolerance, JAX to
rounding, mixed precision within its documented bound; and the batched JAX engine against the CPU
engine's explicit Euler."""

from __future__ import annotations

import numpy as np
import pytest

from powdercloud import setups
from powdercloud.method import Method
from powdercloud.mobility import make_mobility
from powdercloud.params import PhysicalParams
from powdercloud.simulation import simulate


def cloud(dim: int, n: int, seed: int):
    """Random polydisperse particles (a monolayer disk or a 3D ball), a few pairs overlapping."""
    rng = np.random.default_rng(seed)
    size = (n / 0.3) ** (1 / dim) * (1.0 if dim == 3 else 1.2)
    pos = rng.uniform(-size, size, (n, dim))
    for k in range(0, 10, 2):  # overlapping pairs (the RPY overlap branch)
        pos[k + 1] = pos[k] + rng.uniform(0.3, 1.9) * np.r_[1.0, np.zeros(dim - 1)]
    return pos, rng.uniform(0.95, 1.05, n), rng.normal(size=(n, dim))


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", ["paper", "rpy"])
@pytest.mark.parametrize("tolerance", [1e-3, 1e-6, 1e-9])
def test_fmm_is_within_its_tolerance(dim, kernel, tolerance):
    pos, radii, f = cloud(dim, 1500, seed=dim)
    ref = make_mobility(radii, dim, kernel, "numba", precision="double").apply(pos, f)
    v = make_mobility(radii, dim, kernel, "fmm", tolerance=tolerance).apply(pos, f)
    assert np.linalg.norm(v - ref) / np.linalg.norm(ref) < tolerance


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", ["paper", "rpy", "none"])
@pytest.mark.parametrize("tile", [None, 37])
def test_jax_equals_the_direct_sum(dim, kernel, tile):
    pos, radii, f = cloud(dim, 400, seed=5 + dim)
    ref = make_mobility(radii, dim, kernel, "numba", precision="double").apply(pos, f)
    v = make_mobility(radii, dim, kernel, "jax", tile=tile).apply(pos, f)
    assert np.abs(v - ref).max() <= 1e-10 * np.abs(ref).max()


MIXED_BOUND = 1e-6
"""Documented bound of the mixed-precision sum: largest velocity error over the largest velocity."""


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", ["paper", "rpy"])
def test_mixed_precision_is_within_its_bound(dim, kernel):
    for n, seed in ((300, 1), (3000, 2)):
        pos, radii, f = cloud(dim, n, seed)
        pos = pos + 1e3 * np.r_[1.0, np.zeros(dim - 1)]  # far from the origin, as a run's tail is
        ref = make_mobility(radii, dim, kernel, "numba", precision="double").apply(pos, f)
        mixed = make_mobility(radii, dim, kernel, "numba", precision="mixed")
        v = mixed.apply(pos, f)
        err = np.abs(v - ref).max() / np.abs(ref).max()
        assert 0 < err < MIXED_BOUND, err
        np.testing.assert_array_equal(v, mixed.apply(pos, f))  # reproducible


def test_the_fmm_and_jax_back_ends_run_end_to_end(tmp_path):
    from powdercloud import runs

    overrides = {"setup.n": 60, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.01, "run.integrator": "euler"}
    ref = runs.start("circle", tmp_path / "numba", overrides={**overrides, "run.backend_options": {"precision": "double"}}).trajectory()
    for backend, options in (("fmm", {"tolerance": 1e-9}), ("jax", {})):
        run = runs.start("circle", tmp_path / backend, overrides={**overrides, "run.backend": backend, "run.backend_options": options})
        assert run.resolved.backend == backend
        np.testing.assert_allclose(run.trajectory().positions, ref.positions, rtol=0, atol=1e-9)


def test_batched_jax_replicas_equal_the_cpu_engine():
    from powdercloud.batched import simulate_batched

    p = PhysicalParams(a_p=5e-3)
    for name in ("circle", "triangle"):
        configs = [setups.make_setup(name, n=150, params=p, seed=3, replica=k) for k in range(3)]
        t_end, interval = 200 * p.time_unit, 50 * p.time_unit
        batched = simulate_batched(configs, p, t_end, interval)
        for config, traj in zip(configs, batched):
            ref = simulate(config, p, t_end, interval, Method(integrator="euler", backend_options={"precision": "double"}))
            assert [f.time for f in traj.frames] == [f.time for f in ref.frames]
            for a, b in zip(traj.frames, ref.frames):
                assert np.abs(a.positions - b.positions).max() < 1e-10
                assert np.abs(a.velocities - b.velocities).max() < 1e-10 * np.abs(b.velocities).max()
                assert a.max_overlap == pytest.approx(b.max_overlap, rel=1e-9, abs=1e-15)


def test_auto_chooses_by_size():
    radii = np.ones(300)
    assert make_mobility(radii, 2, "paper", "auto").describe()["chosen"] == "numba"
    op = make_mobility(radii, 2, "paper", "auto", tolerance=1e-8, crossover=200)
    assert op.describe()["chosen"] == "fmm" and op.subset(np.arange(50)).describe()["chosen"] == "numba"
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="crossover must be a whole number"):
            make_mobility(radii, 2, "paper", "auto", crossover=bad)
    pos, _, f = cloud(2, 300, seed=9)
    ref = make_mobility(radii, 2, "paper", "numba", precision="double").apply(pos, f)
    assert np.linalg.norm(op.apply(pos, f) - ref) / np.linalg.norm(ref) < 1e-8
