"""Initial conditions: the paper's three set-ups (§2.3, Fig. 3), other sizes, and states read from files.

All lengths are dimensionless, in units of the mean radius a_p.  Particles are placed by random
sequential addition (RSA) without overlap inside the shape, with radii uniform in a_p (1 ± p); every
replica is reproducible from ``(seed, replica)``.  Positions are those of the simulated plane:
``(x, y)`` in the plane of the slope, ``(x, z)`` in the vertical cross-section, where the slope
``z = 0`` is a wall and every particle starts clear of it (``z_i >= a_i``).

The paper's geometry leaves two readings open (docs/model.md):

* rectangle ``width="half"`` (default): x-length 20 a_p ("10 particles"), y in [-W, W]
  (area fraction 0.46); ``width="full"``: y in [-W/2, W/2], x-length set for area fraction 0.5.
* triangle ``aspect="front"`` (default): front face of height D perpendicular to the slope, base 2D
  on the slope; ``aspect="base"``: base D on the slope, front face 2D high.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
from numpy.typing import NDArray

from .neighbors import pairs_within
from .params import PhysicalParams, paper_sizes

__all__ = [
    "Configuration",
    "SETUPS",
    "circle",
    "rectangle",
    "triangle",
    "make_setup",
    "from_file",
    "random_radii",
    "area_fraction",
    "PAPER_N",
]

PAPER_N = 2000
_REFERENCE_A_P_MM = 5.0  # sizes for radii the paper did not run are taken from this one, in units of a_p
RECTANGLE_LENGTH = 20.0  # "the rectangle length in the x direction is fixed as 10 particles" (§2.3)


@dataclass(frozen=True)
class Configuration:
    """Positions and radii of N particles in one simulated plane (dimensionless).

    Attributes
    ----------
    positions : ndarray, shape (N, D)
        Centres in units of a_p.
    radii : ndarray, shape (N,)
        Radii in units of a_p.
    plane : {"xy", "xz", "xyz"}
        Coordinates simulated; "xz" and "xyz" have the slope z = 0 as a wall.
    name : str
        Set-up name, for manifests and plots.
    info : dict
        Shape parameters used to build it (units of a_p).
    """

    positions: NDArray[np.float64]
    radii: NDArray[np.float64]
    plane: str
    name: str = "custom"
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        dim = {"xy": 2, "xz": 2, "xyz": 3}.get(self.plane)
        if dim is None:
            raise ValueError(f"unknown plane {self.plane!r}; expected 'xy', 'xz' or 'xyz'")
        if self.positions.ndim != 2 or self.positions.shape[1] != dim:
            raise ValueError(f"plane {self.plane!r} needs positions of shape (N, {dim}), got {self.positions.shape}")
        if self.radii.shape != (len(self.positions),):
            raise ValueError(f"radii must have shape ({len(self.positions)},), got {self.radii.shape}")

    @property
    def wall(self) -> bool:
        """Whether the slope z = 0 is a wall in this plane."""
        return self.plane != "xy"

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self.radii)


def random_radii(n: int, polydispersity: float, rng: np.random.Generator) -> NDArray[np.float64]:
    """Radii uniform in [1 - p, 1 + p] (units of a_p)."""
    return rng.uniform(1.0 - polydispersity, 1.0 + polydispersity, size=n)


def area_fraction(config: Configuration, area: float) -> float:
    """Fraction of ``area`` (units of a_p^2) covered by the particles' cross-sections."""
    return float(np.pi * np.sum(config.radii**2) / area)


