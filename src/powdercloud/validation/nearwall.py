"""One sphere near a plane no-slip wall: its exact mobilities normal and parallel to the wall.

Lengths in units of the radius a, mobilities in units of the free mobility 1 / (6 pi mu a); ``h``
is the height of the centre above the wall (the gap is h - 1).  Bispherical coordinates, with
``cosh alpha = h``, solve both problems exactly as series:

* normal to the wall, Brenner (1961): :func:`brenner_normal`;
* parallel, the sphere free to rotate (it does, rolling-like): the translating sphere of O'Neill
  (1964) and the rotating sphere of Dean & O'Neill (1963) give the force and couple of each motion,
  whose 2 x 2 resistance inverted is the torque-free mobility :func:`oneill_parallel`.

The method-of-reflection series (Faxén's and Lorentz's) and the lubrication limits of Cox & Brenner
(1967) and Goldman, Cox & Brenner (1967) are in :mod:`.references`; they check these series far
from and close to the wall (tests/test_validation.py).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_banded

__all__ = ["brenner_normal", "parallel_resistance", "oneill_parallel"]


def _terms(alpha: float) -> int:
    """Terms of the bispherical series at ``alpha``: they fall as exp(-(2n+1) alpha)."""
    return int(40 / alpha) + 40


def brenner_normal(h: float) -> float:
    """Mobility normal to the wall, exact (Brenner, Chem. Eng. Sci. 16, 242-251, 1961).

    The drag is ``6 pi mu a U lambda`` with ``cosh alpha = h`` and
    ``lambda = (4/3) sinh(alpha) sum_n n(n+1)/((2n-1)(2n+3)) [(2 sinh((2n+1) alpha) + (2n+1) sinh 2alpha)
    / (4 sinh^2((n+1/2) alpha) - (2n+1)^2 sinh^2 alpha) - 1]``.

    Parameters
    ----------
    h : float
        Height of the centre, in units of a, > 1.

    Returns
    -------
    float
        1 / lambda, the mobility normal to the wall over the free one.
    """
    alpha = math.acosh(h)
    n = np.arange(1, _terms(alpha), dtype=float)
    decay = np.exp(-(2 * n + 1) * alpha)  # numerator and denominator divided by exp((2n+1) alpha)
    num = 1 - decay**2 + (2 * n + 1) * math.sinh(2 * alpha) * decay
    den = (1 - decay) ** 2 - (2 * n + 1) ** 2 * math.sinh(alpha) ** 2 * decay
    terms = n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (num / den - 1)
    return 1.0 / (4.0 / 3.0 * math.sinh(alpha) * float(np.sum(terms)))


def _bispherical(alpha: float, rotating: bool) -> tuple[float, float]:
    """The force and the couple on a sphere near the wall translating parallel to it with unit speed
    (O'Neill, Mathematika 11, 67-74, 1964) or rotating about an axis parallel to it with unit rate
    (Dean & O'Neill, Mathematika 10, 13-24, 1963), no-slip on both surfaces.

    Both reduce to one tridiagonal system for coefficients A_n (n >= 1), from which B_n, C_n, D_n,
    E_n, and the force and couple as sums over n.  Returns (force, couple): the force in units of
    6 pi mu a U (translation) or 6 pi mu a^2 Omega (rotation), the couple in 6 pi mu a^2 U or
    6 pi mu a^3 Omega.
    """
    terms = _terms(alpha)
    n = np.arange(0, terms + 2, dtype=float)
    k = (n + 0.5) / np.tanh((n + 0.5) * alpha) - 1 / math.tanh(alpha)  # k_n
    i = n[1 : terms + 1]  # the rows n = 1 .. terms
    km, k0, kp = k[:terms], k[1 : terms + 1], k[2 : terms + 2]  # k_{n-1}, k_n, k_{n+1}
    ca = (2 * i - 1) * km - (2 * i - 3) * k0
    cb = (2 * i + 5) * k0 - (2 * i + 3) * kp
    lower, diag, upper = ca * (i - 1) / (2 * i - 1), -ca * i / (2 * i + 1) - cb * (i + 1) / (2 * i + 1), cb * (i + 2) / (2 * i + 3)
    if rotating:
        rhs = (
            -math.sqrt(2)
            * np.exp(-(i + 0.5) * alpha)
            / ((2 * i + 1) * math.sinh(alpha))
            * (
                (2 * i + 1) ** 2 * (math.exp(alpha) / (2 * i - 1) + math.exp(-alpha) / (2 * i + 3)) / np.sinh((i + 0.5) * alpha)
                - (2 * i - 1) / np.sinh((i - 0.5) * alpha)
                - (2 * i + 3) / np.sinh((i + 1.5) * alpha)
            )
        )
    else:
        rhs = math.sqrt(2) * (2 / np.tanh((i + 0.5) * alpha) - 1 / np.tanh((i - 0.5) * alpha) - 1 / np.tanh((i + 1.5) * alpha))
    bands = np.zeros((3, terms))
    bands[0, 1:], bands[1], bands[2, :-1] = upper[:-1], diag, lower[1:]
    a = np.zeros(terms + 2)  # A_0 = 0, A_1..A_terms, A_{terms+1} = 0
    a[1 : terms + 1] = solve_banded((1, 1), bands, rhs)
    m = n[: terms + 1]  # n = 0 .. terms
    am, a0, ap = np.concatenate([[0.0], a[:terms]]), a[: terms + 1], a[1 : terms + 2]  # A_{n-1}, A_n, A_{n+1}
    am = np.where(m >= 2, am, 0.0)
    kn = k[: terms + 1]
    e = kn * (m - 1) * m / (2 * m - 1) * am - kn * (m + 1) * (m + 2) / (2 * m + 3) * ap
    c = np.where(m >= 1, -2 * kn * ((m - 1) / (2 * m - 1) * am - a0 + (m + 2) / (2 * m + 3) * ap), 0.0)
    b = np.where(m >= 1, (m - 1) * am - (2 * m + 1) * a0 + (m + 2) * ap, 0.0)
    d = -0.5 * (m - 1) * m * am + 0.5 * (m + 1) * (m + 2) * ap
    if rotating:
        ell = -(np.exp(-(m - 0.5) * alpha) / (2 * m - 1) - np.exp(-(m + 1.5) * alpha) / (2 * m + 3)) / math.sqrt(2)
        e = e + (math.sqrt(2) * (2 * m + 1) * np.exp(-(m + 0.5) * alpha) - ell / math.sinh(alpha)) / np.sinh((m + 0.5) * alpha)
        c = c + np.where(m >= 1, 4 * ell / (math.sinh(alpha) * np.sinh((m + 0.5) * alpha)), 0.0)
    else:
        e = e + 2 * math.sqrt(2) * np.exp(-(m + 0.5) * alpha) / np.sinh((m + 0.5) * alpha)
    coth = 1 / math.tanh(alpha)
    ea = np.exp(-(2 * m + 1) * alpha)
    g = np.sum((2 + ea) * (m * (m + 1) * (2 * a0 + c * coth) - (2 * m + 1 - coth) * e) + (2 - ea) * (m * (m + 1) * b * coth - (2 * m + 1 - coth) * d))
    f = float(np.sum(e + m * (m + 1) * c))
    if rotating:
        return -math.sqrt(2) / 6 * math.sinh(alpha) ** 2 * f, 4 / 9 * (1 - g * math.sinh(alpha) ** 3 / (4 * math.sqrt(2)))
    return math.sqrt(2) / 6 * math.sinh(alpha) * f, 4 / 3 * g * math.sinh(alpha) ** 2 / (12 * math.sqrt(2))


def parallel_resistance(h: float) -> NDArray[np.float64]:
    """The 2 x 2 resistance of a sphere at height ``h`` for motion parallel to the wall, acting on
    (U, a Omega) and giving (F, L / a) in units of 6 pi mu a (O'Neill 1964; Dean & O'Neill 1963)."""
    alpha = math.acosh(h)
    ft, lt = _bispherical(alpha, rotating=False)
    fr, lr = _bispherical(alpha, rotating=True)
    return np.array([[ft, fr], [lt, lr]])


def oneill_parallel(h: float) -> float:
    """Mobility parallel to the wall of a sphere free to rotate, exact, over the free mobility:
    the (U, U) entry of the inverted :func:`parallel_resistance`."""
    return float(np.linalg.inv(parallel_resistance(h))[0, 0])
