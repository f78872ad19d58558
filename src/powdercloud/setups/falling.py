"""A set-up beyond the slope: a spherical cloud in unbounded fluid (plane "free"), the falling cloud.

The classic test of many-body Stokes dynamics (Nitsche & Batchelor, J. Fluid Mech. 340, 161, 1997;
Metzger, Nicolas & Guazzelli, J. Fluid Mech. 580, 283, 2007): N heavy particles, uniformly random in
a ball of radius R0, settle under gravity (along -z) through a fluid with no wall anywhere.  The
cloud falls at about the Hadamard-Rybczynski speed of a drop of the suspension, leaks particles
from its rear into a vertical tail, flattens into a torus, and the torus breaks into secondary
clouds (:mod:`powdercloud.analysis.falling` measures all of it; the speed it starts at is
:func:`powdercloud.validation.references.ball_speedup`).

The ball is packed by random sequential addition at :data:`VOLUME_FRACTION` (dilute, so that the
particles are close to the point particles of the literature's simulations while their finite
size stays resolved by the RPY kernel), with the polydispersity of the paper's runs.  Lengths in
units of a_p; the cloud is centred at the origin; every replica is reproducible from
``(seed, replica)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..facts import N
from ..params import PhysicalParams
from ..state import Configuration
from .packing import random_packing, random_radii
from .shapes import _check_n, _rng

__all__ = ["VOLUME_FRACTION", "sphere"]

VOLUME_FRACTION = 0.05
"""Volume fraction of the falling cloud's packing (the literature's clouds are dilute: a few per cent)."""


def sphere(n: int = N, radius: float | None = None, *, params: PhysicalParams | None = None, seed: int = 0, replica: int = 0) -> Configuration:
    """A ball of N particles in unbounded fluid, centred at the origin (plane "free").

    Parameters
    ----------
    n : int
        Number of particles.
    radius : float, optional
        R0, the ball's radius [a_p]; the particles' centres lie within ``R0 - a_i`` of the centre, so
        that the ball holds them whole.  Default the radius at which they fill :data:`VOLUME_FRACTION`.
    params : PhysicalParams, optional
        Gives the polydispersity.
    seed, replica : int
        The replica's random stream is ``SeedSequence([seed, replica])``.

    Returns
    -------
    Configuration
        Plane "free", name "sphere"; ``info`` holds ``R`` (R0 [a_p]) and the ``volume_fraction``.
    """
    _check_n(n)
    params = params or PhysicalParams()
    rng = _rng(seed, replica)
    radii = random_radii(n, params.polydispersity, rng)
    filled = 4.0 / 3.0 * math.pi * float(np.sum(radii**3))
    if radius is None:
        radius = (filled / VOLUME_FRACTION / (4.0 / 3.0 * math.pi)) ** (1 / 3)
    inner = radius - float(radii.max())
    if not inner > 0:
        raise ValueError(f"sphere radius must exceed the largest particle radius {radii.max():.3g} a_p, got {radius!r}")
    box = np.full(3, inner)
    pos = random_packing(lambda p: np.einsum("ij,ij->i", p, p) <= inner**2, -box, box, radii, rng)
    fraction = filled / (4.0 / 3.0 * math.pi * radius**3)
    return Configuration(pos, radii, "free", "sphere", {"R": radius, "volume_fraction": fraction})
