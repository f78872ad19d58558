"""The ``powdercloud`` command: run a simulation, continue an interrupted one, summarise a run folder.

    powdercloud run                       the paper's circle at a_p = 5 mm, N = 2000, to 5 ms
    powdercloud run triangle --n 500      another set-up, with options
    powdercloud run examples/circle.toml  a configuration file
    powdercloud run DIR/manifest.json --out NEW   repeat a run from its manifest
    powdercloud run --resume DIR          continue an interrupted run, bit for bit
    powdercloud info DIR                  what a run folder holds
    powdercloud analyze DIR...            the paper's measurements and figures
    powdercloud movie DIR                 an animation of a run

The command parses options, calls the run layer (:mod:`powdercloud.runs`) and the analysis, and maps
their errors to messages and exit statuses; it holds no run logic.

Errors are one line, ``error: what; how to fix``, with exit status 2 for anything the user can fix
(options, files, folders, disk space), 1 for a run that failed physically, 130 for an interrupted
run; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import math
import shlex
import sys
from pathlib import Path
from typing import Annotated, Any, Optional

import numpy as np
import typer

from . import __version__, runs
from .config import DEFAULT_T_END_MS, FRAMES_PER_RUN, ConfigError
from .integrators import INTEGRATORS, SimulationError
from .mobility import BACKENDS, KERNELS
from .runs.files import MANIFEST
from .runs.progress import format_duration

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


def main() -> None:  # pragma: no cover - python -m powdercloud
    app()


def _version(value: bool) -> None:
    if value:
        typer.echo(f"powdercloud {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", help="Show the version and exit.", callback=_version, is_eager=True),
    ] = False,
) -> None:
    pass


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
    if isinstance(exc, runs.RunInterrupted):
        return str(exc), EXIT_INTERRUPTED
    if isinstance(exc, runs.RunFailed):
        return str(exc), EXIT_FAILED
    if isinstance(exc, SimulationError):
        return f"the run failed: {exc}", EXIT_FAILED
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted", EXIT_INTERRUPTED
    if isinstance(exc, OSError):
        what = f" {exc.filename}" if exc.filename else ""
        if exc.errno == errno.ENOSPC:
            return f"no space left on device writing{what}; free some space and try again", EXIT_USAGE
        return f"cannot access{what}: {exc.strerror or exc}; check the path and its permissions", EXIT_USAGE
    if isinstance(exc, (ConfigError, runs.RunError)):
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
    "run.trajectory_every": "--trajectory-every",
    "run.dt_s": "--dt",
    "run.kernel": "--kernel",
    "run.backend": "--backend",
    "run.integrator": "--integrator",
    "run.integrator_options": "--integrator-option",
    "run.backend_options": "--backend-option",
    "run.force": "--force",
}

_TARGET_HELP = (
    "What to run: a set-up (the paper's circle, rectangle, triangle, or the 3D cap, box, prism; default "
    "circle), a CONFIG.toml (see examples/), "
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
    trajectory_every: Annotated[
        Optional[int],
        _opt(
            "--trajectory-every",
            help="Keep every k-th frame, and the last, in trajectory.gsd (large runs); observables.csv and the "
            "checkpoints have every frame. >= 1, default 1.",
            rich_help_panel=_OUTPUT,
        ),
    ] = None,
    dt: Annotated[
        Optional[float],
        _opt(
            "--dt",
            help="Time step [s], > 0. For rkc an upper bound of its adaptive step (default none). For euler the step, "
            "shortened to divide the frame interval; default half the measured stability limit (9.1e-8 s for "
            "circle and rectangle, 3.6e-8 s for the triangle at a_p = 5 mm; it scales with a_p), and a step above "
            "2 x the default (the stability limit) is refused unless --force.",
            rich_help_panel=_TIME,
        ),
    ] = None,
    force: Annotated[
        bool, _opt("--force", help="Run even with --dt above the integrator's stability limit (euler: 2 x the default; may become unstable).", rich_help_panel=_TIME)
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
    backend: Annotated[
        Optional[str],
        _opt(
            "--backend",
            help=f"Mobility back end: {', '.join(BACKENDS)} (numba: compiled, threaded direct sum; numpy: the dense "
            "NumPy reference, slow, for checks; fmm: fast multipole method, O(N); jax: JAX, CPU or GPU; auto: numba "
            "below the measured crossover N, fmm above). Default auto.",
            rich_help_panel=_METHOD,
        ),
    ] = None,
    backend_option: Annotated[
        Optional[list[str]],
        _opt(
            "--backend-option",
            metavar="KEY=VALUE",
            help="An option of the mobility back end, repeatable; e.g. precision=double (numba, auto: float64 "
            "throughout; the default is precision=mixed, float32 pair geometry and kernel in float64 sums) or tolerance=1e-4 (fmm, auto: requested relative "
            "precision; default 1e-6) or crossover=150000 (auto: particles from which the FMM is used; default 400000).",
            rich_help_panel=_METHOD,
        ),
    ] = None,
    integrator: Annotated[
        Optional[str],
        _opt(
            "--integrator",
            help=f"Time integrator: {', '.join(INTEGRATORS)} (rkc: damped Runge-Kutta-Chebyshev, its step set by the "
            "flow; euler: explicit Euler at the stable step). Default rkc.",
            rich_help_panel=_METHOD,
        ),
    ] = None,
    integrator_option: Annotated[
        Optional[list[str]],
        _opt(
            "--integrator-option",
            metavar="KEY=VALUE",
            help="An option of the integrator, repeatable, dimensionless; e.g. delta=0.05 (rkc: largest relative "
            "displacement of neighbours per step [a_p], default 0.02).",
            rich_help_panel=_METHOD,
        ),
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
            "run.trajectory_every": trajectory_every,
            "run.dt_s": dt,
            "run.kernel": kernel,
            "run.backend": backend,
            "run.integrator": integrator,
            "run.integrator_options": _options(integrator_option, "--integrator-option", "delta=0.05"),
            "run.backend_options": _options(backend_option, "--backend-option", "precision=double"),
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


def _options(pairs: list[str] | None, option: str, example: str) -> dict[str, float | int | str] | None:
    """``KEY=VALUE`` words as a dict; values that read as numbers become numbers."""
    if not pairs:
        return None
    out: dict[str, float | int | str] = {}
    for word in pairs:
        key, sep, value = word.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise CliError(f"{option} {word!r}: give KEY=VALUE, e.g. {option} {example}")
        value = value.strip()
        try:
            number = float(value)
        except ValueError:
            out[key.strip()] = value
            continue
        out[key.strip()] = int(number) if number.is_integer() and "." not in value and "e" not in value.lower() else number
    return out


def _start(target, given, out, overwrite, checkpoint_every, dry_run, quiet, console) -> None:
    labels = {k: v for k, v in _CLI_LABELS.items() if k in given}
    labels.update({"setup.name": "set-up", "run.force": "--force"})
    the_plan = runs.plan(target, given, labels=labels)
    run_dir = Path(out) if out is not None else runs.default_run_dir(the_plan.config)
    for line in the_plan.settings_text(run_dir).splitlines():
        log.debug(line)
    if dry_run:
        typer.echo(the_plan.settings_text(run_dir))
        return
    run = runs.start(
        the_plan,
        run_dir,
        overwrite=overwrite,
        checkpoint_every=checkpoint_every,
        progress=not quiet,
        console=console,
        command=_command(target, given, run_dir, checkpoint_every),
    )
    _finished(run)


def _resume(run_dir: Path, checkpoint_every: float, quiet: bool, console) -> None:
    with contextlib.suppress(runs.RunError):
        if runs.open_run(run_dir).state == "finished":
            t_end = runs.open_run(run_dir).config.run.t_end_ms
            typer.echo(f"{run_dir}: the run is already finished (t = {t_end:g} ms); nothing to do")
            return
    _finished(runs.resume(run_dir, checkpoint_every=checkpoint_every, progress=not quiet, console=console))


def _finished(run: runs.Run) -> None:
    status = run.status
    typer.echo(
        f"finished {run.path}: {status.get('frames')} frames to t = {run.config.run.t_end_ms:g} ms in "
        f"{format_duration(float(status.get('wall_s', math.nan)))}; summary: powdercloud info {run.path}"
    )


def _command(target: str | None, given: dict[str, Any], run_dir: Path, checkpoint_every: float) -> str:
    """The ``powdercloud run`` command line equivalent to this invocation."""
    words = ["powdercloud", "run"]
    if target is not None:
        words.append(str(target))
    for key, value in given.items():
        if key == "run.force":
            words.append("--force")
        elif key in ("run.integrator_options", "run.backend_options"):
            for k, v in value.items():
                words += [_CLI_LABELS[key], f"{k}={v}"]
        else:
            words += [_CLI_LABELS[key], str(value)]
    words += ["--out", str(run_dir)]
    if checkpoint_every != runs.DEFAULT_CHECKPOINT_EVERY:
        words += ["--checkpoint-every", f"{checkpoint_every:g}"]
    return shlex.join(words)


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
    run = runs.open_run(run_dir)
    cfg, setup, res, status = run.manifest["config"], run.setup, run.resolved, run.status
    ckpt, _, problems = run.checkpoint()
    try:
        table = run.observables()
    except runs.RunFolderError as exc:  # a torn last line from a killed run: report what can be read
        table, problems = {}, [*problems, str(exc)]
    state = run.state
    if state == "interrupted" and status.get("state") == "running":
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
    rows = len(table.get("time_s", ()))
    last = (lambda key: table[key][-1] if key in table and rows else math.nan)  # noqa: E731
    t_ms = last("time_s") * 1e3 if rows else 0.0
    phys = res["physics_si"]
    wall = last("wall_s") if rows and math.isfinite(last("wall_s")) else status.get("wall_s")
    step = f"dt = {res['dt_s']:.4g} s" if res.get("dt_s") is not None else "adaptive step"
    if res.get("dt_s") is None and res.get("dt_requested_s") is not None:
        step += f" <= {res['dt_requested_s']:.4g} s"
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
        f"method     kernel {res['kernel']}, back end {res.get('backend', 'numba')}, integrator {res['integrator']}, {step}",
        f"progress   t = {t_ms:.4g} / {t_end_ms:g} ms ({100 * t_ms / t_end_ms:.0f}%)"
        + (f", step {int(last('step'))}" if rows else ""),
        f"frames     {rows} of {res['n_frames']} written"
        + (f", the trajectory keeps {run.frames_written} (one in {every})" if (every := cfg["run"].get("trajectory_every", 1)) > 1 else "")
        + (f"; checkpoint at frame {ckpt['frames']} (t = {ckpt['time'] * res['time_unit_s'] * 1e3:.4g} ms)" if ckpt else "; no checkpoint"),
        f"wall time  {format_duration(float(wall)) if wall is not None else '-'}",
    ]
    if rows and "n_far" in table:
        cost = f"cost       {int(last('n_far'))} far-field evaluations"
        if t_ms > 0:
            cost += f" ({last('n_far') / (t_ms * 1e-3 / res['time_unit_s']):.3g} per unit time mu a_p/k_n)"
        stages = table.get("stages_per_step", np.zeros(0))
        dts = table.get("dt_mean_s", np.zeros(0))
        if np.isfinite(stages).any():
            cost += f"; {np.nanmean(stages):.3g} stages per step, mean step {np.nanmean(dts):.4g} s"
        lines.append(cost)
    speed = np.flatnonzero(np.isfinite(table.get("front_speed_m_s", np.zeros(0))))
    if len(speed):
        k = speed[-1]
        lines.append(
            f"front      x = {table['front_x_m'][k]:.4g} m, v_f = {table['front_speed_m_s'][k]:.4g} m/s = "
            f"{table['front_speed_over_v_s'][k]:.3g} v_s (at t = {table['time_s'][k] * 1e3:.4g} ms)"
        )
    else:
        lines.append("front      - (needs two frames)")
    env = run.manifest.get("environment", {})
    rev = env.get("git_revision")
    lines.append(
        f"code       powdercloud {env.get('powdercloud', '?')}"
        + (f", git {rev[:10]}{' (modified)' if env.get('git_dirty') else ''}" if rev else "")
        + f"; created {run.manifest.get('created', '?')}"
    )
    for p in problems:
        lines.append(f"warning    {p}")
    return "\n".join(lines)


@app.command(epilog="Exit status: 0 done; 2 not a run folder, in use, or the frames asked for are gone.")
def thin(
    run_dir: Annotated[Path, typer.Argument(metavar="DIR", help="A run folder, finished or interrupted.", show_default=False)],
    every: Annotated[int, _opt("--every", help="Keep every k-th frame (frame 0 included) and the last; >= 1.")],
    quiet: Annotated[bool, _opt("--quiet", "-q", help="Only warnings and errors.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Full traceback on errors.")] = False,
) -> None:
    """Keep every k-th frame of a run's trajectory, to keep or move a large run (a frame of N = 20 000 is ~1 MB).

    The observables table and the checkpoints keep every frame; the run records the rule
    (run.trajectory_every) and, resumed, keeps the same frames.
    """
    with _session(quiet, debug):
        run = runs.thin(run_dir, every)
        typer.echo(f"{run_dir}: the trajectory keeps {run.frames_written} frames (one in {every}, and the last)")


# ----------------------------------------------------------------------------- analyze and movie


def _run_folders(run_dirs: list[Path]) -> list[Path]:
    """The run folders among ``run_dirs``: each given folder, or the run folders directly inside it."""
    found: list[Path] = []
    for d in run_dirs:
        if (d / MANIFEST).is_file():
            found.append(d)
        elif d.is_dir() and (inner := sorted(p.parent for p in d.glob(f"*/{MANIFEST}"))):
            found.extend(inner)
        else:
            raise CliError(f"{d}: not a run folder (no {MANIFEST}); give folders written by powdercloud run")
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
    from .figures.runs import report_runs

    with _session(quiet, debug):
        folders = _run_folders(run_dirs)
        target = out or (folders[0] / "analysis" if len(folders) == 1 else Path("analysis"))
        log.info("analysing %d run(s) into %s", len(folders), target)
        report_runs(folders, target, figures=not no_figures)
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
    from .figures.movie import make_movie

    with _session(quiet, debug):
        (folder,) = _run_folders([run_dir])
        path = make_movie(folder, out or folder / "movie.mp4", fps=fps)
        typer.echo(f"wrote {path}")


# ----------------------------------------------------------------------------- ensembles


_DASK = "Dask"


@app.command(epilog="Exit status: 0 every run finished; 1 a run failed (reported); 2 a usage error; 130 interrupted "
             "(run the same command again to continue).")
def ensemble(
    spec: Annotated[
        Optional[Path],
        typer.Argument(metavar="[SPEC.toml]", help="Ensemble file: [ensemble], [base] and [[sweep]] tables (see examples/ensemble.toml).",
                       show_default=False),
    ] = None,
    out: Annotated[
        Optional[Path], _opt("--out", "-o", help="Ensemble folder (one run folder per member). Default runs/ensembles/<name>.")
    ] = None,
    status: Annotated[
        Optional[Path],
        _opt("--status", metavar="DIR", help="Show how the ensemble in DIR stands (also while another process runs it), and exit."),
    ] = None,
    scheduler: Annotated[
        Optional[str],
        _opt("--scheduler", help="Address of a running Dask scheduler (tcp://host:port) whose workers see the same folders. "
             "Default: a local cluster of one worker process per run slot.", rich_help_panel=_DASK),
    ] = None,
    workers: Annotated[
        Optional[int], _opt("--workers", help="Worker processes of the local cluster, >= 1. Default: cores / threads per run.",
                            min=1, rich_help_panel=_DASK)
    ] = None,
    threads_per_run: Annotated[
        int, _opt("--threads-per-run", help="numba threads of each run, >= 1. Default 1.", min=1, rich_help_panel=_DASK)
    ] = 1,
    retries: Annotated[
        int, _opt("--retries", help="Tries again of a run whose task raised, >= 0, before it is reported. Default 2.", min=0,
                  rich_help_panel=_DASK)
    ] = 2,
    quiet: Annotated[bool, _opt("--quiet", "-q", help="No progress display; warnings and errors still show.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Debug messages, and a full traceback on errors.")] = False,
) -> None:
    """Run an ensemble: replicas x sweeps over any config field, on Dask (local or a cluster).

    Seeds derive from the ensemble's master seed; every member is a run folder with its own manifest.
    Finished members are skipped, interrupted ones resumed from their checkpoints, a failed task is
    retried and then reported. Run the same command again to continue an ensemble.
    """
    from . import ensemble as ens

    with _session(quiet, debug) as console:
        if status is not None:
            if spec is not None or out is not None:
                raise CliError("--status takes only the ensemble folder; leave out SPEC.toml and --out")
            typer.echo(ens.ensemble_status(status).table())
            return
        if spec is None:
            raise CliError("give an ensemble file SPEC.toml (see examples/ensemble.toml), or --status DIR")
        the_spec = ens.load_spec(spec)
        root = out or Path("runs") / "ensembles" / the_spec.name
        final = ens.run_ensemble(the_spec, root, scheduler=scheduler, workers=workers, threads_per_run=threads_per_run,
                                 retries=retries, progress=not quiet, console=console)
        typer.echo(final.table())
        if final.count("failed") or not final.done:
            raise typer.Exit(EXIT_FAILED)


@app.command(epilog="Exit status: 0 the report was written; 1 a run failed (reported; the report covers the others); 2 a usage "
             "error; 130 interrupted (run the same command again to continue).")
def reproduce(
    replicas: Annotated[int, _opt("--replicas", help="Replicas per case, >= 1. Default 20 (the paper's).", min=1)] = 20,
    sizes: Annotated[
        Optional[list[float]], _opt("--sizes", help="Particle radii a_p [mm], repeatable. Default 1, 2.5 and 5 (the paper's).")
    ] = None,
    setups: Annotated[
        Optional[list[str]], _opt("--setups", help="Set-ups, repeatable: circle, rectangle, triangle. Default all three.")
    ] = None,
    no_controls: Annotated[bool, _opt("--no-controls", help="Leave out the no-drag controls (kernel none, a_p = 5 mm).")] = False,
    runs_dir: Annotated[
        Path, _opt("--runs-dir", help="Where the runs go (not committed). Default runs/campaign.")
    ] = Path("runs/campaign"),
    summaries: Annotated[
        Path, _opt("--summaries", help="Where each finished run's summary goes, and is found again. Default docs/campaign.")
    ] = Path("docs/campaign"),
    report_dir: Annotated[Path, _opt("--report-dir", help="Where report.md and report.html go. Default docs.")] = Path("docs"),
    report_only: Annotated[bool, _opt("--report-only", help="Run nothing: write the report from the summaries there are.")] = False,
    scheduler: Annotated[
        Optional[str], _opt("--scheduler", help="Address of a running Dask scheduler (default: a local cluster).", rich_help_panel=_DASK)
    ] = None,
    workers: Annotated[
        Optional[int], _opt("--workers", help="Worker processes of the local cluster. Default: cores / threads per run.", min=1,
                            rich_help_panel=_DASK)
    ] = None,
    threads_per_run: Annotated[
        int, _opt("--threads-per-run", help="numba threads of each run, >= 1. Default 1.", min=1, rich_help_panel=_DASK)
    ] = 1,
    quiet: Annotated[bool, _opt("--quiet", "-q", help="No progress display; warnings and errors still show.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Debug messages, and a full traceback on errors.")] = False,
) -> None:
    """Reproduce the paper: its campaign (set-ups x sizes x replicas, N = 2000, plus no-drag controls) on Dask, then
    report.md and a self-contained report.html comparing every number of the paper with ours.

    Runs that already have a summary in --summaries are not run again, so a campaign continues across
    sessions and machines from the committed summaries.
    """
    from .campaign import PAPER_SETUPS, reproduce as run_campaign
    from .params import PAPER_RADII_MM

    with _session(quiet, debug) as console:
        chosen = setups or list(PAPER_SETUPS)
        bad = [s for s in chosen if s not in PAPER_SETUPS]
        if bad:
            raise CliError(f"--setups {bad[0]!r}: choose among {', '.join(PAPER_SETUPS)}")
        result = run_campaign(
            replicas=replicas, sizes=sizes or list(PAPER_RADII_MM), setups=chosen, controls=not no_controls, runs_dir=runs_dir,
            summaries_dir=summaries, report_dir=report_dir, run=not report_only, scheduler=scheduler, workers=workers,
            threads_per_run=threads_per_run, progress=not quiet, console=console,
        )
        if result.report is None:
            raise CliError(f"no run summaries in {summaries} yet; run without --report-only first")
        typer.echo(f"{result.spec.name}: {result.summarised + result.ran} of {len(result.spec.members())} runs summarised "
                   f"({result.ran} new); wrote {report_dir / 'report.md'} and {report_dir / 'report.html'}")
        if result.failed:
            typer.echo(f"failed: {', '.join(result.failed)}", err=True)
            raise typer.Exit(EXIT_FAILED)
