"""The near-wall kernel (rpy-wall-lub): its self-mobilities against the exact results (Brenner's table and
series normal to the wall; the exact torque-free mobility along it, Goldman, Cox & Brenner near contact,
Faxén far away), its blend smooth, its construction from rpy-wall, and the whole mobility symmetric and
positive definite with particles touching the wall and each other."""

from __future__ import annotations

import math

import numpy as np
import pytest

from powdercloud.method import Method
from powdercloud.mobility import make_mobility
from powdercloud.mobility.wall_lub import BLEND, MIN_GAP, brenner_normal, gcb_parallel, parallel_mobility, self_mobility
from powdercloud.params import PhysicalParams
from powdercloud.simulation import simulate
from powdercloud.state import Configuration

BRENNER_TABLE = {0.5: 9.2518, 1.0: 3.0361, 1.5: 1.8375, 2.0: 1.4129, 2.5: 1.2220}
"""The drag normal to the wall over Stokes', lambda, at cosh(alpha) = h / a (Brenner 1961, Table 1)."""

PARALLEL_EXACT = {
    0.003: 0.25117,
    0.01: 0.29612,
    0.02: 0.32983,
    0.05: 0.38703,
    0.1: 0.44305,
    0.2: 0.51279,
    0.5: 0.62681,
    1.0: 0.72321,
    2.0: 0.81489,
    5.0: 0.90669,
    10.0: 0.94895,
}
"""The mobility along the wall of a sphere free to rotate, over the free one, by gap / a: the 2 x 2
resistance of O'Neill's translating sphere (Mathematika 11, 67, 1964) and Dean & O'Neill's rotating one
(Mathematika 10, 13, 1963), both bispherical series, inverted.  Computed to 5 digits; the translating
force so computed is O'Neill's tabulated one to all its digits (1.0591, 1.1738, 1.5675, 2.1515, 2.6475,
3.7863 at alpha = 3, 2, 1, 0.5, 0.3, 0.1, as Ainley et al., J. Comput. Phys. 227, 4600, 2008, list them)."""


def brenner_series(h: float) -> float:
    """Brenner's (1961) series for lambda as he writes it (direct sinh form; moderate alpha only)."""
    alpha = math.acosh(h)
    n = np.arange(1.0, min(int(60 / alpha) + 20, int(340 / alpha)))
    num = 2 * np.sinh((2 * n + 1) * alpha) + (2 * n + 1) * np.sinh(2 * alpha)
    den = 4 * np.sinh((n + 0.5) * alpha) ** 2 - (2 * n + 1) ** 2 * np.sinh(alpha) ** 2
    return 4 / 3 * math.sinh(alpha) * float(np.sum(n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (num / den - 1)))


def lone(h: float, kernel: str = "rpy-wall-lub") -> np.ndarray:
    """A lone unit sphere's (parallel, normal) mobility at height h, over the free one."""
    v = make_mobility(np.ones(1), 3, kernel, plane="xyz").apply(np.array([[0.0, 0.0, h]]), np.array([[1.0, 0.0, 1.0]]))[0]
    return v[[0, 2]] * 6 * math.pi