@numba.njit(cache=True)
def _rsa(candidates, radii, lo, cell, ncell, slots, wall, placed, count):
    """Place particles ``count..`` at the first candidates that overlap nothing; return the new count.

    ``slots`` must bound the number of non-overlapping particles whose centres share a cell.
    """
    n, dim = placed.shape
    grid = np.full((ncell[0] * ncell[1] * (ncell[2] if dim == 3 else 1), slots), -1, dtype=np.int64)
    for k in range(count):  # re-index what is already placed
        key = 0
        stride = 1
        for d in range(dim):
            key += int((placed[k, d] - lo[d]) / cell) * stride
            stride *= ncell[d]
        for s in range(slots):
            if grid[key, s] < 0:
                grid[key, s] = k
                break
    for c in range(candidates.shape[0]):
        if count == n:
            break
        r = radii[count]
        if wall and candidates[c, dim - 1] < r:
            continue
        ci = np.empty(dim, dtype=np.int64)
        for d in range(dim):
            ci[d] = int((candidates[c, d] - lo[d]) / cell)
        ok = True
        nb = 3**dim
        for o in range(nb):
            rem = o
            key = 0
            stride = 1
            inside = True
            for d in range(dim):
                cd = ci[d] + rem % 3 - 1
                rem //= 3
                if cd < 0 or cd >= ncell[d]:
                    inside = False
                key += cd * stride
                stride *= ncell[d]
            if not inside:
                continue
            for s in range(slots):
                k = grid[key, s]
                if k < 0:
                    break
                r2 = 0.0
                for d in range(dim):
                    dd = candidates[c, d] - placed[k, d]
                    r2 += dd * dd
                reach = r + radii[k]
                if r2 < reach * reach:
                    ok = False
                    break
            if not ok:
                break
        if not ok:
            continue
        placed[count] = candidates[c]
        key = 0
        stride = 1
        for d in range(dim):
            key += ci[d] * stride
            stride *= ncell[d]
        for s in range(slots):
            if grid[key, s] < 0:
                grid[key, s] = count
                break
        count += 1
    return count


def random_packing(
    inside,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    radii: NDArray[np.float64],
    rng: np.random.Generator,
    wall: bool = False,
    max_candidates: int = 50_000_000,
) -> NDArray[np.float64]:
    """Random sequential addition of spheres with centres inside a shape, without overlap.

    Parameters
    ----------
    inside : callable
        ``inside(points) -> bool mask`` for points of shape (M, D): the shape of the centres.
    lo, hi : ndarray, shape (D,)
        Bounding box of the shape.
    radii : ndarray, shape (N,)
        Radii, placed in this order.
    rng : numpy.random.Generator
    wall : bool
        Keep every particle clear of the plane where the last coordinate is 0.
    max_candidates : int
        Give up after this many trial points.

    Raises
    ------
    RuntimeError
        If the shape is too small to hold the particles at this density.
    """
    n, dim = len(radii), len(lo)
    cell = 2.0 * float(radii.max()) + 1e-9
    ncell = np.maximum(1, np.ceil((hi - lo) / cell).astype(np.int64) + 1)
    if dim == 2:
        ncell = np.append(ncell, 1)
    # centres closer than 2 r_min cannot share a cell, so at most (cell / (2 r_min) + 1)^D fit in one
    slots = int((cell / (2.0 * float(radii.min())) + 1.0) ** dim) + 1
    placed = np.zeros((n, dim))
    count, tried, batch = 0, 0, max(4096, 8 * n)
    while count < n:
        if tried > max_candidates:
            raise RuntimeError(
                f"random packing placed only {count} of {n} particles after {tried} trial points: "
                "the shape is too small for this many particles; enlarge it or lower N"
            )
        points = rng.uniform(lo, hi, size=(batch, dim))
        points = points[inside(points)]
        count = _rsa(points, radii, lo, cell, ncell, slots, wall, placed, count)
        tried += batch
    return placed


def _sizes(a_p_mm: float) -> dict[str, float]:
    """Paper sizes in units of a_p; radii the paper did not run use those of a_p = 5 mm."""
    try:
        s = paper_sizes(a_p_mm)
    except ValueError:
        s = paper_sizes(_REFERENCE_A_P_MM)
    return {
        "R": s.circle_radius / s.a_p,
        "W": s.rectangle_width / s.a_p,
        "D": s.triangle_depth / s.a_p,
    }


def _rng(seed: int, replica: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(replica)]))


def _check_n(n: int) -> None:
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"the number of particles N must be an integer >= 1, got {n!r}")


