"""Direct O(N^2) mobility product, compiled with numba and run on all threads.

Each unordered pair is visited once and serves both directions (the hydrodynamic sum is symmetric
in i and j up to the radii in the coefficients).  Rows are dealt to threads in mirrored pairs
``(q, N-1-q)`` so every thread does the same number of pair interactions; each thread accumulates
into its own buffer and the buffers are summed in a fixed order, so results are bit-reproducible
for a given thread count.  Arrays are handled component-major (D, N) so the inner loop over j is
contiguous and vectorises.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Callable

import numba
import numpy as np
from numba import prange
from numpy.typing import NDArray

from .kernels import paper_coefficients, rpy_coefficients

__all__ = ["direct_product"]

_INV_6PI = 1.0 / (6.0 * math.pi)


def _build(kernel: str, dim: int) -> Callable:
    """Compile the pair sum of one kernel for one dimension.

    The closure holds only plain constants (numba freezes them, so the dead branches vanish), and the
    kernels are reached as module globals.

    Not cached on disk, on purpose: numba's cached object code and the code it JIT-compiles in the
    process that compiles it give results that differ in the last bits for this fastmath loop
    (measured: 1e-13 in the velocities), so a run resumed in a new process would not continue bit for
    bit.  Compiling in every process costs about 3 s at start-up.
    """
    three = dim == 3  # the z terms vanish from the 2D code
    paper = kernel == "paper"
    if kernel not in ("paper", "rpy"):
        raise ValueError(f"no direct pair sum for kernel {kernel!r}")

    @numba.njit(parallel=True, fastmath=True, error_model="numpy")
    def product(pos, radii, inv_radii, forces, n_threads):
        n = pos.shape[1]
        buf = np.empty((n_threads, dim, n))
        half = (n + 1) // 2
        for t in prange(n_threads):
            acc = buf[t]
            acc[:] = 0.0
            for q in range(t * half // n_threads, (t + 1) * half // n_threads):
                for side in range(2):
                    i = q if side == 0 else n - 1 - q
                    if side == 1 and i == q:
                        break
                    # Slices starting at i + 1 give loop indices LLVM can prove non-negative, which
                    # lets it vectorise the loop (with a bare range(i + 1, n) it cannot: 4x slower).
                    m = n - i - 1
                    x, y, z = pos[0, i + 1 :], pos[1, i + 1 :], pos[dim - 1, i + 1 :]
                    fx, fy, fz = forces[0, i + 1 :], forces[1, i + 1 :], forces[dim - 1, i + 1 :]
                    ux, uy, uz = acc[0, i + 1 :], acc[1, i + 1 :], acc[dim - 1, i + 1 :]
                    aj = radii[i + 1 :]
                    inv_aj = inv_radii[i + 1 :]
                    ai = radii[i]
                    inv_ai = inv_radii[i]
                    xi, yi, zi = pos[0, i], pos[1, i], pos[dim - 1, i] if three else 0.0
                    fxi, fyi, fzi = forces[0, i], forces[1, i], forces[dim - 1, i] if three else 0.0
                    vx = vy = vz = 0.0
                    for j in range(m):
                        dx = xi - x[j]
                        dy = yi - y[j]
                        dz = zi - z[j] if three else 0.0
                        fzj = fz[j] if three else 0.0
                        r2 = dx * dx + dy * dy + dz * dz
                        if paper:
                            a_ij, b_ij, a_ji, b_ji = paper_coefficients(r2, ai, aj[j], inv_ai, inv_aj[j])
                        else:
                            a_ij, b_ij, a_ji, b_ji = rpy_coefficients(r2, ai, aj[j], inv_ai, inv_aj[j])
                        pj = b_ij * (dx * fx[j] + dy * fy[j] + dz * fzj)
                        pi = b_ji * (dx * fxi + dy * fyi + dz * fzi)
                        vx += a_ij * fx[j] + pj * dx
                        vy += a_ij * fy[j] + pj * dy
                        ux[j] += a_ji * fxi + pi * dx
                        uy[j] += a_ji * fyi + pi * dy
                        if three:
                            vz += a_ij * fzj + pj * dz
                            uz[j] += a_ji * fzi + pi * dz
                    acc[0, i] += vx
                    acc[1, i] += vy
                    if three:
                        acc[2, i] += vz
        out = np.empty((dim, n))
        for i in prange(n):
            inv = _INV_6PI * inv_radii[i]
            for k in range(dim):
                s = forces[k, i] * inv
                for t in range(n_threads):
                    s += buf[t, k, i]
                out[k, i] = s
        return out

    return product


_compiled = cache(_build)

def direct_product(
    positions: NDArray[np.float64], radii: NDArray[np.float64], forces: NDArray[np.float64], kernel: str
) -> NDArray[np.float64]:
    """Velocities ``v_i = F_i / (6 pi a_i) + sum_{j != i} M_ij F_j`` (dimensionless), by direct summation.

    Parameters
    ----------
    positions, forces : ndarray, shape (N, D)
        Validated, float64.
    radii : ndarray, shape (N,)
    kernel : {"paper", "rpy", "none"}

    Returns
    -------
    ndarray, shape (N, D)
    """
    if kernel == "none":
        return forces * (_INV_6PI / radii)[:, None]
    dim = positions.shape[1]
    out = _compiled(kernel, dim)(
        np.ascontiguousarray(positions.T), radii, 1.0 / radii, np.ascontiguousarray(forces.T), numba.get_num_threads()
    )
    return out.T
