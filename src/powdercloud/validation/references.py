"""Closed forms the engine is checked against, each with its source (:data:`SOURCES`).

Dimensionless as the engine (lengths in the sphere radius a, unit viscosity): mobilities and speeds
are given over the free mobility 1 / (6 pi a) or the Stokes speed U_s of one sphere, unless a
docstring says otherwise.  The exact series solutions (bispherical coordinates, Jeffrey & Onishi's
recurrences) are in :mod:`.twospheres` and :mod:`.nearwall`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "SOURCES",
    "ball_speedup",
    "disk_speedup",
    "continuum_speedup",
    "rotne_prager_pair",
    "batchelor_pair",
    "faxen_parallel",
    "normal_reflections",
    "goldman_cox_brenner",
    "cox_brenner_normal",
    "blake",
    "paper_minus_rpy",
]

SOURCES: dict[str, str] = {
    "hadamard": "J. Hadamard, C. R. Acad. Sci. Paris 152, 1735-1738 (1911); W. Rybczynski, Bull. Int. Acad. Sci. Cracovie A, 40-46 (1911)",
    "nitsche": "J. M. Nitsche & G. K. Batchelor, J. Fluid Mech. 340, 161-175 (1997)",
    "derived": "derived in the docstrings of powdercloud.validation.references (mean 1/r of uniform points; excluded volume to first order)",
    "rotne": "J. Rotne & S. Prager, J. Chem. Phys. 50, 4831-4837 (1969); H. Yamakawa, J. Chem. Phys. 53, 436-443 (1970)",
    "zuk": "P. J. Zuk, E. Wajnryb, K. A. Mizerski & P. Szymczak, J. Fluid Mech. 741, R5 (2014)",
    "stimson": "M. Stimson & G. B. Jeffery, Proc. R. Soc. Lond. A 111, 110-116 (1926)",
    "jeffrey": "D. J. Jeffrey & Y. Onishi, J. Fluid Mech. 139, 261-290 (1984); corrections: A. K. Townsend, arXiv:1802.08226 (2018)",
    "batchelor": "G. K. Batchelor, J. Fluid Mech. 74, 1-29 (1976)",
    "faxen": "H. Faxén, dissertation, Uppsala (1921); as quoted by J. Happel & H. Brenner, Low Reynolds Number "
    "Hydrodynamics, Prentice-Hall (1965), ch. 7",
    "brenner": "H. Brenner, Chem. Eng. Sci. 16, 242-251 (1961)",
    "schaffer": "E. Schäffer, S. F. Nørrelykke & J. Howard, Langmuir 23, 3654-3665 (2007), Eq. 2",
    "oneill": "M. E. O'Neill, Mathematika 11, 67-74 (1964); W. R. Dean & M. E. O'Neill, Mathematika 10, 13-24 (1963)",
    "gcb": "A. J. Goldman, R. G. Cox & H. Brenner, Chem. Eng. Sci. 22, 637-651 (1967)",
    "multiblob": "rigid multiblob spheres above a wall (F. Balboa Usabiaga, B. Kallemov, B. Delmotte, A. P. S. Bhalla, B. E. Griffith & "
    "A. Donev, Commun. Appl. Math. Comput. Sci. 11, 217-296 (2016)) with Blake's image system (J. R. Blake, Proc. Camb. Phil. Soc. "
    "70, 303-310 (1971)), computed by powdercloud.validation.multiblob and extrapolated in the blob size",
    "cox": "R. G. Cox & H. Brenner, Chem. Eng. Sci. 22, 1753-1777 (1967)",
    "swan": "J. W. Swan & J. F. Brady, Phys. Fluids 19, 113306 (2007)",
    "blake": "J. R. Blake, Proc. Camb. Phil. Soc. 70, 303-310 (1971)",
    "paper": "Y. Niiya, A. Awazu & H. Nishimori, Geosciences 10(2), 69 (2020), Eq. 3c",
}
"""Full citations, by the key the rows give."""


def ball_speedup(n: int, radius: float, excluded_volume: bool = True) -> float:
    r"""Mean settling speed of N spheres (radius a = 1) spread uniformly in a ball, over U_s.

    Each sphere moves at ``U_s (1 + a sum_j <1/r_ij>)``: the isotropic mean of the Oseen tensor
    ``(1/8 pi r)(I + r̂r̂)`` is ``(1/6 pi r) I`` and the Rotne–Prager dipole term averages to zero.
    The mean 1/r of two uniform points of a ball of radius R is 6/(5R), so the speed-up is
    ``1 + 6 (N-1) a / (5R)``: the N -> infinity limit is the Hadamard–Rybczynski speed of a drop of
    the suspension's viscosity (Hadamard 1911; Rybczynski 1911; Nitsche & Batchelor 1997),
    ``U = (4/15) Δρ g R^2 / mu`` (the drop speed (2/3)(μ + μ_d)/(2μ + 3μ_d) Δρ g R²/μ at μ_d = μ) with ``Δρ g (4/3) pi R^3 = N F``, i.e. ``(6/5) N a U_s / R``.

    Excluded volume (first order): centres come no closer than 2a, so the neighbours a uniform
    density ``n = 3N / (4 pi R^3)`` would put at r < 2a are missing from the sum, ``n int_0^2a 4 pi r dr
    = 8 pi n a^2``: the speed-up drops by ``6 N a^3 / R^3 = 6 phi``.

    ``n`` is N, ``radius`` the radius R of the ball of centres in units of a; ``excluded_volume``
    subtracts the first-order correction.
    """
    lead = 1 + 6 * (n - 1) / (5 * radius)
    return lead - 6 * n / radius**3 if excluded_volume else lead


def disk_speedup(n: int, radius: float, excluded_volume: bool = True) -> float:
    r"""Mean speed, over U_s, of N spheres (a = 1) spread uniformly in a flat disk of radius R (a
    monolayer in unbounded fluid) under equal forces in its plane.

    The in-plane mean of ``(1/8 pi r)(I + r̂r̂)`` is ``(3/2)(1/8 pi r) I`` and the mean 1/r of two
    uniform points of a disk is 16/(3 pi R), so the speed-up is ``1 + 6 (N-1) a / (pi R)``.
    Excluded volume (first order, area density ``n = N / (pi R^2)``): the missing neighbours take
    ``n int_0^2a 2 pi r dr / r = 4 N a / R^2`` from the sum of 1/r, worth ``(9/8) a`` each; the dipole
    term, whose in-plane mean is ``-(1/2) I``, adds ``-(a^3/4) n int_2a^inf 2 pi dr / r^2 = -N a^2 /
    (4 R^2)``: together ``-(19/4) N a^2 / R^2 = -(19/4) phi``.  Arguments as :func:`ball_speedup`'s,
    R the radius of the disk of centres.
    """
    lead = 1 + 6 * (n - 1) / (math.pi * radius)
    return lead - 19 / 4 * n / radius**2 if excluded_volume else lead


def continuum_speedup(shape: str, n: float, phi: float, finite: bool = True) -> float:
    """:func:`ball_speedup` (``shape`` "ball", volume fraction ``phi``) or :func:`disk_speedup` ("disk",
    area fraction ``phi``) of N spheres; ``finite=False``: the continuum law alone, the drop's
    ``(6/5) N a / R`` or the disk's ``6 N a / (pi R)``, which the cloud approaches as N grows."""
    if shape == "ball":
        radius = (n / phi) ** (1 / 3)
        return ball_speedup(n, radius) if finite else 6 * n / (5 * radius)
    radius = math.sqrt(n / phi)
    return disk_speedup(n, radius) if finite else 6 * n / (math.pi * radius)


