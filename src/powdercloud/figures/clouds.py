"""Figures of 3D clouds above the slope: 3D scatter snapshots (matplotlib; OVITO renders the GSD
files for publication quality) and the front seen from above with its lobes and clefts."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator
from numpy.typing import ArrayLike

from .kit import HEAD_COLOUR, Snapshot, length_scale, near_front, new_figure, particle_colours, save_figure, time_label

__all__ = ["draw_cloud", "fig_cloud_snapshots"]


def draw_cloud(
    ax,
    positions: ArrayLike,
    radii: ArrayLike,
    *,
    heads: ArrayLike | None = None,
    a_p: float | None = None,
    behind: float = 80.0,
    time: float | None = None,
) -> None:
    """A 3D scatter of a cloud on a 3D axis: the part within ``behind`` a_p of the front, marker area
    growing with the radius, head particles in blue (none at ``time`` 0, :func:`~.kit.particle_colours`);
    x down the slope, z up from it."""
    pos = np.asarray(positions, float)
    r = np.asarray(radii, float)
    scale, unit = length_scale(a_p)
    keep = near_front(pos, behind)
    colours = particle_colours(len(pos), heads, time)
    p = pos[keep] * scale
    ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=4.0 * (r[keep] / r.mean()) ** 2, c=list(colours[keep]), depthshade=True, linewidths=0)
    span = np.ptp(p, axis=0).max()
    mid = 0.5 * (p.max(axis=0) + p.min(axis=0))
    ax.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
    ax.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
    ax.set_zlim(0, max(span / 2, 1e-12))
    ax.set_xlabel(f"x [{unit}]")
    ax.set_ylabel(f"y [{unit}]")
    ax.set_zlabel(f"z [{unit}]")
    ax.view_init(elev=25, azim=-60)


TOP_VIEW_BEHIND = 80.0
"""How far behind the front the top view of a cloud snapshot reaches [a_p], at least."""


def fig_cloud_snapshots(snapshots: Sequence[Snapshot], path: str | Path | None = None, *, a_p: float | None = None):
    """3D snapshots of a cloud (each a dict of ``positions`` (N, 3), ``radii``, ``time`` [s] and an
    optional ``head`` mask), side by side, and under each the front seen from above: its last
    ``TOP_VIEW_BEHIND`` a_p, or the whole head where the head is longer."""
    m = len(snapshots)
    fig = new_figure(3.4 * m, 5.6)
    grid = fig.add_gridspec(2, m, height_ratios=[1.6, 1.0])
    scale, unit = length_scale(a_p)
    for k, s in enumerate(snapshots):
        ax = fig.add_subplot(grid[0, k], projection="3d")
        draw_cloud(ax, s.positions, s.radii, heads=s.head, a_p=a_p, time=float(s.time))
        ax.set_title(time_label(float(s.time)), fontsize=9)
        top = fig.add_subplot(grid[1, k])
        p = np.asarray(s.positions, float)
        colours = particle_colours(len(p), s.head, float(s.time))
        head = colours == HEAD_COLOUR
        behind = TOP_VIEW_BEHIND if not head.any() else max(TOP_VIEW_BEHIND, p[:, 0].max() - p[head, 0].min() + 5.0)
        keep = near_front(p, behind)
        top.scatter(p[keep, 1] * scale, p[keep, 0] * scale, s=2.0, c=list(colours[keep]), linewidths=0)
        top.invert_yaxis()
        top.set_aspect("equal")
        top.xaxis.set_major_locator(MaxNLocator(3))
        top.set_xlabel(f"y [{unit}]")
        top.set_ylabel(f"x [{unit}] (down)")
    save_figure(fig, path)
    return fig
