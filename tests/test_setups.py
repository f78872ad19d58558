"""Initial states (paper §2.3, Fig. 3): the three set-ups, both readings of the open geometry, files.

All lengths in units of a_p.  Independent checks: brute-force O(N^2) overlap tests, the shapes'
inequalities written out here, the paper's area fractions (~0.43-0.48), and uniform-density statistics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from powdercloud import setups
from powdercloud.facts import paper_sizes
from powdercloud.params import PhysicalParams
from powdercloud.setups import check_configuration, from_file
from powdercloud.state import Configuration

RADII_M = (1e-3, 2.5e-3, 5e-3)


def min_gap(pos: np.ndarray, radii: np.ndarray) -> float:
    """Smallest surface gap r_ij - a_i - a_j over all pairs, by brute force."""
    d = np.sqrt(((pos[:, None, :] - pos[None, :, :]) ** 2).sum(-1))
    gap = d - radii[:, None] - radii[None, :]
    gap[np.diag_indices(len(pos))] = np.inf
    return float(gap.min())


def inside_mask(config: Configuration) -> np.ndarray:
    """The shape's own inequalities for the centres, written from the set-up descriptions."""
    p, info = config.positions, config.info
    tol = 1e-12
    if config.name == "circle":
        return np.hypot(p[:, 0], p[:, 1]) <= info["R"] + tol
    if config.name == "rectangle":
        half_y = info["W"] if info["reading"] == "half" else info["W"] / 2
        return (p[:, 0] >= -info["length"] - tol) & (p[:, 0] <= tol) & (np.abs(p[:, 1]) <= half_y + tol)
    if config.name == "triangle":
        base, height = info["base"], info["height"]
        x, z = p[:, 0], p[:, 1]
        return (x >= -base - tol) & (x <= tol) & (z >= -tol) & (z <= height * (1 + x / base) + tol)
    raise AssertionError(config.name)


def paper_cases():
    for a_p in RADII_M:
        yield a_p, "circle", {}
        yield a_p, "rectangle", {"reading": "half"}
        yield a_p, "rectangle", {"reading": "full"}
        yield a_p, "triangle", {"aspect": "front"}
        yield a_p, "triangle", {"aspect": "base"}


@pytest.mark.parametrize("a_p, name, options", list(paper_cases()), ids=lambda v: str(v))
def test_paper_setups(a_p, name, options):
    """N = 2000 at the paper's sizes: no overlaps, centres inside the shape, clear of the slope in x-z,
    radii in a_p (1 +- p), area fraction near the paper's, and centres spread uniformly."""
    params = PhysicalParams(a_p=a_p)
    config = setups.make_setup(name, params=params, seed=11, **options)
    pos, radii = config.positions, config.radii
    assert config.n == 2000 and pos.shape == (2000, 2)
    assert config.plane == ("xz" if name == "triangle" else "xy")
    assert min_gap(pos, radii) >= -1e-12
    assert inside_mask(config).all()
    if name == "triangle":
        assert config.wall
        assert (pos[:, 1] >= radii - 1e-12).all()
    p = params.polydispersity
    assert radii.min() >= 1 - p and radii.max() <= 1 + p
    assert radii.min() < 1 - 0.95 * p and radii.max() > 1 + 0.95 * p  # the full range is used
    assert abs(radii.mean() - 1) < 4 * p / math.sqrt(3 * 2000)  # uniform: sd p/sqrt(3)
    # the paper's sizes (powdercloud.facts.SIZES) in units of a_p
    sizes = paper_sizes(a_p * 1e3)
    area = config.info["area"]
    phi = math.pi * float(np.sum(radii**2)) / area
    assert phi == pytest.approx(setups.area_fraction(config, area), rel=1e-14)
    if name == "circle":
        assert config.info["R"] == pytest.approx(sizes.circle_radius / a_p)
        assert area == pytest.approx(math.pi * config.info["R"] ** 2)
    elif name == "rectangle":
        assert config.info["W"] == pytest.approx(sizes.rectangle_width / a_p)
        if options["reading"] == "half":
            assert config.info["length"] == 20.0  # "10 particles" along x
            assert area == pytest.approx(20.0 * 2 * config.info["W"])
        else:
            assert phi == pytest.approx(0.5, rel=1e-12)  # x-length chosen for area fraction 0.5
    else:
        depth = sizes.triangle_depth / a_p
        assert config.info["D"] == pytest.approx(depth)
        assert area == pytest.approx(depth**2)
        height, base = (depth, 2 * depth) if options["aspect"] == "front" else (2 * depth, depth)
        assert (config.info["height"], config.info["base"]) == (pytest.approx(height), pytest.approx(base))
    if not (name == "rectangle" and options["reading"] == "full"):
        assert 0.43 <= phi <= 0.48, phi
    # uniform density: the fraction of centres in the inner half of the area is 1/2 (binomial sd
    # 0.011 for N = 2000; RSA's slight excess at the boundary is well inside 0.05)
    if name == "circle":
        inner = np.hypot(pos[:, 0], pos[:, 1]) < config.info["R"] / math.sqrt(2)
    elif name == "rectangle":
        inner = np.abs(pos[:, 1]) < np.abs(pos[:, 1]).max() / 2
    else:
        inner = pos[:, 0] > -config.info["base"] * (1 - 1 / math.sqrt(2))  # the front half of the area
    assert abs(inner.mean() - 0.5) < 0.05


