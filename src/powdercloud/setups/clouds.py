"""Three-dimensional set-ups beyond the paper: clouds free in 3D above the slope (plane "xyz").

The paper simulated monolayers and expected the same behaviour in 3D (§4.3).  These shapes rest on
the slope z = 0 (every particle clear of it, z_i >= a_i), are packed by random sequential addition
at a volume fraction of :data:`VOLUME_FRACTION` (below RSA's jamming limit of 0.38 in 3D), and
scale with N at that fraction:

* :func:`cap`: a hemispherical cap of radius R on the slope (the 3D circle);
* :func:`box`: a box released from rest (lock release), :data:`BOX_LENGTH` = 20 a_p along x (as the
  rectangle), height H, half-width W across the slope; front face at x = 0;
* :func:`prism`: the x–z triangle (front face of height D at x = 0, base 2D) extruded across the
  slope over a half-width W.

Lengths in units of a_p; every replica is reproducible from ``(seed, replica)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..facts import RECTANGLE_LENGTH, N
from ..params import PhysicalParams
from ..state import Configuration
from .packing import random_packing, random_radii
from .shapes import _check_n, _rng

__all__ = ["VOLUME_FRACTION", "BOX_LENGTH", "cap", "box", "prism"]

VOLUME_FRACTION = 0.25
"""Volume fraction of the 3D set-ups' packings."""
BOX_LENGTH = RECTANGLE_LENGTH
"""The box's length along the slope [a_p], the rectangle's (:data:`powdercloud.facts.RECTANGLE_LENGTH`)."""


def _volume(n: int, radii: NDArray[np.float64]) -> float:
    """The volume the particles fill at :data:`VOLUME_FRACTION` [a_p^3]."""
    return float(4.0 / 3.0 * math.pi * np.sum(radii**3) / VOLUME_FRACTION)


def _positive(name: str, value: float) -> None:
    if not value > 0:
        raise ValueError(f"{name} must be positive [a_p], got {value!r}")


def cap(n: int = N, radius: float | None = None, *, params: PhysicalParams | None = None, seed: int = 0, replica: int = 0) -> Configuration:
    """Hemispherical cap of radius R resting on the slope, centred at the origin.

    Parameters
    ----------
    n : int
        Number of particles.
    radius : float, optional
        R [a_p]; default the radius whose half-ball holds N particles at :data:`VOLUME_FRACTION`.
    params : PhysicalParams, optional
        Gives the polydispersity.
    seed, replica : int
        The replica's random stream is ``SeedSequence([seed, replica])``.
    """
    _check_n(n)
    params = params or PhysicalParams()
    rng = _rng(seed, replica)
    radii = random_radii(n, params.polydispersity, rng)
    if radius is None:
        radius = (3.0 * _volume(n, radii) / (2.0 * math.pi)) ** (1 / 3)
    _positive("cap radius", radius)
    pos = random_packing(
        lambda p: np.einsum("ij,ij->i", p, p) <= radius**2,
        np.array([-radius, -radius, 0.0]),
        np.array([radius, radius, radius]),
        radii,
        rng,
        wall=True,
    )
    return Configuration(pos, radii, "xyz", "cap", {"R": radius, "volume": 2.0 / 3.0 * math.pi * radius**3})


def box(
    n: int = N, width: float | None = None, *, height: float = BOX_LENGTH, params: PhysicalParams | None = None, seed: int = 0, replica: int = 0
) -> Configuration:
    """Box on the slope, x in [-20, 0], y in [-W, W], z in [0, H] (a lock release).

    Parameters
    ----------
    n : int
    width : float, optional
        Half-width W [a_p]; default the one that holds N particles at :data:`VOLUME_FRACTION`.
    height : float
        H [a_p].
    params, seed, replica
        As for :func:`cap`.
    """
    _check_n(n)
    _positive("box height", height)
    params = params or PhysicalParams()
    rng = _rng(seed, replica)
    radii = random_radii(n, params.polydispersity, rng)
    if width is None:
        width = _volume(n, radii) / (2.0 * BOX_LENGTH * height)
    _positive("box half-width", width)
    lo, hi = np.array([-BOX_LENGTH, -width, 0.0]), np.array([0.0, width, height])
    pos = random_packing(lambda p: np.ones(len(p), dtype=bool), lo, hi, radii, rng, wall=True)
    return Configuration(pos, radii, "xyz", "box", {"W": width, "height": height, "length": BOX_LENGTH, "volume": 2.0 * width * BOX_LENGTH * height})


def prism(
    n: int = N, depth: float | None = None, *, width: float | None = None, params: PhysicalParams | None = None, seed: int = 0, replica: int = 0
) -> Configuration:
    """The x–z triangle (front face of height D at x = 0, base 2D on the slope) extruded over y in [-W, W].

    Parameters
    ----------
    n : int
    depth : float, optional
        D [a_p]; default 20 (N / 2000)^(1/3).
    width : float, optional
        Half-width W [a_p]; default the one that holds N particles at :data:`VOLUME_FRACTION`.
    params, seed, replica
        As for :func:`cap`.
    """
    _check_n(n)
    params = params or PhysicalParams()
    rng = _rng(seed, replica)
    radii = random_radii(n, params.polydispersity, rng)
    depth = 20.0 * (n / N) ** (1 / 3) if depth is None else depth
    _positive("prism depth", depth)
    height, base = depth, 2.0 * depth
    if width is None:
        width = _volume(n, radii) / (2.0 * 0.5 * height * base)
    _positive("prism half-width", width)

    def inside(p: NDArray) -> NDArray:
        return p[:, 2] <= height * (1.0 + p[:, 0] / base)

    pos = random_packing(inside, np.array([-base, -width, 0.0]), np.array([0.0, width, height]), radii, rng, wall=True)
    return Configuration(
        pos, radii, "xyz", "prism", {"D": depth, "W": width, "height": height, "base": base, "volume": 0.5 * height * base * 2.0 * width}
    )
