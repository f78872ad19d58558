"""The analysis of runs as records: one run (:class:`RunAnalysis`), a group of replicas
(:class:`GroupAnalysis`, bands over replicas at matching times), and ``analysis.json``
(:class:`AnalysisFile`, its one writer :meth:`AnalysisFile.write` and one reader :func:`read_analysis`,
which converts the format before records, ``powdercloud-analysis/1``, in :func:`_legacy_run` and
:func:`_legacy_group`).

Lengths in a_p, times in s, speeds over v_s, angles in degrees, as the paper's figures; ``a_p`` [m]
and ``v_s`` [m/s] say the units.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from .falling import FallingEvents, FallingSeries
from .readings import DEFAULT
from .record import Record, json_ready
from .replicas import Band, ensemble_band, mean_std, pooled
from .series import RunMeasures, SectionMeasures, SlopeMeasures
from .stats import GaussianFit, LinearFit, gaussian_fit, linear_fit

__all__ = [
    "ANALYSIS_FORMAT",
    "RunAnalysis",
    "HeadBands",
    "FinalHeadStats",
    "SectionBands",
    "FallingBands",
    "GroupAnalysis",
    "WidthFit",
    "AnalysisFile",
    "group_analysis",
    "width_vs_radius",
    "read_analysis",
    "run_analysis",
]

ANALYSIS_FORMAT = "powdercloud-analysis/2"
"""The format written; ``powdercloud-analysis/1`` (the layout before records) is read too."""


@dataclass(frozen=True)
class RunAnalysis(Record):
    """One run analysed: what it is and what was measured.

    Attributes
    ----------
    setup, plane, kernel : str
    a_p : float
        The mean radius [m] (the unit of lengths).
    n : int
        Particles.
    t_end : float
        Its last frame's time [s].
    v_s : float
        The single-particle speed (Eq. 5) [m/s] (the unit of speeds).
    readings : dict
        The readings it was measured under (:class:`~.readings.Readings` as a dict).
    source : str or None
        Its run folder (or another label).
    measures : RunMeasures
        A :class:`~.series.SlopeMeasures` in the plane of the slope, a :class:`~.series.SectionMeasures`
        in the cross-section.
    falling : FallingSeries or None
        A falling cloud's series and events (plane ``free``).
    """

    setup: str
    plane: str
    a_p: float
    kernel: str
    n: int
    t_end: float
    v_s: float
    readings: dict
    source: str | None
    measures: RunMeasures
    falling: FallingSeries | None = None

    @property
    def slope(self) -> SlopeMeasures:
        """:attr:`measures` of a run in the plane of the slope (a ValueError elsewhere)."""
        if not isinstance(self.measures, SlopeMeasures):
            raise ValueError(f"run {self.source} is in plane {self.plane}, not in the plane of the slope: it has no heads")
        return self.measures

    @property
    def section(self) -> SectionMeasures:
        """:attr:`measures` of a run in the cross-section (a ValueError elsewhere)."""
        if not isinstance(self.measures, SectionMeasures):
            raise ValueError(f"run {self.source} is in plane {self.plane}, not in the cross-section: it has no frontal angle")
        return self.measures

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunAnalysis:
        m = data["measures"]
        kind = SlopeMeasures if "heads" in m else SectionMeasures if "angle" in m else RunMeasures
        return cls(
            **{
                **{k: data[k] for k in ("setup", "plane", "kernel", "n", "readings", "source")},
                **{k: float(data[k]) for k in ("a_p", "t_end", "v_s")},
                "measures": kind.from_dict(m),
                "falling": FallingSeries.from_dict(data["falling"]) if data.get("falling") is not None else None,
            }
        )


@dataclass(frozen=True)
class HeadBands(Record):
    """The heads across replicas at the sample times (Fig. 9a), and the late w_h/l_h."""

    count: Band
    n_head_particles: Band
    w_h: Band
    l_h: Band
    aspect: Band
    v_f_over_v_s: Band
    aspect_late_mean: float


@dataclass(frozen=True)
class FinalHeadStats(Record):
    """The heads at t_end pooled over replicas (Fig. 9b).

    Attributes
    ----------
    count_mean, count_std : float
        The head count over replicas.
    counts : ndarray
        Each replica's count.
    w_h_all, l_h_all : ndarray
        Every head's width and layer thickness [a_p].
    w_h_fit : GaussianFit
        The Gaussian fitted to the widths (their mean and standard deviation).
    """

    count_mean: float
    count_std: float
    counts: NDArray[np.float64]
    w_h_all: NDArray[np.float64]
    l_h_all: NDArray[np.float64]
    w_h_fit: GaussianFit


@dataclass(frozen=True)
class SectionBands(Record):
    """The frontal angle (Fig. 10c), its chain's length and the thickness across replicas."""

    phi_f: Band
    chain_length: Band
    head: Band
    tail: Band
    ratio: Band