def circle(
    n: int = PAPER_N,
    radius: float | None = None,
    *,
    params: PhysicalParams | None = None,
    seed: int = 0,
    replica: int = 0,
) -> Configuration:
    """Disk of particles in the plane of the slope (paper Fig. 3a).

    Parameters
    ----------
    n : int
        Number of particles.
    radius : float, optional
        Disk radius R in units of a_p; default the paper's R / a_p for ``params.a_p``, scaled by
        sqrt(N / 2000) to keep the area fraction.
    params : PhysicalParams, optional
        Gives a_p (for the default size) and the polydispersity.
    seed, replica : int
        The replica's random stream is ``SeedSequence([seed, replica])``.
    """
    _check_n(n)
    params = params or PhysicalParams()
    if radius is None:
        radius = _sizes(params.a_p * 1e3)["R"] * math.sqrt(n / PAPER_N)
    if not radius > 0:
        raise ValueError(f"circle radius must be positive [a_p], got {radius!r}")
    rng = _rng(seed, replica)
    radii = random_radii(n, params.polydispersity, rng)
    pos = random_packing(
        lambda p: np.einsum("ij,ij->i", p, p) <= radius**2, np.array([-radius] * 2), np.array([radius] * 2), radii, rng
    )
    return Configuration(pos, radii, "xy", "circle", {"R": radius, "area": math.pi * radius**2})


def rectangle(
    n: int = PAPER_N,
    width: float | None = None,
    *,
    reading: str = "half",
    params: PhysicalParams | None = None,
    seed: int = 0,
    replica: int = 0,
) -> Configuration:
    """Band across the slope in its plane (paper Fig. 3b), front at x = 0, extending upslope.

    Parameters
    ----------
    n : int
        Number of particles.
    width : float, optional
        The paper's W in units of a_p; default the paper's W / a_p for ``params.a_p``, scaled by
        N / 2000 to keep the area fraction.
    reading : {"half", "full"}
        ``"half"``: W is the half-width (y in [-W, W]) and the x-length is 20 a_p (default);
        ``"full"``: W is the full width and the x-length gives area fraction 0.5.
    params, seed, replica
        As for :func:`circle`.
    """
    _check_n(n)
    params = params or PhysicalParams()
    if width is None:
        width = _sizes(params.a_p * 1e3)["W"] * n / PAPER_N
    if not width > 0:
        raise ValueError(f"rectangle width must be positive [a_p], got {width!r}")
    rng = _rng(seed, replica)
    radii = random_radii(n, params.polydispersity, rng)
    if reading == "half":
        half_y, length = width, RECTANGLE_LENGTH
    elif reading == "full":
        half_y = width / 2
        length = float(np.pi * np.sum(radii**2) / (0.5 * width))
    else:
        raise ValueError(f"unknown rectangle reading {reading!r}; expected 'half' or 'full'")
    lo, hi = np.array([-length, -half_y]), np.array([0.0, half_y])
    pos = random_packing(lambda p: np.ones(len(p), dtype=bool), lo, hi, radii, rng)
    info = {"W": width, "reading": reading, "length": length, "area": length * 2 * half_y}
    return Configuration(pos, radii, "xy", "rectangle", info)


def triangle(
    n: int = PAPER_N,
    depth: float | None = None,
    *,
    aspect: str = "front",
    params: PhysicalParams | None = None,
    seed: int = 0,
    replica: int = 0,
) -> Configuration:
    """Right triangle in the vertical cross-section, resting on the slope (paper Fig. 3c).

    Coordinates are (x, z); the front face is the line x = 0, perpendicular to the slope.

    Parameters
    ----------
    n : int
        Number of particles.
    depth : float, optional
        The paper's D in units of a_p; default the paper's D / a_p for ``params.a_p``, scaled by
        sqrt(N / 2000).
    aspect : {"front", "base"}
        ``"front"``: D is the height of the front face and the base is 2D (default);
        ``"base"``: the base is D and the front face 2D.
    params, seed, replica
        As for :func:`circle`.
    """
    _check_n(n)
    params = params or PhysicalParams()
    if depth is None:
        depth = _sizes(params.a_p * 1e3)["D"] * math.sqrt(n / PAPER_N)
    if not depth > 0:
        raise ValueError(f"triangle depth must be positive [a_p], got {depth!r}")
    if aspect == "front":
        height, base = depth, 2 * depth
    elif aspect == "base":
        height, base = 2 * depth, depth
    else:
        raise ValueError(f"unknown triangle aspect {aspect!r}; expected 'front' or 'base'")
    rng = _rng(seed, replica)
    radii = random_radii(n, params.polydispersity, rng)

    def inside(p: NDArray) -> NDArray:
        return p[:, 1] <= height * (1.0 + p[:, 0] / base)  # below the hypotenuse

    pos = random_packing(inside, np.array([-base, 0.0]), np.array([0.0, height]), radii, rng, wall=True)
    info = {"D": depth, "aspect": aspect, "height": height, "base": base, "area": 0.5 * height * base}
    return Configuration(pos, radii, "xz", "triangle", info)


