"""The paper's figures of particles (Niiya, Awazu & Nishimori 2020, Figs. 2–8 and 10) from analysis results.

Every function takes plain data (arrays, dicts of snapshots), draws one clean matplotlib figure with
units on its axes, and, given ``path``, saves it as PNG and PDF (``path`` with or without suffix;
:func:`~powdercloud.figures.kit.save_figure`).  Particles are drawn as circles to scale.  Positions
and radii are in units of a_p; pass ``a_p`` [m] to label the axes in metres.  The views of the two
planes, the units, the colours and the files are the shared kit's (:mod:`.kit`); the paper's figures
of measured curves are in :mod:`.curves`.

=============================  ====================================================================
:func:`fig2_induced_field`     induced velocity field of one particle (paper kernel, Eq. 3)
:func:`fig3_setups`            the three initial set-ups
:func:`fig_snapshots`          snapshots on one length scale, head particles coloured (Figs. 4, 6a–c, 7a–c)
:func:`fig4_circle`            Fig. 4 (circle, a–d)
:func:`fig6_rectangle`         Fig. 6a–c
:func:`fig7_triangle`          Fig. 7a–c, 7b shaded by v_x against v_f (:func:`shade_by_front`,
                               its grey scale :func:`front_shading`)
:func:`fig5b_velocity_vectors`  velocity vectors relative to the front
:func:`fig8_heads`             heads by n and n′, the four target particles
:func:`fig10_frontal_angle`    frontal-angle construction and φ_f(t)
=============================  ====================================================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LinearSegmentedColormap, Normalize
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..analysis.headshape import HeadShape
from ..facts import REPORTED
from .kit import (
    MIN_ASPECT,
    PALETTE,
    PLAIN_COLOUR,
    Curve,
    Snapshot,
    display_coordinates,
    draw_particles,
    draw_slope,
    fit_view,
    label_axes,
    length_scale,
    near_front,
    new_figure,
    particle_colours,
    save_figure,
    series_styles,
    set_view,
    time_axis,
    time_label,
    view_box,
)

__all__ = [
    "fig2_induced_field",
    "fig3_setups",
    "fig_snapshots",
    "fig4_circle",
    "fig5b_velocity_vectors",
    "fig6_rectangle",
    "fig7_triangle",
    "front_shading",
    "shade_by_front",
    "fig8_heads",
    "fig10_frontal_angle",
]

# the paper's green, red and blue, in Okabe & Ito's colour-blind-safe hues
TARGET_COLOUR = PALETTE[2]  # bluish green: target particles (Fig. 8c) and the forefront particle (Fig. 10)
CHAIN_COLOUR = PALETTE[1]  # vermillion: the surface chain (Fig. 10)
EXCLUDED_COLOUR = PALETTE[0]  # blue: left out of the angle (Fig. 10)


# ----------------------------------------------------------------------------- Fig. 2


def fig2_induced_field(
    path: str | Path | None = None,
    *,
    force: Sequence[float] = (1.0, 0.0),
    radius: float = 1.0,
    extent: float = 8.0,
    grid: int = 21,
    kernel: str = "paper",
) -> Figure:
    """Fig. 2: the velocity the force on one particle induces in the fluid around it (Eq. 3b–c).

    The source of radius ``radius`` sits at the origin with force ``force`` (units of k_n a_p, in the
    plane of the figure; (1, 0) points down the slope).  Arrows give the direction of the induced
    velocity u at probe points, the colour its magnitude ``|u| 8πμ a_p / |F|`` (dimensionless).  The
    field comes from :func:`powdercloud.mobility.mobility_product` with force-free probes.
    """
    from ..mobility import mobility_product

    f = np.asarray(force, dtype=np.float64)
    fmag = float(np.linalg.norm(f))
    if fmag == 0:
        raise ValueError("the source force must not be zero")
    ticks = np.linspace(-extent, extent, grid)
    gx, gy = np.meshgrid(ticks, ticks)
    probes = np.column_stack([gx.ravel(), gy.ravel()])
    probes = probes[np.linalg.norm(probes, axis=1) > 1.6 * radius]
    pos = np.vstack([[0.0, 0.0], probes])
    radii = np.full(len(pos), radius)
    forces = np.zeros_like(pos)
    forces[0] = f
    u = mobility_product(pos, radii, forces, kernel=kernel, backend="numpy")[1:]
    mag = np.linalg.norm(u, axis=1) * 8 * np.pi / fmag
    unit_u = u / np.linalg.norm(u, axis=1)[:, None]
    fig = new_figure(5.2, 4.4)
    ax = fig.add_subplot()
    q = ax.quiver(probes[:, 0], probes[:, 1], unit_u[:, 0], unit_u[:, 1], np.log10(mag), cmap="viridis", pivot="mid", scale=grid * 1.2, width=0.004)
    cb = fig.colorbar(q, ax=ax)
    cb.set_label(r"$\log_{10}\,(|\mathbf{u}|\,8\pi\mu a_\mathrm{p}/|\mathbf{F}_j|)$")
    draw_particles(ax, [[0.0, 0.0]], [radius], "#f0a030", linewidth=0.8, zorder=3)
    ax.annotate(
        "", xy=(f[0] / fmag * 2.5 * radius, f[1] / fmag * 2.5 * radius), xytext=(0, 0), arrowprops=dict(arrowstyle="-|>", color="k", lw=1.5), zorder=4
    )
    ax.set_xlim(-extent - 0.5, extent + 0.5)
    ax.set_ylim(-extent - 0.5, extent + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ [$a_\mathrm{p}$]")
    ax.set_ylabel(r"$y$ [$a_\mathrm{p}$]")
    ax.set_title(r"Induced velocity $\mathbf{u}(j)$ of a particle pushed by $\mathbf{F}_j^{g+r}$ (black arrow)", fontsize=9)
    save_figure(fig, path)
    return fig


# ----------------------------------------------------------------------------- Fig. 3


def fig3_setups(setups: Sequence[Snapshot], path: str | Path | None = None, *, a_p: float | None = None) -> Figure:
    """Fig. 3: the initial set-ups.

    Parameters
    ----------
    setups : sequence of Snapshot
        Each with ``positions`` (N, 2) and ``radii`` (N,) [a_p], ``plane`` ("xy" or "xz"), a
        ``title`` and an optional ``a_p`` [m] overriding the common one.
    a_p : float, optional
        Mean radius [m] for axes in metres.
    """
    fig = new_figure(4.0 * len(setups), 4.0)
    axes = fig.subplots(1, len(setups), squeeze=False)[0]
    for k, (ax, s) in enumerate(zip(axes, setups)):
        scale, unit = length_scale(s.a_p if s.a_p is not None else a_p)
        pos, r = np.asarray(s.positions, float), np.asarray(s.radii, float)
        draw_particles(ax, display_coordinates(pos, s.plane), r, PLAIN_COLOUR, scale=scale)
        draw_slope(ax, s.plane)
        fit_view(ax, pos, r, scale, s.plane, min_aspect=MIN_ASPECT)
        label_axes(ax, s.plane, unit)
        ax.set_title(f"({'abc'[k] if k < 3 else k}) {s.title}", fontsize=10)
    save_figure(fig, path)
    return fig


# ----------------------------------------------------------------------------- snapshots (Figs. 4, 6, 7)


def fig_snapshots(
    snapshots: Sequence[Snapshot],
    path: str | Path | None = None,
    *,
    plane: str = "xy",
    a_p: float | None = None,
    behind: float | None = None,
    columns: int | None = None,
    suptitle: str | None = None,
) -> Figure:
    """Snapshots of a run, head particles coloured, every panel on one length scale.

    Every panel shows a box of the same width on the page (the widest snapshot's), and the panels of
    a row the same height (the row's tallest), each about its own particles: one length per inch
    throughout, so that sizes compare across times.

    Parameters
    ----------
    snapshots : sequence of dict
        Each with ``positions``, ``radii`` [a_p], ``time`` [s] and optionally ``head`` (bool mask of
        head particles, drawn blue; never at t = 0, :func:`~.kit.particle_colours`) or ``colors``
        (one colour per particle, overrides ``head``), ``label``, and ``colorbar``, a
        :class:`~matplotlib.cm.ScalarMappable` and its label, drawn inside the panel.
    plane : {"xy", "xz"}
    a_p : float, optional
        Mean radius [m] for axes in metres.
    behind : float, optional
        Show only particles within this distance behind the forefront [a_p].
    columns : int, optional
        Panels per row (default all in one row).
    """
    scale, unit = length_scale(a_p)
    m = len(snapshots)
    cols = columns or m
    rows = math.ceil(m / cols)
    shown = []
    for s in snapshots:
        pos, r = np.asarray(s.positions, float), np.asarray(s.radii, float)
        keep = near_front(pos, behind)
        shown.append((keep, view_box(pos[keep], r[keep], plane)))
    sizes = np.array([hi - lo for _, (lo, hi) in shown])
    width = sizes[:, 0].max()
    row_heights = [max(sizes[i * cols : (i + 1) * cols, 1].max(), MIN_ASPECT * width) for i in range(rows)]
    panel_w = 4.2 if cols > 1 else 9.0
    heights = [h / width * panel_w + 0.9 for h in row_heights]
    fig = new_figure(panel_w * cols, sum(heights) + (0.4 if suptitle else 0.0))
    axes = fig.subplots(rows, cols, squeeze=False, gridspec_kw={"height_ratios": heights}).ravel()
    for k, (ax, s) in enumerate(zip(axes, snapshots)):
        pos, r = np.asarray(s.positions, float), np.asarray(s.radii, float)
        keep = shown[k][0]
        if s.colours is not None:
            col = np.asarray(s.colours, dtype=object)[keep]
        else:
            col = particle_colours(len(pos), s.head, float(s.time))[keep]
        draw_particles(ax, display_coordinates(pos[keep], plane), r[keep], list(col), scale=scale)
        draw_slope(ax, plane)
        set_view(ax, *view_box(pos[keep], r[keep], plane, size=(width, row_heights[k // cols])), scale, plane)
        label_axes(ax, plane, unit)
        label = s.label or f"({chr(ord('a') + k)})"
        ax.set_title(f"{label} {time_label(float(s.time))}", fontsize=10)
        if s.colorbar is not None:
            mappable, bar_label = s.colorbar
            bar = fig.colorbar(mappable, cax=ax.inset_axes([0.03, 0.86, 0.28, 0.05]), orientation="horizontal")
            bar.set_label(bar_label, fontsize=8, labelpad=1)
            bar.ax.tick_params(labelsize=7)
            bar.ax.xaxis.set_label_position("top")
    for ax in axes[m:]:
        ax.set_visible(False)
    if suptitle:
        fig.suptitle(suptitle, fontsize=11)
    save_figure(fig, path)
    return fig


def fig4_circle(snapshots: Sequence[Snapshot], path: str | Path | None = None, *, a_p: float | None = None, behind: float | None = None) -> Figure:
    """Fig. 4: single-head formation from the circle (snapshots, head particles blue)."""
    return fig_snapshots(
        snapshots,
        path,
        plane="xy",
        a_p=a_p,
        behind=behind,
        columns=min(4, len(snapshots)),
        suptitle="Circle: formation of a single head (blue: head particles by $n'$)",
    )


def fig6_rectangle(snapshots: Sequence[Snapshot], path: str | Path | None = None, *, a_p: float | None = None, behind: float | None = None) -> Figure:
    """Fig. 6a–c: the rectangle's front going wavy into a multi-head structure (heads blue)."""
    return fig_snapshots(
        snapshots,
        path,
        plane="xy",
        a_p=a_p,
        behind=behind,
        columns=len(snapshots),
        suptitle="Rectangle: flow instability and multi-head structure (blue: head particles)",
    )


FRONT_GREYS = LinearSegmentedColormap.from_list("front_greys", [(0.75, 0.75, 0.75), (0.25, 0.25, 0.25)])
"""Fig. 7b's grey scale of v_x / v_f over the particles faster than the front: light at v_f, dark at the top."""
FRONT_SHADE_TOP = 1.5
"""v_x / v_f of the darkest grey, or the fastest particle's where faster: a fixed scale, so that a
particle a fraction of a percent faster than the front is drawn light, not dark."""
UNSHADED_COLOUR = "#f1dfb8"
"""Fig. 7's panels without velocity shading: a sand colour that none of the shading's white or greys reads as."""


def front_shading(velocities: ArrayLike, v_f: float) -> ScalarMappable:
    """Fig. 7b's grey scale (:data:`FRONT_GREYS`): v_x / v_f from 1, the front's speed, to
    :data:`FRONT_SHADE_TOP` or the fastest particle's, whichever is larger."""
    ratio = np.asarray(velocities, dtype=np.float64)[:, 0] / v_f
    return ScalarMappable(Normalize(1.0, max(float(ratio.max()), FRONT_SHADE_TOP)), FRONT_GREYS)


def shade_by_front(velocities: ArrayLike, v_f: float) -> list:
    """Fig. 7b shading: white where ``v_x < v_f``, grey (darker = faster, :func:`front_shading`) where ``v_x >= v_f``."""
    ratio = np.asarray(velocities, dtype=np.float64)[:, 0] / v_f
    greys = front_shading(velocities, v_f).to_rgba(ratio)[:, :3]
    return [(1.0, 1.0, 1.0) if q < 1.0 else tuple(g) for q, g in zip(ratio, greys)]


def fig7_triangle(snapshots: Sequence[Snapshot], path: str | Path | None = None, *, a_p: float | None = None, behind: float | None = None) -> Figure:
    """Fig. 7a–c: head–tail structure from the triangle in the x–z plane.

    A snapshot with ``velocities`` and ``v_f`` (same units) is shaded as Fig. 7b, with its grey scale
    drawn in the panel: white particles slower than the front, grey ones faster (darker = faster).
    The others are drawn unshaded, in :data:`UNSHADED_COLOUR`, which reads as neither.
    """
    snaps = []
    for s in snapshots:
        if s.velocities is not None and s.v_f is not None:
            bar = (front_shading(s.velocities, float(s.v_f)), r"$v_x/v_\mathrm{f}$ (white: $< 1$)")
            snaps.append(replace(s, colours=shade_by_front(s.velocities, float(s.v_f)), colorbar=bar))
        else:
            snaps.append(replace(s, colours=[UNSHADED_COLOUR] * len(s.radii)))
    return fig_snapshots(
        snaps,
        path,
        plane="xz",
        a_p=a_p,
        behind=behind,
        columns=1,
        suptitle="Triangle: head–tail structure\nshaded by $v_x$: white slower than the front "
        "($v_x < v_\\mathrm{f}$), grey faster (darker = faster); sand: not shaded",
    )


# ----------------------------------------------------------------------------- Fig. 5b


def fig5b_velocity_vectors(
    positions: ArrayLike,
    radii: ArrayLike,
    velocities: ArrayLike,
    v_f: float,
    path: str | Path | None = None,
    *,
    head: ArrayLike | None = None,
    v_s: float | None = None,
    a_p: float | None = None,
    behind: float | None = 60.0,
    time: float | None = None,
) -> Figure:
    """Fig. 5b: particle velocities relative to the front, ``(v_x - v_f, v_y)``, at the head.

    ``velocities`` and ``v_f`` in the same units; ``v_s`` in those units scales the colour bar to
    ``|v - v_f e_x| / v_s``.  Only particles within ``behind`` a_p of the forefront are drawn.
    """
    from ..analysis.front import relative_velocities

    scale, unit = length_scale(a_p)
    pos, r = np.asarray(positions, float), np.asarray(radii, float)
    rel = relative_velocities(velocities, v_f)
    keep = near_front(pos, behind)
    hm = np.zeros(len(pos), bool) if head is None else np.asarray(head, bool)
    fig = new_figure(6.0, 6.0)
    ax = fig.add_subplot()
    dp = display_coordinates(pos[keep], "xy")
    dv = display_coordinates(rel[keep], "xy")
    draw_particles(ax, dp, r[keep], list(np.where(hm[keep], "#aac4ee", "#e4e4e4")), scale=scale, linewidth=0.15)
    sp = np.linalg.norm(rel[keep], axis=1) / (v_s if v_s else 1.0)
    q = ax.quiver(dp[:, 0] * scale, dp[:, 1] * scale, dv[:, 0], dv[:, 1], sp, cmap="plasma", pivot="tail", angles="xy", width=0.0025, zorder=3)
    cb = fig.colorbar(q, ax=ax)
    cb.set_label(r"$|\mathbf{v} - v_\mathrm{f}\mathbf{e}_x|/v_\mathrm{s}$" if v_s else r"$|\mathbf{v} - v_\mathrm{f}\mathbf{e}_x|$")
    fit_view(ax, pos[keep], r[keep], scale, "xy")
    label_axes(ax, "xy", unit)
    ttl = "Velocity relative to the front, $(v_x - v_\\mathrm{f}, v_y)$"
    if time is not None:
        ttl += f", {time_label(time)}"
    ax.set_title(ttl, fontsize=10)
    save_figure(fig, path)
    return fig


# ----------------------------------------------------------------------------- Fig. 8


def fig8_heads(
    positions: ArrayLike,
    radii: ArrayLike,
    head_by_n: ArrayLike,
    head_by_n_prime: ArrayLike,
    targets: Sequence[HeadShape] = (),
    path: str | Path | None = None,
    *,
    a_p: float | None = None,
    behind: float | None = None,
    time: float | None = None,
) -> Figure:
    """Fig. 8: heads defined by (a) n and (b) n′; (c) the four target particles of each head.

    ``targets``: the :class:`~powdercloud.analysis.heads.HeadShape` of each head (its four target
    particles, w_h and l_h [a_p]).
    """
    scale, unit = length_scale(a_p)
    pos, r = np.asarray(positions, float), np.asarray(radii, float)
    keep = near_front(pos, behind)
    hn, hp = np.asarray(head_by_n, bool), np.asarray(head_by_n_prime, bool)
    fig = new_figure(12.0, 4.2)
    axes = fig.subplots(1, 3)
    titles = ["(a) head by $n$", "(b) head by $n'$", "(c) target particles"]
    for k, (ax, mask) in enumerate(zip(axes, (hn, hp, hp))):
        col = particle_colours(len(pos), mask, time)
        if k == 2:
            for shape in targets:
                for index in shape.targets:
                    col[int(index)] = TARGET_COLOUR
        draw_particles(ax, display_coordinates(pos[keep], "xy"), r[keep], list(col[keep]), scale=scale)
        if k == 2:
            for shape in targets:
                # display coordinates (y, x): across the page y, down the page x
                tl, tr_, to, ti = (display_coordinates(pos[int(index)], "xy")[0] * scale for index in shape.targets)
                ahead = to[1] + 3 * scale  # a line just ahead (below) of the head for the width
                ax.annotate("", xy=(tl[0], ahead), xytext=(tr_[0], ahead), arrowprops=dict(arrowstyle="<->", lw=0.8))
                ax.annotate("", xy=(ti[0], to[1]), xytext=(ti[0], ti[1]), arrowprops=dict(arrowstyle="<->", lw=0.8))
                ax.plot([ti[0], to[0]], [to[1], to[1]], ":", color="k", lw=0.6)
                box = dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.85)
                ax.text(0.5 * (tl[0] + tr_[0]), ahead, f"$w_h$ = {shape.w_h:.1f} $a_p$", fontsize=8, ha="center", va="top", bbox=box)
                ax.text(ti[0] + 2 * scale, 0.5 * (to[1] + ti[1]), f"$l_h$ = {shape.l_h:.1f} $a_p$", fontsize=8, ha="left", va="center", bbox=box)
        fit_view(ax, pos[keep], r[keep], scale, "xy", pad=6.0)
        label_axes(ax, "xy", unit)
        ax.set_title(titles[k], fontsize=10)
    if time is not None:
        fig.suptitle(f"Head definition by Eq. (6), {time_label(time)}", fontsize=11)
    save_figure(fig, path)
    return fig


# ----------------------------------------------------------------------------- Fig. 10


def fig10_frontal_angle(
    positions: ArrayLike,
    radii: ArrayLike,
    construction,
    series: Sequence[Curve],
    path: str | Path | None = None,
    *,
    a_p: float | None = None,
    window: float = 40.0,
    radius: float = 3.0,
    time: float | None = None,
) -> Figure:
    """Fig. 10: (a) the frontal-angle construction on a snapshot, (b) the search range around the
    forefront particle, (c) φ_f against time (mean ± std; dotted, the paper's 90° at the start and the 60° it
    approaches).

    Parameters
    ----------
    positions, radii : (x, z) and radii [a_p] of one snapshot.
    construction : :class:`~powdercloud.analysis.angle.FrontalAngle` of that snapshot.
    series : per radius a dict with ``times`` [s], ``mean``, ``std`` [degrees], ``label`` and, to
        compare radii on t v_s / a_p, ``v_s`` [m/s] and ``a_p`` [m] (:func:`~.kit.time_axis`).
    window : float
        Width of panel (a) behind the forefront [a_p].
    radius : float
        Search range drawn in panel (b) [a_p].
    """
    scale, unit = length_scale(a_p)
    pos, r = np.asarray(positions, float), np.asarray(radii, float)
    chain = np.asarray(construction.chain, int)
    col = np.full(len(pos), PLAIN_COLOUR, dtype=object)
    col[np.asarray(construction.excluded, int)] = EXCLUDED_COLOUR
    col[chain] = CHAIN_COLOUR
    col[chain[0]] = TARGET_COLOUR
    fig = new_figure(13.0, 4.0)
    gs = fig.add_gridspec(1, 3, width_ratios=[1.5, 1.0, 1.3])
    tip = pos[chain[0]]
    for k, (sub, half) in enumerate(((gs[0], window), (gs[1], 3 * radius))):
        ax = fig.add_subplot(sub)
        sel = (pos[:, 0] > tip[0] - half - 2) & (pos[:, 0] < tip[0] + half + 2)
        if k == 1:
            sel &= pos[:, 1] < tip[1] + 2 * half
        draw_particles(ax, pos[sel], r[sel], list(col[sel]), scale=scale, linewidth=0.3)
        ax.axhline(0, color="k", lw=0.8)
        if np.all(np.isfinite(construction.direction)):
            c, d = np.asarray(construction.centre), np.asarray(construction.direction)
            ends = np.array([c - 3 * half * d, c + 3 * half * d]) * scale
            ax.plot(ends[:, 0], ends[:, 1], "k--", lw=1)
        if k == 1:
            th = np.linspace(0, np.pi, 100)
            ax.plot((tip[0] + radius * np.cos(th)) * scale, (tip[1] + radius * np.sin(th)) * scale, color=TARGET_COLOUR, lw=1)
            ax.plot([(tip[0] - radius) * scale, (tip[0] + radius) * scale], [tip[1] * scale] * 2, color=TARGET_COLOUR, lw=1)
            ax.set_xlim((tip[0] - half) * scale, (tip[0] + half) * scale)
            ax.set_ylim(0, (tip[1] + 2 * half) * scale)
        else:
            ax.set_xlim((tip[0] - half) * scale, (tip[0] + 4) * scale)
            top = (pos[sel, 1] + r[sel]).max() if sel.any() else tip[1] + 5
            ax.set_ylim(0, (top + 3) * scale)
        ax.set_aspect("equal")
        label_axes(ax, "xz", unit)
        if k == 0:
            ttl = f"(a) $\\phi_f$ = {construction.phi_f:.1f}°"
            if time is not None:
                ttl += f", {time_label(time)}"
        else:
            ttl = f"(b) search: $r < {radius:g}a_p$, $\\varphi$ = 0°–180°"
        ax.set_title(ttl, fontsize=10)
    ax = fig.add_subplot(gs[2])
    for s, x, style in zip(series, time_axis(ax, series), series_styles([c.a_p for c in series])):
        ax.errorbar(x, s.mean, yerr=s.std, ms=3.5, lw=1, capsize=2, label=s.label or None, **style.kwargs)
    for k, reported in enumerate(("triangle_phi_f_start_deg", "triangle_phi_f_end_deg")):  # the paper's 90° and 60°
        ax.axhline(REPORTED[reported].value, color="0.5", ls=":", lw=1, label="paper: 90° at the start, 60° approached" if k else None)
    ax.set_ylabel(r"$\phi_\mathrm{f}$ [°]")
    ax.legend(frameon=False, fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.2))  # below: it hides no point
    ax.set_title("(c) frontal angle", fontsize=10)
    save_figure(fig, path)
    return fig
