"""Measurements on trajectories (paper §3–4): the front, heads, the frontal angle, statistics across
replicas, and the analysis of runs.

On a run, in SI: :func:`front_of`, :func:`heads_of`, :func:`frontal_angle_of` and
:func:`thickness_of` (:mod:`.trajectory`) take a run and return positions and sizes in m, times in
s and speeds in m/s, each result with ``reduced()`` for the flow's units (a_p, v_s, a_p / v_s).
Pure functions on arrays in units of the mean radius a_p live in :mod:`.front`, :mod:`.heads`,
:mod:`.angle` and :mod:`.replicas` (and, for the falling cloud in unbounded fluid, :mod:`.falling`); :mod:`.runs` applies them to runs (:class:`~.runs.RunsAnalysis`,
which writes analysis.json; :mod:`powdercloud.figures.runs` draws it).  The rules the paper leaves
open are listed in docs/model.md.
"""

from .angle import FrontalAngle, Thickness, frontal_angle, surface_chain, thickness_ratio
from .front import forefront_index, front_position, front_positions, front_speed, normalized_front_speed, relative_velocities
from .heads import HeadDetection, HeadShape, density_indices, find_heads, head_shape, measure_heads
from .replicas import Band, ensemble_band, mean_std, sample_times
from .results import AnalysisFile, GroupAnalysis, RunAnalysis, read_analysis
from .runs import RunsAnalysis, analyze_runs, analyze_trajectory
from .trajectory import front_of, frontal_angle_of, heads_of, thickness_of

__all__ = [
    "AnalysisFile",
    "Band",
    "GroupAnalysis",
    "RunAnalysis",
    "analyze_trajectory",
    "read_analysis",
    "FrontalAngle",
    "HeadDetection",
    "HeadShape",
    "RunsAnalysis",
    "Thickness",
    "analyze_runs",
    "density_indices",
    "ensemble_band",
    "find_heads",
    "front_of",
    "forefront_index",
    "front_position",
    "front_positions",
    "front_speed",
    "frontal_angle",
    "frontal_angle_of",
    "head_shape",
    "heads_of",
    "mean_std",
    "measure_heads",
    "normalized_front_speed",
    "relative_velocities",
    "sample_times",
    "surface_chain",
    "thickness_of",
    "thickness_ratio",
]
