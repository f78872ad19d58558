"""A configuration resolved: every default filled in, the numbers the engine uses, and the initial state.

:func:`resolve` is the one call that turns a :class:`~.tables.RunConfig` into what a run needs (a
:class:`ResolvedRun`); :meth:`ResolvedRun.initial_state` builds its initial state and
:attr:`ResolvedRun.method` its numerical method.  Planning a run and resuming one both go through it.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any

from .. import facts, setups
from ..external import Force, ForceError
from ..facts import paper_sizes
from ..integrators import get_integrator
from ..method import Method
from ..mobility import resolved_options
from ..params import PhysicalParams
from ..simulation import frame_count, on_frame_grid
from ..state import Configuration
from .errors import ConfigError
from .feasibility import check_feasible
from .tables import ForceConfig, RunConfig, SetupConfig

__all__ = ["ResolvedRun", "resolve", "plane_of", "make_configuration", "default_t_end_ms", "DEFAULT_T_END_MS", "FRAMES_PER_RUN"]

log = logging.getLogger("powdercloud")

DEFAULT_T_END_MS = 5.0
"""End time for radii the paper did not run [ms]."""
FRAMES_PER_RUN = 100
"""Default number of frame intervals per run (frame interval = t_end / 100)."""


@dataclass(frozen=True)
class ResolvedRun:
    """A configuration with every default filled in, and the numbers the engine uses.

    Attributes
    ----------
    config : RunConfig
        With ``n``, ``t_end_ms``, ``frame_interval_ms`` and (where the integrator has one) ``dt_s``
        set: what the manifest stores.
    params : PhysicalParams
    plane : str
        Simulated plane of the set-up.
    t_end, frame_interval : float
        Dimensionless (units of mu a_p / k_n).
    dt : float or None
        The ``dt`` handed to the integrator (dimensionless; its fixed step, or the bound of its
        adaptive step; None: unbounded).
    dt_default, dt_limit : float or None
        The integrator's default ``dt`` and the largest allowed without ``force`` (dimensionless).
    n_frames : int
        Frame intervals to t_end (the trajectory has n_frames + 1 frames, t = 0 included).
    steps_per_frame : int or None
        Steps per frame interval for a fixed-step integrator (the step is shortened to divide the
        interval); None for an adaptive one.
    forces : tuple of Force
        The external forces of ``config.forces``, imported (:mod:`powdercloud.external`).
    """

    config: RunConfig
    params: PhysicalParams
    plane: str
    t_end: float
    frame_interval: float
    dt: float | None
    dt_default: float | None
    dt_limit: float | None
    n_frames: int
    steps_per_frame: int | None
    forces: tuple[Force, ...] = ()

    @property
    def dt_used(self) -> float | None:
        """The fixed step actually taken: frame interval / steps per frame (dimensionless), or None."""
        return None if self.steps_per_frame is None else self.frame_interval / self.steps_per_frame

    @property
    def trajectory_every(self) -> int:
        """The trajectory keeps one frame in this many, and the last (``run.trajectory_every``, default 1)."""
        return self.config.run.trajectory_every or 1

    @property
    def backend_options(self) -> dict[str, Any]:
        """The back end's options with its defaults filled in, as the run uses them.  The manifest
        records them, and a run continues with them even where a later version changes a default."""
        r = self.config.run
        return resolved_options(r.backend, r.kernel, r.backend_options)

    @property
    def method(self) -> Method:
        """The run's numerical method (kernel, back end and options, integrator and options, step)."""
        r = self.config.run
        return Method(r.kernel, r.backend, r.backend_options, r.integrator, r.integrator_options, r.dt_s)

    def initial_state(self) -> Configuration:
        """Build the run's initial state (the packing of a named set-up, or the file's particles);
        raises as :func:`make_configuration`."""
        return make_configuration(self.config.setup, self.params)


def default_t_end_ms(a_p_mm: float) -> float:
    """The paper's run length for a_p (5, 10, 20 ms for 5, 2.5, 1 mm), else :data:`DEFAULT_T_END_MS`."""
    try:
        return paper_sizes(a_p_mm).t_end * 1e3
    except ValueError:
        return DEFAULT_T_END_MS


