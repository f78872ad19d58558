"""The paper's measurements of one run as records, under many readings at once.

A run is measured at its frames: the front at every frame, the heads (plane of the slope) and the
frontal angle and thickness (cross-section) at the paper's 20 sample times (§4.2), the angle also at
t = 0 (§4.3) and at the frames up to the first sample (:data:`EARLY_FRACTION`, the early course).
Each measurement depends on some of the :class:`~.readings.Readings` only (the front speed on
:data:`~.readings.SPEED_OPTIONS`, the heads found on :data:`~.readings.HEAD_OPTIONS` and their sizes
also on ``sizes``, the angle on ``chain``), so :func:`measure_run` computes it once per distinct value
of those options and shares every step the options do not change (:func:`~.heads.find_heads_grid`):
the whole grid of readings costs little more than one.

The records are frozen; lengths in a_p, times in s, speeds over v_s, angles in degrees.
:class:`RunMeasures` is one run under one reading; :class:`RunMeasurements` holds a run under a set
of readings and answers :meth:`RunMeasurements.under`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from .. import facts
from . import angle as angle_mod
from . import front, heads, replicas
from .readings import DEFAULT, HEAD_OPTIONS, SPEED_OPTIONS, Readings, speed_half_window
from .record import Record

__all__ = [
    "EARLY_FRACTION",
    "FrontSeries",
    "HeadSeries",
    "FinalHeads",
    "AngleSeries",
    "ThicknessSeries",
    "RunMeasures",
    "SlopeMeasures",
    "SectionMeasures",
    "RunMeasurements",
    "FrameSet",
    "measure_run",
    "head_settings",
    "head_size",
    "front_series",
]

EARLY_FRACTION = 0.05
"""The early course of the frontal angle: the frames in (0, EARLY_FRACTION t_end] (up to the first sample)."""

HEAD_KEYS = (*HEAD_OPTIONS, "sizes")
"""The options of the heads' series: which heads (:data:`~.readings.HEAD_OPTIONS`) and their sizes."""


def _array(values: Any, dtype: Any = np.float64) -> NDArray:
    return np.asarray(values, dtype=dtype)


@dataclass(frozen=True)
class FrontSeries(Record):
    """The front at every frame.

    Attributes
    ----------
    times : ndarray, shape (F,)
        [s]
    x_front : ndarray, shape (F,)
        x of the forefront [a_p] (the readings' ``front``).
    v_f_over_v_s : ndarray, shape (F,)
        v_f / v_s by the centred difference of the readings' ``speed_window``.
    half_window : int
        The difference's half-width [frames].
    """

    times: NDArray[np.float64]
    x_front: NDArray[np.float64]
    v_f_over_v_s: NDArray[np.float64]
    half_window: int


@dataclass(frozen=True)
class HeadSeries(Record):
    """The heads at the sample times (plane of the slope, Fig. 9a).

    Attributes
    ----------
    count : ndarray of int, shape (S,)
        Heads found.
    n_head_particles : ndarray of int, shape (S,)
        Particles in all heads.
    w_h, l_h, aspect : ndarray, shape (S,)
        Width, layer thickness [a_p] and w_h / l_h of the largest head (NaN with no head).
    """

    count: NDArray[np.int64]
    n_head_particles: NDArray[np.int64]
    w_h: NDArray[np.float64]
    l_h: NDArray[np.float64]
    aspect: NDArray[np.float64]

    INTS: ClassVar[tuple[str, ...]] = ("count", "n_head_particles")


@dataclass(frozen=True)
class FinalHeads(Record):
    """Every head of the last frame (§4.2: "at the end of the simulations"; Fig. 9b).

    Attributes
    ----------
    count : int
    w_h, l_h : ndarray, shape (H,)
        [a_p], heads in order of mean y.
    n_particles : ndarray of int, shape (H,)
    """

    count: int
    w_h: NDArray[np.float64]
    l_h: NDArray[np.float64]
    n_particles: NDArray[np.int64]

    INTS: ClassVar[tuple[str, ...]] = ("n_particles",)


@dataclass(frozen=True)
class AngleSeries(Record):
    """The frontal angle φ_f (Fig. 10) at some frames.

    Attributes
    ----------
    times : ndarray, shape (K,)
        [s]
    phi_f : ndarray, shape (K,)
        [deg]; NaN where the chain has one particle.
    chain_length : ndarray of int, shape (K,)
        Particles in the surface chain.
    """

    times: NDArray[np.float64]
    phi_f: NDArray[np.float64]
    chain_length: NDArray[np.int64]

    INTS: ClassVar[tuple[str, ...]] = ("chain_length",)


