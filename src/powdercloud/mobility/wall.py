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
from typing import Any

import numba
import numpy as np
from numba import prange
from numpy.typing import NDArray

from ..state import get_plane
from .base import MobilityOperator
from .kernels import rpy_coefficients

__all__ = ["WallMobility", "wall_correction", "self_wall"]

_INV_8PI = 1.0 / (8.0 * math.pi)


@numba.njit(inline="always")
def wall_correction(rx, ry, rz_image, h, a):
    """The wall correction W (module docstring) of the pair tensor, in units of 1/(8π a): a tuple of
    its nine components (row-major), for R = (rx, ry, rz_image) [lengths], source height h, radius a."""
    hh = h / rz_image
    rho = a / math.sqrt(rx * rx + ry * ry + rz_image * rz_image)
    inv_r = rho / a
    ex, ey, ez = rx * inv_r, ry * inv_r, rz_image * inv_r
    ez2 = ez * ez
    rho3 = rho * rho * rho
    rho5 = rho3 * rho * rho
    f1 = -(3.0 * (1.0 + 2.0 * hh * (1.0 - hh) * ez2) * rho + 2.0 * (1.0 - 3.0 * ez2) * rho3 - 2.0 * (1.0 - 5.0 * ez2) * rho5) / 3.0
    f2 = -(3.0 * (1.0 - 6.0 * hh * (1.0 - hh) * ez2) * rho - 6.0 * (1.0 - 5.0 * ez2) * rho3 + 10.0 * (1.0 - 7.0 * ez2) * rho5) / 3.0
    f3 = ez * (3.0 * hh * (1.0 - 6.0 * (1.0 - hh) * ez2) * rho - 6.0 * (1.0 - 5.0 * ez2) * rho3 + 10.0 * (2.0 - 7.0 * ez2) * rho5) * 2.0 / 3.0
    f4 = ez * (3.0 * hh * rho - 10.0 * rho5) * 2.0 / 3.0
    f5 = -(3.0 * hh * hh * ez2 * rho + 3.0 * ez2 * rho3 + (2.0 - 15.0 * ez2) * rho5) * 4.0 / 3.0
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


@numba.njit(inline="always")
def self_wall(h, a):
    """The wall's change of a sphere's own mobility, in units of 1/(8π a): (parallel, normal)."""
    inv = a / max(h, a)
    inv3 = inv * inv * inv
    inv5 = inv3 * inv * inv
    return -(9.0 * inv - 2.0 * inv3 + inv5) / 12.0, -(9.0 * inv - 4.0 * inv3 + inv5) / 6.0


@numba.njit(inline="always")
def _pair(dx, dy, dz, hi, hj, ai, aj, inv_ai, inv_aj, fx, fy, fz):
    """Velocity at sphere i (radius ai, height hi) from the force (fx, fy, fz) on sphere j, at
    separation (dx, dy, dz) = x_i - x_j: free-space RPY plus the wall correction."""
    a_f, b_f, _, _ = rpy_coefficients(dx * dx + dy * dy + dz * dz, ai, aj, inv_ai, inv_aj)
    dot = dx * fx + dy * fy + dz * fz
    a = 0.5 * (ai + aj)
    w = wall_correction(dx, dy, hi + hj, hj, a)
    cw = _INV_8PI / a
    return (
        a_f * fx + b_f * dot * dx + cw * (w[0] * fx + w[1] * fy + w[2] * fz),
        a_f * fy + b_f * dot * dy + cw * (w[3] * fx + w[4] * fy + w[5] * fz),
        a_f * fz + b_f * dot * dz + cw * (w[6] * fx + w[7] * fy + w[8] * fz),
    )


@numba.njit(parallel=True, fastmath=True, error_model="numpy")
def _product(x, y, z, radii, fx, fy, fz, ux, uy, uz):
    """u_i = Σ_j M_ij F_j over every (i, j), the 3D wall-corrected RPY tensor (rows in parallel;
    component-major arrays, the j loop split around i so that it vectorises)."""
    n = x.shape[0]
    h = np.maximum(z, radii)  # heights below the radius (a slight overlap with the slope) count as it
    inv = 1.0 / radii  # hoisted out of the pair loop
    for i in prange(n):
        xi, yi, zi, hi, ai, inv_ai = x[i], y[i], z[i], h[i], radii[i], inv[i]
        par, nor = self_wall(hi, ai)
        c = _INV_8PI / ai
        vx = (4.0 / 3.0 + par) * c * fx[i]
        vy = (4.0 / 3.0 + par) * c * fy[i]
        vz = (4.0 / 3.0 + nor) * c * fz[i]
        for j in range(i):
            px, py, pz = _pair(xi - x[j], yi - y[j], zi - z[j], hi, h[j], ai, radii[j], inv_ai, inv[j], fx[j], fy[j], fz[j])
            vx += px
            vy += py
            vz += pz
        for j in range(i + 1, n):
            px, py, pz = _pair(xi - x[j], yi - y[j], zi - z[j], hi, h[j], ai, radii[j], inv_ai, inv[j], fx[j], fy[j], fz[j])
            vx += px
            vy += py
            vz += pz
        ux[i] = vx
        uy[i] = vy
        uz[i] = vz


class WallMobility(MobilityOperator):
    """The wall-corrected RPY mobility by direct summation (numba, threaded; O(N^2), every pair both ways).

    The ``rpy-wall`` class of the back ends ``numba`` and ``auto`` (:mod:`.registry`); it has no options.

    Parameters
    ----------
    radii, dim, kernel
        As for :class:`~powdercloud.mobility.base.MobilityOperator`; the kernel is the class's (``rpy-wall``).
    plane : {"xy", "xz", "xyz"}
        How the simulated coordinates sit above the wall: "xy" at z = a_i (resting on the slope; the
        in-plane block), "xz" at y = 0, "xyz" as they are (the default for 3 coordinates).  The plane
        "free" has no wall and is refused.
    """

    name = "numba"
    kernels = ("rpy-wall",)

    def __init__(self, radii, dim: int, kernel=None, **options: Any) -> None:
        super().__init__(radii, dim, kernel or self.kernels[0], **options)
        if self.plane is None and dim != 3:
            raise ValueError("the wall-corrected mobility needs the plane of 2 coordinates: plane='xy' (on the slope) or 'xz'")
        self.geometry = get_plane(self.plane or "xyz")
        if not self.geometry.slope:
            raise ValueError(
                f"kernel {self.kernel.name!r} needs the slope as a wall, and plane {self.plane!r} has none "
                "(unbounded fluid); use a free-space kernel: 'paper' or 'rpy'"
            )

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
        out = np.empty_like(p)
        _product(p[0], p[1], p[2], self.radii, f[0], f[1], f[2], out[0], out[1], out[2])
        return out
