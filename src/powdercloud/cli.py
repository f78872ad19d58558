"""The ``powdercloud`` command: run a simulation, continue an interrupted one, summarise a run folder.

    powdercloud run                       the paper's circle at a_p = 5 mm, N = 2000, to 5 ms
    powdercloud run triangle --n 500      another set-up, with options
    powdercloud run examples/circle.toml  a configuration file
    powdercloud run DIR/manifest.json --out NEW   repeat a run from its manifest
    powdercloud run --resume DIR          continue an interrupted run, bit for bit
    powdercloud info DIR                  what a run folder holds

Errors are one line, ``error: what; how to fix``, with exit status 2 for anything the user can fix
(options, files, folders, disk space), 1 for a run that failed physically, 130 for an interrupted
run; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import logging
import math
import os
import shlex
import shutil
import signal
import sys
import threading
import uuid
from pathlib import Path
from typing import Annotated, Any, Callable, Optional

import numpy as np
import typer

from . import io as rio
from .config import (
    DEFAULT_T_END_MS,
    FRAMES_PER_RUN,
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
from .integrate import SimulationError
from .mobility import KERNELS
from .progress import RunProgress, format_duration
from .setups import SETUPS, Configuration
from .simulation import INTEGRATORS, Simulation

__all__ = ["app", "main"]

log = logging.getLogger("powdercloud")

EXIT_USAGE = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130

_EXIT_HELP = (
    "Exit status: 0 done; 1 the run failed physically (e.g. it became unstable); 2 a usage error "
    "(bad option or file, output folder not writable, disk full); 130 interrupted (continue with --resume)."
)

class _App(typer.Typer):
    """The typer app, with the parser's own usage errors (bad option values, unknown options) on one
    line like every other error, when run as the ``powdercloud`` command."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if args or "standalone_mode" in kwargs:  # called programmatically: typer's behaviour
            return super().__call__(*args, **kwargs)
        kwargs.setdefault("prog_name", "powdercloud")
        try:
            rv = super().__call__(standalone_mode=False, **kwargs)
        except Exception as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":
                exc.show()  # type: ignore[attr-defined]
                sys.exit(0)
            if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):  # a usage error of the parser
                ctx = getattr(exc, "ctx", None)
                where = ctx.command_path if ctx is not None else "powdercloud"
                message = " ".join(str(exc.format_message()).split()).rstrip(".")
                typer.echo(f"error: {message}; see '{where} --help'", err=True)
                sys.exit(exc.exit_code)
            if type(exc).__name__ == "Abort":
                typer.echo("error: aborted", err=True)
                sys.exit(EXIT_FAILED)
            raise
        sys.exit(rv if isinstance(rv, int) else 0)


