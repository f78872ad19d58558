"""Forces (paper Eqs. 1-2, 10-11) and the neighbour search the contacts rely on.

Units (paper §4.4): lengths in a_p, forces in k_n a_p (unit spring), gravity gamma V_i (sin, 0, -cos).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from powdercloud.forces import contact_forces, contact_hessian_product, gravity_direction, gravity_forces, in_contact
from powdercloud.neighbors import VerletList, pairs_within

seeds = st.integers(0, 2**32 - 1)


def all_pairs(n: int) -> np.ndarray:
    i, j = np.triu_indices(n, 1)
    return np.stack([i, j], axis=1).astype(np.int64)


def brute_pairs(pos: np.ndarray, cutoff: float) -> set[tuple[int, int]]:
    n = len(pos)
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    return {(i, j) for i in range(n) for j in range(i + 1, n) if d[i, j] < cutoff}


def contact_energy(pos: np.ndarray, radii: np.ndarray, wall: bool) -> float:
    """(1/2) sum over touching pairs of delta^2, plus (1/2)(a - z)^2 at the slope (unit spring)."""
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    delta = np.triu(np.clip(radii[:, None] + radii[None, :] - d, 0, None), 1)
    e = 0.5 * float(np.sum(delta**2))
    if wall:
        e += 0.5 * float(np.sum(np.clip(radii - pos[:, -1], 0, None) ** 2))
    return e


def overlapping_cloud(rng, n, dim, box):
    return rng.uniform(-box, box, size=(n, dim)), rng.uniform(0.8, 1.2, n)


# --------------------------------------------------------------------------------------------------
# Gravity
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("plane", ["xy", "xz", "xyz"])
def test_gravity_is_buoyant_weight(plane):
    """Eq. (11): F^g_i = gamma (4/3) pi a_i^3 (sin theta, 0, -cos theta), projected on the plane
    (in the plane of the slope only the along-slope part acts)."""
    theta = math.radians(37.0)
    gamma = 3.3e-4
    radii = np.array([0.95, 1.0, 1.05])
    full = {"x": math.sin(theta), "y": 0.0, "z": -math.cos(theta)}
    expected = np.array([[gamma * 4 / 3 * math.pi * a**3 * full[c] for c in plane] for a in radii])
    np.testing.assert_allclose(gravity_forces(radii, gamma, plane, theta), expected, rtol=1e-15)
    assert np.linalg.norm(gravity_direction("xyz", theta)) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="plane"):
        gravity_direction("yz", theta)


# --------------------------------------------------------------------------------------------------
# Contacts
# --------------------------------------------------------------------------------------------------


@given(seed=seeds, n=st.integers(2, 40), dim=st.sampled_from([2, 3]), box=st.sampled_from([1.5, 4.0]))
@settings(max_examples=25)
def test_contacts_newton_third_law(seed, n, dim, box):
    """Without the wall every pair force comes with its reaction: the forces sum to zero, and so does
    the torque sum_i r_i x F_i (central forces); with the wall the sum is the wall's push alone."""
    rng = np.random.default_rng(seed)
    pos, radii = overlapping_cloud(rng, n, dim, box)
    f, overlap = contact_forces(pos, radii, all_pairs(n))
    scale = max(np.abs(f).max(), 1e-300)
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-13 * scale * n)
    if dim == 2:
        torque = np.sum(pos[:, 0] * f[:, 1] - pos[:, 1] * f[:, 0])
    else:
        torque = np.cross(pos, f).sum(axis=0)
    np.testing.assert_allclose(torque, 0.0, atol=1e-12 * scale * n * box)
    # max_overlap is the largest a_i + a_j - r_ij (0 if nothing touches)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1) + np.diag(np.full(n, np.inf))
    assert overlap == pytest.approx(max(0.0, float(np.max(radii[:, None] + radii[None] - d))), abs=1e-14)
    fw, _ = contact_forces(pos, radii, all_pairs(n), wall=True)
    wall_push = np.clip(radii - pos[:, -1], 0, None).sum()
    np.testing.assert_allclose(fw.sum(axis=0)[:-1], 0.0, atol=1e-13 * scale * n)
    assert fw.sum(axis=0)[-1] == pytest.approx(wall_push, abs=1e-12 * n)