@dataclass(frozen=True)
class FallingBands(Record):
    """A falling cloud's series across replicas, and each replica's events."""

    fall: Band
    speed: Band
    leaked: Band
    clouds: Band
    aspect: Band
    axis_fraction: Band
    events: tuple[FallingEvents, ...]

    SERIES: ClassVar[tuple[str, ...]] = ("fall", "speed", "leaked", "clouds", "aspect", "axis_fraction")
    """The series banded."""


@dataclass(frozen=True)
class GroupAnalysis(Record):
    """The replicas of one (set-up, a_p, ... ): what they are and their statistics.

    Attributes
    ----------
    setup, plane, kernel : str
    a_p, a_p_mm : float
        [m], [mm]
    n, n_replicas : int
    t_end, v_s : float
        [s], [m/s]
    runs : tuple of str
        The replicas' sources.
    parameters : dict
        The parameters in which the groups of an analysis differ (a sweep's point).
    v_f_over_v_s : Band
        The front speed at every frame.
    heads, final_heads, section, falling
        What the plane has (None otherwise).
    """

    setup: str
    plane: str
    kernel: str
    a_p: float
    a_p_mm: float
    n: int
    n_replicas: int
    t_end: float
    v_s: float
    runs: tuple[str | None, ...]
    parameters: dict
    v_f_over_v_s: Band
    heads: HeadBands | None = None
    final_heads: FinalHeadStats | None = None
    section: SectionBands | None = None
    falling: FallingBands | None = None

    def need(self, name: str) -> Any:
        """The statistics ``name`` (``heads``, ``final_heads``, ``section``, ``falling``), or a ValueError naming the plane."""
        value = getattr(self, name)
        if value is None:
            raise ValueError(f"the {self.setup} group (plane {self.plane}) has no {name.replace('_', ' ')}")
        return value


@dataclass(frozen=True)
class WidthFit(Record):
    """Mean head width against a_p over the groups of a set-up, with a line (Fig. 9c)."""

    setup: str
    a_p_mm: NDArray[np.float64]
    w_h_mean_mm: NDArray[np.float64]
    w_h_std_mm: NDArray[np.float64]
    fit: LinearFit


def _band(times: Sequence[NDArray], values: Sequence[NDArray]) -> Band:
    return ensemble_band(list(times), list(values))


