"""The ``powdercloud`` command: run a simulation, continue an interrupted one, summarise a run folder.

    powdercloud run                       the paper's circle at a_p = 5 mm, N = 2000, to 5 ms
    powdercloud run triangle --n 500      another set-up, with options
    powdercloud run examples/circle.toml  a configuration file
    powdercloud run DIR/manifest.json --out NEW   repeat a run from its manifest
    powdercloud run --resume DIR          continue an interrupted run, bit for bit (--t-end-ms T: to a later end)
    powdercloud info DIR                  what a run folder holds
    powdercloud analyze DIR...            the paper's measurements and figures
    powdercloud movie DIR                 an animation of a run
    powdercloud validate                  the checks against published results: docs/validation.md

The command parses options, calls the run layer (:mod:`powdercloud.runs`) and the analysis, and maps
their errors to messages and exit statuses; it holds no run logic.

Errors are one line, ``error: what; how to fix``, with exit status 2 for anything the user can fix
(options, files, folders, disk space), 1 for a run that failed physically, 130 for an interrupted
run; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import contextlib
import errno
import inspect
import logging
import math
import shlex
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Optional, get_args, get_origin

import typer

from . import __version__, config, facts, runs
from .cli_values import EXIT_USAGE, CliError, command_line, key_values, labels, readings, set_values
from .config import ConfigError
from .integrators import SimulationError
from .progress import format_duration

if TYPE_CHECKING:  # the analysis is imported when a command needs it
    pass

__all__ = ["app", "main"]

log = logging.getLogger("powdercloud")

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
def _root(version: Annotated[bool, typer.Option("--version", help="Show the version and exit.", callback=_version, is_eager=True)] = False) -> None:
    pass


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
    return (f"internal error ({type(exc).__name__}: {exc}); rerun with --debug for the traceback and please report it", EXIT_FAILED)


# ----------------------------------------------------------------------------- options of run

_TARGET_HELP = (
    "What to run: a set-up (the paper's circle, rectangle, triangle, the 3D cap, box, prism, or the falling "
    "cloud sphere; default circle), a CONFIG.toml (see examples/), "
    "a run's manifest.json (repeats that run), or an initial-state file of columns 'x y radius' "
    "(plane xy or xz; see --plane, --units). Options given here override the file's values."
)

_PANELS = {"setup": "Set-up", "physics": "Physics", "run": "Method"}
_RUN_PANELS = {"t_end_ms": "Time", "frame_interval_ms": "Time", "dt_s": "Time", "force": "Time", "trajectory_every": "Output"}
_OUTPUT = "Output"


def _opt(*names: str, help: str, **kw: Any) -> Any:
    return typer.Option(*names, help=help, show_default=False, **kw)


def _config_parameters() -> dict[str, inspect.Parameter]:
    """A keyword parameter of ``run`` for every config field with an option, typed from the field
    (the values are checked by the configuration, with its messages)."""
    out = {}
    for dotted, field in config.fields():
        flag = config.option_name(dotted)
        if flag is None:
            continue
        table, name = dotted.split(".")
        annotation = field.annotation
        short = (field.json_schema_extra or {}).get("short")
        names = (flag, short) if short else (flag,)
        panel = _RUN_PANELS.get(name, _PANELS[table]) if table == "run" else _PANELS[table]
        option = _opt(*names, help=field.description or "", rich_help_panel=panel)
        if annotation is bool:
            kind, default = bool, False
        elif get_origin(annotation) is dict:
            kind, default = Optional[list[str]], None
            option = _opt(*names, metavar="KEY=VALUE", help=field.description or "", rich_help_panel=panel)
        else:
            base = [a for a in get_args(annotation) if a is not type(None)] or [annotation]
            kind, default = Optional[base[0] if base[0] in (int, float) else str], None
        out[dotted] = inspect.Parameter(f"{table}_{name}", inspect.Parameter.KEYWORD_ONLY, default=default, annotation=Annotated[kind, option])
    return out


_CONFIG_OPTIONS = _config_parameters()


_ALLOW_CODE = Annotated[
    Optional[list[str]],
    _opt(
        "--allow-code",
        metavar="MODULE",
        help="Let the configuration's [[forces]] name functions of MODULE (or a package above it), repeatable; "
        "without it only the built-in forces are imported, so a configuration received from someone else runs no code of theirs.",
        rich_help_panel=_OUTPUT,
    ),
]


def _run_options(
    target: Annotated[
        Optional[str], typer.Argument(metavar="[SETUP|CONFIG.toml|MANIFEST.json|STATE.txt]", help=_TARGET_HELP, show_default=False)
    ] = None,
    *,
    out: Annotated[
        Optional[Path],
        _opt(
            "--out",
            "-o",
            help="Output folder. Default runs/<setup>-<a_p>mm-seed<seed> (with -r<replica> for replica > 0), relative to the current folder.",
            rich_help_panel=_OUTPUT,
        ),
    ] = None,
    overwrite: Annotated[
        bool,
        _opt(
            "--overwrite",
            help="Replace a run already in the output folder (removes only the files a run writes). Without it an existing run is never touched.",
            rich_help_panel=_OUTPUT,
        ),
    ] = False,
    resume: Annotated[
        Optional[Path],
        _opt(
            "--resume",
            metavar="DIR",
            help="Continue the interrupted run in DIR from its last checkpoint, bit-identical to an uninterrupted "
            "run; with --t-end-ms, extend a run (finished too) to that later end, frame for frame. No other set-up, physics or time options.",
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
        bool, _opt("--dry-run", help="Check and resolve everything, print every resolved parameter, write nothing.", rich_help_panel=_OUTPUT)
    ] = False,
    set_: Annotated[
        Optional[list[str]],
        _opt(
            "--set",
            metavar="TABLE.FIELD=VALUE",
            help="Set any config field by its name in a config file, repeatable, e.g. "
            "--set physics.rho_p=2000 --set run.kernel=rpy; the value is read as in TOML (a bare word is a string). "
            "The same names as runs.start's overrides.",
            rich_help_panel=_OUTPUT,
        ),
    ] = None,
    allow_code: _ALLOW_CODE = None,
    quiet: Annotated[bool, _opt("--quiet", "-q", help="No progress bar or info messages (batch jobs); warnings and errors still show.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Debug messages, and a full traceback on errors.")] = False,
) -> None:
    """The options of ``run`` that are not config fields (the signature ``run`` extends)."""


def run(
    target: Optional[str] = None,
    *,
    out=None,
    overwrite=False,
    resume=None,
    checkpoint_every=60.0,
    dry_run=False,
    set_=None,
    allow_code=None,
    quiet=False,
    debug=False,
    **fields: Any,
) -> None:
    """Run a simulation (default: the paper's circle at a_p = 5 mm, N = 2000, to t = 5 ms).

    Writes into the output folder: manifest.json (every resolved parameter, versions, command),
    config.toml, trajectory.gsd (frames in SI, double precision), observables.csv (one row per
    frame) and checkpoints. Ctrl-C stops at the next frame with a checkpoint; continue with --resume.
    """
    with _session(quiet, debug) as console:
        if not (math.isfinite(checkpoint_every) and checkpoint_every >= 0):
            raise CliError(f"--checkpoint-every = {checkpoint_every!r}: must be >= 0 seconds; give e.g. 60")
        given = {}
        for dotted, parameter in _CONFIG_OPTIONS.items():
            value = fields[parameter.name]
            if isinstance(value, list):
                value = key_values(value, config.option_name(dotted))
            if value is not None and value is not False:
                given[dotted] = value
        by_set = set_values(set_ or [])
        for dotted, value in by_set.items():
            if dotted in given:
                raise CliError(f"--set {dotted}: also given as {config.option_name(dotted)}; give it once")
            given[dotted] = value
        if resume is not None:
            extra = [config.option_name(k) for k in given if k != "run.t_end_ms"]  # a later end is what a continuation takes
            extra = [repr(target)] * (target is not None) + extra + ["--out"] * (out is not None) + ["--overwrite"] * overwrite
            extra += ["--dry-run"] * dry_run
            if extra:
                raise CliError(
                    f"{', '.join(extra)} cannot be used with --resume: a run continues with the settings in its manifest "
                    f"(--t-end-ms extends it); to change them start a new run: powdercloud run {resume}/manifest.json --out NEW_DIR"
                )
            _resume(Path(resume), checkpoint_every, quiet, console, given.get("run.t_end_ms"), tuple(allow_code or ()))
        else:
            _start(target, given, out, overwrite, checkpoint_every, dry_run, quiet, console, by_set=by_set, allow_code=tuple(allow_code or ()))


_OWN = inspect.signature(_run_options, eval_str=True)
run.__signature__ = _OWN.replace(parameters=[*_OWN.parameters.values(), *_CONFIG_OPTIONS.values()])  # type: ignore[attr-defined]
# typer reads the annotations (typing.get_type_hints) before the signature's: make them one
run.__annotations__ = {p.name: p.annotation for p in run.__signature__.parameters.values()}  # type: ignore[attr-defined]
app.command(epilog=_EXIT_HELP)(run)


def _start(target, given, out, overwrite, checkpoint_every, dry_run, quiet, console, by_set, allow_code) -> None:
    the_plan = runs.plan(target, given, labels=labels(given, by_set), allow_code=allow_code)
    run_dir = Path(out) if out is not None else runs.default_run_dir(the_plan.config)
    the_plan.check_disk(run_dir)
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
        command=command_line(target, given, run_dir, checkpoint_every) + "".join(f" --allow-code {m}" for m in allow_code),
    )
    _finished(run)


def _resume(run_dir: Path, checkpoint_every: float, quiet: bool, console, t_end_ms: float | None, allow_code: tuple[str, ...]) -> None:
    with contextlib.suppress(runs.RunError):
        run = runs.open_run(run_dir)
        if run.state == "finished" and not run.problems and t_end_ms in (None, run.config.run.t_end_ms):
            typer.echo(f"{run_dir}: the run is already finished (t = {run.config.run.t_end_ms:g} ms); nothing to do")
            return
    _finished(runs.resume(run_dir, t_end_ms=t_end_ms, checkpoint_every=checkpoint_every, progress=not quiet, console=console, allow_code=allow_code))


def _finished(run: runs.Run) -> None:
    status = run.status
    typer.echo(
        f"finished {run.path}: {status.frames} frames to t = {run.config.run.t_end_ms:g} ms in "
        f"{format_duration(status.wall_s if status.wall_s is not None else math.nan)}; summary: powdercloud info {run.path}"
    )


# ----------------------------------------------------------------------------- info


@app.command(epilog="Exit status: 0 done; 2 not a run folder or unreadable.")
def info(
    run_dir: Annotated[Path, typer.Argument(metavar="DIR", help="A run folder written by 'powdercloud run'.", show_default=False)],
    debug: Annotated[bool, _opt("--debug", help="Full traceback on errors.")] = False,
) -> None:
    """Summarise a finished or interrupted run: set-up, N, a_p, gamma, progress, frames, wall time, front speed, status."""
    with _session(False, debug):
        typer.echo(runs.open_run(run_dir).describe())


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


@app.command(epilog="Exit status: 0 done; 2 a folder is not a run or is unreadable.")
def analyze(
    run_dirs: Annotated[
        list[Path],
        typer.Argument(
            metavar="DIR...",
            help="Run folders, or folders holding run folders (an ensemble's too); only replicas (runs that differ in their seed alone) are pooled.",
            show_default=False,
        ),
    ],
    out: Annotated[
        Optional[Path],
        _opt(
            "--out",
            "-o",
            help="Output folder for analysis.json and the figures (what an analysis wrote there before is removed). "
            "Default DIR/analysis for one DIR; give it for several.",
        ),
    ] = None,
    no_figures: Annotated[bool, _opt("--no-figures", help="Write analysis.json only.")] = False,
    quiet: Annotated[bool, _opt("--quiet", "-q", help="Only warnings and errors.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Full traceback on errors.")] = False,
) -> None:
    """Measure runs as the paper does (front speed v_f/v_s, heads, w_h and l_h, frontal angle) and draw its figures.

    Runs are pooled only as replicas (every parameter the same but the seed): means and standard deviations
    across them at matching times, one group per point of a sweep, each named by the parameters in which they differ.
    An ensemble folder gives one group per sweep point: the table of its main observables with 95 % intervals over
    replicas is printed and written to sweep.csv, and sweep.png draws each against the swept parameter.
    """
    from .analysis.sweep import format_table, swept
    from .figures.runs import report_runs

    with _session(quiet, debug):
        folders = runs.find_run_folders(run_dirs)
        if out is None and len(run_dirs) > 1:
            raise CliError(f"{len(run_dirs)} folders have no one place for their analysis; give --out FOLDER")
        target = out or run_dirs[0] / "analysis"
        if target.exists() and not target.is_dir():
            raise CliError(f"--out {target} is a file; give a folder for analysis.json and the figures")
        log.info("analysing %d run(s) into %s", len(folders), target)
        result = report_runs(folders, target, figures=not no_figures, progress=not quiet)
        if len(result.groups) > 1:
            typer.echo(format_table(result.table, swept(result.differing_parameters)))
        typer.echo(f"wrote {target / 'analysis.json'}, {target / 'sweep.csv'}" + ("" if no_figures else " and the figures"))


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
        (folder,) = runs.find_run_folders([run_dir])
        path = make_movie(folder, out or folder / "movie.mp4", fps=fps, progress=not quiet)
        typer.echo(f"wrote {path}")


# ----------------------------------------------------------------------------- ensembles


_DASK = "Dask"


@app.command(
    epilog="Exit status: 0 every run finished; 1 a run failed (reported); 2 a usage error; 130 interrupted (run the same command again to continue)."
)
def ensemble(
    spec: Annotated[
        Optional[Path],
        typer.Argument(
            metavar="[SPEC.toml]", help="Ensemble file: [ensemble], [base] and [[sweep]] tables (see examples/ensemble.toml).", show_default=False
        ),
    ] = None,
    out: Annotated[Optional[Path], _opt("--out", "-o", help="Ensemble folder (one run folder per member). Default runs/ensembles/<name>.")] = None,
    status: Annotated[
        Optional[Path], _opt("--status", metavar="DIR", help="Show how the ensemble in DIR stands (also while another process runs it), and exit.")
    ] = None,
    executor: Annotated[
        Optional[str],
        _opt(
            "--executor",
            help="How the members run: dask (each its own task on the CPU engine) or batched (the replicas of "
            "a case together in one JAX program, explicit Euler; for a GPU). Default: the file's [ensemble] executor, else dask.",
        ),
    ] = None,
    scheduler: Annotated[
        Optional[str],
        _opt(
            "--scheduler",
            help="Address of a running Dask scheduler (tcp://host:port) whose workers see the same folders. "
            "Default: a local cluster of one worker process per run slot.",
            rich_help_panel=_DASK,
        ),
    ] = None,
    workers: Annotated[
        Optional[int],
        _opt("--workers", help="Worker processes of the local cluster, >= 1. Default: cores / threads per run.", min=1, rich_help_panel=_DASK),
    ] = None,
    threads_per_run: Annotated[int, _opt("--threads-per-run", help="numba threads of each run, >= 1. Default 1.", min=1, rich_help_panel=_DASK)] = 1,
    retries: Annotated[
        int, _opt("--retries", help="Tries again of a run whose task raised, >= 0, before it is reported. Default 2.", min=0, rich_help_panel=_DASK)
    ] = 2,
    allow_code: _ALLOW_CODE = None,
    quiet: Annotated[bool, _opt("--quiet", "-q", help="No progress display; warnings and errors still show.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Debug messages, and a full traceback on errors.")] = False,
) -> None:
    """Run an ensemble: replicas x sweeps over any config field, on Dask (local or a cluster), or batched in JAX.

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
        final = ens.run_ensemble(
            the_spec,
            root,
            scheduler=scheduler,
            workers=workers,
            threads_per_run=threads_per_run,
            retries=retries,
            progress=not quiet,
            console=console,
            executor=executor,
            allow_code=tuple(allow_code or ()),
        )
        typer.echo(final.table())
        if final.count("failed") or not final.done:
            raise typer.Exit(EXIT_FAILED)


@app.command(
    epilog="Exit status: 0 the report was written; 1 a run failed (reported; the report covers the others); 2 a usage "
    "error; 130 interrupted (run the same command again to continue)."
)
def reproduce(
    replicas: Annotated[int, _opt("--replicas", help="Discovery replicas per case, >= 1. Default 20 (the paper's).", min=1)] = 20,
    confirmation: Annotated[int, _opt("--confirmation", help="Held-out replicas per paper case after those, >= 0. Default 20.", min=0)] = 20,
    sizes: Annotated[Optional[list[float]], _opt("--sizes", help="Particle radii a_p [mm], repeatable. Default 1, 2.5 and 5 (the paper's).")] = None,
    setups: Annotated[Optional[list[str]], _opt("--setups", help="Set-ups, repeatable: circle, rectangle, triangle. Default all three.")] = None,
    no_controls: Annotated[bool, _opt("--no-controls", help="Leave out the no-drag controls (kernel none, a_p = 5 mm).")] = False,
    no_euler: Annotated[bool, _opt("--no-euler", help="Leave out the explicit-Euler comparison (rectangle and triangle, a_p = 5 mm).")] = False,
    no_diagnostics: Annotated[bool, _opt("--no-diagnostics", help="Leave out the half-step runs and the set-ups' other readings.")] = False,
    cases: Annotated[Optional[list[str]], _opt("--cases", metavar="PATTERN", help="Run only the cases matching it (fnmatch), repeatable.")] = None,
    runs_dir: Annotated[Path, _opt("--runs-dir", help="Where the runs go (not committed). Default runs/campaign.")] = Path("runs/campaign"),
    summaries: Annotated[Path, _opt("--summaries", help="Where each run's summary goes and is found again. Default docs/campaign.")] = Path(
        "docs/campaign"
    ),
    report_dir: Annotated[Path, _opt("--report-dir", help="Where report.md and report.html go. Default docs.")] = Path("docs"),
    report_only: Annotated[bool, _opt("--report-only", help="Run nothing: write the report from the summaries there are.")] = False,
    reading: Annotated[
        Optional[list[str]],
        _opt(
            "--reading",
            metavar="NAME=VALUE",
            help="A base reading of the paper's words (the ours column), repeatable: "
            "aggregation=parts|flow, min_head=N, front_test=on|off, merge_distance=D, self_count=included|excluded, "
            "chain=outermost|nearest, speed_window=frame|sample, front=paper|flow, sizes=centres|edges (docs/model.md, 'Readings').",
        ),
    ] = None,
    scheduler: Annotated[
        Optional[str], _opt("--scheduler", help="Address of a running Dask scheduler (default: a local cluster).", rich_help_panel=_DASK)
    ] = None,
    workers: Annotated[
        Optional[int], _opt("--workers", help="Worker processes. Default: cores / threads per run.", min=1, rich_help_panel=_DASK)
    ] = None,
    threads_per_run: Annotated[int, _opt("--threads-per-run", help="numba threads of each run, >= 1. Default 1.", min=1, rich_help_panel=_DASK)] = 1,
    quiet: Annotated[bool, _opt("--quiet", "-q", help="No progress display; warnings and errors still show.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Debug messages, and a full traceback on errors.")] = False,
) -> None:
    """Reproduce the paper: its campaign (set-ups x sizes x replicas, N = 2000, plus no-drag controls) on Dask, then
    report.md and a self-contained report.html comparing every number of the paper with ours.

    Runs that already have a summary in --summaries are not run again, so a campaign continues across
    sessions and machines from the committed summaries.
    """
    from .campaign import reproduce as run_campaign

    with _session(quiet, debug) as console:
        chosen = setups or list(facts.SETUPS)
        bad = [s for s in chosen if s not in facts.SETUPS]
        if bad:
            raise CliError(f"--setups {bad[0]!r}: choose among {', '.join(facts.SETUPS)}")
        result = run_campaign(
            replicas=replicas,
            confirmation=confirmation,
            sizes=sizes or list(facts.RADII_MM),
            setups=chosen,
            controls=not no_controls,
            euler=not no_euler,
            diagnostics=not no_diagnostics,
            cases=cases or (),
            runs_dir=runs_dir,
            summaries_dir=summaries,
            report_dir=report_dir,
            run=not report_only,
            scheduler=scheduler,
            workers=workers,
            threads_per_run=threads_per_run,
            progress=not quiet,
            console=console,
            readings=readings(reading),
        )
        if result.report is None:
            raise CliError(f"no run summaries in {summaries} yet; run without --report-only first")
        typer.echo(
            f"{result.spec.name}: {result.summarised + result.ran} of {len(result.spec.members())} runs summarised "
            f"({result.ran} new); wrote {report_dir / 'report.md'} and {report_dir / 'report.html'}"
        )
        if result.failed:
            typer.echo(f"failed: {', '.join(result.failed)}", err=True)
            raise typer.Exit(EXIT_FAILED)


@app.command(epilog="Exit status: 0 every row passed or is a known limit; 1 a row failed; 2 a usage error (no kept long results).")
def validate(
    out: Annotated[
        Optional[Path],
        _opt(
            "--out",
            "-o",
            help="Folder for validation.md and validation/ (figures, the kept long results). Default a new temporary folder; "
            "the committed page is written only with --write.",
        ),
    ] = None,
    write: Annotated[
        bool, _opt("--write", help="Write the committed page, docs/validation.md and docs/validation/ (every row: not with --fast).")
    ] = False,
    fast: Annotated[bool, _opt("--fast", help="Only the checks that take seconds (as CI runs them): the long cloud ensembles are left out.")] = False,
    recompute: Annotated[bool, _opt("--recompute", help="Measure the long rows again (clouds to N = 10^5, FMM, minutes), not redraw them.")] = False,
    quiet: Annotated[bool, _opt("--quiet", "-q", help="Only warnings and errors.")] = False,
    debug: Annotated[bool, _opt("--debug", help="Full traceback on errors.")] = False,
) -> None:
    """Check the engine against published results; write docs/validation.md: one row per check, its source, tolerance, status, figure."""
    from .validation.page import validate as check

    with _session(quiet, debug):
        if write and (fast or out is not None):
            raise CliError(
                "--write writes the committed page, docs/validation.md, which keeps every row: "
                + ("leave out --fast" if fast else "leave out --out (or give --out alone for another folder)")
            )
        if write:
            out = Path("docs")
        elif out is None:
            out = Path(tempfile.mkdtemp(prefix="powdercloud-validate-"))
        words = ["--fast"] * fast + ["--recompute"] * recompute + (["--write"] if write else ["--out", str(out)])
        result = check(out, fast=fast, recompute=recompute, command=shlex.join(["powdercloud", "validate", *words]), progress=log.info)
        typer.echo(result.summary())
        typer.echo(f"wrote {out / 'validation.md'}")
        raise typer.Exit(EXIT_FAILED if result.count("fail") else 0)
