"""A sweep at a glance: each observable of :mod:`powdercloud.analysis.sweep` against the swept
parameter, one panel per observable, the mean over replicas with its 95 % bootstrap interval, one
line per set-up and a_p."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..analysis.sweep import OBSERVABLES
from .kit import legend_if_labelled, new_figure, save_figure, series_styles

__all__ = ["fig_sweep"]


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def fig_sweep(rows: Sequence[Mapping[str, Any]], parameters: Sequence[str], path: str | Path | None = None) -> Figure:
    """Each observable that a row has against the sweep: the mean over replicas, its 95 % interval
    (bars, from 3 replicas on) and the spread across replicas (± one standard deviation, shaded), on an
    axis that spans at least :data:`MIN_SPAN` of the values, so that noise does not read as a trend.

    Parameters
    ----------
    rows : sequence of mapping
        :func:`powdercloud.analysis.sweep.sweep_rows`.
    parameters : sequence of str
        The swept parameters (:func:`powdercloud.analysis.sweep.swept`).  With one numeric parameter
        it is the abscissa; otherwise the points are placed side by side, each labelled with its values.
    path : path, optional
        Where to save it (PNG and PDF).
    """
    shown = [name for name in OBSERVABLES if any(math.isfinite(row[name]) for row in rows)]
    values = [tuple(row[p] for p in parameters) for row in rows]
    on_axis = len(parameters) == 1 and _numeric([v[0] for v in values])
    points = sorted(set(values), key=str) if not on_axis else None
    lines: dict[str, list[int]] = {}
    for k, row in enumerate(rows):
        lines.setdefault(f"{row['setup']}, $a_\\mathrm{{p}}$ = {row['a_p_mm']:g} mm", []).append(k)
    styles = series_styles([rows[members[0]]["a_p_mm"] * 1e-3 for members in lines.values()])  # a radius keeps its colour
    cols = min(3, len(shown))
    fig = new_figure(3.4 * cols, 2.7 * math.ceil(len(shown) / cols))
    axes = fig.subplots(math.ceil(len(shown) / cols), cols, squeeze=False).ravel()
    for ax, name in zip(axes, shown):
        for (label, members), style in zip(lines.items(), styles):
            x = np.array([values[k][0] if on_axis else points.index(values[k]) for k in members], dtype=np.float64)
            order = np.argsort(x)
            y = np.array([rows[k][name] for k in members])[order]
            lo = np.array([rows[k][f"{name}_low"] for k in members])[order]
            hi = np.array([rows[k][f"{name}_high"] for k in members])[order]
            sd = np.array([rows[k].get(f"{name}_sd", math.nan) for k in members], dtype=np.float64)[order]
            err = np.where(np.isfinite(lo), [y - lo, hi - y], 0.0)
            ax.errorbar(x[order], y, yerr=err, ms=4, capsize=3, label=label, **style.kwargs)
            if np.isfinite(sd).any():
                ax.fill_between(x[order], y - sd, y + sd, color=style.kwargs.get("color"), alpha=0.15, lw=0)
        _floor_span(ax)
        ax.set_ylabel(OBSERVABLES[name])
        if on_axis:
            ax.set_xlabel(parameters[0])
        else:
            ax.set_xticks(
                range(len(points)),
                [", ".join(f"{p.split('.')[-1]}={v}" for p, v in zip(parameters, pt)) for pt in points],
                rotation=30,
                ha="right",
                fontsize=7,
            )
    for ax in axes[len(shown) :]:
        ax.set_visible(False)
    legend_if_labelled(axes[0], list(lines), fontsize=7)
    save_figure(fig, path)
    return fig


MIN_SPAN = 0.1
"""The least span of a sweep panel's axis, relative to the largest value shown (10 %)."""


def _floor_span(ax) -> None:
    """Widen the axis to :data:`MIN_SPAN` of its largest value where the data span less."""
    lo, hi = ax.get_ylim()
    need = MIN_SPAN * max(abs(lo), abs(hi))
    if hi - lo < need:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - need / 2, mid + need / 2)
