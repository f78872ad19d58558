"""A run's lifecycle as a library: plan it, start it in a folder, resume it after an interruption.

    >>> from powdercloud import runs
    >>> run = runs.start("circle", "runs/c", overrides={"setup.n": 300, "run.t_end_ms": 0.5})
    >>> run = runs.resume("runs/c")            # after a kill: continues bit for bit
    >>> runs.open_run("runs/c").state
    'finished'

:func:`plan` resolves a specification (a set-up name, a TOML config, a run's manifest, an
initial-state file, a dict or a :class:`~powdercloud.config.RunConfig`) and builds the initial state
without writing anything.  :func:`start` writes the run folder (manifest, config, trajectory,
observables, checkpoints) and runs it to its end; :func:`resume` continues an interrupted run from
its newest intact checkpoint.  Both return a :class:`~powdercloud.runs.run.Run`; the command line
calls exactly these, so a run started or resumed from Python leaves the same folder.

The manifest's status goes ``running`` -> ``finished``, or ``interrupted`` (a signal, Ctrl-C, a full
disk; resume it) or ``failed`` (the physics became unstable; the frames before it are kept).  A
folder is locked while a process writes it.  The far-field sums depend on the thread count in the
last bits, so a resumed run, or one repeated from a manifest, uses the thread count it started with.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import functools
import logging
import math
import os
import shutil
import signal
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

from ..config import (
    ConfigError,
    ResolvedRun,
    RunConfig,
    config_from_dict,
    dump_config,
    load_config,
    make_configuration,
    plane_of,
    resolve,
)
from ..front import front_position
from ..integrators import SimulationError
from ..setups import SETUPS
from ..simulation import Simulation
from ..state import Configuration
from .checkpoint import latest_checkpoint
from .errors import RunError, RunFailed, RunFolderError, RunInterrupted
from .files import CONFIG, MANIFEST, OBSERVABLES, RUN_FILES, RUN_LOG, TRAJECTORY, RunLock, atomic_write, remove_temporaries
from .manifest import build_manifest, environment, fingerprint, now, read_manifest, write_manifest
from .observables import OBSERVABLE_COLUMNS, truncate_observables
from .progress import RunProgress
from .recorder import Progress, RunRecorder
from .run import Run, open_run
from .trajectory import kept_frames, truncate_gsd

__all__ = ["RunPlan", "plan", "start", "resume", "default_run_dir", "DEFAULT_CHECKPOINT_EVERY"]

log = logging.getLogger("powdercloud")

DEFAULT_CHECKPOINT_EVERY = 60.0
"""Wall-clock seconds between checkpoints (taken at the next frame)."""

# Options that apply to some set-ups only (dotted config keys).
_ONLY_FOR = {
    "setup.reading": ("rectangle",),
    "setup.aspect": ("triangle",),
    "setup.plane": ("file",),
    "setup.units": ("file",),
    "setup.size_mm": tuple(SETUPS),
    "setup.n": tuple(SETUPS),
    "setup.seed": tuple(SETUPS),
    "setup.replica": tuple(SETUPS),
}


# ----------------------------------------------------------------------------- planning


@dataclass(frozen=True)
class RunPlan:
    """A run resolved and its initial state built; nothing written yet.

    Attributes
    ----------
    resolved : ResolvedRun
        The configuration with every default filled in.
    configuration : Configuration
        The initial state.
    source_manifest : dict or None
        The manifest of the run this plan repeats (a ``manifest.json`` spec).
    state_file : bytes or None
        The initial-state file's content, for a file set-up (copied into the run folder).
    """

    resolved: ResolvedRun
    configuration: Configuration
    source_manifest: dict | None = None
    state_file: bytes | None = None

    @property
    def config(self) -> RunConfig:
        """The resolved configuration."""
        return self.resolved.config

    def simulation(self) -> Simulation:
        """A fresh :class:`~powdercloud.simulation.Simulation` of this plan at t = 0."""
        return _simulation(self.configuration, self.resolved)

    def settings_text(self, run_dir: str | os.PathLike) -> str:
        """A few lines saying what will run (``powdercloud run --dry-run``)."""
        s = self.resolved.summary()
        c, p, n = self.config, self.resolved.params, self.configuration.n
        steps = f", dt = {s['dt_s']:.4g} s ({s['n_steps']} steps)" if s["dt_s"] is not None else ""
        bound = f", dt <= {s['dt_requested_s']:.4g} s" if s["dt_s"] is None and s["dt_requested_s"] is not None else ""
        every = self.resolved.trajectory_every
        kept = f"; the trajectory keeps one frame in {every}, and the last" if every > 1 else ""
        return "\n".join(
            [
                f"set-up     {c.setup.name} (plane {self.resolved.plane}), N = {n}, seed {c.setup.seed}, replica {c.setup.replica}",
                f"a_p        {c.physics.a_p_mm:g} mm, theta = {p.theta_deg:g} deg, gamma = {p.gamma:.4g}, v_s = {p.v_s:.4g} m/s",
                f"time       t_end = {c.run.t_end_ms:g} ms, frames every {c.run.frame_interval_ms:g} ms "
                f"({s['n_frames']} frames){steps}",
                f"method     kernel {c.run.kernel}, back end {c.run.backend}, integrator {c.run.integrator}{bound}",
                f"output     {run_dir}{kept}",
            ]
        )


def _set(data: dict, dotted: str, value: Any) -> None:
    table, field = dotted.split(".")
    data.setdefault(table, {})[field] = value


def _load_spec(spec: Any) -> tuple[dict[str, Any], str | None, dict[str, Any] | None]:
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
        data = dict(manifest.get("config", {}))
        setup = dict(data.get("setup", {}))
        if setup.get("path") and not Path(setup["path"]).is_absolute():
            setup["path"] = str((path.parent / setup["path"]).resolve())
        data["setup"] = setup
        return data, str(path), manifest
    if path.exists():
        return {"setup": {"name": "file", "path": str(path.resolve())}}, None, None
    raise ConfigError(
        f"unknown set-up {str(spec)!r}; choose one of {', '.join(SETUPS)}, or give a CONFIG.toml, a run's "
        "manifest.json or an initial-state file that exists"
    )


def plan(spec: Any = None, overrides: Mapping[str, Any] | None = None, *, labels: Mapping[str, str] | None = None) -> RunPlan:
    """Resolve a run and build its initial state, writing nothing.

    Parameters
    ----------
    spec : str, path, mapping, RunConfig or None
        A set-up name (``"circle"``, ``"rectangle"``, ``"triangle"``; None is the circle), a
        ``CONFIG.toml``, a run's ``manifest.json`` (repeats that run), an initial-state file of
        columns ``x y [z] radius``, a dict of ``setup``/``physics``/``run`` tables, or a RunConfig.
    overrides : mapping, optional
        Dotted field names to values that replace the spec's, e.g. ``{"setup.n": 500,
        "run.t_end_ms": 1.0}`` (see :mod:`powdercloud.config`).
    labels : mapping, optional
        Dotted field names to the names the user typed (``"--n"``), for error messages.

    Raises
    ------
    ConfigError
        For an invalid field or combination, naming the field, the value and what is allowed.
    RunFolderError
        For a spec that is a run folder or an unreadable manifest.
    """
    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    data, source, manifest = _load_spec(spec)
    for key, value in overrides.items():
        _set(data, key, value)
    labels = dict(labels or {})
    config = config_from_dict(data, source or "options", labels) if source else _validate(data, labels)
    name = config.setup.name
    for key, owners in _ONLY_FOR.items():
        if key in overrides and name not in owners:
            what = "an initial-state file" if owners == ("file",) else " or ".join(owners)
            raise ConfigError(f"{labels.get(key, key)} applies to {what} only, not to set-up {name!r}; leave it out")
    resolved = resolve(config, plane_of(config.setup), labels)
    configuration = make_configuration(resolved.config.setup, resolved.params)
    if configuration.n != resolved.config.setup.n:
        setup = resolved.config.setup.model_copy(update={"n": configuration.n})
        resolved = dataclasses.replace(resolved, config=resolved.config.model_copy(update={"setup": setup}))
    if manifest is not None:
        old = manifest.get("setup", {}).get("initial_state_sha256")
        if old and old != fingerprint(configuration.positions, configuration.radii):
            log.warning(
                "the initial state differs from that of the original run (the set-up code or its options "
                "changed); the run will not repeat it exactly"
            )
    setup = resolved.config.setup
    state_file = Path(setup.path).read_bytes() if setup.name == "file" else None
    return RunPlan(resolved, configuration, manifest, state_file)


def _validate(data: dict, labels: Mapping[str, str]) -> RunConfig:
    try:
        return config_from_dict(data, "", labels)
    except ConfigError as exc:
        raise ConfigError(str(exc).removeprefix(": ")) from None


def default_run_dir(config: RunConfig) -> Path:
    """``runs/<setup>-<a_p>mm-seed<seed>`` (with ``-r<replica>`` for replica > 0), relative to the current folder."""
    s = config.setup
    stem = Path(s.path).stem if s.name == "file" and s.path else s.name
    name = f"{stem}-{config.physics.a_p_mm:g}mm-seed{s.seed}"
    if s.replica:
        name += f"-r{s.replica}"
    return Path("runs") / name


# ----------------------------------------------------------------------------- starting


def start(
    spec: Any = None,
    out_dir: str | os.PathLike | None = None,
    *,
    overrides: Mapping[str, Any] | None = None,
    overwrite: bool = False,
    checkpoint_every: float = DEFAULT_CHECKPOINT_EVERY,
    progress: bool = False,
    console: Any = None,
    command: str | None = None,
    labels: Mapping[str, str] | None = None,
) -> Run:
    """Start a run in ``out_dir`` and run it to its end.

    Parameters
    ----------
    spec : RunPlan or anything :func:`plan` takes
        What to run.
    out_dir : path, optional
        The run folder; default :func:`default_run_dir`.
    overrides, labels : mapping, optional
        As for :func:`plan` (ignored for a RunPlan).
    overwrite : bool
        Replace a run already in ``out_dir`` (removes only the files a run writes). Without it an
        existing run is never touched.
    checkpoint_every : float
        Wall-clock seconds between checkpoints, >= 0 (at the next frame; 0: every frame).  A
        checkpoint is also written at the end and when the run stops early.
    progress : bool
        Show a progress bar on a terminal (log lines elsewhere).
    console : rich.console.Console, optional
        Where the bar goes (default standard error).
    command : str, optional
        The command line that started the run, for the manifest.

    Returns
    -------
    Run
        The finished run.

    Raises
    ------
    ConfigError, RunFolderError
        For an invalid spec, or a folder that holds a run, is locked or cannot be written.
    RunInterrupted
        If a signal, Ctrl-C or a full disk stopped it (a checkpoint was written; :func:`resume` it).
    RunFailed
        If the physics became unstable (status ``failed``; the frames before are kept).
    """
    _check_interval(checkpoint_every)
    the_plan = spec if isinstance(spec, RunPlan) else plan(spec, overrides, labels=labels)
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(the_plan.config)
    with _threads_of(the_plan.source_manifest):
        sim = the_plan.simulation()
        lock = _prepare_folder(run_dir, overwrite, the_plan)
        try:
            manifest = _write_run_files(run_dir, the_plan, command)
            _execute(run_dir, sim, the_plan.resolved, manifest, None, checkpoint_every, progress, console)
        finally:
            lock.release()
    return open_run(run_dir)


def _check_interval(checkpoint_every: float) -> None:
    if not (math.isfinite(checkpoint_every) and checkpoint_every >= 0):
        raise ConfigError(f"checkpoint interval {checkpoint_every!r}: must be >= 0 seconds; give e.g. 60")


def _prepare_folder(run_dir: Path, overwrite: bool, the_plan: RunPlan) -> RunLock:
    """Make ``run_dir`` ready for a new run and lock it: refuse to replace a run unless asked, check it is
    writable, remove the old run's files under the lock (``overwrite``)."""
    if run_dir.exists() and not run_dir.is_dir():
        raise RunFolderError(f"output folder {run_dir} exists and is not a folder; choose another with --out")
    ours = [p for p in run_dir.glob("*") if p.name in RUN_FILES or p.name.startswith("initial_state")] if run_dir.is_dir() else []
    if ours and not overwrite:
        state = "a run"
        with contextlib.suppress(Exception):
            state = f"a {read_manifest(run_dir)['status']['state']} run"
        cont = "" if state == "a finished run" else f"continue it with --resume {run_dir}, "
        raise RunFolderError(
            f"{run_dir} already holds {state}; {cont}replace it with --overwrite, or choose another folder with --out"
        )
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / f".write-test-{os.getpid()}"
        probe.write_bytes(b"ok")
        probe.unlink()
    except OSError as exc:
        raise RunFolderError(f"output folder {run_dir} is not writable ({exc.strerror or exc}); choose another with --out") from None
    lock = RunLock(run_dir)
    if not lock.acquire():
        raise RunFolderError(f"{run_dir} is in use by another powdercloud process; wait for it or stop it")
    if ours:
        try:
            for p in ours:
                p.unlink()
            remove_temporaries(run_dir)
        except BaseException:
            lock.release()
            raise
        log.info("removed the previous run in %s (--overwrite)", run_dir)
    resolved = the_plan.resolved
    need = kept_frames(resolved.n_frames + 1, resolved.trajectory_every, resolved.n_frames) * the_plan.configuration.n * 6 * 8 * 1.1
    free = shutil.disk_usage(run_dir).free
    if free < need:
        log.warning(
            "only %.3g MB free in %s; the trajectory needs about %.3g MB (the run stops cleanly if the disk fills)",
            free / 1e6,
            run_dir,
            need / 1e6,
        )
    return lock


