"""Two equal spheres settling side by side or one above the other: the exact results.

Lengths in units of the radius a, speeds in units of the Stokes speed U_s = F / (6 pi mu a) of one
sphere under the same force F.  Two equal spheres under equal forces move with the same velocity U,
so U / U_s is one number per separation and direction:

* along the line of centres: ``x11a + x12a`` (mobility functions), and by the resistance of the pair
  translating together, ``1 / (X11A + X12A)``; Stimson & Jeffery (1926) give that drag in closed
  form (bispherical coordinates): :func:`stimson_jeffery`;
* across it: ``y11a + y12a``, the spheres free to rotate (they do, in opposite senses);
  :func:`across_speed` inverts the two-sphere resistance matrix of Jeffrey & Onishi (1984).

The resistance functions are Jeffrey & Onishi's (J. Fluid Mech. 139, 261-290, 1984) series in
``1/s`` (``s = 2r / (a_1 + a_2) = r / a`` for equal spheres), their coefficients from the
recurrence relations of their sections 3-7 (with the corrections of Townsend, arXiv:1802.08226,
2018), and near contact the singular terms summed in closed form and subtracted from the series
(their "lubrication forms", Eqs. 3.17-3.23 and analogues), which then converge at every s > 2.
"""

from __future__ import annotations

import math
from functools import cache

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["ORDER", "stimson_jeffery", "resistance_functions", "grand_resistance", "along_speed", "across_speed", "contact_across"]

ORDER = 120
"""Terms of the 1/s series kept (after the singular part is subtracted the remainder falls as
(2/s)^m / m^2 at contact, so 120 terms leave ~1e-4 at s = 2.0001 and far less beyond)."""


def stimson_jeffery(separation: float) -> float:
    """U / U_s of two equal spheres moving along their line of centres (Stimson & Jeffery 1926).

    Stimson & Jeffery, Proc. R. Soc. Lond. A 111, 110-116 (1926): the drag on each sphere is
    ``6 pi mu a U lambda`` with, for ``cosh alpha = r / (2a)`` and ``x_n = (n + 1/2) alpha``,
    ``lambda = (4/3) sinh(alpha) sum_n n(n+1)/((2n-1)(2n+3)) [1 - (4 sinh^2 x_n - (2n+1)^2 sinh^2 alpha)
    / (2 sinh 2x_n + (2n+1) sinh 2alpha)]``.

    Parameters
    ----------
    separation : float
        Centre-to-centre distance r / a, > 2 (at contact, r -> 2, lambda -> 0.6451).

    Returns
    -------
    float
        1 / lambda.
    """
    alpha = math.acosh(separation / 2.0)
    n = np.arange(1, int(40 / alpha) + 20, dtype=float)  # the terms fall as exp(-2 n alpha)
    decay = np.exp(-(2 * n + 1) * alpha)  # the fraction divided through by exp(2 x_n): nothing overflows
    num = (1 - decay) ** 2 - (2 * n + 1) ** 2 * math.sinh(alpha) ** 2 * decay
    den = 1 - decay**2 + (2 * n + 1) * math.sinh(2 * alpha) * decay
    terms = n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (1 - num / den)
    return 1.0 / (4.0 / 3.0 * math.sinh(alpha) * float(np.sum(terms)))


@numba.njit(cache=True)
def _at(a, n, p, q):
    """``a[n, p, q]``, zero where an index lies outside the array (negative ones included)."""
    if n < 1 or p < 0 or q < 0 or n >= a.shape[0] or p >= a.shape[1] or q >= a.shape[2]:
        return 0.0
    return a[n, p, q]