def rotne_prager_pair(s: float) -> tuple[float, float]:
    """The pair mobility of two equal spheres at distance ``s = r / a >= 2``, over 1 / (6 pi a):
    along the line of centres ``3/(2s) - 1/s^3`` and across it ``3/(4s) + 1/(2s^3)`` (Rotne & Prager
    1969), both kernels' value for equal spheres apart."""
    return 1.5 / s - 1 / s**3, 0.75 / s + 0.5 / s**3


def batchelor_pair(s: float) -> tuple[float, float]:
    """The exact speeds of two equal spheres under equal forces (along, across), over U_s, to the
    order of Batchelor's far-field mobility functions (1976, Eqs. 3.13-3.16, lambda = 1):
    ``x11 + x12 = 1 + 3/(2s) - 1/s^3 - 15/(4 s^4)`` and ``y11 + y12 = 1 + 3/(4s) + 1/(2 s^3) -
    17/(16 s^6)``, errors O(s^-6) and O(s^-8).  The last terms are what RPY leaves out."""
    along, across = rotne_prager_pair(s)
    return 1 + along - 15 / (4 * s**4), 1 + across - 17 / (16 * s**6)


def faxen_parallel(h: float) -> float:
    """Faxén's method-of-reflections series for the mobility parallel to a wall at height h / a:
    ``1 - 9/16 x + 1/8 x^3 - 45/256 x^4 - 1/16 x^5``, x = a / h (Faxén 1921; Happel & Brenner 1965, ch. 7).
    RPY-level wall kernels (Swan & Brady 2007) keep it to x^3 and have -1/16 x^5."""
    x = 1.0 / h
    return 1 - 9 / 16 * x + 1 / 8 * x**3 - 45 / 256 * x**4 - 1 / 16 * x**5


