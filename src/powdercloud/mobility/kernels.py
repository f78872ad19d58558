"""Pair mobility tensors, as scalar coefficient functions for the compiled back ends.

Every kernel here has the form ``M_ij = A_ij I + B_ij d d`` with ``d = r_i - r_j``, so a pair
contributes ``A_ij F_j + B_ij (d . F_j) d`` to the velocity of ``i``.  All quantities are
dimensionless (lengths in a_p, viscosity 1): the self-mobility is ``1 / (6 pi a_i)`` and the Stokes
prefactor is ``1 / (8 pi)`` (paper Eq. 9).

Each function takes ``(r2, p_i, p_j, q_i, q_j)`` and returns ``(A_ij, B_ij, A_ji, B_ji)`` so that
one visit of an unordered pair serves both directions.  ``p`` and ``q`` are two per-particle constants
the kernel chooses (its ``parameters`` function of the radii: ``(a, 1/a)`` for RPY, ``((2/3) a^2, 2 a^2)``
for the paper's tensor), computed once per run so that the pair loop spends no division and no
multiplication on them.  Branches are written as selects: both keep the pair loop vectorised.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Kernel",
    "KERNELS",
    "FREE_SPACE_KERNELS",
    "get_kernel",
    "free_space_kernel",
    "paper_coefficients",
    "rpy_coefficients",
    "paper_coefficients32",
    "rpy_coefficients32",
    "paper_parameters",
    "rpy_parameters",
    "PAPER",
    "RPY",
    "NONE",
    "RPY_WALL",
    "RPY_WALL_LUB",
    "WALL_KERNELS",
]

_INV_8PI = 1.0 / (8.0 * math.pi)
_INV_6PI = 1.0 / (6.0 * math.pi)


def _paper(ftype):
    """The paper's kernel in floating-point type ``ftype`` (its constants typed so, so that float32
    arithmetic stays float32 in the compiled loop)."""
    inv_8pi, one = ftype(_INV_8PI), ftype(1.0)

    @numba.njit(inline="always", fastmath=True, error_model="numpy")
    def paper_coefficients(r2, alpha_i, alpha_j, beta_i, beta_j):
        """The paper's tensor, Eq. (3c): J = (1/r)[I + r̂r̂ + (2/3)(a_j/r)^2 (I - 3 r̂r̂)], source radius a_j.

        Reads the particle parameters ``alpha = (2/3) a^2`` and ``beta = 3 alpha = 2 a^2``
        (:func:`paper_parameters`).  With ``c = 1/(8πr)`` and ``w = c/r^2``: ``A_ij = c + alpha_j w``
        and ``B_ij = w - beta_j w / r^2``.  For unequal radii this is not symmetric: the velocity
        induced at i uses the radius of j only.
        """
        inv_r2 = one / r2
        c = inv_8pi * math.sqrt(inv_r2)
        w = c * inv_r2
        w2 = w * inv_r2
        return c + alpha_j * w, w - beta_j * w2, c + alpha_i * w, w - beta_i * w2

    return paper_coefficients


def paper_parameters(radii: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The per-particle constants of the paper's pair formula: ``((2/3) a^2, 2 a^2)``."""
    return 2.0 / 3.0 * radii**2, 2.0 * radii**2