app = _App(
    name="powdercloud",
    help=(
        "Simulate powder-snow-avalanche-like granular flows in a viscous fluid on a slope "
        "(Niiya, Awazu & Nishimori 2020). Start with 'powdercloud run', then 'powdercloud info DIR'."
    ),
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def main() -> None:  # pragma: no cover - for python -m powdercloud.cli
    app()


class CliError(Exception):
    """An error for the user: a one-line message (what; how to fix) and an exit status."""

    def __init__(self, message: str, code: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.code = code


# ----------------------------------------------------------------------------- logging and errors


@contextlib.contextmanager
def _session(quiet: bool, debug: bool):
    """Logging to standard error for one command, and the translation of errors into one line."""
    from rich.console import Console
    from rich.logging import RichHandler

    console = Console(stderr=True)
    level = logging.DEBUG if debug else logging.WARNING if quiet else logging.INFO
    handler: logging.Handler
    if console.is_terminal:  # above the progress bar
        handler = RichHandler(console=console, show_path=False, show_time=False, rich_tracebacks=False, markup=False)
        handler.setFormatter(logging.Formatter("%(message)s"))
    else:  # plain lines for batch logs
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(levelname)s: %(message)s"))
    handler.setLevel(level)
    log.addHandler(handler)
    old_level = log.level
    log.setLevel(logging.DEBUG)
    log.propagate = False
    try:
        yield console
    except (typer.Exit, typer.Abort):
        raise
    except BaseException as exc:  # noqa: BLE001 - every error becomes one line
        if isinstance(exc, SystemExit):
            raise
        if debug:
            raise
        message, code = _describe(exc)
        typer.echo(f"error: {' '.join(message.split())}", err=True)
        raise typer.Exit(code) from None
    finally:
        log.removeHandler(handler)
        log.setLevel(old_level)


def _describe(exc: BaseException) -> tuple[str, int]:
    """The one-line message and exit status for an exception."""
    if isinstance(exc, CliError):
        return str(exc), exc.code
    if isinstance(exc, SimulationError):
        return f"the run failed: {exc}", EXIT_FAILED
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted", EXIT_INTERRUPTED
    if isinstance(exc, OSError):
        what = f" {exc.filename}" if exc.filename else ""
        if exc.errno == errno.ENOSPC:
            return f"no space left on device writing{what}; free some space and try again", EXIT_USAGE
        return f"cannot access{what}: {exc.strerror or exc}; check the path and its permissions", EXIT_USAGE
    if isinstance(exc, (ConfigError, rio.RunFolderError, rio.CheckpointError)):
        return str(exc), EXIT_USAGE
    if isinstance(exc, (ValueError, RuntimeError)):
        msg = str(exc)
        if ";" not in msg:
            msg += "; check the options (powdercloud run --help)"
        return msg, EXIT_USAGE
    return (
        f"internal error ({type(exc).__name__}: {exc}); rerun with --debug for the traceback and please report it",
        EXIT_FAILED,
    )


# ----------------------------------------------------------------------------- options

_CLI_LABELS = {
    "setup.name": "set-up",
    "setup.n": "--n",
    "setup.seed": "--seed",
    "setup.replica": "--replica",
    "setup.size_mm": "--size-mm",
    "setup.reading": "--reading",
    "setup.aspect": "--aspect",
    "setup.plane": "--plane",
    "setup.units": "--units",
    "physics.a_p_mm": "--a-p-mm",
    "physics.theta_deg": "--theta-deg",
    "run.t_end_ms": "--t-end-ms",
    "run.frame_interval_ms": "--frame-interval-ms",
    "run.dt_s": "--dt",
    "run.kernel": "--kernel",
    "run.integrator": "--integrator",
    "run.force": "--force",
}

_TARGET_HELP = (
    "What to run: a set-up (circle, rectangle, triangle; default circle), a CONFIG.toml (see examples/), "
    "a run's manifest.json (repeats that run), or an initial-state file of columns 'x y radius' "
    "(plane xy or xz; see --plane, --units). Options given here override the file's values."
)


def _opt(*names: str, help: str, **kw: Any) -> Any:
    return typer.Option(*names, help=help, show_default=False, **kw)


_GEOMETRY = "Set-up"
_TIME = "Time"
_OUTPUT = "Output"
_METHOD = "Method"


@app.command(epilog=_EXIT_HELP)
def run(
    target: Annotated[
        Optional[str], typer.Argument(metavar="[SETUP|CONFIG.toml|MANIFEST.json|STATE.txt]", help=_TARGET_HELP, show_default=False)
    ] = None,
    a_p_mm: Annotated[
        Optional[float],
        _opt("--a-p-mm", help="Mean particle radius a_p [mm], > 0. Default 5 (the paper runs 1, 2.5 and 5).", rich_help_panel=_GEOMETRY),
    ] = None,
    n: Annotated[
        Optional[int], _opt("--n", "-n", help="Number of particles N, >= 1. Default 2000.", rich_help_panel=_GEOMETRY)
    ] = None,
    seed: Annotated[
        Optional[int], _opt("--seed", help="Random seed of the packing, >= 0. Default 0.", rich_help_panel=_GEOMETRY)
    ] = None,
    replica: Annotated[
        Optional[int],
        _opt("--replica", help="Replica: an independent packing for the same seed, >= 0. Default 0.", rich_help_panel=_GEOMETRY),
    ] = None,
    size_mm: Annotated[
        Optional[float],
        _opt(
            "--size-mm",
            help="Set-up size [mm]: circle radius R, rectangle width W, triangle depth D. Default the paper's for "
            "a_p (R 340, W 1700, D 600 mm at 5 mm; sizes in units of a_p as at 5 mm for other radii), "
            "scaled to keep the area fraction when N is not 2000.",
            rich_help_panel=_GEOMETRY,
        ),
    ] = None,
    reading: Annotated[
        Optional[str],
        _opt(
            "--reading",
            help="Rectangle only: W is the half-width ('half': y in [-W, W], length 20 a_p) or the full width "
            "('full': length for area fraction 0.5). Default half.",
            rich_help_panel=_GEOMETRY,
        ),
    ] = None,
    aspect: Annotated[
        Optional[str],
        _opt(
            "--aspect",
            help="Triangle only: D is the height of the front face ('front': base 2D) or the base "
            "('base': front face 2D). Default front.",
            rich_help_panel=_GEOMETRY,
        ),
    ] = None,
    plane: Annotated[
        Optional[str],
        _opt(
            "--plane",
            help="Initial-state file only: the file's coordinates, 'xy' (in the slope's plane) or 'xz' "
            "(cross-section, slope z = 0 a wall), or 'xyz'. Default xy.",
            rich_help_panel=_GEOMETRY,
        ),
    ] = None,
    units: Annotated[
        Optional[str],
        _opt("--units", help="Initial-state file only: its length unit, 'm' or 'a_p'. Default m.", rich_help_panel=_GEOMETRY),
    ] = None,
    theta_deg: Annotated[
        Optional[float],
        _opt("--theta-deg", help="Slope angle theta [deg], strictly between 0 and 90. Default 45.", rich_help_panel=_GEOMETRY),
    ] = None,
    t_end_ms: Annotated[
        Optional[float],
        _opt(
            "--t-end-ms",
            help=f"Simulated time [ms], > 0. Default the paper's for a_p: 5, 10, 20 ms for 5, 2.5, 1 mm; "
            f"else {DEFAULT_T_END_MS:g} ms.",
            rich_help_panel=_TIME,
        ),
    ] = None,
    frame_interval_ms: Annotated[
        Optional[float],
        _opt(
            "--frame-interval-ms",
            help=f"Time between saved frames [ms], > 0 and <= t_end. Default t_end / {FRAMES_PER_RUN}.",
            rich_help_panel=_TIME,
        ),
    ] = None,
    dt: Annotated[
        Optional[float],
        _opt(
            "--dt",
            help="Time step [s], > 0. Default the integrator's stable default for the set-up's plane "
            "(half the measured explicit-Euler limit: 9.1e-8 s for circle and rectangle, 3.6e-8 s for the "
            "triangle at a_p = 5 mm; it scales with a_p). A step above 2 x the default (the stability "
            "limit) is refused unless --force. The step is shortened to divide the frame interval.",
            rich_help_panel=_TIME,
        ),
    ] = None,
    force: Annotated[
        bool, _opt("--force", help="Run even with --dt above 2 x the default (may become unstable).", rich_help_panel=_TIME)
    ] = False,
    kernel: Annotated[
        Optional[str],
        _opt(
            "--kernel",
            help=f"Hydrodynamic kernel: {', '.join(KERNELS)} (paper: the paper's Eq. 3 tensor; rpy: symmetric "
            "Rotne-Prager-Yamakawa; none: no drag coupling, the paper's control). Default paper.",
            rich_help_panel=_METHOD,
        ),
    ] = None,
    integrator: Annotated[
        Optional[str],
        _opt("--integrator", help=f"Time integrator: {', '.join(INTEGRATORS)}. Default euler.", rich_help_panel=_METHOD),
    ] = None,
    out: Annotated[
        Optional[Path],
        _opt(
            "--out",
            "-o",
            help="Output folder. Default runs/<setup>-<a_p>mm-seed<seed> (with -r<replica> for replica > 0), "
            "relative to the current folder.",
            rich_help_panel=_OUTPUT,
        ),
    ] = None,
    overwrite: Annotated[
        bool,
        _opt(
            "--overwrite",
            help="Replace a run already in the output folder (removes only the files a run writes). "
            "Without it an existing run is never touched.",
            rich_help_panel=_OUTPUT,
        ),
    ] = False,
    resume: Annotated[
        Optional[Path],
        _opt(
            "--resume",
            metavar="DIR",
            help="Continue the interrupted run in DIR from its last checkpoint to its t_end; the result is "
            "bit-identical to an uninterrupted run. Takes no set-up, physics or time options.",
            rich_help_panel=_OUTPUT,
        ),
    ] = None,
    checkpoint_every: Annotated[
        float,
        _opt(
            "--checkpoint-every",
            help="Wall-clock seconds between checkpoints, >= 0 (taken at the next frame; 0: every frame). "
            "A checkpoint is also written at the end and on Ctrl-C. Default 60.",
            rich_help_panel=_OUTPUT,
        ),
    ] = 60.0,
    dry_run: Annotated[
        bool, _opt("--dry-run", help="Check and resolve everything, print the settings, write nothing.", rich_help_panel=_OUTPUT)
    ] = False,
    quiet: Annotated[
        bool,
        _opt("--quiet", "-q", help="No progress bar or info messages (batch jobs); warnings and errors still show."),
    ] = False,
    debug: Annotated[bool, _opt("--debug", help="Debug messages, and a full traceback on errors.")] = False,
) -> None:
    """Run a simulation (default: the paper's circle at a_p = 5 mm, N = 2000, to t = 5 ms).

    Writes into the output folder: manifest.json (every resolved parameter, versions, command),
    config.toml, trajectory.gsd (frames in SI, double precision), observables.csv (one row per
    frame) and checkpoints. Ctrl-C stops at the next frame with a checkpoint; continue with --resume.
    """
    with _session(quiet, debug) as console:
        if not (math.isfinite(checkpoint_every) and checkpoint_every >= 0):
            raise CliError(f"--checkpoint-every = {checkpoint_every!r}: must be >= 0 seconds; give e.g. 60")
        given = {
            "setup.n": n,
            "setup.seed": seed,
            "setup.replica": replica,
            "setup.size_mm": size_mm,
            "setup.reading": reading,
            "setup.aspect": aspect,
            "setup.plane": plane,
            "setup.units": units,
            "physics.a_p_mm": a_p_mm,
            "physics.theta_deg": theta_deg,
            "run.t_end_ms": t_end_ms,
            "run.frame_interval_ms": frame_interval_ms,
            "run.dt_s": dt,
            "run.kernel": kernel,
            "run.integrator": integrator,
            "run.force": force or None,
        }
        given = {k: v for k, v in given.items() if v is not None}
        if resume is not None:
            extra = [_CLI_LABELS[k] for k in given]
            if target is not None:
                extra.insert(0, repr(target))
            if out is not None:
                extra.append("--out")
            if overwrite:
                extra.append("--overwrite")
            if dry_run:
                extra.append("--dry-run")
            if extra:
                raise CliError(
                    f"{', '.join(extra)} cannot be used with --resume: a run continues with the settings in its "
                    f"manifest; to change them start a new run, e.g. powdercloud run {resume}/manifest.json --out NEW_DIR"
                )
            _resume(Path(resume), checkpoint_every, quiet, console)
        else:
            _start(target, given, out, overwrite, checkpoint_every, dry_run, quiet, console)


# ----------------------------------------------------------------------------- starting a run


def _set(d: dict, dotted: str, value: Any) -> None:
    table, field = dotted.split(".")
    d.setdefault(table, {})[field] = value


def _load_target(target: str | None) -> tuple[dict[str, Any], str | None, dict[str, Any] | None]:
    """The configuration a target names, as a dict; the source to name in errors; the manifest if any."""
    if target is None or target in SETUPS:
        return {"setup": {"name": target or "circle"}}, None, None
    path = Path(target)
    if path.is_dir():
        if (path / rio.MANIFEST).exists():
            raise CliError(
                f"{path} is a run folder; continue it with: powdercloud run --resume {path}, or repeat it "
                f"with: powdercloud run {path / rio.MANIFEST} --out NEW_DIR"
            )
        raise CliError(f"{path} is a folder, not a set-up or file; give circle, rectangle, triangle or a file")
    if path.suffix.lower() == ".toml":
        return load_config(path).to_dict(), str(path), None
    if path.suffix.lower() == ".json":
        manifest = rio.read_manifest(path)
        data = dict(manifest.get("config", {}))
        setup = dict(data.get("setup", {}))
        if setup.get("path") and not Path(setup["path"]).is_absolute():
            setup["path"] = str((path.parent / setup["path"]).resolve())
        data["setup"] = setup
        return data, str(path), manifest
    if path.exists():
        return {"setup": {"name": "file", "path": str(path.resolve())}}, None, None
    raise CliError(
        f"unknown set-up {target!r}; choose one of {', '.join(SETUPS)}, or give a CONFIG.toml, a run's "
        "manifest.json or an initial-state file that exists"
    )


def _default_out(config: RunConfig) -> Path:
    s = config.setup
    stem = Path(s.path).stem if s.name == "file" and s.path else s.name
    name = f"{stem}-{config.physics.a_p_mm:g}mm-seed{s.seed}"
    if s.replica:
        name += f"-r{s.replica}"
    return Path("runs") / name


def _check_options(config: RunConfig, given: dict[str, Any]) -> None:
    name = config.setup.name
    only = {
        "setup.reading": ("rectangle",),
        "setup.aspect": ("triangle",),
        "setup.plane": ("file",),
        "setup.units": ("file",),
        "setup.size_mm": tuple(SETUPS),
        "setup.n": tuple(SETUPS),
        "setup.seed": tuple(SETUPS),
        "setup.replica": tuple(SETUPS),
    }
    for key, setups_ok in only.items():
        if key in given and name not in setups_ok:
            what = "an initial-state file" if setups_ok == ("file",) else " or ".join(setups_ok)
            raise CliError(f"{_CLI_LABELS[key]} applies to {what} only, not to set-up {name!r}; leave it out")


def _fingerprint(config: Configuration) -> str:
    import hashlib

    h = hashlib.sha256()
    h.update(np.ascontiguousarray(config.positions, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(config.radii, dtype=np.float64).tobytes())
    return h.hexdigest()


def _build(config: RunConfig, labels: dict[str, str]) -> tuple[ResolvedRun, Configuration, Simulation]:
    """Resolve the configuration, build the initial state and the simulation (nothing is written)."""
    resolved = resolve(config, plane_of(config.setup), labels)
    configuration = make_configuration(resolved.config.setup, resolved.params)
    sim = Simulation(
        configuration, resolved.params, kernel=resolved.config.run.kernel, integrator=resolved.config.run.integrator, dt=resolved.dt
    )
    if configuration.n != resolved.config.setup.n:
        setup = resolved.config.setup.model_copy(update={"n": configuration.n})
        resolved = dataclasses.replace(resolved, config=resolved.config.model_copy(update={"setup": setup}))
    return resolved, configuration, sim


def _start(target, given, out, overwrite, checkpoint_every, dry_run, quiet, console) -> None:
    data, source, manifest = _load_target(target)
    for key, value in given.items():
        _set(data, key, value)
    labels = {k: v for k, v in _CLI_LABELS.items() if k in given}
    labels.update({"setup.name": "set-up", "run.force": "--force"})
    config = config_from_dict(data, source or "options", labels) if source else _validate_cli(data, labels)
    _check_options(config, given)
    threads = _match_threads(manifest) if manifest is not None else None
    try:
        resolved, configuration, sim = _build(config, labels)
        if manifest is not None:
            old = manifest.get("setup", {}).get("initial_state_sha256")
            if old and old != _fingerprint(configuration):
                log.warning(
                    "the initial state differs from that of the original run (the set-up code or its options "
                    "changed); the run will not repeat it exactly"
                )
        run_dir = Path(out) if out is not None else _default_out(resolved.config)
        _log_settings(resolved, configuration, run_dir)
        if dry_run:
            typer.echo(_settings_text(resolved, configuration, run_dir))
            return
        setup = resolved.config.setup
        state_file = Path(setup.path).read_bytes() if setup.name == "file" else None  # before --overwrite
        lock = _prepare_folder(run_dir, overwrite, resolved, configuration)
        try:
            command = _command(target, given, run_dir, checkpoint_every)
            manifest_out = _write_run_files(run_dir, resolved, configuration, command, state_file, source_manifest=manifest)
            _execute(run_dir, sim, resolved, manifest_out, None, checkpoint_every, quiet, console)
        finally:
            lock.release()
    finally:
        if threads is not None:
            _restore_threads(threads)


def _validate_cli(data: dict, labels: dict[str, str]) -> RunConfig:
    try:
        return config_from_dict(data, "", labels)
    except ConfigError as exc:
        raise CliError(str(exc).removeprefix(": ")) from exc


def _prepare_folder(run_dir: Path, overwrite: bool, resolved: ResolvedRun, configuration: Configuration) -> rio.RunLock:
    """Make ``run_dir`` ready for a new run and lock it: refuse to replace a run unless asked, check it is
    writable, remove the old run's files under the lock (--overwrite)."""
    if run_dir.exists() and not run_dir.is_dir():
        raise CliError(f"output folder {run_dir} exists and is not a folder; choose another with --out")
    ours = [p for p in run_dir.glob("*") if p.name in rio.RUN_FILES or p.name.startswith("initial_state")] if run_dir.is_dir() else []
    if ours and not overwrite:
        state = "a run"
        with contextlib.suppress(Exception):
            state = f"a {rio.read_manifest(run_dir)['status']['state']} run"
        cont = "" if state == "a finished run" else f"continue it with --resume {run_dir}, "
        raise CliError(
            f"{run_dir} already holds {state}; {cont}replace it with --overwrite, or choose another folder with --out"
        )
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / f".write-test-{os.getpid()}"
        probe.write_bytes(b"ok")
        probe.unlink()
    except OSError as exc:
        raise CliError(
            f"output folder {run_dir} is not writable ({exc.strerror or exc}); choose another with --out"
        ) from None
    lock = rio.RunLock(run_dir)
    if not lock.acquire():
        raise CliError(f"{run_dir} is in use by another powdercloud process; wait for it or stop it")
    if ours:
        try:
            for p in ours:
                p.unlink()
            rio.remove_temporaries(run_dir)
        except BaseException:
            lock.release()
            raise
        log.info("removed the previous run in %s (--overwrite)", run_dir)
    need = (resolved.n_frames + 1) * configuration.n * 6 * 8 * 1.1
    free = shutil.disk_usage(run_dir).free
    if free < need:
        log.warning(
            "only %.3g MB free in %s; the trajectory needs about %.3g MB (the run stops cleanly if the disk fills)",
            free / 1e6,
            run_dir,
            need / 1e6,
        )
    return lock


def _write_run_files(
    run_dir: Path,
    resolved: ResolvedRun,
    configuration: Configuration,
    command: str,
    state_file: bytes | None = None,
    source_manifest: dict | None = None,
) -> dict:
    """Write manifest.json, config.toml and (for a file set-up) the copy of the initial state."""
    config = resolved.config
    setup = config.setup
    if setup.name == "file":
        src = Path(setup.path)
        copy = run_dir / f"initial_state{src.suffix or '.txt'}"
        rio.atomic_write(copy, state_file if state_file is not None else src.read_bytes())
        config = config.model_copy(update={"setup": setup.model_copy(update={"path": copy.name})})
        resolved = dataclasses.replace(resolved, config=config)
    a_p = resolved.params.a_p
    info = {k: v for k, v in configuration.info.items()}
    info_si = {k: v * a_p for k, v in configuration.info.items() if isinstance(v, float) and k != "area"}
    if "area" in configuration.info:
        info_si["area"] = configuration.info["area"] * a_p**2
    manifest = {
        "format": rio.MANIFEST_FORMAT,
        "format_version": rio.MANIFEST_VERSION,
        "run_id": uuid.uuid4().hex,
        "created": rio.now(),
        "command": command,
        "argv": list(sys.argv),
        "cwd": os.getcwd(),
        "repeat": f"powdercloud run {run_dir / rio.MANIFEST} --out NEW_DIR",
        "config": config.to_dict(),
        "setup": {
            "name": configuration.name if setup.name != "file" else "file",
            "plane": configuration.plane,
            "n": configuration.n,
            "seed": setup.seed,
            "replica": setup.replica,
            "info": info,
            "info_si": info_si,
            "initial_state_sha256": _fingerprint(configuration),
            "initial_state_file": setup.path if setup.name == "file" else None,
        },
        "resolved": resolved.summary(),
        "files": {
            "trajectory": rio.TRAJECTORY,
            "observables": rio.OBSERVABLES,
            "config": rio.CONFIG,
            "checkpoint": rio.CHECKPOINT,
            "log": rio.RUN_LOG,
        },
        "trajectory_layout": {
            "particles/position": "m, (N, 3); plane xy: (x, y, 0); plane xz: (x, 0, z); x down the slope",
            "particles/velocity": "m/s, (N, 3), mapped like positions",
            "particles/diameter": "m (2 a_i), frame 0",
            "configuration/step": "integration steps so far",
            "configuration/box": "m, centred on the origin, enclosing every particle (2D, L_z = 0, for plane xy)",
            "log/powdercloud/time": "s",
            "log/powdercloud/time_reduced": "units of mu a_p / k_n",
            "log/powdercloud/max_overlap": "m (largest overlap a_i + a_j - r_ij, or with the slope)",
        },
        "observables_columns": list(rio.OBSERVABLE_COLUMNS),
        "environment": rio.environment(),
        "status": {"state": "running", "started": rio.now(), "pid": os.getpid(), "frames": 0, "sessions": 1},
    }
    if source_manifest is not None:
        manifest["repeats"] = {"run_id": source_manifest.get("run_id"), "created": source_manifest.get("created")}
    rio.write_manifest(run_dir, manifest)
    header = (
        f"powdercloud run configuration, resolved ({rio.now()}).\n"
        f"Repeat this run with: powdercloud run {run_dir / rio.CONFIG} --out NEW_DIR"
    )
    rio.atomic_write(run_dir / rio.CONFIG, dump_config(config, header=header).encode())
    return manifest


def _command(target: str | None, given: dict[str, Any], run_dir: Path, checkpoint_every: float) -> str:
    """The ``powdercloud run`` command line equivalent to this invocation."""
    words = ["powdercloud", "run"]
    if target is not None:
        words.append(str(target))
    for key, value in given.items():
        if key == "run.force":
            words.append("--force")
        else:
            words += [_CLI_LABELS[key], str(value)]
    words += ["--out", str(run_dir)]
    if checkpoint_every != 60.0:
        words += ["--checkpoint-every", f"{checkpoint_every:g}"]
    return shlex.join(words)


def _settings_text(resolved: ResolvedRun, configuration: Configuration, run_dir: Path) -> str:
    s = resolved.summary()
    c = resolved.config
    p = resolved.params
    lines = [
        f"set-up     {c.setup.name} (plane {resolved.plane}), N = {configuration.n}, seed {c.setup.seed}, replica {c.setup.replica}",
        f"a_p        {c.physics.a_p_mm:g} mm, theta = {p.theta_deg:g} deg, gamma = {p.gamma:.4g}, v_s = {p.v_s:.4g} m/s",
        f"time       t_end = {c.run.t_end_ms:g} ms, frames every {c.run.frame_interval_ms:g} ms ({s['n_frames']} frames), "
        f"dt = {s['dt_s']:.4g} s ({s['n_steps']} steps)",
        f"method     kernel {c.run.kernel}, integrator {c.run.integrator}",
        f"output     {run_dir}",
    ]
    return "\n".join(lines)


def _log_settings(resolved: ResolvedRun, configuration: Configuration, run_dir: Path) -> None:
    for line in _settings_text(resolved, configuration, run_dir).splitlines():
        log.debug(line)


# ----------------------------------------------------------------------------- threads


def _match_threads(manifest: dict | None) -> int | None:
    """Use the run's numba thread count (the far-field sums depend on it in the last bits)."""
    import numba

    want = (manifest or {}).get("environment", {}).get("numba_threads")
    have = numba.get_num_threads()
    if not want or want == have:
        return None
    if want <= numba.config.NUMBA_NUM_THREADS:
        numba.set_num_threads(int(want))
        log.info("using %d threads, as the original run did", want)
        return have
    log.warning(
        "the original run used %d threads and this machine allows %d; results may differ in the last bits", want, have
    )
    return None


def _warn_if_code_changed(manifest: dict) -> None:
    """Warn when the code or the numerical libraries differ from those that started the run."""
    then, now = manifest.get("environment", {}), rio.environment()
    short = lambda v: v[:12] if isinstance(v, str) and len(v) > 12 else v  # noqa: E731
    changed = [
        f"{key} {short(then.get(key))} -> {short(now.get(key))}"
        for key in ("source_sha256", "numpy", "numba", "python")
        if then.get(key) != now.get(key)
    ]
    if changed:
        log.warning(
            "the code differs from the run's start (%s); the continuation may not be bit-identical", "; ".join(changed)
        )


def _restore_threads(threads: int) -> None:
    import numba

    numba.set_num_threads(threads)


# ----------------------------------------------------------------------------- resuming


def _resume(run_dir: Path, checkpoint_every: float, quiet: bool, console) -> None:
    if not run_dir.is_dir():
        raise CliError(f"--resume {run_dir}: no such folder; give the folder of an interrupted run")
    manifest = rio.read_manifest(run_dir)
    status = manifest.get("status", {})
    state_name = status.get("state")
    if state_name == "finished":
        typer.echo(f"{run_dir}: the run is already finished (t = {manifest['config']['run']['t_end_ms']:g} ms); nothing to do")
        return
    if state_name == "failed":
        raise CliError(
            f"the run in {run_dir} failed ({status.get('message', 'see run.log')}); continuing it would fail the same "
            "way; start it again with other settings (e.g. a smaller --dt) in a new folder"
        )
    lock = rio.RunLock(run_dir)
    if not lock.acquire():
        raise CliError(f"{run_dir} is in use by another powdercloud process; wait for it or stop it")
    threads = _match_threads(manifest)
    try:
        _warn_if_code_changed(manifest)
        rio.remove_temporaries(run_dir)
        data = dict(manifest["config"])
        setup = dict(data["setup"])
        if setup.get("path") and not Path(setup["path"]).is_absolute():
            setup["path"] = str((run_dir / setup["path"]).resolve())
        data["setup"] = setup
        config = config_from_dict(data, str(run_dir / rio.MANIFEST))
        resolved = resolve(config, manifest["setup"]["plane"])
        state, path, problems = rio.latest_checkpoint(run_dir)
        for p in problems:
            log.warning("%s; it is not used", p)
        if state is not None and state.get("run_id") != manifest.get("run_id"):
            raise CliError(f"checkpoint {path} belongs to another run; it is not used; start again with --overwrite")
        if state is None and problems:
            raise CliError(
                f"{problems[-1]} and no intact checkpoint is left, so the run cannot be continued; "
                f"start it again with: powdercloud run {run_dir / rio.MANIFEST} --out {run_dir} --overwrite"
            )
        kernel, integ = resolved.config.run.kernel, resolved.config.run.integrator
        if state is None:
            log.info("no checkpoint yet in %s: starting the run again from t = 0", run_dir)
            configuration = make_configuration(resolved.config.setup, resolved.params)
            if configuration.n != manifest["setup"]["n"] or _fingerprint(configuration) != manifest["setup"].get(
                "initial_state_sha256"
            ):
                raise CliError(
                    f"the initial state of {run_dir} cannot be rebuilt (the set-up code changed); start it again "
                    "in a new folder"
                )
            sim = Simulation(configuration, resolved.params, kernel=kernel, integrator=integ, dt=resolved.dt)
            for name in (rio.TRAJECTORY, rio.OBSERVABLES):
                with contextlib.suppress(FileNotFoundError):
                    (run_dir / name).unlink()
            progress = None
        else:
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
            sim = Simulation(configuration, resolved.params, kernel=kernel, integrator=integ, dt=resolved.dt)
            sim.restore(state)
            frames = int(state["frames"])
            rio.truncate_gsd(run_dir / rio.TRAJECTORY, frames)
            rio.truncate_observables(run_dir / rio.OBSERVABLES, frames)
            progress = rio.Progress(frames, float(state["wall_s"]), float(state["front_x"]), float(state["front_time"]))
            log.info(
                "continuing %s from frame %d, t = %.4g ms",
                run_dir,
                frames,
                sim.time * resolved.params.time_unit * 1e3,
            )
        status = dict(manifest.get("status", {}))
        status.update(state="running", pid=os.getpid(), resumed=rio.now(), sessions=int(status.get("sessions", 1)) + 1)
        status.pop("message", None)
        manifest["status"] = status
        rio.write_manifest(run_dir, manifest)
        _execute(run_dir, sim, resolved, manifest, progress, checkpoint_every, quiet, console)
    finally:
        lock.release()
        if threads is not None:
            _restore_threads(threads)


# ----------------------------------------------------------------------------- the run itself


class _Stop(Exception):
    """Raised from the progress callback when a stop was requested (Ctrl-C or SIGTERM)."""


@contextlib.contextmanager
def _stop_on_signals():
    """First Ctrl-C / SIGTERM: stop at the next frame. A second one: stop at once."""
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
        handler = logging.FileHandler(run_dir / rio.RUN_LOG, encoding="utf-8")
    except OSError:
        return None
    handler.setLevel(logging.INFO)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    log.addHandler(handler)
    return handler


def _execute(
    run_dir: Path,
    sim: Simulation,
    resolved: ResolvedRun,
    manifest: dict,
    resume: rio.Progress | None,
    checkpoint_every: float,
    quiet: bool,
    console,
) -> None:
    """Run to t_end writing frames and checkpoints; record the outcome in the manifest."""
    tu = resolved.params.time_unit
    t_end_ms = resolved.config.run.t_end_ms
    file_handler = _file_log(run_dir)
    recorder = None
    progress = RunProgress(t_end_ms, quiet=quiet, console=console)
    resume_hint = f"continue it with: powdercloud run --resume {run_dir}"

    def set_status(**fields: Any) -> None:
        status = dict(manifest.get("status", {}))
        status.update(fields, updated=rio.now())
        if recorder is not None:
            last = recorder.progress.front_time  # time of the last frame written
            status.update(
                frames=recorder.progress.frames,
                time_s=last * tu if math.isfinite(last) else None,
                wall_s=round(recorder.wall_s, 3),
            )
        manifest["status"] = status
        rio.write_manifest(run_dir, manifest)

    def best_effort(fn: Callable[[], None]) -> None:
        try:
            fn()
        except Exception:  # already failing: keep the first error
            log.debug("could not save the state after the error", exc_info=True)

    try:
        with _stop_on_signals() as flag:
            recorder = rio.RunRecorder(run_dir, sim, manifest["run_id"], checkpoint_every, resume=resume)
            log.info(
                "running %s, N = %d, to t = %g ms; writing %s",
                resolved.config.setup.name,
                sim.config.n,
                t_end_ms,
                run_dir,
            )
            progress.start(sim.time * tu * 1e3, sim.step)

            def on_frame(t: float) -> None:
                progress.update(t * tu * 1e3, sim.step)
                if flag["stop"]:
                    raise _Stop

            sim.run(resolved.t_end, resolved.frame_interval, writers=[recorder], progress=on_frame)
            progress.stop()
            recorder.checkpoint()
    except (_Stop, KeyboardInterrupt):
        progress.stop()
        if recorder is not None:
            best_effort(recorder.checkpoint)
            best_effort(lambda: set_status(state="interrupted", message="stopped by the user or a signal"))
        t = recorder.progress.front_time * tu * 1e3 if recorder and math.isfinite(recorder.progress.front_time) else 0.0
        raise CliError(f"interrupted at t = {t:.4g} ms; {resume_hint}", EXIT_INTERRUPTED) from None
    except SimulationError as exc:
        progress.stop()
        if recorder is not None:
            best_effort(recorder.checkpoint)
            failure = str(exc)
            best_effort(lambda: set_status(state="failed", message=failure))
        raise CliError(
            f"the run failed at t = {sim.time * tu * 1e3:.4g} ms: {exc}; the frames before it are in {run_dir}",
            EXIT_FAILED,
        ) from None
    except OSError as exc:
        progress.stop()
        if recorder is not None:
            best_effort(recorder.checkpoint)
        reason = f"{exc.strerror or exc}"
        best_effort(lambda: set_status(state="interrupted", message=reason))
        what = f" ({exc.filename})" if exc.filename else ""
        if exc.errno == errno.ENOSPC:
            raise CliError(
                f"no space left on device while writing the run in {run_dir}{what}; free some space, then {resume_hint}"
            ) from None
        raise CliError(f"writing the run in {run_dir} failed{what}: {exc.strerror or exc}; fix that, then {resume_hint}") from None
    except BaseException:
        progress.stop()
        if recorder is not None:
            best_effort(recorder.checkpoint)
            best_effort(lambda: set_status(state="interrupted", message="internal error"))
        raise
    finally:
        if recorder is not None:
            recorder.close()
        if file_handler is not None:
            log.removeHandler(file_handler)
            file_handler.close()
    set_status(state="finished", finished=rio.now())
    frames = recorder.progress.frames
    typer.echo(
        f"finished {run_dir}: {frames} frames to t = {t_end_ms:g} ms in {format_duration(recorder.wall_s)}; "
        f"summary: powdercloud info {run_dir}"
    )


# ----------------------------------------------------------------------------- info


@app.command(epilog="Exit status: 0 done; 2 not a run folder or unreadable.")
def info(
    run_dir: Annotated[Path, typer.Argument(metavar="DIR", help="A run folder written by 'powdercloud run'.", show_default=False)],
    debug: Annotated[bool, _opt("--debug", help="Full traceback on errors.")] = False,
) -> None:
    """Summarise a finished or interrupted run: set-up, N, a_p, gamma, progress, frames, wall time, front speed, status."""
    with _session(False, debug):
        typer.echo(_info_text(run_dir))


def _info_text(run_dir: Path) -> str:
    if not run_dir.is_dir():
        raise CliError(f"{run_dir}: no such folder; give a run folder written by powdercloud run")
    m = rio.read_manifest(run_dir)
    cfg, setup, res, status = m["config"], m["setup"], m["resolved"], dict(m.get("status", {}))
    state = status.get("state", "?")
    lock_busy = rio.RunLock(run_dir).held_elsewhere() if os.access(run_dir, os.W_OK) else False
    ckpt, ckpt_path, problems = rio.latest_checkpoint(run_dir)
    rows = []
    table = run_dir / rio.OBSERVABLES
    if table.exists():
        try:
            rows = rio.read_observables(table)
        except Exception as exc:  # a torn last line from a killed run: report what can be read
            problems.append(f"{table} is unreadable ({exc})")
    if state == "running" and not lock_busy:
        state_text = f"interrupted (the process stopped without finishing); continue with: powdercloud run --resume {run_dir}"
    elif state == "running":
        state_text = f"running (pid {status.get('pid', '?')})"
    elif state == "interrupted":
        state_text = f"interrupted ({status.get('message', '')}); continue with: powdercloud run --resume {run_dir}"
    elif state == "failed":
        state_text = f"failed: {status.get('message', '')}"
    else:
        state_text = state
    t_end_ms = float(cfg["run"]["t_end_ms"])
    last = rows[-1] if rows else None
    t_ms = (last["time_s"] or 0.0) * 1e3 if last else 0.0
    phys = res["physics_si"]
    wall = last["wall_s"] if last and last.get("wall_s") is not None else status.get("wall_s")
    lines = [
        f"run        {run_dir}",
        f"status     {state_text}",
        f"set-up     {setup['name']} (plane {setup['plane']}), N = {setup['n']}, "
        + (
            f"from {setup.get('initial_state_file')}"
            if setup["name"] == "file"
            else f"seed {setup['seed']}, replica {setup['replica']}"
        ),
        f"a_p        {cfg['physics']['a_p_mm']:g} mm; gamma = {res['gamma']:.4g}; v_s = {res['v_s_m_s']:.4g} m/s; "
        f"theta = {phys['theta_deg']:g} deg",
        f"method     kernel {res['kernel']}, integrator {res['integrator']}, dt = {res['dt_s']:.4g} s",
        f"progress   t = {t_ms:.4g} / {t_end_ms:g} ms ({100 * t_ms / t_end_ms:.0f}%)"
        + (f", step {last['step']}" if last else ""),
        f"frames     {len(rows)} of {res['n_frames']} written"
        + (f"; checkpoint at frame {ckpt['frames']} (t = {ckpt['time'] * res['time_unit_s'] * 1e3:.4g} ms)" if ckpt else "; no checkpoint"),
        f"wall time  {format_duration(float(wall)) if wall is not None else '-'}",
    ]
    speed = None
    for row in reversed(rows):
        if row.get("front_speed_m_s") is not None:
            speed = row
            break
    if speed is not None:
        lines.append(
            f"front      x = {speed['front_x_m']:.4g} m, v_f = {speed['front_speed_m_s']:.4g} m/s = "
            f"{speed['front_speed_over_v_s']:.3g} v_s (at t = {speed['time_s'] * 1e3:.4g} ms)"
        )
    else:
        lines.append("front      - (needs two frames)")
    env = m.get("environment", {})
    rev = env.get("git_revision")
    lines.append(
        f"code       powdercloud {env.get('powdercloud', '?')}"
        + (f", git {rev[:10]}{' (modified)' if env.get('git_dirty') else ''}" if rev else "")
        + f"; created {m.get('created', '?')}"
    )
    for p in problems:
        lines.append(f"warning    {p}")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    app()


# ----------------------------------------------------------------------------- analyze and movie


def _run_folders(run_dirs: list[Path]) -> list[Path]:
    """The run folders among ``run_dirs``: each given folder, or the run folders directly inside it."""
    found: list[Path] = []
    for d in run_dirs:
        if (d / rio.MANIFEST).is_file():
            found.append(d)
        elif d.is_dir() and (inner := sorted(p.parent for p in d.glob(f"*/{rio.MANIFEST}"))):
            found.extend(inner)
        else:
            raise CliError(f"{d}: not a run folder (no {rio.MANIFEST}); give folders written by powdercloud run")
    return found


@app.command(epilog="Exit status: 0 done; 2 a folder is not a run or is unreadable.")
def analyze(
    run_dirs: Annotated[
        list[Path],
        typer.Argument(metavar="DIR...", help="Run folders, or folders holding run folders; replicas of the same set-up and a_p are pooled.", show_default=False),
    ],
    out: Annotated[Optional[Path], _opt("--out", "-o", help="Output folder for analysis.json and the figures. Default DIR/analysis for one run, else ./analysis.")] = None,
    no_figures: Annotated[bool, _opt("--no-figures", help="Write analysis.json only.")] = False,
    quiet: Annotated[bool, _opt("--quiet", "-q", help="Only warnings and errors.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Full traceback on errors.")] = False,
) -> None:
    """Measure runs as the paper does (front speed v_f/v_s, heads, w_h and l_h, frontal angle) and draw its figures.

    Replicas are grouped by (set-up, a_p): means and standard deviations across them at matching times.
    """
    from .analysis.report import analyze_runs

    with _session(quiet, debug):
        folders = _run_folders(run_dirs)
        target = out or (folders[0] / "analysis" if len(folders) == 1 else Path("analysis"))
        log.info("analysing %d run(s) into %s", len(folders), target)
        analyze_runs(folders, target, figures=not no_figures)
        typer.echo(f"wrote {target / 'analysis.json'}" + ("" if no_figures else " and the figures"))


@app.command(epilog="Exit status: 0 done; 2 not a run folder or unreadable.")
def movie(
    run_dir: Annotated[Path, typer.Argument(metavar="DIR", help="A run folder written by 'powdercloud run'.", show_default=False)],
    out: Annotated[Optional[Path], _opt("--out", "-o", help="Movie file, .mp4 or .gif. Default DIR/movie.mp4.")] = None,
    fps: Annotated[int, _opt("--fps", help="Frames per second of the movie, >= 1. Default 10.", min=1)] = 10,
    quiet: Annotated[bool, _opt("--quiet", "-q", help="Only warnings and errors.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Full traceback on errors.")] = False,
) -> None:
    """Animate a run (heads coloured in the plane of the slope)."""
    from .analysis.report import make_movie

    with _session(quiet, debug):
        (folder,) = _run_folders([run_dir])
        path = make_movie(folder, out or folder / "movie.mp4", fps=fps)
        typer.echo(f"wrote {path}")
