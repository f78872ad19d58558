"""The paper's figures of measured curves (Niiya, Awazu & Nishimori 2020, Figs. 5a, 6d, 7d and 9;
§3.1–3.2): statistics across replicas against time, a radius or each other.

Every function takes arrays or records (:class:`~.kit.Curve`: a quantity against time with its spread
and its radius; :class:`Scatter`), draws one matplotlib figure with units on its axes, and, given ``path``, saves it as PNG and PDF (:func:`~powdercloud.figures.kit.save_figure`).
The paper's figures of particles are in :mod:`.paper`.

=============================  ====================================================================
:func:`fig_front_speed`        v_f / v_s mean ± std bands (Figs. 5a, 6d, 7d)
:func:`fig9a_head_size`        w_h and l_h against time
:func:`fig9b_width_histogram`  w_h distribution with a Gaussian fit
:func:`fig9c_width_vs_radius`  w_h against a_p with a linear fit; the experiments where given
:func:`fig_head_size_vs_speed`  number of head particles against v_f / v_s (§3.1–3.2)
=============================  ====================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from ..analysis.stats import gaussian_fit, linear_fit
from .kit import PALETTE, Curve, legend_if_labelled, new_figure, save_figure, series_styles, time_axis

__all__ = ["Scatter", "Widths", "fig_front_speed", "fig9a_head_size", "fig9b_width_histogram", "fig9c_width_vs_radius", "fig_head_size_vs_speed"]


@dataclass(frozen=True)
class Scatter:
    """Points of one group: ``x`` against ``y``, a ``label`` and the radius ``a_p`` [m] (its colour)."""

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    label: str = ""
    a_p: float | None = None


# ----------------------------------------------------------------------------- front speed (Figs. 5a, 6d, 7d)


def fig_front_speed(curves: Sequence[Curve], path: str | Path | None = None, *, title: str = "") -> Figure:
    """v_f / v_s against time, mean ± standard deviation across replicas (Figs. 5a, 6d, 7d).

    Curves that give ``v_s`` and ``a_p`` are drawn against t v_s / a_p, on which every radius is the
    same problem (:func:`~.kit.time_axis`).  The speed at t = 0 is not drawn: it is a one-sided
    difference from rest over the first interval, in the vertical section while the first layer's
    forefront passes from one particle to another, not the front's speed at the start.

    Parameters
    ----------
    curves : sequence of Curve
        Each with ``times`` [s], ``mean``, optionally ``std`` (a band; none for a single run), a
        ``label`` (e.g. "a_p = 5 mm"), and ``v_s`` [m/s] and ``a_p`` [m].
    """
    fig = new_figure(5.2, 3.8)
    ax = fig.add_subplot()
    for c, x, style in zip(curves, time_axis(ax, curves), series_styles([c.a_p for c in curves])):
        later = np.asarray(c.times, float) > 0
        m = np.asarray(c.mean, float)[later]
        ax.plot(x[later], m, color=style.color, linestyle=style.linestyle, lw=1.5, label=c.label or None)
        if c.std is not None:
            s = np.asarray(c.std, float)[later]
            ax.fill_between(x[later], m - s, m + s, color=style.color, alpha=0.25, lw=0)
    ax.set_ylabel(r"$\tilde{v}_\mathrm{f} = v_\mathrm{f}/v_\mathrm{s}$")
    legend_if_labelled(ax, [c.label for c in curves])
    ax.set_title(title, fontsize=10)
    save_figure(fig, path)
    return fig


# ----------------------------------------------------------------------------- Fig. 9


def fig9a_head_size(widths: Sequence[Curve], thicknesses: Sequence[Curve], path: str | Path | None = None) -> Figure:
    """Fig. 9a: w_h / a_p and l_h / a_p against time (mean ± std across replicas), circle set-up.

    ``widths`` and ``thicknesses``: per radius a :class:`~.kit.Curve` of w_h and of l_h [a_p], with
    ``v_s`` [m/s] and ``a_p`` [m] to compare radii on t v_s / a_p (:func:`~.kit.time_axis`).
    """
    fig = new_figure(5.4, 4.0)
    ax = fig.add_subplot()
    for w, th, t, style in zip(widths, thicknesses, time_axis(ax, widths), series_styles([w.a_p for w in widths])):
        colour, marker = style.color, style.marker  # w_h filled and solid, l_h open and dashed
        ax.errorbar(t, w.mean, yerr=w.std, marker=marker, ls="-", ms=3.5, lw=1, capsize=2, color=colour, label=f"$\\tilde w_h$, {w.label}")
        ax.errorbar(
            t, th.mean, yerr=th.std, marker=marker, ls="--", ms=3.5, lw=1, capsize=2, color=colour, mfc="white", label=f"$\\tilde l_h$, {th.label}"
        )
    ax.set_ylabel(r"$\tilde w_h = w_h/a_\mathrm{p}$, $\tilde l_h = l_h/a_\mathrm{p}$")
    ax.legend(frameon=False, fontsize=7, ncol=2)
    ax.set_title("Head width and layer thickness (circle)", fontsize=10)
    save_figure(fig, path)
    return fig


def fig9b_width_histogram(
    widths: dict,
    path: str | Path | None = None,
    *,
    fit_label: str | None = None,
    bins: int | Sequence[float] | None = None,
    radii: Mapping[str, float] | None = None,
) -> Figure:
    """Fig. 9b: probability density of w_h / a_p per radius, with a Gaussian fitted to one of them.

    ``widths`` maps a label (e.g. "a_p = 5 mm") to the pooled widths [a_p] at the final time;
    ``fit_label`` picks the data set fitted (default the last); ``radii`` maps a label to its a_p [m]
    for the radius's colour (:func:`~.kit.series_styles`).  The legend stands beside the axes, where
    it hides no bar.
    """
    fig = new_figure(6.6, 3.8)
    ax = fig.add_subplot()
    allw = np.concatenate([np.asarray(w, float) for w in widths.values()]) if widths else np.zeros(0)
    allw = allw[np.isfinite(allw)]
    if bins is None:
        hi = float(allw.max()) if len(allw) else 1.0
        bins = np.linspace(0.0, hi * 1.1 + 1e-9, 16)
    styles = series_styles([(radii or {}).get(label) for label in widths])
    for (label, w), style in zip(widths.items(), styles):
        w = np.asarray(w, float)
        w = w[np.isfinite(w)]
        if len(w) == 0:
            continue
        ax.hist(w, bins=bins, density=True, histtype="step", lw=1.5, color=style.color, linestyle=style.linestyle, label=label)
    if widths:
        key = fit_label if fit_label is not None else list(widths)[-1]
        g = gaussian_fit(widths[key])
        if g.n > 1 and g.std > 0:
            xs = np.linspace(0, float(np.max(bins)), 300)
            ax.plot(
                xs,
                np.exp(-0.5 * ((xs - g.mean) / g.std) ** 2) / (g.std * math.sqrt(2 * math.pi)),
                "k--",
                lw=1.2,
                label=f"Gaussian fit ({key}):\n{g.mean:.1f} ± {g.std:.1f}",
            )
    ax.set_xlabel(r"$\tilde w_h = w_h/a_\mathrm{p}$")
    ax.set_ylabel("probability density")
    ax.legend(frameon=False, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("Head widths at the final time (rectangle)", fontsize=10)
    save_figure(fig, path)
    return fig


NO_EXPERIMENTS = (
    "The paper compares with the experiments of Nohguchi et al. (2009, their Table 1);\n"
    "its text gives no numbers for them and we have none: not drawn."
)
"""What Fig. 9c says where the experiments' widths are not given."""


