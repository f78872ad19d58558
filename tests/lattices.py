"""Constructed configurations shared by the tests."""

from __future__ import annotations

import math

import numpy as np


def hex_patch(n: int, spacing: float) -> np.ndarray:
    """The n sites of a triangular lattice nearest the origin (units of a_p)."""
    k = int(math.sqrt(n)) + 3
    i, j = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1))
    pts = np.column_stack([(i + 0.5 * j).ravel(), (j * math.sqrt(3) / 2).ravel()]) * spacing
    order = np.lexsort((pts[:, 1], pts[:, 0], np.round(np.hypot(pts[:, 0], pts[:, 1]), 9)))
    return pts[order[:n]]
