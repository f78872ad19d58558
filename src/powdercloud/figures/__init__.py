"""Figures: the paper's of particles (:mod:`.paper`) and of measured curves (:mod:`.curves`), those of
a set of analysed runs (:mod:`powdercloud.figures.runs`), 3D clouds (:mod:`.clouds`), the falling
cloud (:mod:`.falling`) and movies (:mod:`.movie`), all drawn with the shared kit (:mod:`.kit`).

Nothing here touches pyplot's global state: figures are :class:`matplotlib.figure.Figure` objects
rendered by the Agg canvas.
"""

from __future__ import annotations

from .curves import *  # noqa: F401,F403 - the paper's figures of measured curves
from .curves import __all__ as _curves
from .falling import FallingMeans, fig_falling_cloud, fig_falling_series
from .kit import Curve, Snapshot, Style, default_behind, draw_particles, figure_formats, save_figure
from .movie import make_movie, render_movie
from .paper import *  # noqa: F401,F403 - the paper's figures of particles
from .paper import __all__ as _paper
from .runs import draw_analysis, report_runs

__all__ = [
    "Curve",
    "Snapshot",
    "Style",
    "FallingMeans",
    "save_figure",
    "figure_formats",
    "draw_particles",
    "default_behind",
    *_paper,
    *_curves,
    "render_movie",
    "make_movie",
    "fig_falling_cloud",
    "fig_falling_series",
    "draw_analysis",
    "report_runs",
]
