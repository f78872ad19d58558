"""Hydrodynamic mobility (paper Eqs. 3-4, 8-9): analytic two-sphere values, symmetry, definiteness,
back ends against each other, and the collective sedimentation of a cloud against continuum results.

Units (paper §4.4): lengths in a_p, forces in k_n a_p, velocities in k_n / mu; the self mobility is
1 / (6 pi a_i) and the pair prefactor 1 / (8 pi).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from powdercloud import setups
from powdercloud.mobility import FREE_SPACE_KERNELS, mobility_matrix, mobility_product
from powdercloud.params import PhysicalParams
from powdercloud.validation.clouds import cloud_speedup
from powdercloud.validation.references import disk_speedup, rotne_prager_pair

seeds = st.integers(0, 2**32 - 1)


def random_unit(rng: np.random.Generator, dim: int) -> np.ndarray:
    v = rng.normal(size=dim)
    return v / np.linalg.norm(v)


def exact_product(pos, radii, f, kernel, backend):
    """:func:`mobility_product` in float64 (the direct sum's mixed precision has its own bound, test_backends)."""
    return mobility_product(pos, radii, f, kernel, backend, **({"precision": "double"} if backend == "numba" else {}))


def pair_block(kernel: str, ri, rj, ai: float, aj: float, via: str) -> np.ndarray:
    """The block M_ij (velocity of i per unit force on j) of a two-particle system.

    ``via="matrix"`` reads it from :func:`mobility_matrix`; ``via="numba"``/``"numpy"`` probes
    :func:`mobility_product` with a unit force on j only, column by column.
    """
    pos = np.array([ri, rj], dtype=float)
    radii = np.array([ai, aj])
    dim = pos.shape[1]
    if via == "matrix":
        return mobility_matrix(pos, radii, kernel)[0, :, 1, :]
    cols = []
    for b in range(dim):
        f = np.zeros((2, dim))
        f[1, b] = 1.0
        cols.append(exact_product(pos, radii, f, kernel, via)[0])
    return np.array(cols).T


def decompose(block: np.ndarray, rhat: np.ndarray) -> tuple[float, float, float]:
    """Parallel and perpendicular mobilities of an ``A I + B r̂r̂`` block, and its distance from that form."""
    dim = len(rhat)
    par = float(rhat @ block @ rhat)
    proj = np.eye(dim) - np.outer(rhat, rhat)
    perp = float(np.trace(proj @ block @ proj) / (dim - 1))
    model = perp * np.eye(dim) + (par - perp) * np.outer(rhat, rhat)
    return par, perp, float(np.abs(block - model).max())


# --------------------------------------------------------------------------------------------------
# Two spheres: analytic Rotne-Prager(-Yamakawa) values
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("via", ["matrix", "numba", "numpy"])
@pytest.mark.parametrize("kernel", ["paper", "rpy"])
@given(seed=seeds, a=st.floats(0.3, 3.0), gap=st.floats(2.0001, 40.0), dim=st.sampled_from([2, 3]))
@settings(max_examples=15)
def test_equal_spheres_far_field(kernel, via, seed, a, gap, dim):
    """Equal spheres at r > 2a, in units of 1/(6 pi a): parallel 3a/(2r) - a^3/r^3,
    perpendicular 3a/(4r) + a^3/(2r^3) (Rotne & Prager 1969); both kernels coincide here."""
    rng = np.random.default_rng(seed)
    r = gap * a
    rhat = random_unit(rng, dim)
    ri = rng.uniform(-5, 5, dim)
    rj = ri - r * rhat  # r_i - r_j = r rhat
    block = pair_block(kernel, ri, rj, a, a, via) * (6 * math.pi * a)
    par, perp, off = decompose(block, rhat)
    along, across = rotne_prager_pair(gap)
    assert par == pytest.approx(along, rel=1e-12)
    assert perp == pytest.approx(across, rel=1e-12)
    assert off < 1e-12 * max(par, perp)


@pytest.mark.parametrize("via", ["matrix", "numba", "numpy"])
@given(seed=seeds, a=st.floats(0.3, 3.0), frac=st.floats(1e-3, 0.9999), dim=st.sampled_from([2, 3]))
@settings(max_examples=15)
def test_rpy_equal_spheres_overlap_branch(via, seed, a, frac, dim):
    """RPY for overlapping equal spheres, r < 2a: (1/(6 pi a)) [(1 - 9r/(32a)) I + (3r/(32a)) r̂r̂]."""
    rng = np.random.default_rng(seed)
    r = 2 * a * frac
    rhat = random_unit(rng, dim)
    ri = rng.uniform(-5, 5, dim)
    block = pair_block("rpy", ri, ri - r * rhat, a, a, via) * (6 * math.pi * a)
    expected = (1 - 9 * r / (32 * a)) * np.eye(dim) + (3 * r / (32 * a)) * np.outer(rhat, rhat)
    np.testing.assert_allclose(block, expected, rtol=0, atol=1e-12)


def test_rpy_equal_spheres_limits():
    """Touching: the overlap branch meets the far field (5/8, 7/16 of the self mobility), and as r -> 0
    the pair mobility tends to the self mobility I/(6 pi a) (two coincident spheres move as one)."""
    a = 1.3
    rhat = np.array([1.0, 0.0, 0.0])
    for r, (par, perp) in [(2 * a, (5 / 8, 7 / 16)), (1e-9, (1.0, 1.0))]:
        block = pair_block("rpy", np.zeros(3), -r * rhat, a, a, "matrix") * (6 * math.pi * a)
        p, q, _ = decompose(block, rhat)
        assert p == pytest.approx(par, abs=1e-9)
        assert q == pytest.approx(perp, abs=1e-9)


@pytest.mark.parametrize("via", ["matrix", "numba"])
@given(seed=seeds, ai=st.floats(0.2, 3.0), aj=st.floats(0.2, 3.0), dim=st.sampled_from([2, 3]))
@settings(max_examples=20)
def test_rpy_unequal_continuity(via, seed, ai, aj, dim):
    """The unequal-radius RPY tensor (Zuk, Wajnryb, Mizerski & Szymczak, J. Fluid Mech. 741, R5, 2014)
    is continuous where its branches meet, r = a_i + a_j and r = |a_i - a_j|; inside the larger
    sphere (r < |a_i - a_j|) it is I / (6 pi max(a_i, a_j))."""
    rng = np.random.default_rng(seed)
    rhat = random_unit(rng, dim)
    eps = 1e-9

    def block(r):
        return pair_block("rpy", np.zeros(dim), -r * rhat, ai, aj, via)

    scale = 1 / (6 * math.pi * min(ai, aj))
    for edge in {ai + aj, abs(ai - aj)} - {0.0}:
        if edge < 1e-3:
            continue
        jump = np.abs(block(edge * (1 + eps)) - block(edge * (1 - eps))).max()
        # the branches' slopes are O(scale / edge): a jump would be O(scale), continuity O(eps scale)
        assert jump < 1e-6 * scale, f"jump {jump:.3g} at r = {edge:.6g} (a_i={ai}, a_j={aj})"
    if abs(ai - aj) > 1e-3:
        inner = block(abs(ai - aj) * rng.uniform(0.0, 0.999))
        np.testing.assert_allclose(inner, np.eye(dim) / (6 * math.pi * max(ai, aj)), rtol=1e-12, atol=0)
    # symmetric tensor: swapping the roles of i and j changes nothing
    r = rng.uniform(0.5, 2.0) * (ai + aj)
    pos = np.array([np.zeros(dim), -r * rhat])
    m = mobility_matrix(pos, np.array([ai, aj]), "rpy")
    np.testing.assert_allclose(m[0, :, 1, :], m[1, :, 0, :].T, rtol=1e-13, atol=0)


@pytest.mark.parametrize("kernel", FREE_SPACE_KERNELS)
@pytest.mark.parametrize("backend", ["numba", "numpy"])
@given(seed=seeds, n=st.integers(1, 30), drop=st.sampled_from([1, 2]))
@settings(max_examples=10)
def test_monolayer_equals_3d_slice(kernel, backend, seed, n, drop):
    """A (N, 2) monolayer is a plane of 3D space: its product equals the 3D product with the particles
    at z = 0 (or y = 0) and in-plane forces, and the 3D velocities stay in the plane."""
    rng = np.random.default_rng(seed)
    pos2 = rng.uniform(-8, 8, size=(n, 2))
    radii = rng.uniform(0.5, 1.5, n)
    f2 = rng.normal(size=(n, 2))
    keep = [d for d in range(3) if d != drop]
    pos3 = np.zeros((n, 3))
    f3 = np.zeros((n, 3))
    pos3[:, keep] = pos2
    f3[:, keep] = f2
    v2 = exact_product(pos2, radii, f2, kernel, backend)
    v3 = exact_product(pos3, radii, f3, kernel, backend)
    np.testing.assert_allclose(v2, v3[:, keep], rtol=1e-12, atol=1e-14 * np.abs(v2).max())
    assert np.abs(v3[:, drop]).max() <= 1e-15 * np.abs(v2).max()


def test_wall_kernel_needs_a_plane():
    """The wall-aware kernel is not a function of the separations: the free-space helpers refuse it and
    say where it is prepared."""
    pos, radii, f = np.zeros((2, 3)), np.ones(2), np.ones((2, 3))
    pos[1, 0] = 3.0
    with pytest.raises(ValueError, match=r"make_mobility\(radii, dim, 'rpy-wall', plane=\.\.\.\)"):
        mobility_product(pos, radii, f, "rpy-wall")
    with pytest.raises(ValueError, match="depends on the heights above the slope"):
        mobility_matrix(pos, radii, "rpy-wall")


def test_self_mobility_and_none_kernel():
    """Diagonal blocks are I / (6 pi a_i); kernel "none" is Stokes drag F_i / (6 pi a_i) only."""
    rng = np.random.default_rng(1)
    pos = rng.uniform(-5, 5, size=(7, 3))
    radii = rng.uniform(0.5, 2.0, 7)
    f = rng.normal(size=(7, 3))
    for kernel in FREE_SPACE_KERNELS:
        m = mobility_matrix(pos, radii, kernel)
        for i in range(7):
            np.testing.assert_allclose(m[i, :, i, :], np.eye(3) / (6 * math.pi * radii[i]), rtol=1e-15)
    for backend in ("numba", "numpy"):
        np.testing.assert_allclose(exact_product(pos, radii, f, "none", backend), f / (6 * math.pi * radii[:, None]), rtol=1e-15)


# --------------------------------------------------------------------------------------------------
# Symmetry and definiteness
# --------------------------------------------------------------------------------------------------


def random_cloud(rng: np.random.Generator, n: int, dim: int, box: float) -> tuple[np.ndarray, np.ndarray]:
    """Polydisperse particles in a small box: many overlapping and some engulfed pairs."""
    return rng.uniform(-box, box, size=(n, dim)), rng.uniform(0.3, 1.7, n)


@given(seed=seeds, n=st.integers(2, 25), dim=st.sampled_from([2, 3]), box=st.sampled_from([1.0, 3.0, 10.0]))
@settings(max_examples=30)
def test_rpy_symmetric_positive_definite(seed, n, dim, box):
    """The RPY mobility (N D x N D) is symmetric and positive definite for every configuration,
    overlapping ones included (Zuk et al. 2014) — in 3D and for the in-plane (2D) monolayer."""
    rng = np.random.default_rng(seed)
    pos, radii = random_cloud(rng, n, dim, box)
    m = mobility_matrix(pos, radii, "rpy").reshape(n * dim, n * dim)
    scale = 1 / (6 * math.pi * radii.max())
    assert np.abs(m - m.T).max() <= 1e-14 * scale
    ev = np.linalg.eigvalsh(m)
    assert ev[0] > 1e-9 * ev[-1], f"smallest eigenvalue {ev[0]:.3g} (largest {ev[-1]:.3g})"


@given(seed=seeds, n=st.integers(2, 20), dim=st.sampled_from([2, 3]))
@settings(max_examples=20)
def test_paper_kernel_antisymmetric_part(seed, n, dim):
    """Eq. (3c) uses the source radius a_j only, so M_ij - M_ji^T = (1/8pi)(a_j^2 - a_i^2)/r^3 [(2/3)I - 2 r̂r̂]:
    (1/8pi r)(2/3)(a_j^2 - a_i^2)/r^2 (I - 3 r̂r̂), as the I + r̂r̂ part is even in r and a-free.
    With equal radii the matrix is symmetric."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-10, 10, size=(n, dim))
    radii = rng.uniform(0.5, 1.5, n)
    m = mobility_matrix(pos, radii, "paper")
    scale = 1 / (6 * math.pi * radii.min())
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            d = pos[i] - pos[j]
            r = np.linalg.norm(d)
            rr = np.outer(d, d) / r**2
            expected = (radii[j] ** 2 - radii[i] ** 2) / (8 * math.pi * r**3) * (2 / 3 * np.eye(dim) - 2 * rr)
            np.testing.assert_allclose(m[i, :, j, :] - m[j, :, i, :].T, expected, rtol=0, atol=1e-13 * scale)
    equal = mobility_matrix(pos, np.full(n, radii[0]), "paper").reshape(n * dim, n * dim)
    assert np.abs(equal - equal.T).max() <= 1e-15 * scale


# --------------------------------------------------------------------------------------------------
# Back ends: compiled direct sum against the NumPy reference
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kernel", FREE_SPACE_KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("threads", sorted({1, numba.config.NUMBA_NUM_THREADS}))
@given(seed=seeds, n=st.integers(1, 80), box=st.sampled_from([2.0, 20.0]))
@example(seed=1, n=1, box=2.0)
@example(seed=2, n=2, box=2.0)
@example(seed=3, n=3, box=2.0)
@example(seed=4, n=4, box=2.0)
@example(seed=5, n=5, box=20.0)
@settings(max_examples=10)
def test_numba_matches_numpy_reference(kernel, dim, threads, seed, n, box):
    """The threaded direct sum equals the dense NumPy reference (and the matrix) to ~1e-12 for every N,
    odd and even (rows go to threads in mirrored pairs (q, N-1-q)), overlapping pairs included, and is
    bit-identical when repeated with the same thread count."""
    rng = np.random.default_rng(seed)
    pos, radii = random_cloud(rng, n, dim, box)
    f = rng.normal(size=(n, dim))
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        fast = exact_product(pos, radii, f, kernel, "numba")
        again = exact_product(pos, radii, f, kernel, "numba")
    finally:
        numba.set_num_threads(before)
    ref = mobility_product(pos, radii, f, kernel, backend="numpy")
    dense = np.einsum("iajb,jb->ia", mobility_matrix(pos, radii, kernel), f)
    # scale of the terms summed: |M| |F| summed over j, so cancellations cannot hide an error
    terms = np.einsum("iajb,jb->ia", np.abs(mobility_matrix(pos, radii, kernel)), np.abs(f))
    assert np.abs(fast - ref).max() <= 1e-12 * terms.max()
    assert np.abs(ref - dense).max() <= 1e-13 * terms.max()
    assert np.array_equal(fast, again)


def test_thread_counts_agree_and_each_is_deterministic():
    """Different thread counts sum the same terms in another order (agree to rounding); each thread
    count repeats bit for bit."""
    rng = np.random.default_rng(5)
    pos, radii = random_cloud(rng, 301, 3, 15.0)
    f = rng.normal(size=(301, 3))
    before = numba.get_num_threads()
    results = {}
    try:
        for t in range(1, numba.config.NUMBA_NUM_THREADS + 1):
            numba.set_num_threads(t)
            runs = [exact_product(pos, radii, f, "paper", "numba") for _ in range(3)]
            assert all(np.array_equal(runs[0], r) for r in runs[1:])
            results[t] = runs[0]
    finally:
        numba.set_num_threads(before)
    for v in results.values():
        np.testing.assert_allclose(v, results[1], rtol=1e-12, atol=1e-12 * np.abs(results[1]).max())


# --------------------------------------------------------------------------------------------------
# Collective sedimentation of a cloud against continuum results
# --------------------------------------------------------------------------------------------------

# Replicas per N: the standard error of the mean speed-up is then ~0.3/sqrt(N reps) ~ 0.004 at each N.
CLOUD_REPS = {100: 64, 400: 16, 1600: 4}


@pytest.mark.parametrize("dim, phi", [(3, 0.05), (2, 0.10)])
def test_cloud_sedimentation_continuum(dim, phi):
    r"""A cloud of N spheres (radius a) under equal forces f sediments faster than one sphere
    (:func:`powdercloud.validation.clouds.cloud_speedup`: RSA in a ball or a flat disk, the paper's kernel).

    The continuum results and their first-order excluded-volume corrections (-6 phi in the ball,
    -(19/4) phi in the disk) are derived in :func:`powdercloud.validation.references.ball_speedup` and
    :func:`~powdercloud.validation.references.disk_speedup`: the ball's N -> infinity limit is the
    Hadamard-Rybczynski speed of a drop, 1 + 6 (N-1) a / (5R); the disk's is 1 + 6 (N-1) a / (pi R),
    ~57 for the paper's circle (N = 2000, R = 68 a), within the paper's v_f/v_s = 30-70.
    Relative to the speed-up (~N^{2/3} in 3D, ~N^{1/2} in 2D at fixed phi) these shrink as N grows:
    the leading continuum result is the N -> infinity limit.

    Tolerance: the mean over pairs of 1/r of N random points is a U-statistic, relative standard
    deviation 2 sqrt(Var_x E[1/r|x]) / E[1/r] / sqrt(N) = 0.218/sqrt(N) (ball: E[1/r|x] = (3/2R)(1 - x^2/3R^2))
    and 0.232/sqrt(N) (disk: E[1/r|x] = 4 E(x/R)/(pi R), E the complete elliptic integral); with the
    anisotropy of the finite sample's r̂r̂ we take sigma_N = 0.3/sqrt(N) per configuration, hence
    4 sigma_N / sqrt(reps) for the mean over replicas.  Second-order packing effects (pair correlation
    of RSA beyond contact, O(phi) times the first-order term) get a further 25 % of the first-order term.
    """
    rows = []
    for n, reps in CLOUD_REPS.items():
        got = [cloud_speedup(dim, n, phi, k) for k in range(reps)]
        measured = float(np.mean([g[0] for g in got]))
        lead, corrected = got[0][1], got[0][2]
        tol = 4 * 0.3 / math.sqrt(n * reps)
        first_order = abs(corrected / lead - 1)
        rows.append((n, measured / lead - 1, measured / corrected - 1, first_order, tol))
        # with the excluded-volume correction: agreement to the statistical error
        assert abs(measured / corrected - 1) <= tol + 0.25 * first_order, rows[-1]
        # the leading continuum result, to its first-order correction
        assert abs(measured / lead - 1) <= tol + 1.25 * first_order, rows[-1]
        # and the measured deficit has the predicted sign and size
        assert measured < lead
    # the deviation from the continuum limit shrinks with N (predicted x0.16 in 3D, x0.25 in 2D from
    # N = 100 to 1600); the statistical error is ~0.004, far below the N = 100 deviation (3 %, 6.4 %)
    devs = [abs(row[1]) for row in rows]
    assert devs[-1] < 0.5 * devs[0], rows
    assert devs[1] < devs[0], rows


def test_paper_circle_speedup():
    """The paper's circle (N = 2000, R = 68 a_p for a_p = 5 mm, equal radii here) sediments at
    1 + 6(N-1)a/(pi R) = 57.1 times v_s to leading order, 55.1 with the excluded-volume correction
    (see test_cloud_sedimentation_continuum); at its area fraction (0.43) the RSA pair structure
    adds an O(phi) second-order term, so we allow 3 %; the paper reports v_f/v_s = 30-70."""
    config = setups.circle(params=PhysicalParams(a_p=5e-3, polydispersity=0.0), seed=2)
    n, radius = config.n, config.info["R"]
    assert (n, radius) == (2000, pytest.approx(68.0))
    lead = disk_speedup(n, radius, excluded_volume=False)
    assert lead == pytest.approx(57.1, abs=0.05)
    corrected = disk_speedup(n, radius)
    f = np.zeros((n, 2))
    f[:, 0] = 1.0
    speedup = float(mobility_product(config.positions, config.radii, f, "paper")[:, 0].mean() * 6 * math.pi)
    assert speedup == pytest.approx(corrected, rel=0.03)
    assert 30 < speedup < 70


def test_an_operator_is_prepared_once_and_checks_its_input():
    from powdercloud.mobility import BACKENDS, make_mobility

    rng = np.random.default_rng(5)
    pos = rng.uniform(-10, 10, size=(30, 2))
    radii = rng.uniform(0.95, 1.05, size=30)
    f = rng.normal(size=(30, 2))
    for backend in ("numba", "numpy"):
        op = make_mobility(radii, 2, "rpy", backend)
        assert op.name == backend and op.kernel.name == "rpy" and op.kernel.symmetric and op.n == 30
        np.testing.assert_array_equal(op.apply(pos, f), mobility_product(pos, radii, f, "rpy", backend))
        assert op.describe() == {"backend": backend, "kernel": "rpy", **({"precision": "mixed"} if backend == "numba" else {})}
    with pytest.raises(ValueError, match=r"positions must have shape \(30, 2\)"):
        op.apply(pos[:10], f[:10])
    with pytest.raises(ValueError, match="unknown mobility back end 'gpu'; choose one of " + ", ".join(BACKENDS)):
        make_mobility(radii, 2, "paper", "gpu")
    with pytest.raises(ValueError, match=r"has no option tolerance \(its options: precision\)"):
        make_mobility(radii, 2, "paper", "numba", tolerance=1e-6)
    with pytest.raises(ValueError, match=r"has no option precision \(its options: none\)"):
        make_mobility(radii, 2, "paper", "numpy", precision="mixed")
    with pytest.raises(ValueError, match="unknown hydrodynamic kernel 'stokeslet'"):
        make_mobility(radii, 2, "stokeslet")


def test_the_registry_takes_the_class_that_serves_the_kernel():
    """One rule for every entry: the first class of the back end that lists the kernel; the back end's
    options are its first class's and, for a kernel a later class serves, that class's own; a later
    class takes those it declares and ignores the rest; what the manifest records (resolved_options)
    follows the class taken."""
    from powdercloud.mobility import BACKENDS, backend_class, backend_option_names, make_mobility, resolved_options
    from powdercloud.mobility.direct import DirectMobility
    from powdercloud.mobility.wall import WallMobility

    for name, targets in BACKENDS.items():
        first = backend_class(name)
        for target in targets[1:]:
            module, _, cls = target.partition(":")
            later = getattr(__import__(module, fromlist=[cls]), cls)
            own = set(later.option_names()) - set(first.option_names())
            for kernel in later.kernels:
                assert set(backend_option_names(name, kernel)) == set(first.option_names()) | own, (name, kernel)
            assert not own & set(backend_option_names(name, "paper")), (name, target)  # its own options are its kernels' alone
    assert set(backend_option_names("numba", "rpy-wall-lub")) == {"precision", "min_gap"}
    assert backend_class("numba", "paper") is DirectMobility and backend_class("numba") is DirectMobility
    assert backend_class("numba", "rpy-wall") is WallMobility and backend_class("auto", "rpy-wall") is WallMobility
    from powdercloud.mobility.wall_lub import LubricatedWallMobility

    assert backend_class("numba", "rpy-wall-lub") is LubricatedWallMobility is backend_class("auto", "rpy-wall-lub")
    assert LubricatedWallMobility(np.ones(2), 3).kernel.name == "rpy-wall-lub"  # a wall class's kernel is its own
    radii = np.full(4, 1.0)
    for backend in ("numba", "auto"):
        op = make_mobility(radii, 2, "rpy-wall", backend, plane="xz", precision="double", **({"crossover": 10} if backend == "auto" else {}))
        assert isinstance(op, WallMobility) and op.options == {"precision": "double"} and op.plane == "xz"  # auto's crossover: not the wall sum's
        assert resolved_options(backend, "rpy-wall", {"precision": "double"}) == {"precision": "double"}
        assert resolved_options(backend, "rpy-wall", {}) == {"precision": "mixed"}
    with pytest.raises(ValueError, match=r"has no option tolerance \(its options: precision\)"):
        make_mobility(radii, 2, "rpy-wall", "numba", plane="xz", tolerance=1e-6)  # not an option of numba
    assert resolved_options("numba", "paper", {}) == {"precision": "mixed"}
    assert resolved_options("numba", "rpy", {"precision": "double"}) == {"precision": "double"}
    assert resolved_options("numpy", "paper", {}) == {}
    assert set(resolved_options("auto", "paper", {})) == {"precision", "tolerance", "crossover"}
    with pytest.raises(ValueError, match="DirectMobility does not evaluate kernel 'rpy-wall'"):
        DirectMobility(radii, 2, "rpy-wall")
    with pytest.raises(ValueError, match="plane 'xyz' has 3 coordinates, the positions 2"):
        make_mobility(radii, 2, "paper", plane="xyz")


def test_the_mobility_in_si():
    """One sphere moves at Stokes' F / (6 pi mu a); many move as the dimensionless operator says, in
    any units (the contact stiffness cancels); lengths scaled by s give velocities over s."""
    import math

    from powdercloud.mobility import mobility_product, mobility_product_si

    mu, a = 1.82e-5, 2e-3
    v = mobility_product_si(np.zeros((1, 3)), [a], [[1e-6, 0.0, 0.0]], mu)
    assert v[0, 0] == pytest.approx(1e-6 / (6 * math.pi * mu * a), rel=1e-12) and v[0, 1] == 0.0
    rng = np.random.default_rng(4)
    radii = a * rng.uniform(0.95, 1.05, 40)
    pos = setups.random_packing(lambda p: np.ones(len(p), bool), np.zeros(3), np.full(3, 40 * a), radii, rng)
    forces = rng.normal(0, 1e-6, (40, 3))
    for kernel in ("paper", "rpy"):
        si = mobility_product_si(pos, radii, forces, mu, kernel=kernel, precision="double")
        k_n, unit = 10.0, a  # any stiffness and length unit: the engine's units
        reduced = mobility_product(pos / unit, radii / unit, forces / (k_n * unit), kernel=kernel, precision="double") * k_n / mu
        np.testing.assert_allclose(si, reduced, rtol=1e-12, atol=1e-12 * np.abs(reduced).max())
        scaled = mobility_product_si(3 * pos, 3 * radii, forces, mu, kernel=kernel, precision="double")
        np.testing.assert_allclose(scaled, si / 3, rtol=1e-10)
    wall = mobility_product_si(np.array([[0.0, 0.0, 2 * a]]), [a], [[1e-6, 0.0, 0.0]], mu, kernel="rpy-wall", plane="xyz")
    assert wall[0, 0] / v[0, 0] == pytest.approx(1 - 9 / 32 + 1 / 64, rel=0.01)  # at h = 2a: Faxén's 1 - (9/16)(a/h) + (1/8)(a/h)^3
    with pytest.raises(ValueError, match="viscosity"):
        mobility_product_si(pos, radii, forces, 0.0)
    with pytest.raises(ValueError, match="forces"):
        mobility_product_si(pos, radii, forces[:3], mu)
