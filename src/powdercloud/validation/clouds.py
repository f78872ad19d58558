"""The collective settling speed of a cloud of spheres: ensembles over seeds against the continuum.

A cloud is N equal spheres (a = 1) whose centres are placed by random sequential addition, without
overlap, uniformly in a ball (volume fraction phi) or in a flat disk of spheres (area fraction phi),
each pushed by the same force; its speed-up is the particles' mean velocity along the force over a
lone sphere's, computed by the engine's mobility product with the paper's kernel (for equal spheres
apart it is RPY).  :func:`~.references.ball_speedup` and :func:`~.references.disk_speedup` are the
continuum results it is compared with.

The ensembles up to N = 1000 take seconds (the fast rows); those from N = 3000 to 10^5 take minutes
with the FMM, and their per-seed speed-ups are kept in a small JSON file (:func:`measure_ensembles`,
:func:`read_ensembles`) that the page is redrawn from.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import setups
from ..mobility import mobility_product
from ..params import PhysicalParams
from .references import ball_speedup, disk_speedup

__all__ = ["PHI", "FAST_ENSEMBLES", "LONG_ENSEMBLES", "cloud_speedup", "measure_ensembles", "read_ensembles", "write_ensembles"]

PHI = {"ball": 0.05, "disk": 0.10}
"""The volume fraction of the ball and the area fraction of the disk: dilute, so that the excluded
volume is a small, first-order correction, and packable by RSA in a second."""
FAST_ENSEMBLES = {100: 32, 300: 16, 1000: 8}
"""N and the seeds of the fast rows (direct sum)."""
LONG_ENSEMBLES = {3000: 8, 10_000: 4, 30_000: 4, 100_000: 3}
"""N and the seeds of the long rows (the FMM from N = 10^4)."""
FMM_FROM = 10_000
"""Clouds of at least this many spheres are summed by the ``fmm`` back end, smaller ones by ``numba``."""


def cloud_speedup(dim: int, n: int, phi: float, replica: int, backend: str = "auto") -> tuple[float, float, float]:
    """The speed-up of one cloud, and the continuum results for its N and R.

    Parameters
    ----------
    dim : {2, 3}
        A flat disk of spheres (forces in its plane) or a ball.
    n : int
        Number of spheres.
    phi : float
        Area (disk) or volume (ball) fraction of the cloud.
    replica : int
        Which configuration: the seed is ``(dim, n, replica)`` (ball) or ``seed=n`` with this replica
        of :func:`powdercloud.setups.circle` (disk).
    backend : str
        Mobility back end of the product.

    Returns
    -------
    measured, leading, corrected : float
        Mean velocity along the force over f / (6 pi a); the leading continuum result; the
        continuum result with the first-order excluded-volume correction.
    """
    rng = np.random.default_rng([dim, n, replica])
    if dim == 3:
        radius = (n / phi) ** (1 / 3)
        inside = lambda p: np.einsum("ij,ij->i", p, p) <= radius**2  # noqa: E731
        pos = setups.random_packing(inside, np.full(3, -radius), np.full(3, radius), np.ones(n), rng)
        lead, corrected = ball_speedup(n, radius, False), ball_speedup(n, radius)
    else:
        radius = math.sqrt(n / phi)
        pos = setups.circle(n, radius, params=PhysicalParams(polydispersity=0.0), seed=n, replica=replica).positions
        lead, corrected = disk_speedup(n, radius, False), disk_speedup(n, radius)
    f = np.zeros((n, dim))
    f[:, 0] = 1.0
    v = mobility_product(pos, np.ones(n), f, "paper", backend)
    return float(v[:, 0].mean() * 6 * math.pi), lead, corrected


def measure_ensembles(ensembles: dict[int, int], progress=None) -> list[dict[str, Any]]:
    """The speed-ups of every seed of every N, for the ball and the disk.

    Parameters
    ----------
    ensembles : dict
        N -> number of seeds.
    progress : callable, optional
        Called with a line of text after each ensemble.

    Returns
    -------
    list of dict
        One entry per shape and N: ``shape, n, phi, radius, backend, leading, corrected`` and
        ``speedups`` (one per seed).
    """
    out = []
    for shape, dim in (("ball", 3), ("disk", 2)):
        for n, reps in ensembles.items():
            backend = "fmm" if n >= FMM_FROM else "numba"
            got = [cloud_speedup(dim, n, PHI[shape], k, backend) for k in range(reps)]
            radius = (n / PHI[shape]) ** (1 / 3) if dim == 3 else math.sqrt(n / PHI[shape])
            out.append(
                {
                    "shape": shape,
                    "n": n,
                    "phi": PHI[shape],
                    "radius": radius,
                    "backend": backend,
                    "leading": got[0][1],
                    "corrected": got[0][2],
                    "speedups": [g[0] for g in got],
                }
            )
            if progress is not None:
                progress(f"{shape} N = {n}: {reps} seeds, mean speed-up {np.mean([g[0] for g in got]):.4g}")
    return out


def write_ensembles(path: Path, ensembles: list[dict[str, Any]]) -> None:
    """Keep measured ensembles in ``path`` (JSON)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"format": 1, "ensembles": ensembles}, indent=1) + "\n")


def read_ensembles(path: Path) -> list[dict[str, Any]]:
    """The ensembles :func:`write_ensembles` kept in ``path``."""
    return json.loads(path.read_text())["ensembles"]