@pytest.mark.parametrize("name", ["circle", "rectangle", "triangle"])
def test_replicas_are_reproducible_and_distinct(name):
    """Same (seed, replica) -> identical state; another replica or seed -> another state."""
    a = setups.make_setup(name, n=300, seed=4, replica=2)
    b = setups.make_setup(name, n=300, seed=4, replica=2)
    c = setups.make_setup(name, n=300, seed=4, replica=3)
    d = setups.make_setup(name, n=300, seed=5, replica=2)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.radii, b.radii)
    for other in (c, d):
        assert not np.array_equal(a.radii, other.radii)
        assert np.abs(a.positions - other.positions).max() > 1.0


@pytest.mark.parametrize("name", ["circle", "rectangle", "triangle"])
@pytest.mark.parametrize("n", [50, 500])
def test_other_n_keeps_area_fraction(name, n):
    """With the default size, other N scale the shape (R, D by sqrt(N/2000), W by N/2000) so the
    area fraction stays that of the paper's N = 2000 (up to the radius sampling noise)."""
    ref = setups.make_setup(name, n=2000, seed=1)
    config = setups.make_setup(name, n=n, seed=1)
    assert config.n == n
    phi_ref = setups.area_fraction(ref, ref.info["area"])
    phi = setups.area_fraction(config, config.info["area"])
    # mean a^2 has relative sd ~ 2 p / sqrt(3 n) (p = 0.05)
    assert phi == pytest.approx(phi_ref, rel=4 * 2 * 0.05 / math.sqrt(3 * n))
    assert min_gap(config.positions, config.radii) >= -1e-12
    assert inside_mask(config).all()


def test_setup_argument_errors():
    with pytest.raises(ValueError, match="set-up"):
        setups.make_setup("hexagon")
    with pytest.raises(ValueError, match="N"):
        setups.circle(0)
    with pytest.raises(ValueError, match="reading"):
        setups.rectangle(100, reading="diagonal")
    with pytest.raises(ValueError, match="aspect"):
        setups.triangle(100, aspect="tall")
    with pytest.raises(ValueError, match="radius"):
        setups.circle(10, radius=-1.0)
    rng = np.random.default_rng(0)
    with pytest.raises(RuntimeError, match="too small"):  # 200 discs cannot fit a disc of radius 5 a_p
        setups.random_packing(
            lambda p: np.hypot(p[:, 0], p[:, 1]) <= 5.0, np.full(2, -5.0), np.full(2, 5.0), np.ones(200), rng, max_candidates=200_000
        )


# --------------------------------------------------------------------------------------------------
# check_configuration and files
# --------------------------------------------------------------------------------------------------