@dataclass(frozen=True)
class Widths:
    """Head widths against particle radius, one data set of Fig. 9c (mean and spread [mm] per a_p [mm])."""

    a_p_mm: NDArray[np.float64]
    w_mm: NDArray[np.float64]
    w_std_mm: NDArray[np.float64] | None = None
    label: str = "experiments"


def fig9c_width_vs_radius(
    a_p_mm: ArrayLike, w_mean_mm: ArrayLike, w_std_mm: ArrayLike, path: str | Path | None = None, *, experiments: Widths | None = None
) -> Figure:
    """Fig. 9c: head width w_h [mm] against particle radius a_p [mm], each data set with a linear fit.

    The paper sets its widths beside the experiments of Nohguchi et al. (2009), whose frontal radii
    it doubles into widths (§3.2: "w_h corresponds to the diameter of the frontal shape").  Its text
    gives no number of theirs, so they are drawn only where ``experiments`` gives them (a
    :class:`Widths`); otherwise the figure says, in :data:`NO_EXPERIMENTS`, that they are missing.
    """
    ours = Widths(np.asarray(a_p_mm, float), np.asarray(w_mean_mm, float), np.asarray(w_std_mm, float), "this model")
    sets = [ours] if experiments is None else [ours, experiments]
    fig = new_figure(4.8, 4.2)
    ax = fig.add_subplot()
    top = max(float(np.nanmax(np.asarray(d.a_p_mm, float))) if len(d.a_p_mm) else 1.0 for d in sets)
    xs = np.linspace(0, max(top, 1e-9) * 1.1, 50)
    for d, colour, marker in zip(sets, ("k", PALETTE[1]), ("o", "s")):
        x, y = np.asarray(d.a_p_mm, float), np.asarray(d.w_mm, float)
        ax.errorbar(x, y, yerr=None if d.w_std_mm is None else np.asarray(d.w_std_mm, float), fmt=marker, capsize=3, color=colour, label=d.label)
        fit = linear_fit(x, y)
        if np.isfinite(fit.slope):
            ax.plot(xs, fit.slope * xs + fit.intercept, "--", color=colour, label=f"fit: {fit.slope:.1f} $a_p$ {fit.intercept:+.1f} mm")
        elif np.isfinite(fit.slope_through_origin):
            ax.plot(xs, fit.slope_through_origin * xs, "--", color=colour, label=f"fit: {fit.slope_through_origin:.1f} $a_p$")
    ax.set_xlabel(r"$a_\mathrm{p}$ [mm]")
    ax.set_ylabel(r"$w_h$ [mm]")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(frameon=False, fontsize=8, loc="upper left")
    if experiments is None:
        ax.text(0.98, 0.03, NO_EXPERIMENTS, transform=ax.transAxes, ha="right", va="bottom", fontsize=6.5, color="0.25", wrap=True)
    ax.set_title("Head width against particle radius (rectangle)", fontsize=10)
    save_figure(fig, path)
    return fig


# ----------------------------------------------------------------------------- §3.1–3.2


def fig_head_size_vs_speed(series: Sequence[Scatter], path: str | Path | None = None) -> Figure:
    """Number of head particles against v_f / v_s (§3.1–3.2: the front speed follows the head size).

    ``series``: per group a :class:`Scatter` of the head particles (``x``) and v_f / v_s (``y``),
    pooled over replicas and sample times; each radius has its colour, and groups of one radius
    (set-ups, kernels) differ in marker (:func:`~.kit.series_styles`).
    """
    fig = new_figure(6.4, 3.8)
    ax = fig.add_subplot()
    for s, style in zip(series, series_styles([s.a_p for s in series])):
        ax.plot(s.x, s.y, linestyle="none", marker=style.marker, ms=3, alpha=0.6, color=style.color, label=s.label or None)
    ax.set_xlabel("number of head particles")
    ax.set_ylabel(r"$v_\mathrm{f}/v_\mathrm{s}$")
    legend_if_labelled(ax, [s.label for s in series], fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("Front speed against head size", fontsize=10)
    save_figure(fig, path)
    return fig