def _write_run_files(run_dir: Path, the_plan: RunPlan, command: str | None) -> dict:
    """Write manifest.json, config.toml and (for a file set-up) the copy of the initial state."""
    resolved = the_plan.resolved
    config = resolved.config
    setup = config.setup
    if setup.name == "file":
        src = Path(setup.path)
        copy = run_dir / f"initial_state{src.suffix or '.txt'}"
        atomic_write(copy, the_plan.state_file if the_plan.state_file is not None else src.read_bytes())
        config = config.model_copy(update={"setup": setup.model_copy(update={"path": copy.name})})
        resolved = dataclasses.replace(resolved, config=config)
    manifest = build_manifest(
        resolved,
        the_plan.configuration,
        run_dir,
        command=command,
        observable_columns=OBSERVABLE_COLUMNS,
        source_manifest=the_plan.source_manifest,
    )
    write_manifest(run_dir, manifest)
    header = (
        f"powdercloud run configuration, resolved ({now()}).\n"
        f"Repeat this run with: powdercloud run {run_dir / CONFIG} --out NEW_DIR"
    )
    atomic_write(run_dir / CONFIG, dump_config(config, header=header).encode())
    return manifest


# ----------------------------------------------------------------------------- resuming


def resume(
    run_dir: str | os.PathLike,
    *,
    checkpoint_every: float = DEFAULT_CHECKPOINT_EVERY,
    progress: bool = False,
    console: Any = None,
) -> Run:
    """Continue an interrupted run from its newest intact checkpoint to its end, bit for bit.

    A finished run is returned as it is.  Files written after the checkpoint (frames, table rows)
    are dropped and recomputed.  With no checkpoint yet, the run starts again from t = 0.

    Raises
    ------
    RunFolderError
        If the folder is not a run, is in use, or its run failed.
    CheckpointError
        If every checkpoint is damaged, or one belongs to another run.
    RunInterrupted, RunFailed
        As for :func:`start`.
    """
    _check_interval(checkpoint_every)
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunFolderError(f"--resume {run_dir}: no such folder; give the folder of an interrupted run")
    manifest = read_manifest(run_dir)
    status = manifest.get("status", {})
    if status.get("state") == "finished":
        log.info("%s: the run is already finished; nothing to do", run_dir)
        return open_run(run_dir)
    if status.get("state") == "failed":
        raise RunFolderError(
            f"the run in {run_dir} failed ({status.get('message', 'see run.log')}); continuing it would fail the same "
            "way; start it again with other settings (e.g. a smaller --dt) in a new folder"
        )
    lock = RunLock(run_dir)
    if not lock.acquire():
        raise RunFolderError(f"{run_dir} is in use by another powdercloud process; wait for it or stop it")
    try:
        with _threads_of(manifest):
            _warn_if_code_changed(manifest)
            remove_temporaries(run_dir)
            sim, resolved, progress_at = _restore(run_dir, manifest)
            status = dict(manifest.get("status", {}))
            status.update(state="running", pid=os.getpid(), resumed=now(), sessions=int(status.get("sessions", 1)) + 1)
            status.pop("message", None)
            manifest["status"] = status
            write_manifest(run_dir, manifest)
            _execute(run_dir, sim, resolved, manifest, progress_at, checkpoint_every, progress, console)
    finally:
        lock.release()
    return open_run(run_dir)


