"""3D clouds above the slope: the set-ups, a cloud's collective settling against the continuum
result, the 3D analysis (heads, lobes and clefts, slice angles), and runs from the command line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from powdercloud import setups
from powdercloud.analysis import clouds
from powdercloud.mobility import mobility_product


@pytest.mark.parametrize("name", ["cap", "box", "prism"])
def test_3d_setups_rest_on_the_slope_without_overlaps(name):
    config = setups.make_setup(name, n=600, seed=2)
    assert config.plane == "xyz" and config.positions.shape == (600, 3) and config.wall
    assert np.all(config.positions[:, 2] >= config.radii - 1e-12)
    setups.check_configuration(config)
    phi = 4 / 3 * math.pi * np.sum(config.radii**3) / config.info["volume"]
    assert phi == pytest.approx(setups.clouds.VOLUME_FRACTION, rel=0.15)
    again = setups.make_setup(name, n=600, seed=2)
    np.testing.assert_array_equal(config.positions, again.positions)  # reproducible


@pytest.mark.parametrize("kernel", ["paper", "rpy"])
def test_a_spherical_cloud_settles_as_a_drop(kernel):
    """N point-like spheres spread uniformly through a ball of radius R, each pulled by f, settle on
    average at the speed of a Hadamard–Rybczynski drop of the suspending fluid's viscosity that
    carries the total force: U = N f / (5 π μ R) (viscosity ratio 1: F = 2π μ U R (2 + 3λ)/(1 + λ)),
    plus each sphere's own f / (6 π μ a).  Dilute (volume fraction 0.005) so the continuum holds;
    the finite N leaves a few per cent."""
    rng = np.random.default_rng(7)
    n, big_r = 4000, 0.0
    big_r = (n / 0.005) ** (1 / 3)  # volume fraction n a^3 / R^3 = 0.005 (a = 1)
    pts = rng.normal(size=(3 * n, 3))
    pts = pts / np.linalg.norm(pts, axis=1, keepdims=True) * big_r * rng.uniform(0, 1, (3 * n, 1)) ** (1 / 3)
    pos = pts[:n]
    radii = np.ones(n)
    f = np.zeros((n, 3))
    f[:, 2] = -1.0
    v = mobility_product(pos, radii, f, kernel)
    predicted = n / (5 * math.pi * big_r) + 1 / (6 * math.pi)
    assert -v[:, 2].mean() == pytest.approx(predicted, rel=0.04)
    assert np.abs(v[:, :2].mean(axis=0)).max() < 0.02 * predicted  # straight down


def test_3d_analysis_of_a_packed_front():
    """A dense slab behind a straight front with two fingers ahead: the heads are found at the front,
    the fingers are lobes with a cleft between, and a vertical face gives slice angles near 90°."""
    g = np.arange(0.0, 20.0, 2.0)
    slab = np.array([(x, y, z) for x in -g for y in np.arange(-30.0, 30.0, 2.0) for z in np.arange(1.0, 9.0, 2.0)])
    finger = lambda y0: np.array([(x, y, z) for x in (2.0, 4.0, 6.0) for y in (y0 - 2, y0, y0 + 2) for z in (1.0, 3.0)])  # noqa: E731
    pos = np.vstack([slab, finger(-15.0), finger(15.0)])
    radii = np.ones(len(pos))
    heads = clouds.find_heads_3d(pos, radii)
    assert heads and all(pos[h.members, 0].max() >= 0 for h in heads)
    assert sum(h.n_particles for h in heads) > 0.3 * len(slab)
    lc = clouds.lobes_and_clefts(pos, radii)
    assert len(lc.lobes) == 2 and len(lc.clefts) >= 1
    assert lc.spacing == pytest.approx(30.0, abs=6.0)
    yc, phi = clouds.slice_angles(slab)
    assert np.nanmedian(phi) == pytest.approx(90.0, abs=10.0)


def test_a_3d_run_from_the_command_line(tmp_path):
    from helpers import invoke

    from powdercloud import runs

    out = tmp_path / "box"
    result = invoke("run", "box", "--n", "200", "--t-end-ms", "0.05", "--quiet", "--out", out)
    assert result.exit_code == 0, result.stderr
    run = runs.open_run(out)
    assert run.state == "finished" and run.setup.plane == "xyz"
    traj = run.trajectory()
    assert traj.positions.shape[-1] == 3 and np.all(traj.frames[-1].positions[:, 2] > 0)


def test_3d_snapshots_and_movie(tmp_path):
    from powdercloud.figures.clouds import fig_cloud_snapshots
    from powdercloud.figures.kit import Snapshot
    from powdercloud.figures.movie import render_cloud_movie

    config = setups.cap(300, seed=1)
    snaps = [Snapshot(config.positions + [dx, 0, 0], config.radii, t, head=config.positions[:, 2] < 5) for dx, t in ((0.0, 0.0), (30.0, 1e-3))]
    fig_cloud_snapshots(snaps, tmp_path / "snap", a_p=5e-3)
    assert (tmp_path / "snap.png").stat().st_size > 10_000
    frames = np.stack([config.positions + [dx, 0, 0] for dx in (0.0, 5.0, 10.0)])
    movie = render_cloud_movie([0.0, 1e-4, 2e-4], frames, config.radii, tmp_path / "cloud.gif")
    assert movie.stat().st_size > 10_000