@dataclass(frozen=True)
class ThicknessSeries(Record):
    """Head and tail thickness at the sample times (§3.3) [a_p], and their ratio."""

    head: NDArray[np.float64]
    tail: NDArray[np.float64]
    ratio: NDArray[np.float64]


@dataclass(frozen=True)
class RunMeasures(Record):
    """One run measured under one reading: what every plane has.

    Attributes
    ----------
    readings : Readings
    front : FrontSeries
    sample_times : ndarray, shape (S,)
        The sample times k t_end / S, k = 1..S [s].
    sample_frames : ndarray of int, shape (S,)
        The frames nearest to them.
    """

    readings: Readings
    front: FrontSeries
    sample_times: NDArray[np.float64]
    sample_frames: NDArray[np.int64]

    INTS: ClassVar[tuple[str, ...]] = ("sample_frames",)


@dataclass(frozen=True)
class SlopeMeasures(RunMeasures):
    """A run in the plane of the slope under one reading: also its heads.

    Attributes
    ----------
    heads : HeadSeries
        At the sample times.
    final_heads : FinalHeads
        At the last frame.
    """

    heads: HeadSeries
    final_heads: FinalHeads


@dataclass(frozen=True)
class SectionMeasures(RunMeasures):
    """A run in the cross-section under one reading: also its frontal angle and thickness.

    Attributes
    ----------
    angle : AngleSeries
        At t = 0 and the sample times.
    early_angle : AngleSeries
        At the frames in (0, EARLY_FRACTION t_end] the run keeps.
    thickness : ThicknessSeries
        At the sample times.
    """

    angle: AngleSeries
    early_angle: AngleSeries
    thickness: ThicknessSeries


