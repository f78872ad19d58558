"""The kit every figure module shares: figures, files, units, views of the two planes, particles, colours.

Figures are :class:`matplotlib.figure.Figure` objects rendered by the Agg canvas, never pyplot's
global state.  Positions and radii are in units of a_p; given ``a_p`` [m], axes are in metres
(:func:`length_scale`).  Views of the plane of the slope ("xy") are drawn as the paper describes
them ("the head elongates downward"): y across the page and x, the downslope direction, pointing down
the page; views of the vertical section ("xz") have x across and z up, the slope at z = 0
(:func:`display_coordinates`, :func:`fit_view`, :func:`label_axes`, :func:`draw_slope`).

=============================  ====================================================================
:func:`new_figure`             a constrained-layout figure on an Agg canvas
:func:`save_figure`            PNG and PDF, or the formats of :func:`figure_formats`
:func:`length_scale`           factor and unit of the axes for a_p [m] or units of a_p
:func:`time_label`             "t = 2.45 ms"
:func:`time_axis`              the time axis of curves: t v_s / a_p where they give v_s and a_p
:func:`display_coordinates`    plane coordinates to page coordinates
:func:`near_front`             the particles within a distance behind the forefront
:func:`default_behind`         how far behind the forefront a view of a run reaches
:func:`view_box`               the page box around particles, grown to a size or an aspect
:func:`set_view`               equal-aspect limits of a page box
:func:`fit_view`               equal-aspect limits around particles
:func:`label_axes`             axis labels of a plane, with units
:func:`draw_slope`             the slope's line in the vertical section
:func:`draw_particles`         particles as circles to scale
:func:`particle_colours`       head particles blue, the others grey; none at t = 0
:func:`series_styles`          a colour, line style and marker per curve; a radius's colour fixed
:func:`legend_if_labelled`     a legend where any curve has a label
=============================  ====================================================================

Colours are Okabe & Ito's (2008) set, which stays distinguishable under the common colour-vision
deficiencies; each of the paper's radii has one colour in every figure (:data:`SIZE_COLOURS`), and
curves that share a colour differ in line style and marker (:func:`series_styles`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from itertools import cycle
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from ..facts import RADII_MM

__all__ = [
    "HEAD_COLOUR",
    "PLAIN_COLOUR",
    "EDGE_COLOUR",
    "PALETTE",
    "SIZE_COLOURS",
    "LINESTYLES",
    "MARKERS",
    "MIN_ASPECT",
    "new_figure",
    "figure_formats",
    "save_figure",
    "length_scale",
    "time_label",
    "time_axis",
    "display_coordinates",
    "near_front",
    "default_behind",
    "view_box",
    "set_view",
    "fit_view",
    "label_axes",
    "draw_slope",
    "draw_particles",
    "particle_colours",
    "series_styles",
    "legend_if_labelled",
    "Style",
    "Curve",
    "Snapshot",
]


@dataclass(frozen=True)
class Style:
    """How one curve is drawn (:func:`series_styles`): its colour, line style and marker."""

    color: str
    linestyle: Any
    marker: str

    @property
    def kwargs(self) -> dict[str, Any]:
        """The three as matplotlib keywords."""
        return {"color": self.color, "linestyle": self.linestyle, "marker": self.marker}


@dataclass(frozen=True)
class Curve:
    """A quantity of one group against time, what the curve figures draw.

    Attributes
    ----------
    times : ndarray
        [s] (or the abscissa's unit)
    mean : ndarray
        The quantity (a mean over replicas, or one run's).
    std : ndarray or None
        Its standard deviation over replicas (a band or error bars; None for one run).
    label : str
    a_p : float or None
        The particle radius [m] (its colour, and with ``v_s`` the axis t v_s / a_p).
    v_s : float or None
        The single-particle speed [m/s].
    """

    times: NDArray[np.float64]
    mean: NDArray[np.float64]
    std: NDArray[np.float64] | None = None
    label: str = ""
    a_p: float | None = None
    v_s: float | None = None


@dataclass(frozen=True)
class Snapshot:
    """One frame of particles, what the snapshot figures draw.

    Attributes
    ----------
    positions : ndarray, shape (N, D)
        [a_p]
    radii : ndarray, shape (N,)
        [a_p]
    time : float
        [s]
    head : ndarray of bool or None
        The head particles (coloured), if any.
    velocities : ndarray or None
        For a shading by v_x / v_f (Fig. 7b), with ``v_f`` in the same units.
    v_f : float or None
    plane : str
        "xy" or "xz" (the panel's axes).
    title : str
    a_p : float or None
        [m] (the panel's length scale; default the figure's).
    fall : float or None
        A falling cloud's fall then [R0].
    label : str
        The panel's label (default (a), (b), ...).
    colours : sequence of str or None
        Each particle's colour, where the figure shades them itself (default: heads blue).
    colorbar : tuple or None
        (mappable, label) of a colour scale drawn in the panel.
    """

    positions: NDArray[np.float64]
    radii: NDArray[np.float64]
    time: float = 0.0
    head: NDArray[np.bool_] | None = None
    velocities: NDArray[np.float64] | None = None
    v_f: float | None = None
    plane: str = "xy"
    title: str = ""
    a_p: float | None = None
    fall: float | None = None
    label: str = ""
    colours: Sequence[str] | None = None
    colorbar: Any = None


HEAD_COLOUR = "#0072B2"
"""Head particles: blue, as the paper's (Okabe & Ito's blue)."""
PLAIN_COLOUR = "#c8c8c8"
"""Particles outside a head."""
EDGE_COLOUR = "#404040"
"""The outline of a particle."""
PALETTE = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"]
"""Colours of the curves of one figure, in order (:func:`series_styles`): Okabe & Ito's, without
their yellow, which does not show on white."""
SIZE_COLOURS = dict(zip(RADII_MM, ("#E69F00", "#009E73", "#0072B2")))
"""The colour of each of the paper's radii a_p [mm] (orange 1 mm, bluish green 2.5 mm, blue 5 mm), in
every figure that compares sizes."""
LINESTYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1)))
"""Line styles of curves that share a colour, in order (:func:`series_styles`)."""
MARKERS = ("o", "s", "^", "D", "v")
"""Markers of curves that share a colour, in order (:func:`series_styles`)."""
MIN_ASPECT = 0.2
"""The flattest view of particles, height over width: flatter panels overprint their tick labels."""


def new_figure(width: float, height: float, **kwargs: Any) -> Figure:
    """A figure of ``width`` × ``height`` inches with constrained layout, on an Agg canvas.

    Parameters
    ----------
    width, height : float
        Size [inches].
    **kwargs
        Passed to :class:`matplotlib.figure.Figure` (e.g. ``dpi``).
    """
    fig = Figure(figsize=(width, height), layout="constrained", **kwargs)
    FigureCanvasAgg(fig)
    return fig


_FORMATS: ContextVar[tuple[str, ...]] = ContextVar("figure_formats", default=(".png", ".pdf"))


@contextmanager
def figure_formats(*suffixes: str) -> Iterator[None]:
    """Within the block, figures are saved in these formats only (e.g. ``".png"``; default PNG and PDF)."""
    token = _FORMATS.set(tuple(suffixes))
    try:
        yield
    finally:
        _FORMATS.reset(token)


def save_figure(fig: Figure, path: str | Path | None, dpi: int = 200) -> list[Path]:
    """Save ``fig`` as ``path.png`` and ``path.pdf``, or in the formats of :func:`figure_formats`.

    Parameters
    ----------
    fig : Figure
    path : path or None
        Where, with or without a suffix (a suffix ``.png``, ``.pdf`` or ``.svg`` is replaced); None
        saves nothing.  Missing folders are made.
    dpi : int
        Resolution of the raster formats [dots per inch].

    Returns
    -------
    list of Path
        The files written.
    """
    if path is None:
        return []
    stem = Path(path)
    if stem.suffix.lower() in (".png", ".pdf", ".svg"):
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in _FORMATS.get():
        target = stem.with_name(stem.name + ext)
        fig.savefig(target, dpi=dpi)
        out.append(target)
    return out


def length_scale(a_p: float | None) -> tuple[float, str]:
    """The factor from units of a_p to the axis unit, and the unit's label.

    Parameters
    ----------
    a_p : float or None
        Mean particle radius [m] for axes in metres; None for axes in units of a_p.
    """
    if a_p is None:
        return 1.0, "$a_\\mathrm{p}$"
    return float(a_p), "m"


def time_label(t_s: float) -> str:
    """A panel's time, ``t_s`` [s], in milliseconds ("$t$ = 0 s" at zero)."""
    if t_s == 0:
        return "$t$ = 0 s"
    return f"$t$ = {t_s * 1e3:.3g} ms"


def time_axis(ax: Axes, series: Sequence[Curve]) -> list[NDArray[np.float64]]:
    """Label the time axis of ``ax`` for ``series`` and return each curve's abscissae.

    Curves that give ``v_s`` [m/s] and ``a_p`` [m] are drawn against the dimensionless time
    t v_s / a_p, in which runs of every radius are the same problem (γ ≪ 1, paper §4.4); where they
    all share one a_p, a second axis on top gives t in ms.  Curves without them are drawn against t
    in ms, which only curves of one radius may share.

    Parameters
    ----------
    ax : Axes
    series : sequence of Curve
        Each with ``times`` [s] and, optionally, ``v_s`` [m/s] and ``a_p`` [m].

    Returns
    -------
    list of ndarray
        The abscissae of each curve.

    Raises
    ------
    ValueError
        If curves of different radii do not all give ``v_s`` and ``a_p``.
    """
    times = [np.asarray(s.times, dtype=np.float64) for s in series]
    if series and all(s.v_s and s.a_p for s in series):
        factors = [float(s.v_s) / float(s.a_p) for s in series]  # type: ignore[arg-type]  # not None: checked
        ax.set_xlabel(r"$t\,v_\mathrm{s}/a_\mathrm{p}$")
        if np.allclose(factors, factors[0]):
            f = factors[0]
            top = ax.secondary_xaxis("top", functions=(lambda x: x / f * 1e3, lambda t: t * 1e-3 * f))
            top.set_xlabel("$t$ [ms]", fontsize=8)
            top.tick_params(labelsize=7)
        return [t * f for t, f in zip(times, factors)]
    if len({s.a_p for s in series}) > 1:
        raise ValueError("curves of different radii are compared on t v_s / a_p: give every curve v_s and a_p")
    ax.set_xlabel("$t$ [ms]")
    return [t * 1e3 for t in times]


def display_coordinates(positions: ArrayLike, plane: str) -> NDArray[np.float64]:
    """Page coordinates of ``positions`` (N, 2): (y, x) for the plane of the slope "xy" (x down the
    page once :func:`fit_view` flips the axis), (x, z) for the vertical section "xz"."""
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    return pos[:, ::-1] if plane == "xy" else pos


def near_front(positions: NDArray, behind: float | None) -> NDArray[np.bool_]:
    """The particles within ``behind`` [a_p] of the forefront (largest x); all where ``behind`` is None."""
    if behind is None:
        return np.ones(len(positions), dtype=bool)
    return positions[:, 0] >= positions[:, 0].max() - behind


def default_behind(initial_positions: ArrayLike) -> float:
    """How far behind the forefront a view of a run reaches [a_p]: 1.2 times the initial extent (at least 20)."""
    ext = np.ptp(np.asarray(initial_positions, dtype=np.float64), axis=0)
    return 1.2 * float(max(ext.max(), 20.0))


def view_box(
    positions: NDArray, radii: NDArray, plane: str, pad: float = 2.0, *, size: Sequence[float] | None = None, min_aspect: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The page box around particles given in plane coordinates, grown to a size or an aspect.

    Parameters
    ----------
    positions, radii : ndarray
        Plane coordinates (N, 2) and radii (N,) [a_p].
    plane : {"xy", "xz"}
        In the vertical section "xz" the box starts at the slope, z = 0, and grows upward.
    pad : float
        Margin around the particles [a_p].
    size : (float, float), optional
        The least (width, height) of the box on the page [a_p]: boxes of one size drawn on axes of
        one size share one length scale.  It grows about the particles' centre.
    min_aspect : float
        The least height over width (:data:`MIN_ASPECT`).

    Returns
    -------
    lo, hi : ndarray
        The box's corners in page coordinates (:func:`display_coordinates`) [a_p].
    """
    d = display_coordinates(positions, plane)
    lo = (d - radii[:, None]).min(axis=0) - pad
    hi = (d + radii[:, None]).max(axis=0) + pad
    if plane == "xz":
        lo[1] = 0.0
    want = np.maximum(hi - lo, 0.0 if size is None else np.asarray(size, dtype=np.float64))
    want[1] = max(want[1], min_aspect * want[0])
    grow = want - (hi - lo)
    lo, hi = lo - grow / 2, hi + grow / 2
    if plane == "xz":
        lo[1], hi[1] = 0.0, want[1]
    return lo, hi


def set_view(ax: Axes, lo: NDArray, hi: NDArray, scale: float, plane: str) -> None:
    """Equal-aspect axis limits of the page box ``lo``–``hi`` [a_p] (:func:`view_box`); in the plane
    of the slope "xy", x grows down the page.  ``scale``: axis units per a_p (:func:`length_scale`)."""
    ax.set_xlim(lo[0] * scale, hi[0] * scale)
    if plane == "xy":
        ax.set_ylim(hi[1] * scale, lo[1] * scale)  # x grows down the page
    else:
        ax.set_ylim(lo[1] * scale, hi[1] * scale)
    ax.set_aspect("equal")


def fit_view(ax: Axes, positions: NDArray, radii: NDArray, scale: float, plane: str, pad: float = 2.0, min_aspect: float = 0.0) -> None:
    """Equal-aspect axis limits around particles given in plane coordinates (:func:`view_box`,
    :func:`set_view`): ``scale`` axis units per a_p, ``pad`` [a_p] of margin, at least ``min_aspect``
    high over wide."""
    set_view(ax, *view_box(positions, radii, plane, pad, min_aspect=min_aspect), scale, plane)


def label_axes(ax: Axes, plane: str, unit: str) -> None:
    """Label the axes of a view of ``plane`` ("xy" or "xz") in ``unit`` (:func:`length_scale`)."""
    if plane == "xy":
        ax.set_xlabel(f"$y$ [{unit}]")
        ax.set_ylabel(f"$x$ (down the slope) [{unit}]")
    else:
        ax.set_xlabel(f"$x$ [{unit}]")
        ax.set_ylabel(f"$z$ [{unit}]")


def draw_slope(ax: Axes, plane: str) -> None:
    """The slope, z = 0, as a black line in a view of the vertical section; nothing in the plane of the slope."""
    if plane == "xz":
        ax.axhline(0.0, color="k", lw=0.8, zorder=0)


def draw_particles(
    ax: Axes,
    positions: ArrayLike,
    radii: ArrayLike,
    colors: Any = PLAIN_COLOUR,
    *,
    scale: float = 1.0,
    edgecolor: str = EDGE_COLOUR,
    linewidth: float = 0.2,
    zorder: float = 1.0,
) -> EllipseCollection:
    """Draw particles as circles to scale.

    Parameters
    ----------
    ax : Axes
    positions : array_like, shape (N, 2)
        Centres in page coordinates (:func:`display_coordinates`) [a_p].
    radii : array_like, shape (N,)
        Radii [a_p].
    colors : colour or sequence of colours
        One for all, or one per particle.
    scale : float
        Axis units per a_p (:func:`length_scale`).
    edgecolor, linewidth, zorder
        The outlines and the drawing order.

    Returns
    -------
    EllipseCollection
        The circles, added to ``ax``.
    """
    pos = np.asarray(positions, dtype=np.float64) * scale
    d = 2.0 * np.asarray(radii, dtype=np.float64) * scale
    coll = EllipseCollection(
        d,
        d,
        np.zeros_like(d),
        units="xy",
        offsets=pos,
        offset_transform=ax.transData,
        facecolors=colors,
        edgecolors=edgecolor,
        linewidths=linewidth,
        zorder=zorder,
    )
    ax.add_collection(coll)
    return coll


def particle_colours(n: int, head: ArrayLike | None = None, time: float | None = None) -> NDArray[np.object_]:
    """One colour per particle: :data:`HEAD_COLOUR` for head particles, :data:`PLAIN_COLOUR` for the others.

    At t = 0 no particle is coloured, whatever ``head`` says: the packing is the initial condition,
    and a head is what the flow forms from it (the paper's heads appear as the front develops).

    Parameters
    ----------
    n : int
        Number of particles.
    head : array_like of bool, shape (n,), optional
        Head particles.
    time : float, optional
        The snapshot's time [any unit]; 0 colours no head.
    """
    out = np.full(n, PLAIN_COLOUR, dtype=object)
    if head is not None and (time is None or time > 0):
        out[np.asarray(head, dtype=bool)] = HEAD_COLOUR
    return out


def _size_colour(a_p: float | None) -> str | None:
    """The colour of radius ``a_p`` [m] where it is one of the paper's (:data:`SIZE_COLOURS`)."""
    return None if a_p is None else SIZE_COLOURS.get(round(float(a_p) * 1e3, 6))


def series_styles(radii: Sequence[float | None]) -> list[Style]:
    """A colour, a line style and a marker for each curve of a figure, no two alike.

    A curve with ``a_p`` [m] one of the paper's radii takes that radius's colour
    (:data:`SIZE_COLOURS`), the same in every figure; the others take the colours of
    :data:`PALETTE` that no radius took, in order.  Curves that share a colour (two set-ups or two
    kernels at one radius, or more curves than colours) differ in line style and marker, in order
    (:data:`LINESTYLES`, :data:`MARKERS`).

    Parameters
    ----------
    radii : sequence of float or None
        Each curve's particle radius a_p [m] (None: no radius of the paper's).

    Returns
    -------
    list of Style
        ``color``, ``linestyle`` and ``marker`` per curve (``**style.kwargs`` passes all three).
    """
    sized = [_size_colour(a) for a in radii]
    free = cycle([c for c in PALETTE if c not in sized] or PALETTE)
    colours = [c if c is not None else next(free) for c in sized]
    styles = []
    for k, c in enumerate(colours):
        repeat = colours[:k].count(c)
        styles.append(Style(c, LINESTYLES[repeat % len(LINESTYLES)], MARKERS[repeat % len(MARKERS)]))
    return styles


def legend_if_labelled(ax: Axes, labels: Sequence[str | None], **kwargs: Any) -> None:
    """A frameless legend on ``ax`` where any of the curves drawn has a label.

    Parameters
    ----------
    ax : Axes
    labels : sequence of str or None
        The curves' labels.
    **kwargs
        Passed to :meth:`matplotlib.axes.Axes.legend` (e.g. ``fontsize``).
    """
    if any(labels):
        ax.legend(frameon=False, **kwargs)