def rpy_parameters(radii: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The per-particle constants of the RPY pair formula: ``(a, 1/a)``."""
    return radii, 1.0 / radii


def _rpy(ftype):
    """The Rotne-Prager-Yamakawa kernel in floating-point type ``ftype``."""
    inv_8pi, inv_6pi_32, one, three, sixteen = ftype(_INV_8PI), ftype(_INV_6PI / 32.0), ftype(1.0), ftype(3.0), ftype(16.0)
    inv_6pi, zero = ftype(_INV_6PI), ftype(0.0)

    @numba.njit(inline="always", fastmath=True, error_model="numpy")
    def rpy_coefficients(r2, ai, aj, inv_ai, inv_aj):
        """Rotne-Prager-Yamakawa tensor for unequal spheres with its overlap branches (Zuk et al. 2014).

        Far (r > a_i + a_j): (1/8πr)[(1 + (a_i²+a_j²)/(3r²)) I + (1 - (a_i²+a_j²)/r²) r̂r̂].
        Overlapping (|a_i - a_j| < r <= a_i + a_j):
        (1/(6π a_i a_j)) [(16r³(a_i+a_j) - ((a_i-a_j)² + 3r²)²)/(32r³) I + 3((a_i-a_j)² - r²)²/(32r³) r̂r̂].
        Engulfed (r <= |a_i - a_j|): I / (6π max(a_i, a_j)).  The tensor is symmetric: A_ij = A_ji.
        """
        inv_r2 = one / r2
        r = math.sqrt(r2)
        inv_r = r * inv_r2
        c = inv_8pi * inv_r
        s = (ai * ai + aj * aj) * inv_r2
        far_a = c * (one + s / three)
        far_b = c * (one - s) * inv_r2
        diff2 = (ai - aj) * (ai - aj)
        cn = inv_6pi_32 * inv_ai * inv_aj * inv_r2 * inv_r
        q = diff2 + three * r2
        t = diff2 - r2
        near_a = cn * (sixteen * r2 * r * (ai + aj) - q * q)
        near_b = cn * three * t * t * inv_r2
        inside_a = inv_6pi * (inv_ai if inv_ai < inv_aj else inv_aj)
        apart = r2 > (ai + aj) * (ai + aj)
        overlapping = r2 > diff2
        a = far_a if apart else near_a
        b = far_b if apart else near_b
        a = a if overlapping else inside_a
        b = b if overlapping else zero
        return a, b, a, b

    return rpy_coefficients


paper_coefficients = _paper(np.float64)
rpy_coefficients = _rpy(np.float64)
paper_coefficients32 = _paper(np.float32)
rpy_coefficients32 = _rpy(np.float32)


@dataclass(frozen=True)
class Kernel:
    """A hydrodynamic pair kernel: what the mobility back ends need to know about it.

    Attributes
    ----------
    name : str
        Its name in configs, manifests and ``--kernel``.
    summary : str
        One line for help texts.
    coefficients : callable or None
        A numba function ``(r2, p_i, p_j, q_i, q_j) -> (A_ij, B_ij, A_ji, B_ji)`` (module
        docstring), float64; None for a kernel without pair coupling (self-mobility only).
    coefficients32 : callable or None
        The same in float32 arithmetic (the mixed-precision pair sum).
    parameters : callable or None
        ``radii -> (p, q)``: the per-particle constants ``coefficients`` reads.
    wall : bool
        Whether the kernel depends on the heights above the slope (it is then not a function of the
        pair's separation alone, and has its own direct sum, :mod:`.wall`).
    symmetric : bool
        Whether ``M_ij = M_ji`` (then the mobility matrix is symmetric).
    """

    name: str
    summary: str
    coefficients: Callable | None
    symmetric: bool
    coefficients32: Callable | None = None
    parameters: Callable | None = None
    wall: bool = False

    @property
    def pairwise(self) -> bool:
        """Whether particles interact through the fluid at all."""
        return self.coefficients is not None or self.wall


PAPER = Kernel("paper", "the paper's Eq. 3 tensor, source radius only", paper_coefficients, False, paper_coefficients32, paper_parameters)
RPY = Kernel(
    "rpy", "symmetric Rotne-Prager-Yamakawa for unequal spheres, with overlap branches", rpy_coefficients, True, rpy_coefficients32, rpy_parameters
)
NONE = Kernel("none", "no drag coupling, Stokes drag F/(6 pi a) only: the paper's control", None, symmetric=True)
RPY_WALL = Kernel("rpy-wall", "RPY corrected for the no-slip slope (Swan & Brady 2007): screened, not the paper's", None, symmetric=True, wall=True)
RPY_WALL_LUB = Kernel(
    "rpy-wall-lub",
    "rpy-wall with the exact near-wall self-mobilities (Brenner; O'Neill), pair terms damped to stay positive definite",
    None,
    symmetric=True,
    wall=True,
)

KERNELS: dict[str, Kernel] = {k.name: k for k in (PAPER, RPY, NONE, RPY_WALL, RPY_WALL_LUB)}
"""The kernels, by name."""


FREE_SPACE_KERNELS: tuple[str, ...] = tuple(name for name, k in KERNELS.items() if not k.wall)
"""The kernels that are functions of the pair's separation alone (all but the wall-aware ones)."""

WALL_KERNELS: tuple[str, ...] = tuple(name for name, k in KERNELS.items() if k.wall)
"""The kernels that feel the no-slip slope (each has an operator class of its own: :mod:`.wall`, :mod:`.wall_lub`)."""


def free_space_kernel(kernel: str | Kernel) -> Kernel:
    """:func:`get_kernel`, refusing a kernel that feels the slope (it needs a plane: :func:`make_mobility`)."""
    k = get_kernel(kernel)
    if k.wall:
        raise ValueError(
            f"kernel {k.name!r} depends on the heights above the slope, not on the separations alone: "
            f"prepare it with make_mobility(radii, dim, {k.name!r}, plane=...), or use one of "
            f"{', '.join(FREE_SPACE_KERNELS)}"
        )
    return k


def get_kernel(kernel: str | Kernel) -> Kernel:
    """The :class:`Kernel` named ``kernel`` (a Kernel is returned as is); a ValueError listing the choices."""
    if isinstance(kernel, Kernel):
        return kernel
    try:
        return KERNELS[kernel]
    except (KeyError, TypeError):
        raise ValueError(f"unknown hydrodynamic kernel {kernel!r}; choose one of {', '.join(KERNELS)}") from None