def recorded_backend_options(manifest: dict) -> dict[str, Any]:
    """The back-end options a run was made with: as its manifest resolved them, or, for a manifest from
    before they were recorded, as its config gave them, with float64 for the direct sum (then the
    default)."""
    if "backend_options" in manifest["resolved"]:
        return dict(manifest["resolved"]["backend_options"])
    run = manifest["config"]["run"]
    options = dict(run.get("backend_options") or {})
    if run.get("backend", "auto") in ("numba", "auto"):
        options.setdefault("precision", "double")
    return options


def _restore(run_dir: Path, manifest: dict) -> tuple[Simulation, ResolvedRun, Progress | None]:
    """The simulation at the newest intact checkpoint (files truncated to it), or at t = 0 if there is none."""
    data = dict(manifest["config"])
    setup = dict(data["setup"])
    if setup.get("path") and not Path(setup["path"]).is_absolute():
        setup["path"] = str((run_dir / setup["path"]).resolve())
    data["setup"] = setup
    data["run"] = dict(data["run"], backend_options=recorded_backend_options(manifest))
    config = config_from_dict(data, str(run_dir / MANIFEST))
    resolved = resolve(config, manifest["setup"]["plane"])
    state, path, problems = latest_checkpoint(run_dir)
    for p in problems:
        log.warning("%s; it is not used", p)
    if state is not None and state.get("run_id") != manifest.get("run_id"):
        raise RunFolderError(f"checkpoint {path} belongs to another run; it is not used; start again with --overwrite")
    if state is None and problems:
        raise RunFolderError(
            f"{problems[-1]} and no intact checkpoint is left, so the run cannot be continued; "
            f"start it again with: powdercloud run {run_dir / MANIFEST} --out {run_dir} --overwrite"
        )
    if state is None:
        log.info("no checkpoint yet in %s: starting the run again from t = 0", run_dir)
        configuration = make_configuration(resolved.config.setup, resolved.params)
        if configuration.n != manifest["setup"]["n"] or fingerprint(configuration.positions, configuration.radii) != manifest[
            "setup"
        ].get("initial_state_sha256"):
            raise RunFolderError(
                f"the initial state of {run_dir} cannot be rebuilt (the set-up code changed); start it again in a new folder"
            )
        for name in (TRAJECTORY, OBSERVABLES):
            with contextlib.suppress(FileNotFoundError):
                (run_dir / name).unlink()
        return _simulation(configuration, resolved), resolved, None
    if problems:
        log.warning("continuing from the previous checkpoint %s", path.name)
    m = manifest["setup"]
    configuration = Configuration(
        np.array(state["positions"], dtype=np.float64),
        np.array(state["radii"], dtype=np.float64),
        m["plane"],
        m.get("name", config.setup.name),
        dict(m.get("info", {})),
    )
    sim = _simulation(configuration, resolved)
    sim.restore(state)
    frames = int(state["frames"])
    truncate_gsd(run_dir / TRAJECTORY, kept_frames(frames, resolved.trajectory_every, resolved.n_frames))
    truncate_observables(run_dir / OBSERVABLES, frames)
    at = Progress(
        frames,
        float(state["wall_s"]),
        float(state["front_x"]),
        float(state["front_time"]),
        int(state.get("progress_steps", 0)),
        int(state.get("progress_stages", 0)),
    )
    log.info("continuing %s from frame %d, t = %.4g ms", run_dir, frames, sim.time * resolved.params.time_unit * 1e3)
    return sim, resolved, at


