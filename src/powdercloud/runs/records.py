"""The records of a run's manifest (:mod:`.manifest`): frozen, validated, strict about types.

==========================  =================================================================
:class:`SetupRecord`        the initial state: set-up, plane, N, seed, replica, shape, fingerprint
:class:`ResolvedRecord`     every resolved parameter, SI and dimensionless (γ, v_s, units, steps)
:class:`ForceRecord`        an external force: its import path, parameters and code's fingerprint
:class:`Status`             ``running`` → ``finished`` | ``interrupted`` | ``failed``, with progress
:class:`Thinning`           one thinning of the trajectory
:class:`Extension`          one extension of the run to a later end
:class:`Batch`              the group and slot of a member computed by the batched executor
==========================  =================================================================

A status changes through its methods (:meth:`Status.finish`, :meth:`Status.interrupt`,
:meth:`Status.fail`, :meth:`Status.resume`, :meth:`Status.progress`), which return a new record.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from datetime import datetime, timezone
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from ..config import ResolvedRun
from ..params import PhysicalParams

__all__ = [
    "Record",
    "State",
    "SetupRecord",
    "Reduced",
    "Units",
    "PhysicsRecord",
    "ForceRecord",
    "ResolvedRecord",
    "Status",
    "Thinning",
    "Extension",
    "Repeats",
    "Batch",
    "now",
    "info_si",
]

State = Literal["running", "interrupted", "failed", "finished"]
"""How a run stands."""


Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
"""A time, a step or a unit: a finite number above zero (an edited manifest's zero or sign is refused
where it is read, not met later as an error of arithmetic)."""


def now() -> str:
    """The current time, ISO 8601 with the time zone."""
    return datetime.now(timezone.utc).astimezone().isoformat(timespec="seconds")


class Record(BaseModel):
    """A frozen record whose fields are checked strictly (no string is taken for a number)."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)


# ----------------------------------------------------------------------------- records


class SetupRecord(Record):
    """The initial state of a run.

    Attributes
    ----------
    name : str
        The set-up (``circle``, ..., or ``file``).
    plane : {"xy", "xz", "xyz", "free"}
    n : int
        Number of particles.
    seed, replica : int or None
        The random stream of a named set-up (None for a file).
    info : dict
        Shape parameters in units of a_p (areas a_p², volumes a_p³), and named readings.
    info_si : dict
        The same lengths, areas and volumes in m, m², m³.
    initial_state_sha256 : str or None
        Fingerprint of the initial positions and radii (:func:`~powdercloud.runs.provenance.fingerprint`).
    initial_state_file : str or None
        The run folder's copy of the initial-state file, for a file set-up.
    label : str or None
        A file set-up's own name (the Configuration's, e.g. "ellipse"; the file's stem by default),
        which its trajectory and analysis carry.
    """

    name: str
    plane: Literal["xy", "xz", "xyz", "free"]
    n: int = Field(ge=1)
    seed: int | None = None
    replica: int | None = None
    info: dict[str, float | int | str] = Field(default_factory=dict)
    info_si: dict[str, float] = Field(default_factory=dict)
    initial_state_sha256: str | None = None
    initial_state_file: str | None = None
    label: str | None = None

    @property
    def title(self) -> str:
        """The set-up's name, or a file set-up's own (:attr:`label`)."""
        return self.label or self.name


_AREAS, _VOLUMES = ("area",), ("volume",)


def info_si(info: Mapping[str, Any], a_p: float) -> dict[str, float]:
    """Lengths (and areas, volumes) of a shape's ``info`` in SI."""
    power = lambda k: 2 if k in _AREAS else 3 if k in _VOLUMES else 1  # noqa: E731
    return {k: float(v) * a_p ** power(k) for k, v in info.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}


class Reduced(Record):
    """The dimensionless numbers of a run (units of paper §4.4: a_p, μ a_p / k_n, k_n / μ)."""

    gamma: float
    theta_deg: float
    v_s: float
    t_end: Positive
    frame_interval: Positive
    dt_requested: Positive | None
    dt: Positive | None
    dt_default: Positive | None
    dt_limit: Positive | None


class Units(Record):
    """The units of the dimensionless numbers, in SI."""

    length_m: Positive
    time_s: Positive
    velocity_m_s: Positive
    force_N: Positive