def test_check_configuration_names_the_problem():
    pos = np.array([[0.0, 3.0], [1.9, 3.0], [6.0, 0.5]])
    radii = np.ones(3)
    with pytest.raises(ValueError, match=r"particles 0 and 1 overlap by 0\.1"):
        check_configuration(Configuration(pos, radii, "xy"))
    pos[1, 0] = 2.5
    check_configuration(Configuration(pos, radii, "xy"))  # no wall in the plane of the slope
    with pytest.raises(ValueError, match=r"particle 2 overlaps the slope z = 0 by 0\.5"):
        check_configuration(Configuration(pos, radii, "xz"))
    with pytest.raises(ValueError, match="radius of particle 1"):
        check_configuration(Configuration(pos, np.array([1.0, -1.0, 1.0]), "xy"))
    with pytest.raises(ValueError, match="NaN"):
        check_configuration(Configuration(np.array([[0.0, np.nan]]), np.ones(1), "xy"))
    with pytest.raises(ValueError, match="shape"):
        Configuration(np.zeros((3, 3)), np.ones(3), "xz")


@pytest.mark.parametrize("plane", ["xy", "xz", "xyz"])
def test_from_file_round_trip(tmp_path, plane):
    """Writing a state as columns x y [z] radius and reading it back gives it again, in units of a_p
    or in metres with a_p given; comments and comma separators are accepted."""
    config = setups.triangle(120, seed=3) if plane == "xz" else setups.circle(120, seed=3)
    pos = config.positions
    if plane == "xyz":
        pos = np.column_stack([pos, np.full(len(pos), 5.0)])
    data = np.column_stack([pos, config.radii])
    path = tmp_path / "state.txt"
    np.savetxt(path, data, header="x y radius", fmt="%.17g")
    got = from_file(path, plane)
    assert got.plane == plane and got.name == "state"
    np.testing.assert_array_equal(got.positions, pos)
    np.testing.assert_array_equal(got.radii, config.radii)
    a_p = 2.5e-3
    metres = tmp_path / "metres.csv"
    lines = ["# in metres", *(", ".join(f"{v:.17g}" for v in row * a_p) + "  # a particle" for row in data)]
    metres.write_text("\n".join(lines) + "\n")
    got = from_file(metres, plane, a_p=a_p, name="m")
    assert got.name == "m"
    np.testing.assert_allclose(got.positions, pos, rtol=1e-14)
    np.testing.assert_allclose(got.radii, config.radii, rtol=1e-14)


@pytest.mark.parametrize(
    "plane, text, message",
    [
        ("xy", "0 0 1\n3 0 1 7\n", r":2: expected 3 columns"),
        ("xyz", "0 0 1\n", r":1: expected 4 columns"),
        ("xy", "0 0 1\n3 zero 1\n", r":2: not a number"),
        ("xy", "0 0 1\n1.5 0 1\n", r"particles 0 and 1 overlap"),
        ("xz", "0 3 1\n5 0.8 1\n", r"particle 1 overlaps the slope"),
        ("xy", "0 0 1\n5 0 0\n", r"radius of particle 1"),
        ("xy", "# only a comment\n\n", r"no particles"),
        ("xy", "", r"no particles"),
    ],
)
def test_from_file_errors(tmp_path, plane, text, message):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as err:
        from_file(path, plane)
    assert str(path) in str(err.value)


def test_from_file_missing_and_bad_plane(tmp_path):
    with pytest.raises(ValueError, match="cannot read initial state"):
        from_file(tmp_path / "nowhere.txt")
    (tmp_path / "ok.txt").write_text("0 0 1\n")
    with pytest.raises(ValueError, match="plane"):
        from_file(tmp_path / "ok.txt", "yz")


def test_random_packing_no_overlaps_polydisperse():
    """RSA with a broad radius distribution (radii 0.1 ... 1.9, p = 0.9) still places no overlaps."""
    rng = np.random.default_rng(2)
    radii = rng.uniform(0.1, 1.9, 1000)  # area fraction 0.35
    radius = 60.0
    pos = setups.random_packing(lambda p: np.hypot(p[:, 0], p[:, 1]) <= radius, np.full(2, -radius), np.full(2, radius), radii, rng)
    assert min_gap(pos, radii) >= -1e-12


def test_random_packing_no_overlaps_small_before_large():
    rng = np.random.default_rng(0)
    radii = np.r_[np.full(300, 0.1), [2.0]]  # a valid input: radii are 'placed in this order'
    radius = 12.0
    pos = setups.random_packing(lambda p: np.hypot(p[:, 0], p[:, 1]) <= radius, np.full(2, -radius), np.full(2, radius), radii, rng)
    assert min_gap(pos, radii) >= -1e-12