@given(seed=seeds, dim=st.sampled_from([2, 3]), ai=st.floats(0.5, 2.0), aj=st.floats(0.5, 2.0), frac=st.floats(0.05, 1.2))
@settings(max_examples=25)
def test_pair_contact_magnitude_and_direction(seed, dim, ai, aj, frac):
    """Eq. (2)/(10): the force on i is -delta n_ij, n_ij = (r_j - r_i)/r_ij, delta = a_i + a_j - r_ij > 0;
    it pushes the particles apart along the centre line, and vanishes once they separate."""
    rng = np.random.default_rng(seed)
    n_ij = rng.normal(size=dim)
    n_ij /= np.linalg.norm(n_ij)
    r = frac * (ai + aj)
    ri = rng.uniform(-3, 3, dim)
    pos = np.array([ri, ri + r * n_ij])
    f, overlap = contact_forces(pos, np.array([ai, aj]), np.array([[0, 1]]))
    delta = max(0.0, ai + aj - r)
    np.testing.assert_allclose(f[0], -delta * n_ij, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(f[1], delta * n_ij, rtol=1e-12, atol=1e-15)
    assert overlap == pytest.approx(delta, abs=1e-15)


@given(seed=seeds, n=st.integers(1, 30), dim=st.sampled_from([2, 3]))
@settings(max_examples=15)
def test_wall_force(seed, n, dim):
    """The slope z = 0 (last coordinate) pushes with a - z on z where z < a, and nowhere else."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 40, size=(n, dim))
    pos[:, -1] = rng.uniform(-0.3, 2.5, n)
    radii = rng.uniform(0.9, 1.1, n)
    f, overlap = contact_forces(pos, radii, np.empty((0, 2), dtype=np.int64), wall=True)
    expected = np.zeros_like(pos)
    expected[:, -1] = np.clip(radii - pos[:, -1], 0, None)
    np.testing.assert_allclose(f, expected, rtol=1e-15, atol=0)
    assert overlap == pytest.approx(max(0.0, float(expected[:, -1].max())), abs=1e-15)
    f_nowall, _ = contact_forces(pos, radii, np.empty((0, 2), dtype=np.int64), wall=False)
    assert not f_nowall.any()


@given(seed=seeds, n=st.integers(2, 15), dim=st.sampled_from([2, 3]), wall=st.booleans())
@settings(max_examples=15)
def test_contacts_are_minus_energy_gradient(seed, n, dim, wall):
    """The contact force is -grad of E = (1/2) sum delta^2 (finite differences of an independently
    written energy), and the Hessian product used by the stability analysis is its derivative."""
    rng = np.random.default_rng(seed)
    pos, radii = overlapping_cloud(rng, n, dim, 2.0)
    if wall:
        pos[:, -1] = rng.uniform(0.7, 4.0, n)
    pairs = all_pairs(n)
    f, _ = contact_forces(pos, radii, pairs, wall)
    h = 1e-6
    grad = np.zeros_like(pos)
    for i in range(n):
        for d in range(dim):
            e = np.zeros_like(pos)
            e[i, d] = h
            grad[i, d] = (contact_energy(pos + e, radii, wall) - contact_energy(pos - e, radii, wall)) / (2 * h)
    # central differences are exact for the quadratic energy except where a contact opens within h
    np.testing.assert_allclose(f, -grad, atol=1e-6)
    u = rng.normal(size=pos.shape)
    hu = contact_hessian_product(pos, radii, pairs, wall, u)
    fp, _ = contact_forces(pos + h * u, radii, pairs, wall)
    fm, _ = contact_forces(pos - h * u, radii, pairs, wall)
    np.testing.assert_allclose(hu, -(fp - fm) / (2 * h), atol=1e-5)


@given(seed=seeds, dim=st.sampled_from([2, 3]), wall=st.booleans())
@settings(max_examples=10)
def test_in_contact_marks_the_particles_the_springs_act_on(seed, dim, wall):
    """The mask is where the contact force acts and where the Hessian K has rows: the particles the
    spectral estimate restricts the mobility to."""
    rng = np.random.default_rng(seed)
    pos, radii = overlapping_cloud(rng, 30, dim, 6.0)
    if wall:
        pos[:, -1] = rng.uniform(0.5, 5.0, 30)
    pairs = all_pairs(30)
    mask = in_contact(pos, radii, pairs, wall)
    f, _ = contact_forces(pos, radii, pairs, wall)
    k = np.stack([contact_hessian_product(pos, radii, pairs, wall, e.reshape(30, dim)) for e in np.eye(30 * dim)])
    np.testing.assert_array_equal(mask, np.any(f != 0, axis=1))
    np.testing.assert_array_equal(mask, np.any(k.reshape(30, dim, 30, dim) != 0, axis=(0, 1, 3)))


def test_contact_forces_only_need_a_superset_of_pairs():
    """Pairs from pairs_within (any cutoff >= contact range) give the same forces as all N^2 pairs."""
    rng = np.random.default_rng(3)
    pos, radii = overlapping_cloud(rng, 200, 2, 12.0)
    exact, ov = contact_forces(pos, radii, all_pairs(200))
    for cutoff in (2 * radii.max(), 3.0, 7.0):
        f, ov2 = contact_forces(pos, radii, pairs_within(pos, cutoff))
        np.testing.assert_allclose(f, exact, rtol=1e-13, atol=1e-15)
        assert ov2 == ov


# --------------------------------------------------------------------------------------------------
# Neighbour search
# --------------------------------------------------------------------------------------------------


@given(
    seed=seeds,
    n=st.integers(0, 120),
    dim=st.sampled_from([2, 3]),
    spread=st.sampled_from([0.5, 5.0, 60.0]),
    cutoff=st.sampled_from([0.3, 2.1, 7.5, 500.0]),
)
@pytest.mark.slow
@settings(max_examples=40)
def test_pairs_within_matches_brute_force(seed, n, dim, spread, cutoff):
    """The cell list finds exactly the pairs closer than the cutoff, i < j, each once, sorted
    lexicographically — also in 3D and for a cutoff larger than the whole cloud."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-spread, spread, size=(n, dim))
    if n > 6:
        e = np.r_[1.0, np.zeros(dim - 1)]
        pos[-1] = pos[0]  # coincident points
        pos[-2] = pos[1] + cutoff * (1 + 1e-9) * e  # just beyond the cutoff: excluded
        pos[-3] = pos[2] + cutoff * (1 - 1e-9) * e  # just inside: included
    got = pairs_within(pos, cutoff)
    assert got.dtype == np.int64 and got.shape[1] == 2
    listed = [tuple(p) for p in got.tolist()]
    assert len(listed) == len(set(listed))
    assert set(listed) == brute_pairs(pos, cutoff)
    assert listed == sorted(listed)
    assert all(i < j for i, j in listed)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("tail", [0.0, 3000.0])
def test_pairs_within_on_packed_sets_and_long_tails(dim, tail):
    """Both search paths (the dense cell table and the key-sorted one a long sparse tail takes) give
    exactly the array of an independent search (scipy's KD tree, sorted)."""
    from scipy.spatial import cKDTree

    from powdercloud import neighbors

    rng = np.random.default_rng(9)
    n = 3000
    pos = rng.uniform(0, (n / 0.4) ** (1 / dim), size=(n, dim))
    if tail:
        pos[: n // 5, 0] = -rng.exponential(tail, n // 5)
    cutoff = 2.6
    keys, ncell = neighbors._cell_keys(pos, cutoff)
    dense = float(np.prod(ncell.astype(float))) <= neighbors.DENSE_CELLS_PER_PARTICLE * n + 4096
    assert dense == (tail == 0.0)  # the case takes the path it is meant to test
    ref = cKDTree(pos).query_pairs(cutoff, output_type="ndarray").astype(np.int64)
    ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))]
    np.testing.assert_array_equal(neighbors.pairs_within(pos, cutoff), ref)