def normal_reflections(h: float) -> float:
    """The mobility normal to a wall at height h / a, ``1 - 9/8 x + 1/2 x^3 - 57/100 x^4 + 1/5 x^5 +
    7/200 x^11 - 1/25 x^12`` (Schäffer, Nørrelykke & Howard 2007: the method of reflections to x^3,
    then a fit to Brenner's exact result; within 0.1 % of :func:`~.nearwall.brenner_normal` at gaps
    from 0.1 a up, 0.4 % down to 0.01 a).  RPY-level wall kernels keep it to x^3 and have -1/8 x^5;
    the exact result's x^4 coefficient is -0.53 (read off the series at h = 40 a), not the fit's -0.57."""
    x = 1.0 / h
    return 1 - 9 / 8 * x + 1 / 2 * x**3 - 57 / 100 * x**4 + 1 / 5 * x**5 + 7 / 200 * x**11 - 1 / 25 * x**12


def goldman_cox_brenner(gap: float) -> tuple[float, float, float]:
    """Near-contact resistance of a sphere moving parallel to a wall, gap = h / a - 1 -> 0 (Goldman,
    Cox & Brenner 1967): the force on the translating sphere ``(8/15) ln(1/gap) + 0.9588`` (over
    6 pi mu a U), the force on the rotating one ``(2/15) ln(1/gap) - 0.2526`` (6 pi mu a^2 Omega, equal
    by reciprocity to the couple on the translating one), the couple on the rotating one
    ``(4/3)[(2/5) ln(1/gap) + 0.3817]`` (6 pi mu a^3 Omega).  Errors O(gap ln gap); signs as
    magnitudes (the coupling's sign depends on the sense of the axes)."""
    ln = math.log(1.0 / gap)
    return 8 / 15 * ln + 0.9588, 2 / 15 * ln - 0.2526, 4 / 3 * (2 / 5 * ln + 0.3817)


def cox_brenner_normal(gap: float) -> float:
    """Near-contact mobility normal to a wall, ``1 / (1/gap + (1/5) ln(1/gap) + 0.971)`` (Cox & Brenner
    1967), error O(gap ln gap)."""
    return 1.0 / (1.0 / gap + 0.2 * math.log(1.0 / gap) + 0.971)


def blake(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Blake's (1971) Green's function of a point force at ``y`` above the no-slip wall z = 0, the
    velocity at ``x`` per unit force, with the 1/(8 pi) of unit viscosity; the image's derivative by
    central differences."""

    def stokeslet(r):
        d = np.linalg.norm(r)
        return (np.eye(3) / d + np.outer(r, r) / d**3) / (8 * math.pi)

    h = y[2]
    r = x - y
    big_r = x - y * np.array([1.0, 1.0, -1.0])

    def phi(rr):  # h R_a / R^3 - (δ_a3 / R + R_a R_3 / R^3)
        d = np.linalg.norm(rr)
        return h * rr / d**3 - (np.array([0.0, 0.0, 1.0]) / d + rr * rr[2] / d**3)

    eps = 1e-6 * np.linalg.norm(big_r)
    deriv = np.empty((3, 3))  # deriv[a, g] = d phi_a / d R_g
    for g in range(3):
        e = np.zeros(3)
        e[g] = eps
        deriv[:, g] = (phi(big_r + e) - phi(big_r - e)) / (2 * eps)
    sign = np.array([1.0, 1.0, -1.0])
    return stokeslet(r) - stokeslet(big_r) + 2 * h * deriv * sign[None, :] / (8 * math.pi)


def paper_minus_rpy(d: NDArray[np.float64], ai: float, aj: float) -> NDArray[np.float64]:
    """The paper's pair tensor (Eq. 3c over 8 pi, source radius a_j) minus RPY's, for a pair apart
    (r > a_i + a_j), ``d = r_i - r_j``: ``(a_j^2 - a_i^2) / (8 pi r^3) [(1/3) I - r̂r̂]``.

    It changes sign when i and j swap, so it is the antisymmetric part of the paper's mobility
    matrix: the paper's symmetric part is RPY's, and ``F . M F`` (the dissipation) is RPY's too.
    """
    r = float(np.linalg.norm(d))
    dim = len(d)
    return (aj**2 - ai**2) / (8 * math.pi * r**3) * (np.eye(dim) / 3 - np.outer(d, d) / r**2)