def dense(kernel: str, pos: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """The 3N x 3N mobility matrix, column by column (in double: the tests compare it to rounding)."""
    op = make_mobility(radii, 3, kernel, plane="xyz", precision="double")
    return np.column_stack([op.apply(pos, e.reshape(-1, 3)).ravel() for e in np.eye(3 * len(pos))])


def test_normal_is_brenners_exact_result():
    for alpha, lam in BRENNER_TABLE.items():
        assert 1 / brenner_normal(math.cosh(alpha)) == pytest.approx(lam, rel=1e-4)
    for gap in (0.1, 0.5, 1.0, 3.0):  # the issue asks 5 % at 0.1, 0.5 and 1 a: it is the series
        assert lone(1 + gap)[1] == pytest.approx(1 / brenner_series(1 + gap), rel=1e-10)
    assert lone(1.1, "rpy-wall")[1] > 3 * lone(1.1)[1]  # the RPY-level kernel: 0.275 where the exact is 0.0873
    for gap in (1e-3, 1e-2):  # the lubrication limit (Cox & Brenner 1967)
        assert 1 / brenner_normal(1 + gap) == pytest.approx(1 / gap + math.log(1 / gap) / 5 + 0.971, rel=1e-4)
    assert brenner_normal(1e6) == pytest.approx(1 - 9 / 8 * 1e-6, rel=1e-12)  # far: Lorentz's reflection


def test_parallel_is_the_exact_torque_free_mobility():
    """Within 0.9 % of the exact result at every gap (0.3 % below 0.01 a and above 1 a); Goldman, Cox &
    Brenner's near-contact form below BLEND[0] and within 3.5 % of it to 0.1 a; Faxén's series above BLEND[1]."""
    for gap, exact in PARALLEL_EXACT.items():
        tol = 0.003 if gap <= 0.01 or gap >= 1 else 0.009
        assert parallel_mobility(1 + gap) == pytest.approx(exact, rel=tol), gap
    for gap in np.geomspace(1e-3, BLEND[0], 5):
        assert parallel_mobility(1 + gap) == pytest.approx(gcb_parallel(gap), rel=1e-12)
    for gap in np.geomspace(BLEND[0], 0.1, 5):
        assert parallel_mobility(1 + gap) == pytest.approx(gcb_parallel(gap), rel=0.035)
    for h in (1 + BLEND[1], 3.0, 10.0, 100.0):
        x = 1 / h
        assert lone(h)[0] == pytest.approx(1 - 9 / 16 * x + x**3 / 8 - 45 / 256 * x**4 - x**5 / 16, rel=1e-12)


def test_the_blend_is_smooth_and_monotonic():
    h = 1 + np.geomspace(MIN_GAP, 50, 2000)
    par = np.array([parallel_mobility(x) for x in h])
    nor = np.array([brenner_normal(x) for x in h])
    assert np.all(np.diff(par) > 0) and np.all(np.diff(nor) > 0) and par[-1] < 1 and nor[-1] < 1
    for gap in BLEND:  # one-sided slopes in ln(gap) meet at both ends of the blend
        step = 1e-5 * gap
        left = (parallel_mobility(1 + gap) - parallel_mobility(1 + gap - step)) / step
        right = (parallel_mobility(1 + gap + step) - parallel_mobility(1 + gap)) / step
        assert right == pytest.approx(left, rel=1e-3)


def test_self_terms_are_exact_and_the_kernel_is_rpy_wall_far_away():
    rest = self_mobility(1 + MIN_GAP)
    for h in (1.0, 0.97, 1.0 + MIN_GAP / 2):  # resting on the slope or pressed into it: the roughness gap
        np.testing.assert_allclose(lone(h), rest, rtol=1e-13)
    for h in np.geomspace(1.0 + MIN_GAP, 200, 60):  # the damping needs mu <= mu_SB: it holds everywhere
        assert np.all(lone(h) <= lone(h, "rpy-wall"))
        np.testing.assert_allclose(lone(h), self_mobility(h), rtol=1e-13)
    rng = np.random.default_rng(5)
    pos = np.column_stack([rng.uniform(-6, 6, (8, 2)), rng.uniform(30, 40, 8)])
    radii = rng.uniform(0.95, 1.05, 8)
    lub, sb = dense("rpy-wall-lub", pos, radii), dense("rpy-wall", pos, radii)
    assert np.abs(lub - sb).max() < 1e-6 * np.abs(sb).max()  # Faxén's x^4 term, (45/256) / 30^4


def test_construction_from_rpy_wall():
    """M = C M_SB C + D with the Swan-Brady matrix at heights max(z, a), c = mu / mu_SB, D = mu - c^2 mu_SB."""
    rng = np.random.default_rng(6)
    n = 12
    radii = rng.uniform(0.95, 1.05, n)
    pos = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(0.97, 3.0, n) * radii])
    clamped = pos.copy()
    clamped[:, 2] = np.maximum(pos[:, 2], radii)
    sb = dense("rpy-wall", clamped, radii)
    mu = np.array([self_mobility(z / a) for z, a in zip(clamped[:, 2], radii)])[:, [0, 0, 1]].ravel()
    mu_sb = np.diag(sb) * 6 * math.pi * np.repeat(radii, 3)
    c = mu / mu_sb
    expected = c[:, None] * sb * c[None, :] + np.diag((mu - c**2 * mu_sb) / (6 * math.pi * np.repeat(radii, 3)))
    np.testing.assert_allclose(dense("rpy-wall-lub", pos, radii), expected, rtol=0, atol=1e-14)


def _touching(rng: np.random.Generator, n: int, layers: bool) -> tuple[np.ndarray, np.ndarray]:
    """n spheres of radii 0.95-1.05 on a close-packed lattice 1.9 apart (neighbours overlap by up to 10 %),
    jittered, on the wall (pressed into it by up to 3 %) and, with ``layers``, some in a second layer
    resting in the hollows of the first."""
    k = int(math.ceil(math.sqrt(n))) + 1
    sites = [(1.9 * (i + 0.5 * (j % 2)), 1.9 * j * math.sqrt(3) / 2, 0.0) for i in range(k) for j in range(k)]
    if layers:
        sites += [(x + 0.95, y + 0.55, 1.55) for x, y, _ in sites]
    pick = np.array(sites)[rng.choice(len(sites), n, replace=False)]
    radii = rng.uniform(0.95, 1.05, n)
    pos = pick + np.column_stack([rng.normal(0, 0.03, (n, 2)), radii * rng.uniform(0.97, 1.0, n)])
    return pos, radii


