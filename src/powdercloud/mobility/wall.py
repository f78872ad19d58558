"""The wall-corrected Rotne–Prager–Yamakawa mobility (kernel ``"rpy-wall"``): hydrodynamics that feel
the no-slip slope z = 0.

For spheres above a plane wall, Swan & Brady (Phys. Fluids 19, 113306, 2007) give the RPY-level
mobility as the free-space RPY tensor plus a wall correction built on the image of the source,
``R = (x_i - x_j, y_i - y_j, z_i + z_j)``.  In units of ``1/(8π a)``, with lengths in units of a,
``h = z_j / a``, ``ĥ = h / R_z``, ``e = R/|R|`` and ``ρ = 1/|R|``:

    W_ab = f1 δ_ab + f2 e_a e_b + f3 e_a δ_bz + f4 δ_az e_b + f5 δ_az δ_bz,
    f1 = -[3(1 + 2ĥ(1-ĥ) e_z²) ρ + 2(1 - 3e_z²) ρ³ - 2(1 - 5e_z²) ρ⁵] / 3
    f2 = -[3(1 - 6ĥ(1-ĥ) e_z²) ρ - 6(1 - 5e_z²) ρ³ + 10(1 - 7e_z²) ρ⁵] / 3
    f3 = (2/3) e_z [3ĥ(1 - 6(1-ĥ) e_z²) ρ - 6(1 - 5e_z²) ρ³ + 10(2 - 7e_z²) ρ⁵]
    f4 = (2/3) e_z [3ĥ ρ - 10 ρ⁵]
    f5 = -(4/3) [3ĥ² e_z² ρ + 3 e_z² ρ³ + (2 - 15 e_z²) ρ⁵],

and for a sphere's own mobility (h = z_i / a) the parallel and normal parts become
``(4/3) - (9/h - 2/h³ + 1/h⁵)/12`` and ``(4/3) - (9/h - 4/h³ + 1/h⁵)/6``, i.e.
``μ_∥ = (1 - 9/16 (a/h) + 1/8 (a/h)³ - 1/16 (a/h)⁵)/(6π a)`` and
``μ_⊥ = (1 - 9/8 (a/h) + 1/2 (a/h)³ - 1/8 (a/h)⁵)/(6π a)``: the method-of-reflections series of
Faxén and Lorentz–Brenner to order (a/h)³.  The leading (ρ) terms are Blake's image system for a
point force (Blake 1971); the ρ³, ρ⁵ terms are the finite size's Faxén corrections.

Our readings (docs/model.md): the free-space part is the RPY tensor for unequal radii with its
overlap branches (:mod:`.kernels`); the wall correction of a pair uses the pair's mean radius (the
formula is for equal spheres; the radii differ by at most 10 %); heights below a particle's radius
(a slight overlap with the slope) count as the radius, where the formula holds.  In the plane of the
slope ("xy") the particles rest on it, at z = a_i, and only the in-plane block acts; in the
cross-section ("xz") y = 0.  The kernel screens the long-range interaction (a force parallel to the
wall induces a flow decaying as 1/r³, not 1/r, beyond the height): it changes the physics of the
paper, whose drag is that of an unbounded fluid.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cache
from typing import Any

import numba
import numpy as np
from numba import prange
from numpy.typing import NDArray

from ..state import get_plane
from .base import MobilityOperator
from .direct import _FLUSH_ROWS, _ROW_CHUNK, DEFAULT_PRECISION
from .direct import _flush as flush
from .kernels import rpy_coefficients, rpy_coefficients32

__all__ = ["WallMobility", "wall_correction", "wall_correction32", "self_wall"]

_INV_8PI = 1.0 / (8.0 * math.pi)


def _wall(ftype):
    """The wall correction W (module docstring) in floating-point type ``ftype`` (its constants typed so,
    so that float32 arithmetic stays float32 in the compiled loop)."""
    one, two, three, five, six, seven, ten, fifteen = (ftype(c) for c in (1, 2, 3, 5, 6, 7, 10, 15))
    third, two_thirds, four_thirds = ftype(1.0 / 3.0), ftype(2.0 / 3.0), ftype(4.0 / 3.0)

    @numba.njit(inline="always", fastmath=True, error_model="numpy")
    def wall_correction(rx, ry, rz_image, h, a):
        """The wall correction W of the pair tensor, in units of 1/(8π a): a tuple of its nine
        components (row-major), for R = (rx, ry, rz_image) [lengths], source height h, radius a.
        W of the pair (j, i) is the transpose of that of (i, j) (the mobility is symmetric)."""
        hh = h / rz_image
        inv_r = one / math.sqrt(rx * rx + ry * ry + rz_image * rz_image)
        rho = a * inv_r
        ex, ey, ez = rx * inv_r, ry * inv_r, rz_image * inv_r
        ez2 = ez * ez
        rho3 = rho * rho * rho
        rho5 = rho3 * rho * rho
        f1 = -(three * (one + two * hh * (one - hh) * ez2) * rho + two * (one - three * ez2) * rho3 - two * (one - five * ez2) * rho5) * third
        f2 = -(three * (one - six * hh * (one - hh) * ez2) * rho - six * (one - five * ez2) * rho3 + ten * (one - seven * ez2) * rho5) * third
        f3 = (
            ez * (three * hh * (one - six * (one - hh) * ez2) * rho - six * (one - five * ez2) * rho3 + ten * (two - seven * ez2) * rho5) * two_thirds
        )
        f4 = ez * (three * hh * rho - ten * rho5) * two_thirds
        f5 = -(three * hh * hh * ez2 * rho + three * ez2 * rho3 + (two - fifteen * ez2) * rho5) * four_thirds
        return (
            f1 + f2 * ex * ex,
            f2 * ex * ey,
            f2 * ex * ez + f3 * ex,
            f2 * ey * ex,
            f1 + f2 * ey * ey,
            f2 * ey * ez + f3 * ey,
            f2 * ez * ex + f4 * ex,
            f2 * ez * ey + f4 * ey,
            f1 + f2 * ez * ez + f3 * ez + f4 * ez + f5,
        )

    return wall_correction


wall_correction = _wall(np.float64)
wall_correction32 = _wall(np.float32)


@numba.njit(inline="always")
def self_wall(h, a):
    """The wall's change of a sphere's own mobility, in units of 1/(8π a): (parallel, normal)."""
    inv = a / max(h, a)
    inv3 = inv * inv * inv
    inv5 = inv3 * inv * inv
    return -(9.0 * inv - 2.0 * inv3 + inv5) / 12.0, -(9.0 * inv - 4.0 * inv3 + inv5) / 6.0


def _build(mixed: bool) -> Callable:
    """Compile the pair sum of the wall-corrected tensor in float64 or in mixed precision.

    Each unordered pair is visited once and serves both directions (the free part is symmetric, the
    wall part of (j, i) the transpose of that of (i, j)); rows are dealt to threads in mirrored pairs
    and each thread sums into its own buffer, the buffers added in a fixed order, as in
    :mod:`.direct` (whose docstring gives the mixed precision: float32 pair arithmetic on positions
    split as ``x = hi + lo``, float64 sums in blocks).  The heights enter as float32 in mixed
    precision: they are at most the cloud's thickness, so float32 keeps their relative precision.
    """
    real = np.float32 if mixed else np.float64
    rpy = rpy_coefficients32 if mixed else rpy_coefficients
    wall = wall_correction32 if mixed else wall_correction
    chunk = _ROW_CHUNK if mixed else 1 << 62
    flush_rows = _FLUSH_ROWS
    half_, inv_8pi = real(0.5), real(_INV_8PI)

    @numba.njit(parallel=True, fastmath=True, error_model="numpy")
    def product(pos, low, heights, radii, inv_radii, forces, n_threads):
        n = pos.shape[1]
        buf = np.zeros((n_threads, 3, n))
        half = (n + 1) // 2
        for t in prange(n_threads):
            acc = buf[t]
            part = np.zeros((3, n), np.float32) if mixed else acc
            rows = 0
            for q in range(t * half // n_threads, (t + 1) * half // n_threads):
                for side in range(2):
                    i = q if side == 0 else n - 1 - q
                    if side == 1 and i == q:
                        break
                    xi, yi, zi, lxi, lyi, lzi = pos[0, i], pos[1, i], pos[2, i], low[0, i], low[1, i], low[2, i]
                    hi, ai, inv_ai = heights[i], radii[i], inv_radii[i]
                    fxi, fyi, fzi = forces[0, i], forces[1, i], forces[2, i]
                    for j0 in range(i + 1, n, chunk):
                        j1 = min(j0 + chunk, n)
                        x, y, z, lx, ly, lz = pos[0, j0:j1], pos[1, j0:j1], pos[2, j0:j1], low[0, j0:j1], low[1, j0:j1], low[2, j0:j1]
                        h, a, inv_a = heights[j0:j1], radii[j0:j1], inv_radii[j0:j1]
                        fx, fy, fz = forces[0, j0:j1], forces[1, j0:j1], forces[2, j0:j1]
                        ux, uy, uz = part[0, j0:j1], part[1, j0:j1], part[2, j0:j1]
                        vx = vy = vz = real(0.0)
                        for j in range(j1 - j0):
                            if mixed:
                                dx, dy, dz = (xi - x[j]) + (lxi - lx[j]), (yi - y[j]) + (lyi - ly[j]), (zi - z[j]) + (lzi - lz[j])
                            else:
                                dx, dy, dz = xi - x[j], yi - y[j], zi - z[j]
                            a_f, b_f, _, _ = rpy(dx * dx + dy * dy + dz * dz, ai, a[j], inv_ai, inv_a[j])
                            am = half_ * (ai + a[j])
                            w = wall(dx, dy, hi + h[j], h[j], am)
                            cw = inv_8pi / am
                            gj = b_f * (dx * fx[j] + dy * fy[j] + dz * fz[j])
                            gi = b_f * (dx * fxi + dy * fyi + dz * fzi)
                            vx += a_f * fx[j] + gj * dx + cw * (w[0] * fx[j] + w[1] * fy[j] + w[2] * fz[j])
                            vy += a_f * fy[j] + gj * dy + cw * (w[3] * fx[j] + w[4] * fy[j] + w[5] * fz[j])
                            vz += a_f * fz[j] + gj * dz + cw * (w[6] * fx[j] + w[7] * fy[j] + w[8] * fz[j])
                            ux[j] += a_f * fxi + gi * dx + cw * (w[0] * fxi + w[3] * fyi + w[6] * fzi)
                            uy[j] += a_f * fyi + gi * dy + cw * (w[1] * fxi + w[4] * fyi + w[7] * fzi)
                            uz[j] += a_f * fzi + gi * dz + cw * (w[2] * fxi + w[5] * fyi + w[8] * fzi)
                        acc[0, i] += vx
                        acc[1, i] += vy
                        acc[2, i] += vz
                    rows += 1
                    if mixed and rows % flush_rows == 0:
                        flush(part, acc)
            if mixed:
                flush(part, acc)
        return buf

    return product


_compiled = cache(_build)


@numba.njit(parallel=True)
def _with_self_terms(buf, heights, radii, forces):
    """The velocities (3, N): the threads' pair sums ``buf`` (T, 3, N), added in a fixed order, and each
    sphere's own wall-corrected mobility in float64."""
    n = radii.shape[0]
    out = np.empty((3, n))
    for i in prange(n):
        par, nor = self_wall(heights[i], radii[i])
        c = _INV_8PI / radii[i]
        for k in range(3):
            s = (4.0 / 3.0 + (par if k < 2 else nor)) * c * forces[k, i]
            for t in range(buf.shape[0]):
                s += buf[t, k, i]
            out[k, i] = s
    return out