SETUPS = {"circle": circle, "rectangle": rectangle, "triangle": triangle}


def make_setup(name: str, **kwargs) -> Configuration:
    """Build a named set-up (``"circle"``, ``"rectangle"`` or ``"triangle"``) with keyword options."""
    try:
        factory = SETUPS[name]
    except KeyError:
        raise ValueError(f"unknown set-up {name!r}; choose one of {', '.join(SETUPS)}") from None
    return factory(**kwargs)


def check_configuration(config: Configuration, tolerance: float = 1e-9) -> None:
    """Raise a ValueError naming the first problem: non-finite values, bad radii, overlaps, wall."""
    pos, radii = config.positions, config.radii
    if not np.all(np.isfinite(pos)):
        raise ValueError("positions contain NaN or infinite values")
    if not np.all(np.isfinite(radii) & (radii > 0)):
        bad = int(np.flatnonzero(~(np.isfinite(radii) & (radii > 0)))[0])
        raise ValueError(f"radius of particle {bad} is {radii[bad]!r}; radii must be positive")
    pairs = pairs_within(pos, 2 * float(radii.max()))
    if len(pairs):
        gap = np.linalg.norm(pos[pairs[:, 1]] - pos[pairs[:, 0]], axis=1) - radii[pairs].sum(axis=1)
        worst = int(np.argmin(gap))
        if gap[worst] < -tolerance:
            i, j = pairs[worst]
            raise ValueError(
                f"particles {i} and {j} overlap by {-gap[worst]:.3g} a_p; an initial state must have no overlaps"
            )
    if config.wall:
        below = radii - pos[:, -1]
        worst = int(np.argmax(below))
        if below[worst] > tolerance:
            raise ValueError(
                f"particle {worst} overlaps the slope z = 0 by {below[worst]:.3g} a_p; "
                "every particle must start with z >= its radius"
            )


def from_file(path: str | Path, plane: str = "xy", *, a_p: float | None = None, name: str | None = None) -> Configuration:
    """Read an initial state from a plain text file of columns ``x y [z] radius``.

    Lines starting with ``#`` are comments; columns may be separated by spaces or commas.

    Parameters
    ----------
    path : str or Path
        The file.
    plane : {"xy", "xz", "xyz"}
        Which coordinates the columns hold (2 for "xy"/"xz", 3 for "xyz").
    a_p : float, optional
        If given, the file is in metres and is divided by this radius [m]; else it is in units of a_p.
    name : str, optional
        Name for the configuration (default: the file's stem).

    Raises
    ------
    ValueError
        For a malformed file, a wrong column count, bad radii or overlapping particles.
    """
    path = Path(path)
    dim = {"xy": 2, "xz": 2, "xyz": 3}.get(plane)
    if dim is None:
        raise ValueError(f"unknown plane {plane!r}; expected 'xy', 'xz' or 'xyz'")
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"cannot read initial state {path}: {exc.strerror or exc}") from None
    rows = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        if len(fields) != dim + 1:
            raise ValueError(
                f"{path}:{lineno}: expected {dim + 1} columns (coordinates of plane {plane!r}, then radius), "
                f"got {len(fields)}"
            )
        try:
            rows.append([float(f) for f in fields])
        except ValueError:
            raise ValueError(f"{path}:{lineno}: not a number in {line!r}") from None
    if not rows:
        raise ValueError(f"{path}: no particles found (expected lines of 'x y radius')")
    data = np.array(rows)
    if a_p is not None:
        data /= a_p
    config = Configuration(np.ascontiguousarray(data[:, :dim]), np.ascontiguousarray(data[:, dim]), plane, name or path.stem)
    try:
        check_configuration(config)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    return config
