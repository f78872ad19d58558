"""The falling cloud at a glance: side views of its shape as it falls, and its measurements
(:mod:`powdercloud.analysis.falling`) against the distance fallen."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..analysis.falling import TORUS_AXIS_FRACTION, FallingSeries, major_clusters
from .kit import PALETTE, PLAIN_COLOUR, Snapshot, legend_if_labelled, new_figure, save_figure, series_styles

__all__ = ["FallingMeans", "fig_falling_cloud", "fig_falling_series"]


@dataclass(frozen=True)
class FallingMeans:
    """The ensemble means of one group of falling clouds against the fall (:func:`fig_falling_series`).

    Attributes
    ----------
    label : str
    fall : ndarray
        The fall [R0] at matching frames.
    mean, std : mapping
        Per measurement of :data:`_PANELS` (``speed``, ``leaked``, ...), its mean and standard
        deviation over replicas there.
    """

    label: str
    fall: NDArray[np.float64]
    mean: Mapping[str, NDArray[np.float64]]
    std: Mapping[str, NDArray[np.float64]]


_PANELS = (
    ("speed", "fall speed [U_s]"),
    ("leaked", "leaked share"),
    ("aspect", "aspect ratio (horizontal / vertical)"),
    ("axis_fraction", "axis fraction (1 ball, 0 torus)"),
    ("clouds", "clouds (major clusters)"),
)


VIEW = 3.0
"""Half-width of a side view about the cloud's centre [R0]."""


def _view(ax, positions: np.ndarray, radius0: float, axes: tuple[int, int]) -> None:
    """One snapshot about the cloud's centre, in R0, :data:`VIEW` R0 each way, along ``axes``
    ((0, 2): from the side, the tail leaving at the top; (0, 1): from above, where a torus shows its
    hole); particles coloured by their major cluster, leaked ones grey."""
    colours, n_major = major_clusters(positions, radius0)
    centre = positions[colours >= 0].mean(axis=0) if (colours >= 0).any() else positions.mean(axis=0)
    u, v = ((positions[:, k] - centre[k]) / radius0 for k in axes)
    ax.scatter(u[colours < 0], v[colours < 0], s=1.5, c=PLAIN_COLOUR, linewidths=0)
    for k in range(n_major):
        m = colours == k
        ax.scatter(u[m], v[m], s=1.5, c=PALETTE[k % len(PALETTE)], linewidths=0)
    ax.set_xlim(-VIEW, VIEW)
    ax.set_ylim(-VIEW, VIEW)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)


def fig_falling_cloud(snapshots: Sequence[Snapshot], series: FallingSeries, radius0: float, *, title: str = "", path: str | Path | None = None):
    """Snapshots of one falling cloud from the side and from above, and its measurements against the fall.

    Parameters
    ----------
    snapshots : sequence of Snapshot
        Each with ``positions`` (N, 3) [a_p] and ``fall`` [R0], in order of time.
    series : FallingSeries
        :func:`powdercloud.analysis.falling.falling_series` of the run.
    radius0 : float
        R0 [a_p].
    title : str
        The figure's title.
    path : path, optional
        Where to save it (PNG and PDF).
    """
    ncol = max(len(snapshots), len(_PANELS))
    fig = new_figure(2.0 * ncol, 7.6)
    grid = fig.add_gridspec(3, ncol, height_ratios=(1.2, 1.2, 1.0))
    for k, snap in enumerate(snapshots):
        positions = np.asarray(snap.positions, dtype=np.float64)
        for row, (axes, ylabel) in enumerate((((0, 2), "side: (z - z_c) / R0"), ((0, 1), "above: (y - y_c) / R0"))):
            ax = fig.add_subplot(grid[row, k])
            _view(ax, positions, radius0, axes)
            if row == 0:
                ax.set_title(f"fallen {float(snap.fall or 0.0):.0f} R0", fontsize=9)
            if k == 0:
                ax.set_ylabel(ylabel, fontsize=8)
            ax.set_xlabel("(x - x_c) / R0", fontsize=7)
    fall = np.asarray(series.fall, dtype=np.float64)
    for k, (key, label) in enumerate(_PANELS):
        ax = fig.add_subplot(grid[2, k])
        ax.plot(fall, np.asarray(getattr(series, key), dtype=np.float64), color=PALETTE[0], lw=1.2)
        if key == "axis_fraction":
            ax.axhline(TORUS_AXIS_FRACTION, color="0.5", lw=0.8, ls=":")
        if key == "clouds":
            ax.yaxis.get_major_locator().set_params(integer=True)
        ax.set_xlabel("fall / R0", fontsize=8)
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle(title or "A falling cloud (colours: its clusters; grey: leaked particles)", fontsize=10)
    save_figure(fig, path)
    return fig


def fig_falling_series(groups: Sequence[FallingMeans], path: str | Path | None = None):
    """Ensemble means of the falling clouds' measurements against the fall, one line per N.

    Parameters
    ----------
    groups : sequence of FallingMeans
        One per group (e.g. per N).
    path : path, optional
        Where to save it (PNG and PDF).
    """
    fig = new_figure(3.0 * len(_PANELS), 3.0)
    axes = fig.subplots(1, len(_PANELS))
    styles = series_styles([None] * len(groups))
    for ax, (key, label) in zip(axes, _PANELS):
        for g, style in zip(groups, styles):
            x = np.asarray(g.fall, dtype=np.float64)
            y = np.asarray(g.mean[key], dtype=np.float64)
            s = np.asarray(g.std[key], dtype=np.float64) if key in g.std else np.zeros_like(y)
            ax.plot(x, y, label=g.label, color=style.color, linestyle=style.linestyle, lw=1.2)
            ax.fill_between(x, y - s, y + s, color=style.color, alpha=0.15, linewidth=0)
        if key == "axis_fraction":
            ax.axhline(TORUS_AXIS_FRACTION, color="0.5", lw=0.8, ls=":")
        ax.set_xlabel("fall / R0")
        ax.set_ylabel(label)
        ax.tick_params(labelsize=8)
    legend_if_labelled(axes[0], [g.label for g in groups], fontsize=8)
    save_figure(fig, path)
    return fig
