"""Direct O(N^2) mobility product, compiled with numba and run on all threads.

Each unordered pair is visited once and serves both directions (the hydrodynamic sum is symmetric
in i and j up to the radii in the coefficients).  Rows are dealt to threads in mirrored pairs
``(q, N-1-q)`` so every thread does the same number of pair interactions; each thread accumulates
into its own buffer and the buffers are summed in a fixed order, so results are bit-reproducible
for a given thread count.  Arrays are handled component-major (D, N) so the inner loop over j is
contiguous and vectorises.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any

import numba
import numpy as np
from numba import prange
from numpy.typing import NDArray

from .base import SELF_MOBILITY, MobilityOperator
from .kernels import KERNELS

__all__ = ["DirectMobility", "DEFAULT_PRECISION"]

DEFAULT_PRECISION = "mixed"
"""Precision of the direct sum unless asked otherwise: its front-speed curves differ from float64's by
less than the default integrator's own step error (docs/performance.md), and its product is 1.6x as
fast at N = 2000 (a run: 1.2x)."""

_INV_6PI = SELF_MOBILITY


_ROW_CHUNK = 1024
"""Mixed precision: j-terms a row sums in float32 before they are added to its float64 velocity."""

_FLUSH_ROWS = 64
"""Mixed precision: rows a thread sums into its float32 buffer before it adds that to its float64 one."""


def _build(kernel: str, dim: int, mixed: bool = False) -> Callable:
    """Compile the pair sum of one kernel for one dimension, in float64 or in mixed precision.

    The closure holds plain constants and the kernel's coefficient function (numba freezes both:
    the z terms vanish from the 2D code and the coefficients are inlined).

    ``mixed``: the pair arithmetic runs in float32, eight lanes to a vector instead of four, and the
    sums are float64 in blocks.  Positions arrive split in two float32 parts, ``x = hi + lo``, and a
    separation is formed as ``(hi_i - hi_j) + (lo_i - lo_j)``: the difference of the high parts is
    exact to float32 rounding *of the separation*, so a pair's geometry keeps float32's relative
    precision however far the particles are from the origin (a plain float32 copy of the positions
    would lose it in the tail of a long flow).  Each row sums at most ``_ROW_CHUNK`` terms in float32
    before adding them to its float64 velocity, and each thread adds at most ``_FLUSH_ROWS`` rows'
    terms to a particle in float32 before adding those to its float64 buffer, so no float32 sum is
    longer than about 10^3 terms at any N.  The self term stays float64.

    Not cached on disk, on purpose: numba's cached object code and the code it JIT-compiles in the
    process that compiles it give results that differ in the last bits for this fastmath loop
    (measured: 1e-13 in the velocities), so a run resumed in a new process would not continue bit for
    bit.  Compiling in every process costs about 3 s at start-up.
    """
    three = dim == 3  # the z terms vanish from the 2D code
    k = KERNELS[kernel]
    coefficients = k.coefficients32 if mixed else k.coefficients
    if coefficients is None:
        raise ValueError(f"kernel {kernel!r} has no pair sum{' in mixed precision' if mixed else ''}")
    real = np.float32 if mixed else np.float64
    chunk = _ROW_CHUNK if mixed else 1 << 62  # double: a row is one chunk
    flush_rows = _FLUSH_ROWS

    @numba.njit(parallel=True, fastmath=True, error_model="numpy")
    def product(pos, low, inv_radii, forces, pair_p, pair_q, pair_forces, n_threads):
        n = pos.shape[1]
        buf = np.zeros((n_threads, dim, n))
        half = (n + 1) // 2
        for t in prange(n_threads):
            acc = buf[t]
            if mixed:
                part = np.zeros((dim, n), np.float32)  # this thread's float32 terms since its last flush
            else:
                part = acc
            rows = 0
            for q in range(t * half // n_threads, (t + 1) * half // n_threads):
                for side in range(2):
                    i = q if side == 0 else n - 1 - q
                    if side == 1 and i == q:
                        break
                    p_i, q_i = pair_p[i], pair_q[i]
                    xi, yi, zi = pos[0, i], pos[1, i], pos[dim - 1, i] if three else real(0.0)
                    lxi, lyi, lzi = low[0, i], low[1, i], low[dim - 1, i] if three else real(0.0)
                    fxi, fyi = pair_forces[0, i], pair_forces[1, i]
                    fzi = pair_forces[dim - 1, i] if three else real(0.0)
                    for j0 in range(i + 1, n, chunk):
                        j1 = min(j0 + chunk, n)
                        # Slices give loop indices LLVM can prove non-negative, which lets it vectorise
                        # the loop (with a bare range(j0, j1) it cannot: 4x slower).
                        x, y, z = pos[0, j0:j1], pos[1, j0:j1], pos[dim - 1, j0:j1]
                        lx, ly, lz = low[0, j0:j1], low[1, j0:j1], low[dim - 1, j0:j1]
                        fx, fy, fz = pair_forces[0, j0:j1], pair_forces[1, j0:j1], pair_forces[dim - 1, j0:j1]
                        ux, uy, uz = part[0, j0:j1], part[1, j0:j1], part[dim - 1, j0:j1]
                        p_j, q_j = pair_p[j0:j1], pair_q[j0:j1]
                        vx = vy = vz = real(0.0)
                        for j in range(j1 - j0):
                            if mixed:
                                dx = (xi - x[j]) + (lxi - lx[j])
                                dy = (yi - y[j]) + (lyi - ly[j])
                                dz = (zi - z[j]) + (lzi - lz[j]) if three else real(0.0)
                            else:
                                dx = xi - x[j]
                                dy = yi - y[j]
                                dz = zi - z[j] if three else real(0.0)
                            fzj = fz[j] if three else real(0.0)
                            r2 = dx * dx + dy * dy + dz * dz
                            a_ij, b_ij, a_ji, b_ji = coefficients(r2, p_i, p_j[j], q_i, q_j[j])
                            gj = b_ij * (dx * fx[j] + dy * fy[j] + dz * fzj)
                            gi = b_ji * (dx * fxi + dy * fyi + dz * fzi)
                            vx += a_ij * fx[j] + gj * dx
                            vy += a_ij * fy[j] + gj * dy
                            ux[j] += a_ji * fxi + gi * dx
                            uy[j] += a_ji * fyi + gi * dy
                            if three:
                                vz += a_ij * fzj + gj * dz
                                uz[j] += a_ji * fzi + gi * dz
                        acc[0, i] += vx
                        acc[1, i] += vy
                        if three:
                            acc[2, i] += vz
                    rows += 1
                    if mixed and rows % flush_rows == 0:
                        _flush(part, acc)
            if mixed:
                _flush(part, acc)
        out = np.empty((dim, n))
        for i in range(n):  # serial: a few adds per particle cost less than waking the threads again
            inv = _INV_6PI * inv_radii[i]
            for k in range(dim):
                s = forces[k, i] * inv
                for t in range(n_threads):
                    s += buf[t, k, i]
                out[k, i] = s
        return out

    return product


@numba.njit(fastmath=True)
def _flush(part, acc):
    """Add the float32 partial sums ``part`` to the float64 ``acc`` and clear them."""
    for k in range(part.shape[0]):
        for j in range(part.shape[1]):
            acc[k, j] += part[k, j]
            part[k, j] = 0.0


_compiled = cache(_build)


@numba.njit(cache=True)
def _split(positions, forces):
    """The arrays of the mixed-precision sum, component-major, in one pass: the positions as
    ``high + low`` (``high = float32(x)``, ``low = float32(x - high)``) and the forces in float64 and
    float32."""
    n, dim = positions.shape
    high, low = np.empty((dim, n), np.float32), np.empty((dim, n), np.float32)
    f, f32 = np.empty((dim, n)), np.empty((dim, n), np.float32)
    for i in range(n):
        for k in range(dim):
            x = positions[i, k]
            h = np.float32(x)
            high[k, i] = h
            low[k, i] = np.float32(x - np.float64(h))
            f[k, i] = forces[i, k]
            f32[k, i] = np.float32(forces[i, k])
    return high, low, f, f32


class DirectMobility(MobilityOperator):
    """Direct O(N^2) summation, compiled with numba and threaded (the default back end).

    The pair sum of the kernel, dimension and precision is compiled on first use in a process (about
    3 s) and shared by every operator of that kind.  Results are bit-reproducible for a given thread
    count (``numba.get_num_threads()``).

    Parameters
    ----------
    radii, dim, kernel
        As for :class:`~powdercloud.mobility.base.MobilityOperator`.
    precision : {"double", "mixed"}
        ``"mixed"`` (default, :data:`DEFAULT_PRECISION`): pair geometry and kernel in float32, sums in
        float64 in blocks of at most ~10^3 terms, the self term in float64; velocities within 10^-6 of
        the largest (docs/performance.md gives its error and speed).  ``"double"``: float64 throughout.
    """

    name = "numba"
    per_particle = ("_inv_radii", "_pair_p", "_pair_q")

    def __init__(self, radii, dim: int, kernel="paper", precision: str = DEFAULT_PRECISION, **options: Any) -> None:
        super().__init__(radii, dim, kernel, **options)
        if precision not in ("double", "mixed"):
            raise ValueError(f"precision must be 'double' or 'mixed', got {precision!r}")
        self.precision = precision
        self.options = {"precision": precision}
        self._inv_radii = 1.0 / self.radii
        pair = np.float32 if precision == "mixed" else np.float64
        p, q = self.kernel.parameters(self.radii) if self.kernel.parameters else (self.radii, self._inv_radii)
        self._pair_p = p.astype(pair)
        self._pair_q = q.astype(pair)

    def _product(self, positions: NDArray[np.float64], forces: NDArray[np.float64]) -> NDArray[np.float64]:
        mixed = self.precision == "mixed"
        if mixed:  # x = high + low, both float32 (see _build)
            high, low, f, f32 = _split(positions, forces)
        else:  # the double sum reads no low part
            high = low = np.ascontiguousarray(positions.T)
            f = f32 = np.ascontiguousarray(forces.T)
        out = _compiled(self.kernel.name, self.dim, mixed)(high, low, self._inv_radii, f, self._pair_p, self._pair_q, f32, numba.get_num_threads())
        return out.T