def test_pairs_within_rejects_bad_cutoff():
    with pytest.raises(ValueError, match="cutoff"):
        pairs_within(np.zeros((3, 2)), 0.0)


@given(seed=seeds, n=st.integers(2, 80), dim=st.sampled_from([2, 3]))
@settings(max_examples=15)
def test_verlet_list_stays_valid_within_half_skin(seed, n, dim):
    """After any moves smaller than skin/2 (measured from the last build, relative to the common
    motion) every pair closer than the cutoff is still listed, without a rebuild; a larger move
    triggers a rebuild."""
    rng = np.random.default_rng(seed)
    cutoff, skin = 2.1, 0.6
    pos0 = rng.uniform(-6, 6, size=(n, dim))
    vl = VerletList(cutoff, skin)
    vl.update(pos0)
    assert vl.n_builds == 1
    for _ in range(5):
        step = rng.normal(size=pos0.shape)
        step *= (0.4999 * skin * rng.uniform(0, 1, (n, 1))) / np.linalg.norm(step, axis=1, keepdims=True)
        pos = pos0 + step
        listed = {tuple(p) for p in vl.update(pos).tolist()}
        assert vl.n_builds == 1
        assert brute_pairs(pos, cutoff) <= listed
    far = pos0.copy()
    far[0, 0] += 1.01 * skin  # 0.505 skin from the midrange of the displacements
    listed = {tuple(p) for p in vl.update(far).tolist()}
    assert vl.n_builds == 2
    assert brute_pairs(far, cutoff) <= listed
    # a common translation, however long, needs no rebuild; moves relative to it do
    shift = rng.normal(size=dim) * 50.0
    moved = far + shift + 0.3 * step  # |0.3 step| < 0.15 skin: within skin/2 of the midrange in any dimension
    assert brute_pairs(moved, cutoff) <= {tuple(p) for p in vl.update(moved).tolist()}
    assert vl.n_builds == 2
    moved[0] += 0.51 * skin * np.r_[1.0, np.zeros(dim - 1)] + 0.51 * skin
    assert brute_pairs(moved, cutoff) <= {tuple(p) for p in vl.update(moved).tolist()}