@pytest.mark.parametrize("layers", [False, True])
def test_symmetric_and_positive_definite_touching_the_wall_and_each_other(layers):
    rng = np.random.default_rng(7 + layers)
    for n in (20, 50, 100):
        pos, radii = _touching(rng, n, layers)
        m = dense("rpy-wall-lub", pos, radii)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-14 * np.abs(m).max())
        eig = np.linalg.eigvalsh(0.5 * (m + m.T)) * 6 * math.pi
        assert eig.min() > 1e-3, (n, eig.min())
        # the exact self terms in rpy-wall's matrix without the damping of the pairs are not:
        naive = dense("rpy-wall", pos, radii)
        idx = np.arange(3 * n)
        naive[idx, idx] = m[idx, idx]
        assert np.linalg.eigvalsh(naive).min() < 0


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_a_lone_sphere_on_the_slope_runs_at_its_exact_speed(plane):
    """In a run: a sphere resting on the slope slides at mu_par(MIN_GAP) v_s (0.297 v_s; rpy-wall 0.5)."""
    params = PhysicalParams(a_p=5e-3)
    at_rest = np.array([[0.0, 1.0 if plane == "xz" else 0.0]])
    config = Configuration(at_rest, np.array([1.0]), plane)
    unit = params.time_unit
    traj = simulate(config, params, t_end=60 * unit, frame_interval=30 * unit, method=Method(kernel="rpy-wall-lub", integrator="euler"))
    frames = [traj.frames[0].positions[0, 0], traj.frames[-1].positions[0, 0]]
    speed = (frames[1] - frames[0]) / (traj.frames[-1].time - traj.frames[0].time)
    assert speed == pytest.approx(self_mobility(1 + MIN_GAP)[0] * params.v_s_dimensionless, rel=1e-3)


@pytest.mark.parametrize("gap", [0.01, 0.1, 0.5, 1.0, 3.0])
def test_self_terms_against_the_validation_pages_independent_exact_solutions(gap):
    """A second implementation: the validation page's Brenner series and O'Neill / Dean & O'Neill
    solver (powdercloud.validation.nearwall), written apart from this kernel."""
    from powdercloud.validation.checks import wall_self_mobility
    from powdercloud.validation.nearwall import brenner_normal, oneill_parallel

    parallel, normal = wall_self_mobility("rpy-wall-lub", 1 + gap)
    assert normal == pytest.approx(brenner_normal(1 + gap), rel=1e-6)  # the same series, summed apart
    assert parallel == pytest.approx(oneill_parallel(1 + gap), rel=0.01)


@pytest.mark.parametrize("plane", ["xy", "xz"])
@pytest.mark.parametrize("roughness", [0.003, 0.1])
def test_the_roughness_option_sets_a_resting_spheres_speed_to_the_exact_one_at_that_gap(plane, roughness):
    """``min_gap``: a sphere resting on the slope (or pressed into it) slides at the exact torque-free
    mobility of a sphere at that gap (O'Neill's and Dean & O'Neill's values, PARALLEL_EXACT), and the
    option travels with the operator's subsets."""
    radii = np.array([1.0, 1.05])
    pos = np.array([[0.0, 0.0, 0.97], [10.0, 0.0, 1.05]])  # pressed into the slope; resting on it
    op = make_mobility(radii, 3, "rpy-wall-lub", "numba", precision="double", min_gap=roughness)
    assert op.options == {"precision": "double", "min_gap": roughness}
    lone = op.subset([0]).apply(pos[:1], np.array([[1.0, 0.0, 0.0]]))[0, 0] * 6 * math.pi
    assert lone == pytest.approx(PARALLEL_EXACT[roughness], rel=0.01)
    assert lone == pytest.approx(self_mobility(1 + roughness, roughness)[0], rel=1e-12)
    both = op.apply(pos, np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))[1, 0] * 6 * math.pi * 1.05
    assert both == pytest.approx(PARALLEL_EXACT[roughness], rel=0.02)  # its neighbour 10 a away barely moves it


def test_the_roughness_is_checked_and_belongs_to_the_near_wall_kernel_alone():
    from powdercloud.config import ConfigError, RunConfig, apply_overrides, config_from_dict
    from powdercloud.mobility import resolved_options

    base = RunConfig().to_dict()
    with pytest.raises(ValueError, match="min_gap.*must be in"):
        make_mobility(np.ones(2), 3, "rpy-wall-lub", "numba", min_gap=0.0)
    with pytest.raises(ConfigError, match="no option min_gap"):
        config_from_dict(apply_overrides(base, {"run.backend_options": {"min_gap": 0.1}}))
    run = config_from_dict(apply_overrides(base, {"run.kernel": "rpy-wall-lub", "run.backend_options": {"min_gap": 0.1}})).run
    assert resolved_options(run.backend, run.kernel, run.backend_options) == {"precision": "mixed", "min_gap": 0.1}
    assert resolved_options(run.backend, "rpy-wall-lub", {}) == {"precision": "mixed", "min_gap": MIN_GAP}