def _simulation(configuration: Configuration, resolved: ResolvedRun) -> Simulation:
    r = resolved.config.run
    return Simulation(
        configuration,
        resolved.params,
        kernel=r.kernel,
        backend=r.backend,
        integrator=r.integrator,
        dt=resolved.dt,
        integrator_options=r.integrator_options,
        backend_options=r.backend_options,
    )


def _warn_if_code_changed(manifest: dict) -> None:
    """Warn when the code or the numerical libraries differ from those that started the run."""
    then, now_ = manifest.get("environment", {}), environment()
    short = lambda v: v[:12] if isinstance(v, str) and len(v) > 12 else v  # noqa: E731
    changed = [
        f"{key} {short(then.get(key))} -> {short(now_.get(key))}"
        for key in ("source_sha256", "numpy", "numba", "python")
        if then.get(key) != now_.get(key)
    ]
    if changed:
        log.warning("the code differs from the run's start (%s); the continuation may not be bit-identical", "; ".join(changed))


@contextlib.contextmanager
def _threads_of(manifest: dict | None) -> Iterator[None]:
    """Use the run's numba thread count while inside (the far-field sums depend on it in the last bits)."""
    import numba

    want = (manifest or {}).get("environment", {}).get("numba_threads")
    have = numba.get_num_threads()
    if not want or want == have:
        yield
        return
    if want > numba.config.NUMBA_NUM_THREADS:
        log.warning("the original run used %d threads and this machine allows %d; results may differ in the last bits", want, have)
        yield
        return
    numba.set_num_threads(int(want))
    log.info("using %d threads, as the original run did", want)
    try:
        yield
    finally:
        numba.set_num_threads(have)


