"""The paper's three set-ups (§2.3, Fig. 3): circle, rectangle and triangle, packed at random.

All lengths are dimensionless, in units of the mean radius a_p.  Particles are placed by random
sequential addition without overlap inside the shape (:mod:`.packing`), with radii uniform in
a_p (1 ± p); every replica is reproducible from ``(seed, replica)``.

The paper's geometry leaves two readings open (docs/model.md):

* rectangle ``reading="half"`` (default): x-length 20 a_p ("10 particles"), y in [-W, W]
  (area fraction 0.46); ``reading="full"``: y in [-W/2, W/2], x-length set for area fraction 0.5.
* triangle ``aspect="front"`` (default): front face of height D perpendicular to the slope, base 2D
  on the slope; ``aspect="base"``: base D on the slope, front face 2D high.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..facts import RECTANGLE_LENGTH, N, paper_sizes
from ..params import PhysicalParams
from ..state import Configuration
from .packing import random_packing, random_radii

__all__ = ["circle", "rectangle", "triangle"]

_REFERENCE_A_P_MM = 5.0  # sizes for radii the paper did not run are taken from this one, in units of a_p


def _sizes(a_p_mm: float) -> dict[str, float]:
    """Paper sizes in units of a_p; radii the paper did not run use those of a_p = 5 mm."""
    try:
        s = paper_sizes(a_p_mm)
    except ValueError:
        s = paper_sizes(_REFERENCE_A_P_MM)
    return {"R": s.circle_radius / s.a_p, "W": s.rectangle_width / s.a_p, "D": s.triangle_depth / s.a_p}


def _rng(seed: int, replica: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(replica)]))


def _check_n(n: int) -> None:
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"the number of particles N must be an integer >= 1, got {n!r}")


def circle(n: int = N, radius: float | None = None, *, params: PhysicalParams | None = None, seed: int = 0, replica: int = 0) -> Configuration:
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
        radius = _sizes(params.a_p * 1e3)["R"] * math.sqrt(n / N)
    if not radius > 0:
        raise ValueError(f"circle radius must be positive [a_p], got {radius!r}")
    rng = _rng(seed, replica)
    radii = random_radii(n, params.polydispersity, rng)
    pos = random_packing(lambda p: np.einsum("ij,ij->i", p, p) <= radius**2, np.array([-radius] * 2), np.array([radius] * 2), radii, rng)
    return Configuration(pos, radii, "xy", "circle", {"R": radius, "area": math.pi * radius**2})


def rectangle(
    n: int = N, width: float | None = None, *, reading: str = "half", params: PhysicalParams | None = None, seed: int = 0, replica: int = 0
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
        width = _sizes(params.a_p * 1e3)["W"] * n / N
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
    n: int = N, depth: float | None = None, *, aspect: str = "front", params: PhysicalParams | None = None, seed: int = 0, replica: int = 0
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
        depth = _sizes(params.a_p * 1e3)["D"] * math.sqrt(n / N)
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
