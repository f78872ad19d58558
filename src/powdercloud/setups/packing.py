"""Random sequential addition (RSA) of spheres inside a shape, without overlap, and the radii drawn.

Used by every named set-up (:mod:`powdercloud.setups.shapes`), and public for initial states of your
own (lengths in units of a_p).  An ellipse of 300 particles in the plane of the slope, ready for
:func:`powdercloud.runs.start`::

    >>> import numpy as np
    >>> from powdercloud import runs, setups
    >>> from powdercloud.state import Configuration
    >>> rng = np.random.default_rng(0)
    >>> radii = setups.random_radii(300, 0.05, rng)                 # a_p (1 +- 0.05)
    >>> inside = lambda p: (p[:, 0] / 40) ** 2 + (p[:, 1] / 20) ** 2 < 1     # semi-axes 40 and 20 a_p
    >>> positions = setups.random_packing(inside, np.array([-40.0, -20.0]), np.array([40.0, 20.0]), radii, rng)
    >>> run = runs.start(Configuration(positions, radii, "xy", "ellipse"), "runs/ellipse")
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ..state import Configuration

__all__ = ["random_radii", "area_fraction", "random_packing"]


def random_radii(n: int, polydispersity: float, rng: np.random.Generator) -> NDArray[np.float64]:
    """Radii uniform in [1 - p, 1 + p] (units of a_p), as the paper draws them (§2.3).

    Parameters
    ----------
    n : int
        Number of particles.
    polydispersity : float
        p, in [0, 1) (:attr:`powdercloud.params.PhysicalParams.polydispersity`; the paper's 0.05).
    rng : numpy.random.Generator
        The random stream (e.g. ``np.random.default_rng(seed)``).

    Returns
    -------
    ndarray, shape (n,)
        Radii in units of a_p.
    """
    return rng.uniform(1.0 - polydispersity, 1.0 + polydispersity, size=n)


def area_fraction(config: Configuration, area: float) -> float:
    """Fraction of ``area`` (units of a_p^2) covered by the particles' cross-sections."""
    return float(np.pi * np.sum(config.radii**2) / area)


MAX_SLOTS = 1024
"""The most particles the packing's cells are sized to hold, ``(r_max / r_min + 1)^D``: a spread of
radii beyond it (about 31 in 2D, 9 in 3D) would make the packing's grid too large to fill."""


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

    Uniform trial points in the box ``[lo, hi]`` that fall inside the shape are taken in turn, each
    particle at the first that overlaps no particle already placed (module docstring: an example).

    Parameters
    ----------
    inside : callable
        ``inside(points) -> bool mask`` for points of shape (M, D) [a_p]: the shape of the centres.
    lo, hi : ndarray, shape (D,)
        Bounding box of the shape [a_p]; D = 2 for the planes xy and xz, 3 for xyz.
    radii : ndarray, shape (N,)
        Radii [a_p], placed in this order (e.g. :func:`random_radii`).
    rng : numpy.random.Generator
        The random stream.
    wall : bool
        Keep every particle clear of the plane where the last coordinate is 0 (the slope, for the
        planes xz and xyz): its centre at least its radius above it.
    max_candidates : int
        Give up after this many trial points.

    Returns
    -------
    ndarray, shape (N, D)
        The centres [a_p]; with ``radii``, a :class:`~powdercloud.state.Configuration`.

    Raises
    ------
    RuntimeError
        If the shape is too small to hold the particles at this density.
    ValueError
        If the radii are too spread to pack (:data:`MAX_SLOTS`).
    """
    n, dim = len(radii), len(lo)
    spread = float(radii.max()) / float(radii.min())
    if (spread + 1.0) ** dim > MAX_SLOTS:
        most = MAX_SLOTS ** (1.0 / dim) - 1.0
        raise ValueError(
            f"radii from {float(radii.min()):.3g} to {float(radii.max()):.3g} a_p (largest over smallest {spread:.3g}) are too "
            f"spread for the random packing, which would take for ever; keep that ratio below {most:.3g} in {dim}D "
            f"(a polydispersity below {(most - 1.0) / (most + 1.0):.3g})"
        )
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