def resolve(
    config: RunConfig, labels: Mapping[str, str] | None = None, *, initial_state: Configuration | None = None, allow_code: Collection[str] = ()
) -> ResolvedRun:
    """Fill the defaults of ``config`` and check the time step rule.

    The plane is the set-up's (a file's own); N of a file set-up is the file's.  The step rule is the
    integrator's (:meth:`~powdercloud.integrators.Integrator.default_dt`,
    :meth:`~powdercloud.integrators.Integrator.dt_limit`).

    Parameters
    ----------
    config : RunConfig
    labels : mapping, optional
        Dotted field names to the names the user typed, for the messages.

    initial_state : Configuration, optional
        The initial state when it is given rather than built (:func:`powdercloud.runs.plan` of a
        Configuration): a file set-up's N is then its N, and no file is read.
    allow_code : collection of str
        Modules (or packages) whose functions the configuration's ``[[forces]]`` may name besides the
        built-in ones (:data:`powdercloud.external.BUILT_IN`); nothing else is imported.

    Raises
    ------
    ConfigError
        If the frame interval exceeds t_end, dt exceeds the integrator's limit without ``force``, an
        initial-state file cannot be read, a force cannot be imported, or the derived quantities say
        the run cannot be computed or is almost certainly a mistake (:func:`~.feasibility.check_feasible`;
        warnings are logged).
    """
    labels = labels or {}
    name = lambda dotted: labels.get(dotted, dotted)  # noqa: E731
    plane = plane_of(config.setup)
    params = config.physics.params()
    tu = params.time_unit
    r = config.run
    t_end_ms = r.t_end_ms if r.t_end_ms is not None else default_t_end_ms(config.physics.a_p_mm)
    fi_ms = r.frame_interval_ms if r.frame_interval_ms is not None else t_end_ms / FRAMES_PER_RUN
    if fi_ms > t_end_ms * (1 + 1e-12):
        raise ConfigError(
            f"{name('run.frame_interval_ms')} = {fi_ms!r} ms exceeds {name('run.t_end_ms')} = {t_end_ms!r} ms; "
            "give a frame interval no longer than the run"
        )
    integrator = get_integrator(r.integrator)
    dt_default = integrator.default_dt(plane)
    dt_limit = integrator.dt_limit(plane)
    dt_s = r.dt_s if r.dt_s is not None else (None if dt_default is None else dt_default * tu)
    dt = None if dt_s is None else dt_s / tu
    if dt is not None and dt_limit is not None and dt > dt_limit and not r.force:
        default = f"the default {dt_default * tu:.4g} s" if dt_default is not None else "no default"
        raise ConfigError(
            f"{name('run.dt_s')} = {dt_s!r} s is above the stability limit {dt_limit * tu:.4g} s "
            f"({default} for plane {plane} with integrator {r.integrator}); "
            f"lower it, or pass {name('run.force')} to run anyway"
        )
    t_end = t_end_ms * 1e-3 / tu
    fi = fi_ms * 1e-3 / tu
    if not (math.isfinite(t_end) and math.isfinite(fi) and (dt is None or math.isfinite(dt))):
        raise ConfigError("times are not finite in units of mu a_p / k_n; check t_end_ms, dt_s and the physics")
    if not on_frame_grid(t_end, fi):
        below = frame_count(t_end, fi) * fi_ms
        raise ConfigError(
            f"{name('run.t_end_ms')} = {t_end_ms!r} ms is not a whole number of frame intervals ({name('run.frame_interval_ms')} = {fi_ms!r} ms), "
            f"so its last frame would fall before it; give {below:.6g} ms or {below + fi_ms:.6g} ms, or another frame interval"
        )
    n_frames = frame_count(t_end, fi)
    steps_per_frame = integrator.steps_for(fi, dt) if integrator.fixed_step and dt is not None else None
    n = initial_state.n if initial_state is not None else _particle_count(config.setup, params)
    full = config.model_copy(
        update={
            "setup": config.setup.model_copy(update={"n": n}),
            "run": r.model_copy(update={"t_end_ms": t_end_ms, "frame_interval_ms": fi_ms, "dt_s": dt_s}),
        }
    )
    forces = tuple(_force(k, f, allow_code) for k, f in enumerate(config.forces))
    resolved = ResolvedRun(full, params, plane, t_end, fi, dt, dt_default, dt_limit, n_frames, steps_per_frame, forces)
    for warning in check_feasible(resolved):
        log.warning("%s", warning)
    return resolved


def _force(k: int, force: ForceConfig, allow_code: Collection[str]) -> Force:
    """The force of the k-th ``[[forces]]`` table, imported if built in or allowed (:meth:`~powdercloud.external.Force.from_path`)."""
    try:
        return Force.from_path(force.function, force.params, allow_code)
    except ForceError as exc:
        raise ConfigError(f"forces[{k}]: {exc}") from None


def _particle_count(setup: SetupConfig, params: PhysicalParams) -> int:
    """N of a set-up: as given, the paper's for a named set-up, or the file's."""
    if setup.name != "file":
        return setup.n if setup.n is not None else facts.N
    try:
        return make_configuration(setup, params).n
    except (OSError, ValueError) as exc:
        raise ConfigError(f"initial-state file {setup.path}: {exc}") from None


def plane_of(setup: SetupConfig) -> str:
    """The simulated plane of a set-up (:data:`powdercloud.setups.PLANE_OF`), else the file's."""
    return setups.PLANE_OF.get(setup.name, setup.plane)


def make_configuration(setup: SetupConfig, params: PhysicalParams) -> Configuration:
    """Build the initial :class:`~powdercloud.state.Configuration` a set-up table describes.

    Raises
    ------
    ValueError
        For a bad or unreadable initial-state file, or impossible sizes.
    RuntimeError
        If the shape is too small to pack the particles.
    """
    if setup.name == "file":
        if setup.path is None:
            raise ConfigError("set-up 'file' needs setup.path, the initial-state file")
        return setups.from_file(setup.path, setup.plane, a_p=params.a_p if setup.units == "m" else None)
    size = None if setup.size_mm is None else setup.size_mm * 1e-3 / params.a_p
    kwargs: dict[str, Any] = {"n": setup.n if setup.n is not None else facts.N, "params": params, "seed": setup.seed, "replica": setup.replica}
    kwargs[setups.SIZE_ARGUMENT[setup.name]] = size
    if setup.name == "rectangle":
        kwargs["reading"] = setup.reading
    elif setup.name == "triangle":
        kwargs["aspect"] = setup.aspect
    return setups.make_setup(setup.name, **kwargs)