class WallMobility(MobilityOperator):
    """The wall-corrected RPY mobility by direct summation (numba, threaded; O(N^2), each pair once).

    The ``rpy-wall`` class of the back ends ``numba`` and ``auto`` (:mod:`.registry`).  The pair sum
    of a precision is compiled on first use in a process and shared.  Results are bit-reproducible for
    a given thread count.

    Parameters
    ----------
    radii, dim, kernel
        As for :class:`~powdercloud.mobility.base.MobilityOperator`; the kernel is the class's (``rpy-wall``).
    plane : {"xy", "xz", "xyz"}
        How the simulated coordinates sit above the wall: "xy" at z = a_i (resting on the slope; the
        in-plane block), "xz" at y = 0, "xyz" as they are (the default for 3 coordinates).  The plane
        "free" has no wall and is refused.
    precision : {"double", "mixed"}
        As for :class:`~.direct.DirectMobility` (default ``"mixed"``: pair arithmetic in float32, sums
        and self terms in float64; velocities within 10^-6 of the largest of ``"double"``'s).
    """

    name = "numba"
    kernels = ("rpy-wall",)

    def __init__(self, radii, dim: int, kernel=None, precision: str = DEFAULT_PRECISION, **options: Any) -> None:
        super().__init__(radii, dim, kernel or self.kernels[0], **options)
        if precision not in ("double", "mixed"):
            raise ValueError(f"precision must be 'double' or 'mixed', got {precision!r}")
        self.precision = precision
        self.options = {"precision": precision}
        if self.plane is None and dim != 3:
            raise ValueError("the wall-corrected mobility needs the plane of 2 coordinates: plane='xy' (on the slope) or 'xz'")
        self.geometry = get_plane(self.plane or "xyz")
        if not self.geometry.slope:
            raise ValueError(
                f"kernel {self.kernel.name!r} needs the slope as a wall, and plane {self.plane!r} has none "
                "(unbounded fluid); use a free-space kernel: 'paper' or 'rpy'"
            )
        real = np.float32 if precision == "mixed" else np.float64
        self._radii, self._inv_radii = self.radii.astype(real), (1.0 / self.radii).astype(real)

    def _product(self, positions: NDArray[np.float64], forces: NDArray[np.float64]) -> NDArray[np.float64]:
        g = self.geometry
        pos3 = g.to_3d(positions)
        f3 = g.to_3d(forces)
        if g.layer:  # the plane of the slope: resting on it
            pos3[:, 2] = self.radii
        out = self._sum(np.ascontiguousarray(pos3.T), np.ascontiguousarray(f3.T))
        return g.from_3d(np.ascontiguousarray(out.T))

    def _sum(self, p: NDArray[np.float64], f: NDArray[np.float64]) -> NDArray[np.float64]:
        """The 3D velocities, component-major (3, N), of the 3D positions and forces ``p``, ``f`` (3, N)."""
        heights = np.maximum(p[2], self.radii)  # heights below the radius (a slight overlap with the slope) count as it
        mixed = self.precision == "mixed"
        arrays: tuple[NDArray[Any], ...] = (p, p, heights, f)  # the double sum reads no low part
        if mixed:  # x = high + low, both float32 (mobility/direct.py)
            high = p.astype(np.float32)
            arrays = (high, (p - high).astype(np.float32), heights.astype(np.float32), f.astype(np.float32))
        high, low, pair_h, pair_f = arrays
        buf = _compiled(mixed)(high, low, pair_h, self._radii, self._inv_radii, pair_f, numba.get_num_threads())
        return _with_self_terms(buf, heights, self.radii, f)
