"""The wall mobility that is right at small gaps (kernel ``"rpy-wall-lub"``): ``rpy-wall`` with the exact
self-mobilities of a sphere near a no-slip wall, its pair terms damped so that it stays positive definite.

The RPY-level wall mobility (Swan & Brady, Phys. Fluids 19, 113306, 2007; :mod:`.wall`) keeps the
reflections between a sphere and the wall to (a/h)^3 and so misses the lubrication in a thin gap: at a
gap of 0.1 a it makes a sphere 3x too mobile normal to the wall and, at contact, leaves it half its free
mobility along it, where the exact mobility goes to zero like 1 / ln.  This kernel is

    M = C M_SB C + D,   C = diag(c_i),   c_i = min(mu_i / mu_SB,i, 1),   D = diag(mu_i - c_i^2 mu_SB,i),

per particle and per direction (two along the wall, one normal to it), with ``M_SB`` the Swan-Brady
mobility of ``rpy-wall`` at the heights ``max(z_i, a_i)`` (for the pairs' separations too), ``mu_SB,i``
its self-mobility and ``mu_i`` the exact one (lengths in units of a, mobilities over 1/(6π μ a)):

* normal to the wall: Brenner's exact series (Chem. Eng. Sci. 16, 242-251, 1961), :func:`brenner_normal`;
* along the wall, the sphere free to rotate: the near-contact resistances of Goldman, Cox & Brenner
  (Chem. Eng. Sci. 22, 637-651, 1967; from O'Neill, Mathematika 11, 67-74, 1964 and Dean & O'Neill,
  Mathematika 10, 13-24, 1963) with the couple eliminated, :func:`gcb_parallel`, blended into Faxén's
  series (Happel & Brenner, Low Reynolds Number Hydrodynamics, 1965, Eq. 7-4.28), :func:`faxen_parallel`,
  between the gaps :data:`BLEND` by a quintic step in ln(gap): :func:`parallel_mobility`, within 0.9 %
  of the exact torque-free result (O'Neill's and Dean & O'Neill's resistances inverted) at every gap.

The self blocks are thus exactly ``mu_i``; ``M`` is symmetric, and positive definite wherever ``M_SB``
is (``C`` is invertible and ``D`` >= 0), which holds for spheres on or pressed slightly into the wall
and overlapping each other (tests/test_wall_lub.py): the damping is the generalisation of the one
libMobility and RigidMultiblobsWall apply to blobs that overlap the wall (Usabiaga et al., J. Chem.
Phys. 146, 134104, 2017), ``B M B`` with ``B = z / a``.  With ``c = mu / mu_SB`` (rather than its square
root, which would need no D) the flow of the other particles moves a sphere near contact as the exact
results scale: by ~4 / ln(a / gap) along the wall (Goldman, Cox & Brenner, Chem. Eng. Sci. 22,
653-660, 1967, give 3.7 / ln for a sphere in a shear flow) and in proportion to the gap normal to it
(docs/model.md: the construction, its errors and its limits).

Gaps below the roughness ``min_gap`` (the operator's option, default :data:`MIN_GAP`; a sphere resting
on the slope, or pressed into it by the contact spring) count as that gap: without it a sphere touching
the wall could not move along it.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from .direct import DEFAULT_PRECISION
from .wall import WallMobility, self_wall

__all__ = [
    "MIN_GAP",
    "BLEND",
    "LubricatedWallMobility",
    "brenner_normal",
    "gcb_parallel",
    "faxen_parallel",
    "parallel_mobility",
    "self_mobility",
    "damping",
]

MIN_GAP = 0.01
"""The default smallest gap between a sphere and the wall the mobility sees, in units of its radius: the
roughness (the operator's option ``min_gap``).  A sphere resting on the slope has 0.296 of its free
mobility along it and 0.0098 normal to it (0.220 and 0.0010 at a gap of 0.001, 0.442 and 0.087 at 0.1)."""

BLEND = (0.01, 1.2)
"""The gaps (in units of a) between which the parallel mobility passes from Goldman, Cox & Brenner's
near-contact form (below) to Faxén's series (above)."""


@numba.njit(cache=True)
def brenner_normal(h):
    """The exact mobility of a sphere moving normal to the wall, over its free mobility (Brenner 1961).

    ``1 / lambda`` with ``cosh(alpha) = h`` and ``lambda = (4/3) sinh(alpha) sum_n n(n+1)/((2n-1)(2n+3))
    [(2 sinh((2n+1)alpha) + (2n+1) sinh(2 alpha)) / (4 sinh^2((n+1/2)alpha) - (2n+1)^2 sinh^2(alpha)) - 1]``,
    each bracket written with ``e = exp(-(2n+1) alpha)`` so that it neither overflows nor cancels; the
    terms fall like ``e``, and the sum stops when they no longer change it.

    Parameters
    ----------
    h : float
        Height of the centre above the wall, in units of the radius, > 1.

    Returns
    -------
    float
        The mobility normal to the wall over 1 / (6π μ a).
    """
    alpha = math.acosh(h)
    s1 = math.sinh(alpha)
    s2 = math.sinh(2.0 * alpha)
    total = 0.0
    n = 1
    while True:
        k = 2.0 * n + 1.0
        e = math.exp(-k * alpha)
        bracket = e * (k * s2 + 2.0 + k * k * s1 * s1 - 2.0 * e) / ((1.0 - e) ** 2 - k * k * s1 * s1 * e)
        term = n * (n + 1.0) / ((2.0 * n - 1.0) * (2.0 * n + 3.0)) * bracket
        total += term
        if k * alpha > 2.0 and term <= 1e-17 * total:
            break
        n += 1
    return 1.0 / (4.0 / 3.0 * s1 * total)


@numba.njit(cache=True)
def gcb_parallel(gap):
    """The mobility along the wall of a sphere free to rotate, near contact (Goldman, Cox & Brenner 1967).

    Their lubrication forms, with ``l = ln(gap / a)``: translating, force ``(8/15) l - 0.9588`` (in 6π μ a U)
    and couple ``-l/10 - 0.1895`` (in 8π μ a² U); rotating, force ``-(2/15) l - 0.2526`` (in 6π μ a² Ω) and
    couple ``(2/5) l - 0.3817`` (in 8π μ a³ Ω).  With no couple the force is ``6π μ a U (f_t - f_r c_t / c_r)``.
    Within 0.2 % of the exact result at a gap of 0.01 a, 2.7 % at 0.08 a; only for gaps below ~1.5 a
    (beyond, its denominator vanishes).

    Parameters
    ----------
    gap : float
        The gap between the sphere and the wall, in units of the radius, > 0.

    Returns
    -------
    float
        The mobility along the wall over 1 / (6π μ a).
    """
    ell = math.log(gap)
    force_t = 8.0 / 15.0 * ell - 0.9588
    force_r = -2.0 / 15.0 * ell - 0.2526
    couple_t = -0.1 * ell - 0.1895
    couple_r = 0.4 * ell - 0.3817
    return -couple_r / (force_t * couple_r - force_r * couple_t)


@numba.njit(cache=True)
def faxen_parallel(h):
    """Faxén's series for the mobility along the wall, ``1 - 9/16 x + 1/8 x^3 - 45/256 x^4 - 1/16 x^5``,
    ``x = a / h`` (h: the centre's height in units of a), over the free mobility; within 0.1 % of the
    exact result above h = 2.5 a, 4.4 % too small at h = 1.11 a."""
    x = 1.0 / h
    x3 = x * x * x
    return 1.0 - 9.0 / 16.0 * x + x3 / 8.0 - 45.0 / 256.0 * x3 * x - x3 * x * x / 16.0


@numba.njit(cache=True)
def parallel_mobility(h):
    """The mobility along the wall of a sphere free to rotate at height ``h`` (in units of a, > 1), over
    the free one: :func:`gcb_parallel` below the gap ``BLEND[0]``, :func:`faxen_parallel` above
    ``BLEND[1]``, and between them ``w gcb + (1 - w) faxen`` with ``w = 1 - s^3 (10 - 15 s + 6 s^2)``,
    ``s = ln(gap / BLEND[0]) / ln(BLEND[1] / BLEND[0])`` (twice continuously differentiable).  Within
    0.9 % of the exact result of O'Neill (1964) and Dean & O'Neill (1963) at every gap, within 0.2 %
    below 0.01 a and above 1.5 a (docs/model.md)."""
    gap = h - 1.0
    lo, hi = BLEND
    if gap <= lo:
        return gcb_parallel(gap)
    if gap >= hi:
        return faxen_parallel(h)
    s = math.log(gap / lo) / math.log(hi / lo)
    w = 1.0 - s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
    return w * gcb_parallel(gap) + (1.0 - w) * faxen_parallel(h)


@numba.njit(cache=True)
def self_mobility(h, min_gap=MIN_GAP):
    """The exact self-mobility (parallel, normal) of a sphere at height ``h`` (in units of a) over its free
    one, gaps below ``min_gap`` (the roughness, in units of a) counting as it (the kernel's; a sphere
    pressed into the wall too)."""
    h = max(h, 1.0 + min_gap)
    return parallel_mobility(h), brenner_normal(h)


@numba.njit  # not cached: it inlines wall.self_wall, whose changes numba's cache would not see
def damping(z, radii, min_gap, scale, extra):
    """The kernel's per-particle factors (module docstring), for heights ``z`` (>= the radii), radii and
    the roughness ``min_gap`` (in units of the radius).

    Fills ``scale`` (3, N) with ``c`` and ``extra`` (3, N) with ``D``, in the units of the mobility
    (1 / (6π a) for the free one), x and y along the wall, z normal to it.  Particles at the same gap
    share the series: those resting on the wall cost one.
    """
    last_h = -1.0
    par = nor = 0.0
    for i in range(z.shape[0]):
        h = max(z[i] / radii[i], 1.0 + min_gap)
        if h != last_h:
            par, nor = self_mobility(h, min_gap)
            last_h = h
        sb_par, sb_nor = self_wall(z[i], radii[i])  # in units of 1 / (8π a): mu_SB = 1 + (3/4) sb
        free = 1.0 / (6.0 * math.pi * radii[i])
        for k in range(3):
            exact, sb = (par, 1.0 + 0.75 * sb_par) if k < 2 else (nor, 1.0 + 0.75 * sb_nor)
            c = min(exact / sb, 1.0)
            scale[k, i] = c
            extra[k, i] = (exact - c * c * sb) * free


class LubricatedWallMobility(WallMobility):
    """The ``rpy-wall-lub`` mobility: :class:`~.wall.WallMobility`'s direct sum, congruent to the exact
    self-mobilities near the wall (module docstring).  A class of the back ends ``numba`` and ``auto``
    (:mod:`.registry`); the planes as for ``rpy-wall``.

    Parameters
    ----------
    radii, dim, kernel, precision
        As for :class:`~.wall.WallMobility`.
    min_gap : float
        The slope's roughness: the smallest gap between a sphere and the slope the mobility sees, in
        units of the sphere's radius, in (0, 1]. Default :data:`MIN_GAP` (0.01).
    """

    kernels = ("rpy-wall-lub",)

    def __init__(self, radii, dim: int, kernel=None, precision: str = DEFAULT_PRECISION, min_gap: float = MIN_GAP, **options: Any) -> None:
        super().__init__(radii, dim, kernel, precision=precision, **options)
        min_gap = float(min_gap)
        if not 0.0 < min_gap <= 1.0:
            raise ValueError(f"min_gap, the slope's roughness in units of a sphere's radius, must be in (0, 1]; got {min_gap!r}")
        self.min_gap = min_gap
        self.options = {**self.options, "min_gap": min_gap}

    def _sum(self, p: NDArray[np.float64], f: NDArray[np.float64]) -> NDArray[np.float64]:
        z = np.maximum(p[2], self.radii)  # the Swan-Brady mobility of the heights it holds for
        scale, extra = np.empty_like(p), np.empty_like(p)
        damping(z, self.radii, self.min_gap, scale, extra)
        inner = super()._sum(np.stack([p[0], p[1], z]), scale * f)
        return scale * inner + extra * f