# ----------------------------------------------------------------------------- the run itself


class _Stop(Exception):
    """Raised from the progress callback when a stop was requested (Ctrl-C or SIGTERM)."""


@contextlib.contextmanager
def _stop_on_signals() -> Iterator[dict]:
    """First Ctrl-C / SIGTERM: stop at the next frame. A second one: stop at once.  (Main thread only.)"""
    flag = {"stop": False}
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        if flag["stop"]:
            raise KeyboardInterrupt
        flag["stop"] = True
        log.warning("stopping after the current frame, with a checkpoint (press Ctrl-C again to stop at once)")

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield flag
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _file_log(run_dir: Path) -> logging.Handler | None:
    try:
        handler = logging.FileHandler(run_dir / RUN_LOG, encoding="utf-8")
    except OSError:
        return None
    handler.setLevel(logging.INFO)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    log.addHandler(handler)
    if log.level == logging.NOTSET or log.level > logging.INFO:
        log.setLevel(logging.INFO)
    return handler


def _execute(
    run_dir: Path,
    sim: Simulation,
    resolved: ResolvedRun,
    manifest: dict,
    resume_at: Progress | None,
    checkpoint_every: float,
    show_progress: bool,
    console: Any,
) -> None:
    """Run to t_end writing frames and checkpoints; record the outcome in the manifest."""
    tu = resolved.params.time_unit
    t_end_ms = resolved.config.run.t_end_ms
    old_level = log.level
    file_handler = _file_log(run_dir)
    recorder: RunRecorder | None = None
    bar = RunProgress(t_end_ms, quiet=not show_progress, console=console)
    resume_hint = f"continue it with: powdercloud run --resume {run_dir}"

    def set_status(**fields: Any) -> None:
        status = dict(manifest.get("status", {}))
        status.update(fields, updated=now())
        if recorder is not None:
            last = recorder.progress.front_time  # time of the last frame written
            status.update(
                frames=recorder.progress.frames,
                time_s=last * tu if math.isfinite(last) else None,
                wall_s=round(recorder.wall_s, 3),
            )
        manifest["status"] = status
        write_manifest(run_dir, manifest)

    def best_effort(fn) -> None:
        try:
            fn()
        except Exception:  # already failing: keep the first error
            log.debug("could not save the state after the error", exc_info=True)

    def save(state: str, message: str) -> None:
        if recorder is not None:
            best_effort(recorder.checkpoint)
            best_effort(lambda: set_status(state=state, message=message))

    front = functools.partial(front_position, radii=sim.config.radii, plane=sim.config.plane)
    try:
        with _stop_on_signals() as flag:
            recorder = RunRecorder(
                run_dir,
                sim,
                manifest["run_id"],
                checkpoint_every,
                front,
                resume=resume_at,
                trajectory_every=resolved.trajectory_every,
                last_frame=resolved.n_frames,
            )
            log.info("running %s, N = %d, to t = %g ms; writing %s", resolved.config.setup.name, sim.config.n, t_end_ms, run_dir)
            bar.start(sim.time * tu * 1e3, sim.step)

            status_at = recorder.checkpointed_frames

            def on_frame(t: float) -> None:
                nonlocal status_at
                bar.update(t * tu * 1e3, sim.step)
                if recorder.checkpointed_frames != status_at:  # a checkpoint: show watchers the progress
                    status_at = recorder.checkpointed_frames
                    set_status()
                if flag["stop"]:
                    raise _Stop

            sim.run(resolved.t_end, resolved.frame_interval, writers=[recorder], progress=on_frame)
            bar.stop()
            recorder.checkpoint()
    except (_Stop, KeyboardInterrupt):
        bar.stop()
        save("interrupted", "stopped by the user or a signal")
        t = recorder.progress.front_time * tu * 1e3 if recorder and math.isfinite(recorder.progress.front_time) else 0.0
        raise RunInterrupted(f"interrupted at t = {t:.4g} ms; {resume_hint}", str(run_dir)) from None
    except SimulationError as exc:
        bar.stop()
        save("failed", str(exc))
        raise RunFailed(
            f"the run failed at t = {sim.time * tu * 1e3:.4g} ms: {exc}; the frames before it are in {run_dir}"
        ) from None
    except OSError as exc:
        bar.stop()
        reason = f"{exc.strerror or exc}"
        if recorder is not None:
            best_effort(recorder.checkpoint)
        best_effort(lambda: set_status(state="interrupted", message=reason))
        what = f" ({exc.filename})" if exc.filename else ""
        if exc.errno == errno.ENOSPC:
            raise RunError(
                f"no space left on device while writing the run in {run_dir}{what}; free some space, then {resume_hint}"
            ) from None
        raise RunError(f"writing the run in {run_dir} failed{what}: {reason}; fix that, then {resume_hint}") from None
    except BaseException:
        bar.stop()
        save("interrupted", "internal error")
        raise
    finally:
        if recorder is not None:
            recorder.close()
        if file_handler is not None:
            log.removeHandler(file_handler)
            file_handler.close()
            log.setLevel(old_level)
    set_status(state="finished", finished=now())
    log.info("finished %s: %d frames to t = %g ms", run_dir, recorder.progress.frames, t_end_ms)
