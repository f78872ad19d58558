"""Constructed configurations shared by the tests."""

from __future__ import annotations

import math

import numpy as np

from powdercloud.state import Configuration


def hex_patch(n: int, spacing: float) -> np.ndarray:
    """The n sites of a triangular lattice nearest the origin (units of a_p)."""
    k = int(math.sqrt(n)) + 3
    i, j = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1))
    pts = np.column_stack([(i + 0.5 * j).ravel(), (j * math.sqrt(3) / 2).ravel()]) * spacing
    order = np.lexsort((pts[:, 1], pts[:, 0], np.round(np.hypot(pts[:, 0], pts[:, 1]), 9)))
    return pts[order[:n]]


def pressed_cluster(plane: str, n: int, seed: int) -> Configuration:
    """A lattice patch (x-y) or a 6-row block on the slope (x-z) at spacing 1.9 a_p, radii 1 +- 0.05:
    every neighbour pair overlaps by ~0.1 a_p and, in x-z, the bottom row presses 0.05 a_p into the slope."""
    rng = np.random.default_rng(seed)
    if plane == "xy":
        pos = hex_patch(n, 1.9)
    else:
        rows = 6
        pos = np.array([[1.9 * c + 0.95 * (r % 2), 0.95 + 1.9 * math.sqrt(3) / 2 * r] for r in range(rows) for c in range(n // rows)])
    pos = pos + rng.uniform(-0.03, 0.03, pos.shape)
    return Configuration(pos, rng.uniform(0.95, 1.05, len(pos)), plane)
