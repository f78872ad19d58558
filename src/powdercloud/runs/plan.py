"""Planning a run: a specification resolved and its initial state built, nothing written.

    >>> from powdercloud import runs
    >>> p = runs.plan("triangle", {"setup.n": 500, "physics.a_p_mm": 2.5})
    >>> print(p.settings_text("runs/t"))

A specification is a set-up name, a TOML config, a run's ``manifest.json`` (repeats that run), an
initial-state file, a dict of ``setup``/``physics``/``run`` tables (and ``forces``), a
:class:`~powdercloud.config.RunConfig`, or a :class:`~powdercloud.state.Configuration` built in
Python (an initial state of your own)::

    >>> conf = setups.circle(300, params=params)          # or positions and radii of any shape
    >>> p = runs.plan(conf, {"physics.theta_deg": 30})
    >>> p = runs.plan("examples/obstacle.toml", initial_state=conf)   # a config's physics and forces

A Configuration is run as an initial-state file: the run folder gets a copy (in units of a_p, to
the last bit), from which a resume or a repeat rebuilds it.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import ConfigError, ResolvedRun, RunConfig, applies_to, apply_overrides, config_from_dict, load_config, resolve
from ..external import ExternalForces, ForceError
from ..setups import SETUPS, check_configuration, configuration_text
from ..simulation import Simulation
from ..state import Configuration
from .errors import RunFolderError
from .files import MANIFEST
from .manifest import Manifest, ResolvedRecord, fingerprint, read_manifest
from .resources import check_disk, check_memory

__all__ = ["RunPlan", "plan", "default_run_dir"]

log = logging.getLogger("powdercloud")


@dataclass(frozen=True)
class RunPlan:
    """A run resolved and its initial state built; nothing written yet.

    Attributes
    ----------
    resolved : ResolvedRun
        The configuration with every default filled in.
    configuration : Configuration
        The initial state.
    repeats : Manifest or None
        The manifest of the run this plan repeats (a ``manifest.json`` spec).
    state_file : bytes or None
        The initial-state file's content, for a file set-up (copied into the run folder).
    """

    resolved: ResolvedRun
    configuration: Configuration
    repeats: Manifest | None = None
    state_file: bytes | None = None

    def __repr__(self) -> str:
        c, conf = self.config, self.configuration
        return (
            f"RunPlan({conf.name}, N = {conf.n}, plane {conf.plane}, a_p = {c.physics.a_p_mm:g} mm, t_end = {c.run.t_end_ms:g} ms, "
            f"{self.resolved.method.kernel} / {self.resolved.method.backend} / {self.resolved.method.integrator}"
            + (f", {len(self.resolved.forces)} force(s)" if self.resolved.forces else "")
            + "; settings_text() for every parameter)"
        )

    @property
    def config(self) -> RunConfig:
        """The resolved configuration."""
        return self.resolved.config

    def simulation(self) -> Simulation:
        """A fresh :class:`~powdercloud.simulation.Simulation` of this plan at t = 0."""
        return Simulation(self.configuration, self.resolved.params, self.resolved.method, self.resolved.forces)

    def check_disk(self, run_dir: str | os.PathLike) -> None:
        """Refuse to write the run into ``run_dir`` if its files would not fit there
        (:func:`~.resources.check_disk`; raises :class:`~powdercloud.config.ConfigError`)."""
        check_disk(self.resolved, self.configuration.n, run_dir)

    def settings_text(self, run_dir: str | os.PathLike) -> str:
        """What will run, every resolved parameter included (``powdercloud run --dry-run``)."""
        s = ResolvedRecord.of(self.resolved)
        c, p, n = self.config, self.resolved.params, self.configuration.n
        steps = f" ({s.n_steps} steps)" if s.n_steps is not None else ""
        every = self.resolved.trajectory_every
        kept = f"; the trajectory keeps one frame in {every}, and the last" if every > 1 else ""
        options = lambda d: ", ".join(f"{k} = {v}" for k, v in d.items()) or "defaults"  # noqa: E731
        where = f"from {c.setup.path} ({c.setup.units})" if c.setup.name == "file" else f"seed {c.setup.seed}, replica {c.setup.replica}"
        forces = "; ".join(f"{f.function} ({options(f.params)})" for f in c.forces) or "none"
        return "\n".join(
            [
                f"set-up     {c.setup.name} (plane {self.resolved.plane}), N = {n}, {where}",
                f"physics    a_p = {c.physics.a_p_mm:g} mm, rho_p = {p.rho_p:g} kg/m^3, rho_f = {p.rho_f:g} kg/m^3, "
                f"mu = {p.mu:.4g} Pa s, k_n = {p.k_n:g} N/m, g = {p.g:g} m/s^2, theta = {p.theta_deg:g} deg, "
                f"polydispersity {p.polydispersity:g}, slope " + (f"friction {p.slope_friction:g} (Coulomb)" if p.slope_friction else "frictionless"),
                f"derived    gamma = {p.gamma:.4g}, v_s = {p.v_s:.4g} m/s, time unit mu a_p / k_n = {p.time_unit:.4g} s",
                f"time       t_end = {c.run.t_end_ms:g} ms, frames every {c.run.frame_interval_ms:g} ms ({s.n_frames} frames), {s.step_text}{steps}",
                f"method     kernel {c.run.kernel}, back end {c.run.backend} ({options(s.backend_options)}), "
                f"integrator {c.run.integrator} ({options(c.run.integrator_options)})",
                f"forces     {forces}",
                f"output     {run_dir}{kept}",
            ]
        )


def _load_spec(spec: Any) -> tuple[dict[str, Any], str | None, Manifest | None]:
    """The configuration a specification names, as a dict; the source to name in errors; the manifest if any."""
    if isinstance(spec, RunConfig):
        return spec.to_dict(), None, None
    if isinstance(spec, Mapping):
        return {k: dict(v) if isinstance(v, Mapping) else v for k, v in spec.items()}, None, None
    if spec is None or spec in SETUPS:
        return {"setup": {"name": spec or "circle"}}, None, None
    path = Path(spec)
    if path.is_dir():
        if (path / MANIFEST).exists():
            raise RunFolderError(
                f"{path} is a run folder; continue it with: powdercloud run --resume {path}, or repeat it "
                f"with: powdercloud run {path / MANIFEST} --out NEW_DIR"
            )
        raise RunFolderError(f"{path} is a folder, not a set-up or file; give circle, rectangle, triangle or a file")
    if path.suffix.lower() == ".toml":
        return load_config(path).to_dict(), str(path), None
    if path.suffix.lower() == ".json":
        manifest = read_manifest(path)
        return manifest.config_in(path.parent).to_dict(), str(path), manifest
    if path.exists():
        return {"setup": {"name": "file", "path": str(path.resolve())}}, None, None
    raise ConfigError(
        f"unknown set-up {str(spec)!r}; choose one of {', '.join(SETUPS)}, or give a CONFIG.toml, a run's "
        "manifest.json or an initial-state file that exists"
    )


def plan(
    spec: Any = None,
    overrides: Mapping[str, Any] | None = None,
    *,
    labels: Mapping[str, str] | None = None,
    initial_state: Configuration | None = None,
    allow_code: Collection[str] = (),
) -> RunPlan:
    """Resolve a run and build its initial state, writing nothing.

    Parameters
    ----------
    spec : str, path, mapping, RunConfig, Configuration or None
        A set-up name (``"circle"``, ``"rectangle"``, ``"triangle"``, ``"cap"``, ``"box"``,
        ``"prism"``; None is the circle), a ``CONFIG.toml``, a run's ``manifest.json`` (repeats that
        run), an initial-state file of columns ``x y [z] radius``, a dict of
        ``setup``/``physics``/``run`` tables and ``forces``, a RunConfig, or a Configuration (the
        initial state, with the default physics and method).
    overrides : mapping, optional
        Dotted field names to values that replace the spec's, e.g. ``{"setup.n": 500,
        "run.t_end_ms": 1.0}`` (:func:`powdercloud.config.apply_overrides`); None values are left out.
    labels : mapping, optional
        Dotted field names to the names the user typed (``"--n"``), for error messages.
    initial_state : Configuration, optional
        An initial state built in Python (positions and radii in units of a_p, e.g. with
        :func:`powdercloud.setups.random_packing`) that replaces the spec's set-up: the run is that of
        an initial-state file, which the run folder keeps.
    allow_code : collection of str
        Modules (or packages) whose functions the configuration's ``[[forces]]`` may name besides the
        built-in ones (:data:`powdercloud.external.BUILT_IN`); nothing else is imported.

    Raises
    ------
    ConfigError
        For an invalid field or combination, naming the field, the value and what is allowed; for an
        initial state with overlaps; for a force that cannot be imported or fails on the initial state.
    RunFolderError
        For a spec that is a run folder or an unreadable manifest.
    """
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ConfigError(f"overrides must map dotted config fields to values, e.g. {{'setup.n': 500}}; got a {type(overrides).__name__}")
    if isinstance(spec, Configuration):
        if initial_state is not None:
            raise ConfigError("give the initial state once: as the spec or as initial_state, not both")
        spec, initial_state = None, spec
    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    labels = dict(labels or {})
    data, source, manifest = _load_spec(spec)
    if initial_state is not None:
        data["setup"] = _state_setup(initial_state)
    config = config_from_dict(apply_overrides(data, overrides, labels), source or "", labels)
    name = config.setup.name
    for key in overrides:
        owners = applies_to(key)
        if owners is not None and name not in owners:
            what = "an initial-state file" if owners == ("file",) else " or ".join(owners)
            raise ConfigError(f"{labels.get(key, key)} applies to {what} only, not to set-up {name!r}; leave it out")
    resolved = resolve(config, labels, initial_state=initial_state, allow_code=allow_code)
    if initial_state is None:
        check_memory(resolved.config.n)  # before the packing, which would take the memory first
    configuration = resolved.initial_state() if initial_state is None else initial_state
    _check_method(resolved, configuration)
    if resolved.forces:
        try:
            ExternalForces(resolved.forces, resolved.params, resolved.plane).check(configuration.positions, configuration.radii)
        except ForceError as exc:
            raise ConfigError(str(exc)) from None
    if manifest is not None and manifest.setup.initial_state_sha256 not in (None, fingerprint(configuration.positions, configuration.radii)):
        log.warning(
            "the initial state differs from that of the original run (the set-up code or its options changed); the run will not repeat it exactly"
        )
    setup = resolved.config.setup
    state_file: bytes | None = None
    if initial_state is not None:
        state_file = configuration_text(initial_state).encode()
    elif setup.name == "file":
        state_file = resolved.config.state_path.read_bytes()
    return RunPlan(resolved, configuration, manifest, state_file)


def _check_method(resolved: ResolvedRun, configuration: Configuration) -> None:
    """Build the run's model and integrator on two of its particles, so that every back-end and
    integrator option is checked by the code that uses it before anything is written (``--dry-run``
    refuses what the run would).

    Raises
    ------
    ConfigError
        If the kernel does not fit the plane, or an option's value is refused.
    """
    few = Configuration(configuration.positions[:2], configuration.radii[:2], configuration.plane)
    try:
        Simulation(few, resolved.params, resolved.method)
    except ValueError as exc:
        raise ConfigError(f"{exc}; check the method (--kernel, --backend, --integrator and their options)") from None


def _state_setup(configuration: Configuration) -> dict[str, Any]:
    """The ``[setup]`` table of an initial state built in Python: a file (in units of a_p) that the run
    folder will hold.

    Raises
    ------
    ConfigError
        If the state has overlaps, bad radii or particles in the slope.
    """
    try:
        check_configuration(configuration)
    except ValueError as exc:
        raise ConfigError(f"initial state: {exc}") from None
    return {"name": "file", "path": f"{configuration.name}.txt", "plane": configuration.plane, "units": "a_p"}


def default_run_dir(config: RunConfig) -> Path:
    """``runs/<setup>-<a_p>mm-seed<seed>`` (with ``-r<replica>`` for replica > 0), relative to the current folder."""
    s = config.setup
    stem = Path(s.path).stem if s.name == "file" and s.path else s.name
    name = f"{stem}-{config.physics.a_p_mm:g}mm-seed{s.seed}"
    if s.replica:
        name += f"-r{s.replica}"
    return Path("runs") / name