class PhysicsRecord(Record):
    """The physical parameters in SI and the quantities derived from them (:class:`PhysicalParams`)."""

    a_p: float
    rho_p: float
    rho_f: float
    mu: float
    k_n: float
    g: float
    theta_deg: float
    polydispersity: float
    slope_friction: float = 0.0
    """0 in the manifests of runs made before the slope had friction to choose."""
    gamma: float
    v_s: float
    time_unit: Positive
    velocity_unit: Positive
    force_unit: Positive

    @property
    def params(self) -> PhysicalParams:
        """The :class:`PhysicalParams` these are."""
        return PhysicalParams(
            a_p=self.a_p,
            rho_p=self.rho_p,
            rho_f=self.rho_f,
            mu=self.mu,
            k_n=self.k_n,
            g=self.g,
            theta_deg=self.theta_deg,
            polydispersity=self.polydispersity,
            slope_friction=self.slope_friction,
        )


class ForceRecord(Record):
    """An external force of a run (:mod:`powdercloud.external`).

    Attributes
    ----------
    function : str
        Its import path, ``module:function``.
    params : dict
        Its parameters, as given (units in their names).
    source_sha256 : str or None
        SHA-256 of its module's source file when the run started: a resume warns when it changed.
    """

    function: str
    params: dict[str, Any] = Field(default_factory=dict)
    source_sha256: str | None = None


class ResolvedRecord(Record):
    """Every resolved parameter of a run, SI and dimensionless.

    Times end in ``_s`` [s]; ``n_frames`` counts frames, t = 0 included; ``dt_s`` is the fixed
    step taken (None for an adaptive integrator), ``dt_requested_s`` the step or bound asked for;
    ``forces`` are the external forces (none for the paper's model).
    """

    setup: str
    plane: Literal["xy", "xz", "xyz", "free"]
    kernel: str
    backend: str
    backend_options: dict[str, float | int | str]
    integrator: str
    physics_si: PhysicsRecord
    dimensionless: Reduced
    units: Units
    gamma: float
    v_s_m_s: float
    time_unit_s: Positive
    t_end_s: Positive
    frame_interval_s: Positive
    dt_s: Positive | None
    dt_requested_s: Positive | None
    dt_default_s: Positive | None
    dt_limit_s: Positive | None
    n_frames: int = Field(ge=1)
    steps_per_frame: Annotated[int, Field(ge=1)] | None
    n_steps: Annotated[int, Field(ge=1)] | None
    forces: tuple[ForceRecord, ...] = ()

    @classmethod
    def of(cls, resolved: ResolvedRun) -> ResolvedRecord:
        """The record of a :class:`~powdercloud.config.ResolvedRun`."""
        p, tu = resolved.params, resolved.params.time_unit
        r = resolved.config.run
        si = lambda x: None if x is None else x * tu  # noqa: E731
        return cls(
            setup=resolved.config.setup.name,
            plane=resolved.plane,  # type: ignore[arg-type]  # one of PLANES, checked by the record
            kernel=r.kernel,
            backend=r.backend,
            backend_options=resolved.backend_options,
            integrator=r.integrator,
            physics_si=PhysicsRecord(**p.to_dict()),
            dimensionless=Reduced(
                gamma=p.gamma,
                theta_deg=p.theta_deg,
                v_s=p.v_s_dimensionless,
                t_end=resolved.t_end,
                frame_interval=resolved.frame_interval,
                dt_requested=resolved.dt,
                dt=resolved.dt_used,
                dt_default=resolved.dt_default,
                dt_limit=resolved.dt_limit,
            ),
            units=Units(length_m=p.length_unit, time_s=tu, velocity_m_s=p.velocity_unit, force_N=p.force_unit),
            gamma=p.gamma,
            v_s_m_s=p.v_s,
            time_unit_s=tu,
            t_end_s=resolved.t_end * tu,
            frame_interval_s=resolved.frame_interval * tu,
            dt_s=si(resolved.dt_used),
            dt_requested_s=si(resolved.dt),
            dt_default_s=si(resolved.dt_default),
            dt_limit_s=si(resolved.dt_limit),
            n_frames=resolved.n_frames + 1,
            steps_per_frame=resolved.steps_per_frame,
            n_steps=None if resolved.steps_per_frame is None else resolved.n_frames * resolved.steps_per_frame,
            forces=tuple(
                ForceRecord(function=c.function, params=dict(c.params), source_sha256=f.source_sha256)
                for c, f in zip(resolved.config.forces, resolved.forces)
            ),
        )

    @property
    def step_text(self) -> str:
        """The time step in words: ``dt = ... s``, or ``adaptive step [<= bound]``."""
        if self.dt_s is not None:
            return f"dt = {self.dt_s:.4g} s"
        bound = f" <= {self.dt_requested_s:.4g} s" if self.dt_requested_s is not None else ""
        return f"adaptive step{bound}"