@dataclass(frozen=True)
class RunMeasurements:
    """One run measured under a set of readings, each measurement stored once per value of the
    options it depends on.

    Attributes
    ----------
    fronts : dict
        :meth:`Readings.only` of :data:`~.readings.SPEED_OPTIONS` to FrontSeries.
    sample_times, sample_frames : ndarray
    heads : dict
        ``only(HEAD_KEYS)`` to (HeadSeries, FinalHeads); empty outside the plane of the slope.
    angles : dict
        ``only(("chain",))`` to (AngleSeries at 0 and the samples, AngleSeries of the early frames);
        empty outside the cross-section.
    thickness : ThicknessSeries or None
    """

    fronts: dict
    sample_times: NDArray[np.float64]
    sample_frames: NDArray[np.int64]
    heads: dict = field(default_factory=dict)
    angles: dict = field(default_factory=dict)
    thickness: ThicknessSeries | None = None

    def under(self, readings: Readings = DEFAULT) -> RunMeasures:
        """The run under ``readings``: a :class:`SlopeMeasures` in the plane of the slope, a
        :class:`SectionMeasures` in the cross-section, else a :class:`RunMeasures`.

        Raises
        ------
        KeyError
            If it was not measured under them (name the readings to :func:`measure_run`).
        """

        def pick(store: dict, options: Sequence[str]) -> Any:
            key = readings.only(options)
            if key not in store:
                raise KeyError(f"the run was not measured under {key.label}; pass those readings to measure_run")
            return store[key]

        front_ = pick(self.fronts, SPEED_OPTIONS)
        if self.heads:
            heads_, final = pick(self.heads, HEAD_KEYS)
            return SlopeMeasures(readings, front_, self.sample_times, self.sample_frames, heads_, final)
        if self.angles and self.thickness is not None:
            angle, early = pick(self.angles, ("chain",))
            return SectionMeasures(readings, front_, self.sample_times, self.sample_frames, angle, early, self.thickness)
        return RunMeasures(readings, front_, self.sample_times, self.sample_frames)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (the measurement cache): every record under its readings' changed options."""
        label = lambda r: r.changed()  # noqa: E731
        return {
            "fronts": [[label(r), f.to_dict()] for r, f in self.fronts.items()],
            "sample_times": self.sample_times.tolist(),
            "sample_frames": self.sample_frames.tolist(),
            "heads": [[label(r), h.to_dict(), f.to_dict()] for r, (h, f) in self.heads.items()],
            "angles": [[label(r), a.to_dict(), e.to_dict()] for r, (a, e) in self.angles.items()],
            "thickness": self.thickness.to_dict() if self.thickness is not None else None,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunMeasurements:
        """The inverse of :meth:`to_dict`."""
        r = lambda changed: Readings.from_mapping(changed)  # noqa: E731
        return cls(
            fronts={r(k): FrontSeries.from_dict(v) for k, v in data["fronts"]},
            sample_times=_array(data["sample_times"]),
            sample_frames=_array(data["sample_frames"], np.int64),
            heads={r(k): (HeadSeries.from_dict(h), FinalHeads.from_dict(f)) for k, h, f in data["heads"]},
            angles={r(k): (AngleSeries.from_dict(a), AngleSeries.from_dict(e)) for k, a, e in data["angles"]},
            thickness=ThicknessSeries.from_dict(data["thickness"]) if data["thickness"] is not None else None,
        )


@dataclass(frozen=True)
class FrameSet:
    """What :func:`measure_run` measures: some frames of a run and its front at every frame.

    Attributes
    ----------
    times : ndarray, shape (F,)
        Every frame's time [s].
    positions : dict
        Frame index to positions [a_p] of the frames kept (at least 0, the samples and the last).
    radii : ndarray, shape (N,)
        [a_p]
    plane : str
    fronts : dict
        The front reading (``"paper"``, ``"flow"``) to x of that forefront at every frame [a_p].
    speed_units : tuple of (ndarray, float, float)
        ``(t, scale, v_s)``: the front speed is the centred difference of ``x * scale`` over ``t``
        (every frame's time), over ``v_s`` in those units (a run's engine units: reduced times, 1 and
        v_s in k_n / mu; a summary's: s, a_p in m and v_s in m/s).
    """

    times: NDArray[np.float64]
    positions: Mapping[int, NDArray[np.float64]]
    radii: NDArray[np.float64]
    plane: str
    fronts: Mapping[str, NDArray[np.float64]]
    speed_units: tuple[NDArray[np.float64], float, float]


def front_series(times: NDArray, x_front: NDArray, v_s: float, readings: Readings = DEFAULT, samples: int = facts.SAMPLES) -> NDArray:
    """v_f / v_s at every frame from the forefront's x at every frame (``x_front`` and ``v_s`` in the
    same length unit per time unit as ``times``), by the centred difference the readings' window gives."""
    if len(times) < 2:
        return np.full(len(times), np.nan)
    return front.normalized_front_speed(times, x_front, v_s, speed_half_window(len(times), readings, samples))


def head_settings(readings: Readings) -> heads.HeadSettings:
    """The settings of :func:`~.heads.find_heads` that ``readings`` give."""
    return heads.HeadSettings(
        include_self=readings.self_count == "included",
        aggregation=readings.aggregation,
        merge_distance=readings.merge_distance,
        min_size=readings.min_head,
        front_share=heads.FRONT_SHARE if readings.front_test == "on" else 0.0,
    )


def head_size(shape: heads.HeadShape, radii: NDArray, readings: Readings = DEFAULT) -> tuple[float, float]:
    """(w_h, l_h) of a head [a_p] between its target particles' centres or, with ``readings.sizes =
    "edges"``, to their edges (``radii`` [a_p])."""
    if readings.sizes == "centres":
        return shape.w_h, shape.l_h
    t = shape.targets
    return shape.w_h + radii[t.left] + radii[t.right], shape.l_h + radii[t.outer] + radii[t.inner]


def _largest_shape(pos: NDArray[np.float64], det: heads.HeadDetection, known: dict[bytes, heads.HeadShape]) -> heads.HeadShape | None:
    """The shape of the head of most particles (the first such in the heads' order), or None: sized
    alone, which gives the same numbers as sizing every head (each head's targets are its own), and
    once per set of particles (``known``: the shapes of this frame's heads by their members)."""
    if det.n_heads == 0:
        return None
    members = np.flatnonzero(det.labels == int(np.argmax(np.bincount(det.labels[det.labels >= 0], minlength=det.n_heads))))
    key = members.tobytes()
    if key not in known:
        known[key] = heads.head_shape(pos, members)
    return known[key]


def _head_measures(frames: FrameSet, sample_frames: NDArray[np.int64], keys: Sequence[Readings]) -> dict:
    """(HeadSeries, FinalHeads) per ``only(HEAD_KEYS)`` key: the heads found once per head setting
    and frame; at the sample frames only the largest head sized, at the last frame every head, once
    per distinct set of heads."""
    radii = frames.radii
    keys = list(dict.fromkeys(keys))
    detections = list(dict.fromkeys(k.only(HEAD_OPTIONS) for k in keys))
    settings = [head_settings(r) for r in detections]
    last = max(frames.positions)
    found = {}  # (frame, detection) -> (HeadDetection, the largest head's shape)
    for k in dict.fromkeys([*sample_frames.tolist(), last]):
        pos = frames.positions[k]
        known: dict[bytes, heads.HeadShape] = {}
        for r, det in zip(detections, heads.find_heads_grid(pos, settings)):
            found[k, r] = (det, _largest_shape(pos, det, known))
    every: dict[bytes, list[heads.HeadShape]] = {}  # the last frame's labels -> its heads' shapes
    out = {}
    for key in keys:
        r = key.only(HEAD_OPTIONS)
        rows: dict[str, list] = {"count": [], "n_head_particles": [], "w_h": [], "l_h": [], "aspect": []}
        for k in sample_frames.tolist():
            det, main = found[k, r]
            w, l_ = head_size(main, radii, key) if main else (np.nan, np.nan)
            for name, value in zip(rows, (det.n_heads, det.n_head_particles, w, l_, w / l_ if l_ > 0 else np.nan)):
                rows[name].append(value)
        det = found[last, r][0]
        label_key = det.labels.tobytes()
        if label_key not in every:
            every[label_key] = heads.measure_heads(frames.positions[last], det)
        sized = [head_size(s, radii, key) for s in every[label_key]]
        final = FinalHeads(
            det.n_heads, _array([w for w, _ in sized]), _array([l_ for _, l_ in sized]), _array([s.n_particles for s in every[label_key]], np.int64)
        )
        out[key] = (HeadSeries(**{k: _array(v, np.int64 if k in HeadSeries.INTS else np.float64) for k, v in rows.items()}), final)
    return out


def _angle_series(frames: FrameSet, which: NDArray[np.int64], chain: str) -> AngleSeries:
    found = [angle_mod.frontal_angle(frames.positions[k], pick=chain) for k in which.tolist()]
    return AngleSeries(frames.times[which], _array([a.phi_f for a in found]), _array([len(a.chain) for a in found], np.int64))


def measure_run(frames: FrameSet, readings: Sequence[Readings] = (DEFAULT,), samples: int = facts.SAMPLES) -> RunMeasurements:
    """Every measurement of the paper on one run under each of ``readings`` (module docstring).

    Parameters
    ----------
    frames : FrameSet
        The run's frames; those nearest to the sample times must be among them.
    readings : sequence of Readings
    samples : int
        Sample times (the paper's 20).

    Raises
    ------
    ValueError
        If a sample frame is not among the frames given.
    """
    times = np.asarray(frames.times, dtype=np.float64)
    t_end = float(times[-1])
    t, scale, v_s = frames.speed_units
    fronts = {}
    for r in dict.fromkeys(x.only(SPEED_OPTIONS) for x in readings):
        x = np.asarray(frames.fronts[r.front], dtype=np.float64)
        fronts[r] = FrontSeries(times, x, front_series(t, x * scale, v_s, r, samples), speed_half_window(len(times), r, samples))
    if t_end <= 0:
        return RunMeasurements(fronts, _array([]), _array([], np.int64))
    sample_times = replicas.sample_times(t_end, samples)
    sample_frames = replicas.nearest_frames(times, sample_times)
    missing = sorted(set(sample_frames.tolist()) - set(frames.positions))
    if missing:
        raise ValueError(f"the frames given lack sample frames {missing[:5]}; the heads and angles are measured there")
    if frames.plane == "xy":
        return RunMeasurements(
            fronts, sample_times, sample_frames, heads=_head_measures(frames, sample_frames, [r.only(HEAD_KEYS) for r in readings])
        )
    if frames.plane != "xz":
        return RunMeasurements(fronts, sample_times, sample_frames)
    kept = np.array(sorted(frames.positions), dtype=np.int64)
    at = np.concatenate([[0], sample_frames])
    early = kept[(times[kept] > 0) & (times[kept] <= EARLY_FRACTION * t_end * (1 + 1e-9))]
    angles = {
        Readings(chain=chain): (_angle_series(frames, at, chain), _angle_series(frames, early, chain))
        for chain in dict.fromkeys(r.chain for r in readings)
    }
    th = [angle_mod.thickness_ratio(frames.positions[k], frames.radii) for k in sample_frames.tolist()]
    thickness = ThicknessSeries(_array([x.head for x in th]), _array([x.tail for x in th]), _array([x.ratio for x in th]))
    return RunMeasurements(fronts, sample_times, sample_frames, angles=angles, thickness=thickness)