def group_analysis(runs: Sequence[RunAnalysis], kernel: str, parameters: Mapping[str, Any]) -> GroupAnalysis:
    """The statistics of replicas of one group: bands of every measure at matching times, the pooled
    final heads and their Gaussian fit."""
    first = runs[0]
    fronts = [r.measures.front for r in runs]
    heads = final = section = falling = None
    if all(isinstance(r.measures, SlopeMeasures) for r in runs):
        slope = [r.slope for r in runs]
        st = [m.sample_times for m in slope]
        v_at = [m.front.v_f_over_v_s[m.sample_frames] for m in slope]
        bands = {k: _band(st, [getattr(m.heads, k).astype(float) for m in slope]) for k in ("count", "n_head_particles", "w_h", "l_h", "aspect")}
        late = np.asarray(bands["aspect"].mean, float)[len(bands["aspect"].mean) // 4 :]
        heads = HeadBands(**bands, v_f_over_v_s=_band(st, v_at), aspect_late_mean=float(np.nanmean(late)) if np.isfinite(late).any() else math.nan)
        counts = np.array([m.final_heads.count for m in slope], float)
        m_, s_, _ = mean_std(counts[:, None])
        widths = pooled([m.final_heads.w_h for m in slope])
        final = FinalHeadStats(float(m_[0]), float(s_[0]), counts, widths, pooled([m.final_heads.l_h for m in slope]), gaussian_fit(widths))
    if all(isinstance(r.measures, SectionMeasures) for r in runs):
        sec = [r.section for r in runs]
        at = [m.angle.times for m in sec]
        st = [m.sample_times for m in sec]
        section = SectionBands(
            _band(at, [m.angle.phi_f for m in sec]),
            _band(at, [m.angle.chain_length.astype(float) for m in sec]),
            *(_band(st, [getattr(m.thickness, k) for m in sec]) for k in ("head", "tail", "ratio")),
        )
    if all(r.falling is not None for r in runs):
        fs = [r.falling for r in runs if r.falling is not None]
        series = {k: _band([f.times for f in fs], [getattr(f, k) for f in fs]) for k in FallingBands.SERIES}
        falling = FallingBands(**series, events=tuple(f.events for f in fs))
    return GroupAnalysis(
        first.setup,
        first.plane,
        kernel,
        first.a_p,
        first.a_p * 1e3,
        first.n,
        len(runs),
        first.t_end,
        first.v_s,
        tuple(r.source for r in runs),
        dict(parameters),
        _band([f.times for f in fronts], [f.v_f_over_v_s for f in fronts]),
        heads,
        final,
        section,
        falling,
    )


def width_vs_radius(groups: Sequence[GroupAnalysis], setup: str) -> WidthFit | None:
    """Mean head width [mm] against a_p [mm] over the groups of ``setup``, with a linear fit (Fig. 9c)."""
    rows = [(g, g.final_heads) for g in groups if g.setup == setup and g.final_heads is not None]
    if not rows:
        return None
    a_mm = np.array([g.a_p_mm for g, _ in rows])
    w_mm = np.array([f.w_h_fit.mean * g.a_p_mm for g, f in rows])
    s_mm = np.array([f.w_h_fit.std * g.a_p_mm for g, f in rows])
    return WidthFit(setup, a_mm, w_mm, s_mm, linear_fit(a_mm, w_mm))


@dataclass(frozen=True)
class AnalysisFile(Record):
    """``analysis.json``: the groups, the per-run analyses, the table of a sweep and the figures drawn.

    Attributes
    ----------
    groups : tuple of GroupAnalysis
    differing_parameters : tuple of str
        The parameters in which the groups differ.
    w_h_vs_a_p : dict
        Set-up to :class:`WidthFit` (of the paper's kernel's groups).
    paper_reference : dict
        The paper's reported numbers (:data:`powdercloud.facts.REPORTED`).
    per_run : tuple of RunAnalysis
    table : tuple of dict
        The sweep table's rows (:func:`~powdercloud.analysis.sweep.sweep_rows`).
    figures : tuple of str
        The files drawn.
    """

    groups: tuple[GroupAnalysis, ...]
    differing_parameters: tuple[str, ...]
    w_h_vs_a_p: dict[str, WidthFit]
    paper_reference: dict
    per_run: tuple[RunAnalysis, ...]
    table: tuple[dict, ...] = ()
    figures: tuple[str, ...] = ()

    FORMAT: ClassVar[str] = ANALYSIS_FORMAT

    def to_dict(self) -> dict[str, Any]:
        return {"format": self.FORMAT, **super().to_dict(), "w_h_vs_a_p": {k: v.to_dict() for k, v in self.w_h_vs_a_p.items()}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> AnalysisFile:
        if data.get("format") == "powdercloud-analysis/1":
            v_s = {r.get("source"): r["v_s"] for r in data["per_run"]}
            data = {
                **data,
                "groups": [_legacy_group(g, v_s) for g in data["groups"]],
                "per_run": [_legacy_run(r) for r in data["per_run"]],
                "w_h_vs_a_p": {k: {**w, "fit": w["linear_fit_mm"]} for k, w in data.get("w_h_vs_a_p", {}).items()},
            }
        elif data.get("format") != ANALYSIS_FORMAT:
            raise ValueError(f"an analysis of format {data.get('format')!r}, not {ANALYSIS_FORMAT!r}: analyse the runs again (powdercloud analyze)")
        return cls(
            tuple(GroupAnalysis.from_dict(g) for g in data["groups"]),
            tuple(data["differing_parameters"]),
            {k: WidthFit.from_dict(v) for k, v in data["w_h_vs_a_p"].items()},
            dict(data["paper_reference"]),
            tuple(RunAnalysis.from_dict(r) for r in data["per_run"]),
            tuple(data.get("table", ())),
            tuple(data.get("figures", ())),
        )

    def write(self, out_dir: str | os.PathLike) -> Path:
        """Write ``analysis.json`` into ``out_dir`` (NaN as null); return its path."""
        path = Path(out_dir) / "analysis.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(json_ready(self.to_dict()), indent=1, allow_nan=False) + "\n")
        return path


def run_analysis(data: Mapping[str, Any]) -> RunAnalysis:
    """A run's analysis from its JSON form, of this format or the one before (a summary's meta)."""
    return RunAnalysis.from_dict(data if "measures" in data else _legacy_run(data))


def read_analysis(path: str | os.PathLike) -> AnalysisFile:
    """Read an ``analysis.json`` (a file or the folder that holds it), of this format or the one before.

    Raises
    ------
    ValueError
        For a file of another format, or not JSON.
    """
    p = Path(path)
    p = p / "analysis.json" if p.is_dir() else p
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p} is not an analysis (not JSON: {exc})") from None
    return AnalysisFile.from_dict(data)


# ----------------------------------------------------------------------------- the format before records (powdercloud-analysis/1)


def _legacy_run(r: Mapping[str, Any]) -> dict[str, Any]:
    """A run of format 1 (the dict of ``analyze_trajectory``) as the dict of a :class:`RunAnalysis`."""
    f = r["front"]
    samples = r.get("samples", {"times": [], "frames": []})
    readings = {**asdict(DEFAULT), **(r.get("readings") or {})}  # the readings of then kept their names; the later ones were fixed at their defaults
    m: dict[str, Any] = {
        "readings": readings,
        "sample_times": samples["times"],
        "sample_frames": samples["frames"],
        "front": {"times": f["times"], "x_front": f["x_front"], "v_f_over_v_s": f["v_f_over_v_s"], "half_window": f.get("half_window", 1)},
    }
    if "heads" in r:
        h, fin = r["heads"], r["final_heads"]
        m["heads"] = {k: h[k] for k in ("count", "n_head_particles", "w_h", "l_h", "aspect")}
        m["final_heads"] = {k: fin[k] for k in ("count", "w_h", "l_h", "n_particles")}
    if "angle" in r:
        m["angle"] = dict(r["angle"])
        m["early_angle"] = {"times": [], "phi_f": [], "chain_length": []}
        m["thickness"] = dict(r["thickness"])
    falling = r.get("falling")
    return {
        **{k: r[k] for k in ("setup", "plane", "a_p", "kernel", "n", "t_end", "v_s")},
        "readings": readings,
        "source": r.get("source"),
        "measures": m,
        "falling": falling,
    }


def _legacy_group(g: Mapping[str, Any], v_s: Mapping[str | None, float]) -> dict[str, Any]:
    """A group of format 1 as the dict of a :class:`GroupAnalysis` (``v_s``: the runs' v_s by source, which format 1 kept per run only)."""
    out: dict[str, Any] = {k: g[k] for k in ("setup", "plane", "a_p", "a_p_mm", "n", "n_replicas", "t_end", "runs")}
    speed = v_s.get(g["runs"][0], math.nan) if g["runs"] else math.nan
    out.update(kernel=g.get("kernel", "paper"), parameters=g.get("parameters", {}), v_s=speed, v_f_over_v_s=g["v_f_over_v_s"])
    out.update(heads=None, final_heads=None, section=None, falling=None)
    if "heads" in g:
        out["heads"] = {
            **{k: g["heads"][k] for k in ("count", "n_head_particles", "w_h", "l_h", "aspect", "v_f_over_v_s")},
            "aspect_late_mean": g["heads"].get("aspect_late_mean", math.nan),
        }
        f = g["final_heads"]
        out["final_heads"] = {
            "count_mean": f["count_mean"],
            "count_std": f["count_std"],
            "counts": f["counts"],
            "w_h_all": f["w_h_all"],
            "l_h_all": f["l_h_all"],
            "w_h_fit": f["w_h_gaussian_fit"],
        }
    if "phi_f" in g:
        out["section"] = {"phi_f": g["phi_f"], "chain_length": g["chain_length"], **{k: g["thickness"][k] for k in ("head", "tail", "ratio")}}
    if "falling" in g:
        out["falling"] = {**{k: g["falling"][k] for k in FallingBands.SERIES}, "events": g["falling"]["events"]}
    return out
