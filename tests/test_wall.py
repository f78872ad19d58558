"""The wall-corrected RPY kernel (rpy-wall): the known self-mobility series near a wall, Blake's image
system for small spheres far apart, no flow at the wall, symmetry and positive definiteness; the planes
and subsets of every wall kernel (rpy-wall-lub's physics: tests/test_wall_lub.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from powdercloud.mobility import make_mobility
from powdercloud.mobility.kernels import WALL_KERNELS
from powdercloud.mobility.reference import pair_coefficients
from powdercloud.validation.nearwall import brenner_normal, oneill_parallel
from powdercloud.validation.references import blake


def wall_matrix(pos: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """The dense 3N x 3N mobility of the kernel, column by column."""
    op = make_mobility(radii, 3, "rpy-wall", plane="xyz", precision="double")
    n = len(pos)
    cols = []
    for c in range(3 * n):
        f = np.zeros((n, 3))
        f.flat[c] = 1.0
        cols.append(op.apply(pos, f).ravel())
    return np.array(cols).T


def swan_brady_dense(pos: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """The 3N x 3N rpy-wall mobility transcribed in NumPy from Swan & Brady's formulas (mobility/wall.py
    docstring) and the reference RPY (mobility/reference.py): every ordered pair on its own, no
    symmetry used, heights below the radius counting as it."""
    n = len(pos)
    h = np.maximum(pos[:, 2], radii)
    m = np.zeros((n, 3, n, 3))
    eye = np.eye(3)
    for i in range(n):
        x = radii[i] / h[i]
        par, nor = 1 - 9 / 16 * x + x**3 / 8 - x**5 / 16, 1 - 9 / 8 * x + x**3 / 2 - x**5 / 8
        m[i, :, i, :] = np.diag([par, par, nor]) / (6 * math.pi * radii[i])
        for j in range(n):
            if j == i:
                continue
            d = pos[i] - pos[j]
            r = np.linalg.norm(d)
            a_f, b_f = pair_coefficients(np.array(r), np.array(radii[i]), np.array(radii[j]), "rpy")
            a = 0.5 * (radii[i] + radii[j])
            big = np.array([d[0], d[1], h[i] + h[j]])
            e, rho, hh = big / np.linalg.norm(big), a / np.linalg.norm(big), h[j] / (h[i] + h[j])
            ez = e[2]
            f1 = -(3 * (1 + 2 * hh * (1 - hh) * ez**2) * rho + 2 * (1 - 3 * ez**2) * rho**3 - 2 * (1 - 5 * ez**2) * rho**5) / 3
            f2 = -(3 * (1 - 6 * hh * (1 - hh) * ez**2) * rho - 6 * (1 - 5 * ez**2) * rho**3 + 10 * (1 - 7 * ez**2) * rho**5) / 3
            f3 = 2 / 3 * ez * (3 * hh * (1 - 6 * (1 - hh) * ez**2) * rho - 6 * (1 - 5 * ez**2) * rho**3 + 10 * (2 - 7 * ez**2) * rho**5)
            f4 = 2 / 3 * ez * (3 * hh * rho - 10 * rho**5)
            f5 = -4 / 3 * (3 * hh**2 * ez**2 * rho + 3 * ez**2 * rho**3 + (2 - 15 * ez**2) * rho**5)
            z = eye[2]
            w = f1 * eye + f2 * np.outer(e, e) + f3 * np.outer(e, z) + f4 * np.outer(z, e) + f5 * np.outer(z, z)
            m[i, :, j, :] = a_f * eye + b_f * np.outer(d, d) + w / (8 * math.pi * a)
    return m.reshape(3 * n, 3 * n)


@pytest.mark.parametrize("precision, tolerance", [("double", 1e-12), ("mixed", 1e-6)])
def test_the_threaded_sum_is_the_transcribed_formula(precision, tolerance):
    """The compiled sum (each pair once, both directions, threads' buffers) against the NumPy
    transcription of every ordered pair, for a cloud above the wall and one pressed slightly into it,
    in double (to rounding) and in mixed precision (to 10^-6 of the largest velocity)."""
    rng = np.random.default_rng(11)
    n = 120
    radii = rng.uniform(0.9, 1.1, n)
    pos = np.column_stack([rng.uniform(-12, 12, (n, 2)) + 1e4, rng.uniform(0.95, 6.0, n)])  # far from the origin
    f = rng.normal(size=(n, 3))
    want = (swan_brady_dense(pos, radii) @ f.ravel()).reshape(n, 3)
    got = make_mobility(radii, 3, "rpy-wall", plane="xyz", precision=precision).apply(pos, f)
    assert np.abs(got - want).max() < tolerance * np.abs(want).max()


@pytest.mark.parametrize("h", [1.2, 2.0, 4.0, 10.0, 50.0])
def test_self_mobility_is_the_known_series(h):
    """μ_∥ and μ_⊥ against the exact results (O'Neill's torque-free parallel mobility, Brenner's normal
    one; powdercloud.validation.nearwall): they agree to the order the RPY-level formula keeps, the
    first neglected terms being (45/256)(a/h)^4 and about 0.53 (a/h)^4."""
    v = make_mobility(np.ones(1), 3, "rpy-wall", plane="xyz").apply(np.array([[0.0, 0.0, h]]), np.array([[1.0, 0.0, 1.0]]))[0]
    x = 1.0 / h
    assert v[0] * 6 * math.pi == pytest.approx(oneill_parallel(h), abs=0.25 * x**4)
    assert v[2] * 6 * math.pi == pytest.approx(brenner_normal(h), abs=0.8 * x**4)
    assert v[2] < v[0] < 1 / (6 * math.pi)  # the wall slows, normal motion most


def test_blake_vanishes_at_the_wall():
    y = np.array([0.3, -0.2, 1.7])
    for x in (np.array([2.0, 1.0, 0.0]), np.array([-5.0, 3.0, 0.0])):
        assert np.abs(blake(x, y)).max() < 1e-8


@pytest.mark.parametrize("sep", [np.array([5.0, 0.0, 0.0]), np.array([3.0, 4.0, 2.0]), np.array([8.0, -2.0, -1.5])])
def test_pair_mobility_tends_to_blake_for_small_spheres(sep):
    """Two spheres of radius a, 3 above the wall and 5–9 apart: as a → 0 the pair block tends to Blake's
    tensor, the finite-size (Faxén) terms vanishing like a^2."""
    yj = np.array([0.0, 0.0, 3.0])
    xi = yj + sep
    ref = blake(xi, yj)
    errs = []
    for a in (0.1, 0.05, 0.025):
        m = wall_matrix(np.array([xi, yj]), np.array([a, a]))
        errs.append(np.abs(m[0:3, 3:6] - ref).max() / np.abs(ref).max())
    assert errs[-1] < 2e-3, errs
    assert errs[0] / errs[-1] > 10  # second order in a


def test_no_flow_at_the_wall():
    """A small sphere pushed near the wall moves a target sphere barely above the wall hardly at all."""
    a = 1e-3
    pos = np.array([[0.0, 0.0, 1.0], [0.7, 0.4, 1.5 * a]])
    f = np.array([[1.0, 0.5, -0.3], [0.0, 0.0, 0.0]])
    wall = make_mobility(np.full(2, a), 3, "rpy-wall", plane="xyz").apply(pos, f)[1]
    free = make_mobility(np.full(2, a), 3, "rpy").apply(pos, f)[1]
    assert np.abs(wall).max() < 1e-2 * np.abs(free).max()


def test_symmetric_and_positive_definite_on_random_configurations():
    rng = np.random.default_rng(3)
    for _ in range(3):
        n = 25
        radii = rng.uniform(0.95, 1.05, n)
        pos = np.column_stack([rng.uniform(-8, 8, (n, 2)), rng.uniform(1.0, 6.0, n)])
        pos[:, 2] = np.maximum(pos[:, 2], radii)
        m = wall_matrix(pos, radii)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
        assert np.linalg.eigvalsh(0.5 * (m + m.T)).min() > 0


@pytest.mark.parametrize("kernel", WALL_KERNELS)
def test_planes_embed_as_the_slope_sees_them(kernel):
    """In the plane of the slope the particles rest on it (z = a): the in-plane block of the 3D tensor;
    in the cross-section y = 0."""
    rng = np.random.default_rng(1)
    radii = rng.uniform(0.95, 1.05, 6)
    xy = rng.uniform(-6, 6, (6, 2))
    f = rng.normal(size=(6, 2))
    v = make_mobility(radii, 2, kernel, plane="xy").apply(xy, f)
    pos3 = np.column_stack([xy, radii])
    f3 = np.column_stack([f, np.zeros(6)])
    np.testing.assert_allclose(v, make_mobility(radii, 3, kernel, plane="xyz").apply(pos3, f3)[:, :2], rtol=1e-14)
    xz = np.column_stack([xy[:, 0], 2 + np.abs(xy[:, 1])])
    v = make_mobility(radii, 2, kernel, plane="xz").apply(xz, f)
    pos3 = np.column_stack([xz[:, 0], np.zeros(6), xz[:, 1]])
    f3 = np.column_stack([f[:, 0], np.zeros(6), f[:, 1]])
    np.testing.assert_allclose(v, make_mobility(radii, 3, kernel, plane="xyz").apply(pos3, f3)[:, [0, 2]], rtol=1e-14)
    for backend in ("fmm", "numpy", "jax"):  # the wall sum is a class of numba and auto only
        with pytest.raises(ValueError, match=f"'{kernel}' is not available with back end '{backend}'; back ends that have it: numba, auto"):
            make_mobility(radii, 2, kernel, backend, plane="xy")


@pytest.mark.parametrize("kernel", WALL_KERNELS)
def test_a_subset_keeps_the_plane(kernel):
    """The spectral estimate's operator on the touching particles: the same plane as the whole."""
    rng = np.random.default_rng(4)
    radii = rng.uniform(0.95, 1.05, 8)
    pos, f = rng.uniform(-5, 5, (8, 2)), rng.normal(size=(8, 2))
    pos[:, 1] = 1.0 + np.abs(pos[:, 1])
    idx = np.array([1, 4, 6])
    op = make_mobility(radii, 2, kernel, plane="xz").subset(idx)
    assert op.plane == "xz"
    np.testing.assert_array_equal(op.apply(pos[idx], f[idx]), make_mobility(radii[idx], 2, kernel, plane="xz").apply(pos[idx], f[idx]))
    assert not np.array_equal(op.apply(pos[idx], f[idx]), make_mobility(radii[idx], 2, kernel, plane="xy").apply(pos[idx], f[idx]))