@numba.njit(cache=True)
def _coefficients(order, kind):
    """Jeffrey & Onishi's arrays P, V, Q ``[n, p, q]`` for p + q <= order.

    ``kind`` 0: X^A (their Eqs. 3.9-3.12); 1: Y^A and Y^B (Eqs. 4.6-4.11); 2: Y^C (section 7: the
    Y recurrences with Q_100 = 1 instead of P_100 = V_100 = 1).  Each entry of total order p + q
    depends only on entries of lower total order.
    """
    size = order + 2
    binom = np.zeros((2 * size, 2 * size))  # Pascal's triangle, binom[n, k] = C(n, k)
    for i in range(2 * size):
        binom[i, 0] = 1.0
        for j in range(1, i + 1):
            binom[i, j] = binom[i - 1, j - 1] + binom[i - 1, j]
    P = np.zeros((size, size, size))
    V = np.zeros((size, size, size))
    Q = np.zeros((size, size, size))
    if kind == 2:
        Q[1, 0, 0] = 1.0
    else:
        P[1, 0, 0] = 1.0
        V[1, 0, 0] = 1.0
    for m in range(1, order + 1):
        for p in range(m + 1):
            q = m - p
            for n in range(1, size):
                sp = 0.0
                sv = 0.0
                sq = 0.0
                for s in range(1, q + 1):
                    if kind == 0:
                        c = binom[n + s, n]
                        sp += c * (
                            n * (2 * n + 1) * (2 * n * s - n - s + 2) / (2 * (n + 1) * (2 * s - 1) * (n + s)) * _at(P, s, q - s, p - n + 1)
                            - n * (2 * n - 1) / (2 * (n + 1)) * _at(P, s, q - s, p - n - 1)
                            - n * (4 * n * n - 1) / (2 * (n + 1) * (2 * s + 1)) * _at(V, s, q - s - 2, p - n + 1)
                        )
                        sv -= c * _at(P, s, q - s, p - n - 1)
                    else:
                        c = binom[n + s, n + 1]
                        sp += c * (
                            (2 * n + 1)
                            / (2 * (n + 1))
                            * (3 * (n + s) - (n * s + 1) * (2 * n * s - s - n + 2))
                            / (s * (n + s) * (2 * s - 1))
                            * _at(P, s, q - s, p - n + 1)
                            + n * (2 * n - 1) / (2 * (n + 1)) * _at(P, s, q - s, p - n - 1)
                            + n * (4 * n * n - 1) / (2 * (n + 1) * (2 * s + 1)) * _at(V, s, q - s - 2, p - n + 1)
                            - 2 * (4 * n * n - 1) / (3 * (n + 1)) * _at(Q, s, q - s - 1, p - n + 1)
                        )
                        sv += c * _at(P, s, q - s, p - n - 1)
                        sq += c * (s / (n + 1) * _at(Q, s, q - s - 1, p - n) - 3 / (2 * n * s * (n + 1)) * _at(P, s, q - s, p - n))
                P[n, p, q] = sp
                V[n, p, q] = sp + 2 * n / ((n + 1) * (2 * n + 3)) * sv
                Q[n, p, q] = sq
    return P, V, Q


@cache
def _series(order: int = ORDER) -> dict[str, NDArray[np.float64]]:
    """The coefficients f_k (k = 0..order) of each resistance function of equal spheres (lambda = 1):
    ``f_k = 2^k sum_q P_{1,k-q,q}`` (X^A, Y^A, Jeffrey & Onishi Eq. 3.15), ``2^(k+1) sum_q Q_{1,k-q,q}``
    (Y^B, Eq. 5.2), ``2^k sum_q Q_{1,k-q,q}`` (Y^C, Eq. 7.6)."""
    out = {}
    for name, kind, array in (("XA", 0, 0), ("YA", 1, 0), ("YB", 1, 2), ("YC", 2, 2)):
        a = _coefficients(order, kind)[array]
        f = np.array([sum(a[1, k - q, q] for q in range(k + 1)) * 2.0**k for k in range(order + 1)])
        out[name] = 2 * f if name == "YB" else f
    return out


# The singular parts of equal spheres (lambda = 1) near contact, Jeffrey & Onishi's g coefficients:
# X^A (Eqs. 3.19-3.21), Y^A (4.16), Y^B (5.6), Y^C (7.10): the self (11) and the pair (12) function.
_G = {
    "XA": ((1 / 4, 9 / 40, 3 / 112), (1 / 4, 9 / 40, 3 / 112)),
    "YA": ((0.0, 1 / 6, 0.0), (0.0, 1 / 6, 0.0)),
    "YB": ((0.0, -1 / 4, -1 / 8), (0.0, -1 / 4, -1 / 8)),
    "YC": ((0.0, 1 / 5, 47 / 250), (0.0, 1 / 20, 31 / 500)),
}
# the parity in 1/s of the self function (the pair function has the other), and the factor of the
# pair function: -2/(1+lambda), -2/(1+lambda), -4/(1+lambda)^2, 8/(1+lambda)^3 (J&O Eqs. 3.13, 4.13, 5.3, 7.7)
_PARITY = {"XA": (0, -1.0), "YA": (0, -1.0), "YB": (1, -1.0), "YC": (0, 1.0)}


def _lubrication_form(f: NDArray[np.float64], g: tuple[float, float, float], t: float, parity: int) -> float:
    """One resistance function from its series ``sum_m f_m (2s)^-m`` over m of one parity, with the
    singular terms ``g1/xi + g2 ln(1/xi) + g3 xi ln(1/xi)`` summed in closed form and their expansion
    in ``t = 2/s`` subtracted term by term (Jeffrey & Onishi, Eqs. 3.17-3.23 and analogues)."""
    g1, g2, g3 = g
    m = np.arange(len(f), dtype=float)
    u = t / 4  # (2 s)^-1
    if parity == 0:
        log1 = math.log1p(-t * t)
        closed = g1 / (1 - t * t) - g2 * log1 - g3 * (1 - t * t) * log1 + f[0] - g1
        even = m[2::2]
        a = -g1 - 2 * g2 / even + np.where(even == 2, -g3, 4 * g3 / np.maximum(even * (even - 2), 1))
        return closed + float(np.sum(f[2::2] * u**even + a * t**even))
    log2 = math.log((1 + t) / (1 - t))
    closed = t * g1 / (1 - t * t) + g2 * log2 + g3 * (1 - t * t) * log2 + 2 * g3 * t
    odd = m[1::2]
    a = -g1 - 2 * g2 / odd + 4 * g3 / (odd * (odd - 2))
    return closed + float(np.sum(f[1::2] * u**odd + a * t**odd))


