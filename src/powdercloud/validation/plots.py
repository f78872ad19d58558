"""The figures of the validation page: each family's exact curves, our kernels, the rows' points.

Figures are drawn with the figure kit (:mod:`powdercloud.figures.kit`) and saved as small PNGs.
Mobilities and speeds are over the free mobility 1 / (6 pi mu a) or the Stokes speed U_s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..figures.kit import PALETTE, figure_formats, new_figure, save_figure
from . import nearwall, references, twospheres
from .checks import wall_self_mobility
from .clouds import PHI

__all__ = ["cloud_figure", "two_sphere_figure", "wall_figure"]

DPI = 110
"""Resolution of the page's PNGs (small files, legible on a screen)."""


def _finish(ax, xlabel: str, ylabel: str, *, xscale: str = "log", yscale: str = "linear", fontsize: int = 8) -> None:
    """Scales, labels and a frameless legend of one panel."""
    ax.set_xscale(xscale)
    ax.set_yscale(yscale)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(frameon=False, fontsize=fontsize)


def _save(fig, path: Path) -> Path:
    with figure_formats(".png"):
        (written,) = save_figure(fig, path, dpi=DPI)
    return written


def cloud_figure(curves: dict[str, Any], path: Path) -> Path:
    """Mean speed-up over the pure continuum law against N, with the finite-N prediction."""
    fig = new_figure(6.0, 3.6)
    ax = fig.add_subplot()
    for colour, (shape, points) in zip(PALETTE, sorted(curves.items())):
        if not points:
            continue
        n, ratio, err, _ = (np.array(v) for v in zip(*sorted(points)))
        ax.errorbar(n, ratio, yerr=err, fmt="o", color=colour, ms=4, capsize=2, label=f"{shape}: ours (mean, 3 s.e.)")
        grid = np.geomspace(n.min(), n.max(), 60)
        law = [references.continuum_speedup(shape, k, PHI[shape]) / references.continuum_speedup(shape, k, PHI[shape], finite=False) for k in grid]
        ax.plot(grid, law, "-", color=colour, lw=1, label=f"{shape}: continuum with finite-N terms")
    ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
    _finish(ax, "N", "speed / continuum law")
    return _save(fig, path)


def two_sphere_figure(curves: dict[str, Any], path: Path) -> Path:
    """U / U_s against r / a along and across the line of centres: exact (crosses: the rows', contact's limit
    included), far field, RPY (dots: our operator); and RPY's error."""
    s = np.concatenate([2 + np.geomspace(1e-3, 1, 30), np.linspace(3.05, 10, 25)])
    exact = {"along": [twospheres.stimson_jeffery(x) for x in s], "across": [twospheres.across_speed(x) for x in s]}
    rpy = {
        "along": 1 + np.array([references.rotne_prager_pair(x)[0] for x in s]),
        "across": 1 + np.array([references.rotne_prager_pair(x)[1] for x in s]),
    }
    far = dict(zip(("along", "across"), np.array([references.batchelor_pair(x) for x in s]).T))
    fig = new_figure(8.0, 3.4)
    left, right = fig.subplots(1, 2)
    for colour, d in zip(PALETTE, ("along", "across")):
        left.plot(s, exact[d], "-", color=colour, label=f"{d}: exact")
        left.plot(s, far[d], ":", color=colour, lw=1, label=f"{d}: far field to O(r^-4), O(r^-6)")
        left.plot(s, rpy[d], "--", color=colour, lw=1, label=f"{d}: RPY")
        left.plot(curves["separations"], curves["rpy"][d], "o", color=colour, ms=3)
        left.plot(curves["separations"], curves["exact"][d], "x", color=colour, ms=4)
        right.plot(s - 2, np.abs(rpy[d] / np.array(exact[d]) - 1), "-", color=colour, label=d)
    _finish(left, "r / a", "U / U_s", xscale="linear", fontsize=7)
    right.axhline(0.01, color="0.5", lw=0.8, ls=":")
    _finish(right, "gap (r - 2a) / a", "|RPY / exact - 1|", yscale="log")
    return _save(fig, path)


def wall_figure(curves: dict[str, Any], path: Path) -> Path:
    """Mobility against the gap, parallel and normal: exact, reflections, lubrication, each wall kernel."""
    gaps = np.geomspace(1e-3, 10, 50)
    exact = {"parallel": [nearwall.oneill_parallel(1 + g) for g in gaps], "normal": [nearwall.brenner_normal(1 + g) for g in gaps]}
    series = {"parallel": [references.faxen_parallel(1 + g) for g in gaps], "normal": [references.normal_reflections(1 + g) for g in gaps]}
    near = gaps[gaps <= 0.1]
    lubrication = {
        "parallel": [_torque_free(*references.goldman_cox_brenner(g)) for g in near],
        "normal": [references.cox_brenner_normal(g) for g in near],
    }
    fig = new_figure(8.0, 3.4)
    for ax, d in zip(fig.subplots(1, 2), ("parallel", "normal")):
        ax.plot(gaps, exact[d], "-", color="k", label="exact (O'Neill; Brenner)")
        ax.plot(gaps, series[d], ":", color="k", lw=1, label="reflections (Faxén; Schäffer et al.)")
        ax.plot(near, lubrication[d], "--", color="0.4", lw=1, label="lubrication (Goldman, Cox & Brenner)")
        for colour, (kernel, values) in zip(PALETTE, curves["kernels"].items()):
            line = [wall_self_mobility(kernel, 1 + g)[0 if d == "parallel" else 1] for g in gaps]
            ax.plot(gaps, line, "-", color=colour, label=kernel)
            ax.plot(curves["gaps"], values[d], "o", color=colour, ms=3)
        ax.axhline(1.0, color=PALETTE[len(curves["kernels"])], lw=1, ls="-.", label="paper, rpy (no wall)")
        _finish(ax, "gap (h - a) / a", f"{d} mobility x 6 pi mu a", yscale="log" if d == "normal" else "linear", fontsize=7)
    return _save(fig, path)


def _torque_free(force_t: float, coupling: float, couple_r: float) -> float:
    """The torque-free mobility of a 2 x 2 resistance (translation force, coupling, rotation couple)."""
    return 1.0 / (force_t - coupling**2 / couple_r)
