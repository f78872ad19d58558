"""The campaign's cases: replicas grouped by everything but their random stream, and measured under
any set of readings from their summaries.

A :class:`Case` is the summaries of one member case of the campaign (``circle-5mm``,
``triangle-5mm-integrator-euler``, ...): runs whose configurations differ only in ``setup.seed`` and
``setup.replica`` (:func:`group_cases` never pools two others).  :func:`~powdercloud.campaign.cache.measure_cases` measures every
summary once under every reading its claims need (:func:`~powdercloud.analysis.series.measure_run`:
the heads, sizes and frontal angle from the summary's kept frames, the front speed from its forefront
at every frame), from the cache where it has them (:mod:`~powdercloud.campaign.cache`) and in parallel over the cores where
it has not; :meth:`Case.measured` then gives each replica's :class:`~powdercloud.analysis.series.RunMeasures`
under one reading.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .. import facts
from ..analysis.readings import DEFAULT, Readings
from ..analysis.series import FrameSet, RunMeasurements, RunMeasures, SectionMeasures, SlopeMeasures, measure_run
from ..integrators import DEFAULT_INTEGRATOR
from .summary import RunSummary

__all__ = ["Case", "group_cases", "summary_frames", "measure_summary", "replica_key", "replica_index"]


def replica_key(summary: RunSummary) -> str:
    """Every configuration field but the random stream, as text: what replicas of one case share."""
    data = summary.manifest.config.to_dict()
    for name in ("seed", "replica"):
        data["setup"].pop(name, None)
    return json.dumps(data, sort_keys=True)


def replica_index(summary: RunSummary) -> int:
    """The summary's replica k (``<case>/r<k>``)."""
    return int(summary.key.rsplit("/r", 1)[1])


def summary_frames(summary: RunSummary) -> FrameSet:
    """A summary's kept frames, with the forefront at every frame from its observables table (the
    paper's front, the first layer's in the cross-section) and from ``flow_front_x`` (the flow's)."""
    obs = summary.observables
    times = np.asarray(obs["time_s"], dtype=np.float64)
    a_p = summary.params.a_p
    fronts = {"paper": np.asarray(obs["front_x_m"], float) / a_p, "flow": np.asarray(summary.flow_front_x, float)}
    positions = {int(k): summary.positions[i] for i, k in enumerate(summary.frames)}
    return FrameSet(times, positions, summary.radii, summary.manifest.setup.plane, fronts, (times, a_p, summary.params.v_s))


def measure_summary(summary: RunSummary, readings: Sequence[Readings] = (DEFAULT,)) -> RunMeasurements:
    """One replica measured under each of ``readings`` (:func:`~powdercloud.analysis.series.measure_run`
    of :func:`summary_frames`)."""
    return measure_run(summary_frames(summary), readings)


@dataclass
class Case:
    """The replicas of one case of the campaign.

    Attributes
    ----------
    name : str
        The member case (``circle-5mm``, ``rectangle-5mm-kernel-none``, ...).
    setup, a_p_mm, kernel, integrator
        What the case is.
    summaries : list of RunSummary
        Its replicas, by key.
    measures : list of RunMeasurements
        Each replica's measurements (:func:`~powdercloud.campaign.cache.measure_cases`), in the order of ``summaries``.
    """

    name: str
    setup: str
    a_p_mm: float
    kernel: str
    integrator: str
    summaries: list[RunSummary] = field(default_factory=list)
    measures: list[RunMeasurements] = field(default_factory=list, repr=False)

    @property
    def n(self) -> int:
        """Replicas."""
        return len(self.summaries)

    @property
    def paper(self) -> bool:
        """Whether it is one of the paper's cases: its kernel and the default integrator and options
        (and the set-up's default reading)."""
        cfg = self.summaries[0].manifest.config if self.summaries else None
        default_shape = cfg is None or (cfg.setup.reading == "half" and cfg.setup.aspect == "front")
        plain = cfg is None or not cfg.run.integrator_options
        return self.kernel == "paper" and self.integrator == DEFAULT_INTEGRATOR and default_shape and plain

    @property
    def label(self) -> str:
        return f"{self.setup}, {self.a_p_mm:g} mm" + "".join(f", {part.replace('-', ' ', 1)}" for part in self.name.split("mm-", 1)[1:])

    @property
    def replicas(self) -> list[int]:
        """Each summary's replica index."""
        return [replica_index(s) for s in self.summaries]

    def measured(self, readings: Readings = DEFAULT) -> list[RunMeasures]:
        """Each replica's measurements under ``readings``.

        Raises
        ------
        RuntimeError
            If the case has not been measured (:func:`~powdercloud.campaign.cache.measure_cases`).
        KeyError
            If it was not measured under ``readings``.
        """
        if len(self.measures) != len(self.summaries):
            raise RuntimeError(f"case {self.name} has not been measured; call measure_cases first")
        return [m.under(readings) for m in self.measures]

    def slope_measured(self, readings: Readings = DEFAULT) -> list[SlopeMeasures]:
        """:meth:`measured` of a case in the plane of the slope (with its heads).

        Raises
        ------
        ValueError
            If the case is not in the plane of the slope.
        """
        runs = self.measured(readings)
        slope = [r for r in runs if isinstance(r, SlopeMeasures)]
        if len(slope) != len(runs):
            raise ValueError(f"case {self.name} is not in the plane of the slope: it has no heads")
        return slope

    def section_measured(self, readings: Readings = DEFAULT) -> list[SectionMeasures]:
        """:meth:`measured` of a case in the cross-section (with its frontal angle and thickness).

        Raises
        ------
        ValueError
            If the case is not in the cross-section.
        """
        runs = self.measured(readings)
        section = [r for r in runs if isinstance(r, SectionMeasures)]
        if len(section) != len(runs):
            raise ValueError(f"case {self.name} is not in the cross-section: it has no frontal angle")
        return section

    def subset(self, keep: Callable[[int], bool]) -> Case:
        """The replicas whose index passes ``keep`` (the discovery or the confirmation set), measured as here."""
        rows = [k for k, r in enumerate(self.replicas) if keep(r)]
        return replace(self, summaries=[self.summaries[k] for k in rows], measures=[self.measures[k] for k in rows] if self.measures else [])


def group_cases(summaries: Sequence[RunSummary]) -> dict[str, Case]:
    """The cases of ``summaries``: one per configuration but for seed and replica, named by the member
    case, the paper's cases first (in the paper's order of set-ups, then by a_p).

    Raises
    ------
    ValueError
        If two summaries of one member case differ in more than their seed (they would be pooled).
    """
    cases: dict[str, Case] = {}
    keys: dict[str, str] = {}
    for s in summaries:
        cfg = s.manifest.config
        key = replica_key(s)
        if s.case in keys and keys[s.case] != key:
            raise ValueError(f"the summaries of case {s.case} differ in more than their seed (e.g. {s.key}); summarise them apart")
        keys[s.case] = key
        cases.setdefault(s.case, Case(s.case, cfg.setup.name, float(cfg.physics.a_p_mm), cfg.run.kernel, cfg.run.integrator)).summaries.append(s)
    for case in cases.values():
        case.summaries.sort(key=lambda s: s.key)
    order = lambda c: (not c.paper, c.kernel, c.integrator, facts.setup_order(c.setup), c.a_p_mm, c.name)  # noqa: E731
    return {c.name: c for c in sorted(cases.values(), key=order)}