def resistance_functions(separation: float, order: int = ORDER) -> dict[str, float]:
    """Jeffrey & Onishi's resistance functions of two equal spheres at ``separation`` r / a > 2.

    Returns
    -------
    dict
        ``XA11, XA12, YA11, YA12, YB11, YB12, YC11, YC12`` in their normalisation (forces by
        6 pi mu a U, couples and force-rotation terms by 4 pi mu a^2, couples by 8 pi mu a^3 Omega).
    """
    t = 2.0 / separation
    series = _series(order)
    out = {}
    for name, (parity, factor) in _PARITY.items():
        g11, g12 = _G[name]
        out[f"{name}11"] = _lubrication_form(series[name], g11, t, parity)
        out[f"{name}12"] = factor * _lubrication_form(series[name], g12, t, 1 - parity)
    return out


def _levi_civita_dot(d: NDArray[np.float64]) -> NDArray[np.float64]:
    """The matrix ``(epsilon . d)_ij = epsilon_ijk d_k``."""
    return np.array([[0.0, d[2], -d[1]], [-d[2], 0.0, d[0]], [d[1], -d[0], 0.0]])


def grand_resistance(separation: float, order: int = ORDER) -> NDArray[np.float64]:
    """The 12 x 12 resistance matrix of two equal spheres (line of centres along x), acting on
    ``(U_1, U_2, a Omega_1, a Omega_2)`` and giving ``(F_1, F_2, L_1 / a, L_2 / a)`` in units of
    6 pi mu a (Jeffrey & Onishi Eqs. 1.6-1.9; for lambda = 1, Y^B_22 = -Y^B_11, Y^B_21 = -Y^B_12).

    The axial couples (rotation about the line of centres, X^C) decouple from every force and are set
    to a sphere's own 4/3, which changes no translational velocity.
    """
    s = resistance_functions(separation, order)
    d = np.array([1.0, 0.0, 0.0])
    dd = np.outer(d, d)
    perp = np.eye(3) - dd
    eps = _levi_civita_dot(d)
    a = {(0, 0): s["XA11"] * dd + s["YA11"] * perp, (0, 1): s["XA12"] * dd + s["YA12"] * perp}
    b = {(0, 0): 2 / 3 * s["YB11"] * eps, (0, 1): 2 / 3 * s["YB12"] * eps}
    c = {(0, 0): 4 / 3 * (dd + s["YC11"] * perp), (0, 1): 4 / 3 * s["YC12"] * perp}
    a[1, 1], a[1, 0] = a[0, 0], a[0, 1]
    b[1, 1], b[1, 0] = -b[0, 0], -b[0, 1]
    c[1, 1], c[1, 0] = c[0, 0], c[0, 1]
    out = np.zeros((12, 12))
    for i in range(2):
        for j in range(2):
            out[3 * i : 3 * i + 3, 3 * j : 3 * j + 3] = a[i, j]
            out[3 * i : 3 * i + 3, 6 + 3 * j : 9 + 3 * j] = b[j, i].T  # F = A U + B~ Omega, B~_ij = B_ji^T
            out[6 + 3 * i : 9 + 3 * i, 3 * j : 3 * j + 3] = b[i, j]
            out[6 + 3 * i : 9 + 3 * i, 6 + 3 * j : 9 + 3 * j] = c[i, j]
    return out


def across_speed(separation: float, order: int = ORDER) -> float:
    """U / U_s of two equal spheres settling side by side (force across the line of centres), free
    to rotate: the pair's mobility ``y11a + y12a`` from the inverted resistance matrix."""
    force = np.zeros(12)
    force[[2, 5]] = 1.0
    return float(np.linalg.solve(grand_resistance(separation, order), force)[2])


def along_speed(separation: float, order: int = ORDER) -> float:
    """U / U_s along the line of centres from Jeffrey & Onishi's X^A: ``1 / (X11A + X12A)``
    (:func:`stimson_jeffery` is the same in closed form, and better conditioned near contact)."""
    s = resistance_functions(separation, order)
    return 1.0 / (s["XA11"] + s["XA12"])


def contact_across() -> float:
    """U / U_s across the line of centres at contact: the couple that counter-rotating spheres need
    diverges as ln(1/gap), so they stop rotating and move as a pair that does not, ``1 / (Y11A + Y12A)``
    (whose logarithms cancel) at gap -> 0; at a gap of 1e-4 a the torque-free speed is still 0.017 above it."""
    s = resistance_functions(2.0 + 1e-12)
    return 1.0 / (s["YA11"] + s["YA12"])