class Status(Record):
    """How a run stands.

    Attributes
    ----------
    state : {"running", "interrupted", "failed", "finished"}
        As written; :attr:`powdercloud.runs.Run.state` also tells a running run whose process is gone.
    started, updated, resumed, finished : str or None
        Times (ISO 8601) of the start, the last change, the last resume and the end.
    pid : int or None
        The process that wrote it last.
    frames : int
        Frames written (t = 0 included).
    sessions : int
        The start and every resume.
    time_s, wall_s : float or None
        Simulated time of the last frame [s]; wall-clock time spent on the run [s].
    message : str or None
        Why it stopped (interrupted, failed).
    checkpoint_sha256 : str or None
        SHA-256 of the payload of the newest checkpoint when the status was written: the checkpoint
        this manifest vouches for (None before the first, and in manifests written before it was kept).
    """

    state: State
    started: str | None = None
    pid: int | None = None
    frames: int = Field(0, ge=0)
    sessions: int = Field(1, ge=1)
    updated: str | None = None
    time_s: float | None = None
    wall_s: float | None = None
    message: str | None = None
    resumed: str | None = None
    finished: str | None = None
    checkpoint_sha256: str | None = None

    @classmethod
    def start(cls) -> Status:
        """A run started by this process."""
        return cls(state="running", started=now(), pid=os.getpid())

    def _to(self, **fields: Any) -> Status:
        return self.model_copy(update={**fields, "updated": now()})

    def resume(self) -> Status:
        """Running again, in this process: one more session, no message."""
        return self._to(state="running", pid=os.getpid(), resumed=now(), sessions=self.sessions + 1, message=None)

    def progress(self, frames: int, time_s: float | None, wall_s: float, checkpoint_sha256: str | None = None) -> Status:
        """The same state, ``frames`` written to ``time_s`` in ``wall_s`` of wall time, the newest
        checkpoint's digest (kept if None)."""
        return self._to(
            frames=int(frames), time_s=time_s, wall_s=round(float(wall_s), 3), checkpoint_sha256=checkpoint_sha256 or self.checkpoint_sha256
        )

    def finish(self) -> Status:
        """Finished now."""
        return self._to(state="finished", finished=now(), message=None)

    def interrupt(self, message: str) -> Status:
        """Stopped before its end (a signal, Ctrl-C, a full disk); it can be resumed."""
        return self._to(state="interrupted", message=message)

    def fail(self, message: str) -> Status:
        """Stopped because the physics became unstable."""
        return self._to(state="failed", message=message)


class Thinning(Record):
    """One thinning of a run's trajectory (:func:`powdercloud.runs.thin`)."""

    every: int = Field(ge=1)
    at: str
    frames_before: int = Field(ge=0)
    frames_after: int = Field(ge=0)


class Extension(Record):
    """One extension of a run to a later end (:func:`powdercloud.runs.resume` with ``t_end_ms``)."""

    at: str
    from_t_end_ms: float = Field(gt=0)
    to_t_end_ms: float = Field(gt=0)


class Repeats(Record):
    """The run that a run repeats (started from its manifest)."""

    run_id: str | None
    created: str | None


class Batch(Record):
    """How a member of a batched ensemble was computed (:mod:`powdercloud.ensemble.batched`): in one JAX
    program with the other members of its group, each in a slot of its own.  A run without it was
    computed alone, by :class:`~powdercloud.simulation.Simulation`.

    Attributes
    ----------
    executor : {"batched"}
    group : tuple of str
        The member keys of its group (``<case>/r<k>``), in slot order: the program's batch.
    slot : int
        Its slot, an index into ``group``.
    """

    executor: Literal["batched"] = "batched"
    group: tuple[str, ...] = Field(min_length=1)
    slot: int = Field(ge=0)
