"""Progress of long work: a rich progress bar on a terminal, periodic log lines elsewhere, nothing when quiet.

:class:`RunProgress` follows a run's simulated time; :func:`track` follows a loop over items (the
runs of an analysis, the frames of a movie, the summaries of a report).  For a run, the bar shows the simulated time against t_end [ms], steps per second and the estimated time left.
The estimate (:class:`TimeLeft`) leaves out the first frame interval, which holds the compilation of
the kernels, and follows the recent pace: an adaptive step grows as a flow settles, so a run's early
pace overstates what is left.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterable, Iterator, Sized
from typing import TypeVar

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn, TimeRemainingColumn

__all__ = ["RunProgress", "TimeLeft", "format_duration", "track"]

T = TypeVar("T")

log = logging.getLogger(__name__)


def format_duration(seconds: float) -> str:
    """``3 h 02 min``, ``4 min 05 s`` or ``12.3 s``; ``?`` for NaN."""
    if seconds != seconds:  # NaN
        return "?"
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.1f} s"
    m, s = divmod(int(round(seconds)), 60)
    if m < 60:
        return f"{m} min {s:02d} s"
    h, m = divmod(m, 60)
    return f"{h} h {m:02d} min"


class TimeLeft:
    """Wall-clock time left of a run, from the pace of its recent frames.

    The pace (simulated ms per wall second) is an exponentially weighted mean over the frame
    intervals after the first, which also holds the compilation, each weighted by its wall time, so
    that the estimate follows a pace that changes over the run.

    Parameters
    ----------
    t_end_ms : float
        Simulated end time [ms].
    memory_s : float
        Wall seconds over which the pace is averaged (older intervals weigh e^-1 less per memory_s).
    clock : callable
        The wall clock [s] (for tests).
    """

    def __init__(self, t_end_ms: float, memory_s: float = 30.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.t_end_ms = float(t_end_ms)
        self.memory_s = float(memory_s)
        self.clock = clock
        self._last: tuple[float, float] | None = None
        self._intervals = 0
        self._pace = math.nan  # ms per s

    def start(self, t_ms: float) -> None:
        """The run starts (or continues) at ``t_ms``."""
        self._last = (self.clock(), float(t_ms))
        self._intervals = 0
        self._pace = math.nan

    def frame(self, t_ms: float) -> float:
        """A frame was reached at ``t_ms``: the seconds left (NaN until a pace is known; 0 at the end)."""
        now = self.clock()
        if self._last is None:
            self._last = (now, t_ms)
        then, t_then = self._last
        self._last = (now, float(t_ms))
        self._intervals += 1
        wall, done = now - then, t_ms - t_then
        if self._intervals > 1 and wall > 0 and done > 0:  # the first interval holds the compilation
            pace = done / wall
            weight = 1.0 - math.exp(-wall / self.memory_s)
            self._pace = pace if math.isnan(self._pace) else self._pace + weight * (pace - self._pace)
        left = max(0.0, self.t_end_ms - t_ms)
        if left <= 1e-9 * self.t_end_ms:
            return 0.0
        return left / self._pace if self._pace > 0 else math.nan


class RunProgress:
    """Report a run's progress.

    Parameters
    ----------
    t_end_ms : float
        Simulated end time [ms].
    quiet : bool
        Report nothing.
    console : rich.console.Console, optional
        Where the bar goes (default: standard error).
    log_every : float
        Off a terminal, log a line every this fraction of the run.
    clock : callable
        The wall clock [s] (for tests).
    """

    def __init__(
        self,
        t_end_ms: float,
        quiet: bool = False,
        console: Console | None = None,
        log_every: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.t_end_ms = float(t_end_ms)
        self.quiet = quiet
        self.console = console or Console(stderr=True)
        self.log_every = log_every
        self.clock = clock
        self.left = TimeLeft(t_end_ms, clock=clock)
        self._bar: Progress | None = None
        self._task: TaskID | None = None
        self._next_log = 0.0
        self._last = (clock(), 0)
        self._rate = 0.0

    def start(self, t_ms: float, step: int) -> RunProgress:
        self._last = (self.clock(), step)
        self._rate = 0.0
        self.left.start(t_ms)
        self._next_log = (int(t_ms / self.t_end_ms / self.log_every) + 1) * self.log_every if self.t_end_ms else 1.0
        if self.quiet or not self.console.is_terminal:
            return self
        self._bar = Progress(
            TextColumn("t = {task.fields[t]:.4g} / {task.fields[t_end]:.4g} ms"),
            BarColumn(bar_width=24),
            TextColumn("{task.percentage:>3.0f}%"),
            TextColumn("{task.fields[rate]:.0f} steps/s"),
            TextColumn("{task.fields[left]}"),
            console=self.console,
        )
        self._bar.start()
        self._task = self._bar.add_task(
            "run",
            total=self.t_end_ms,
            completed=t_ms,  # type: ignore[arg-type]  # rich takes a float, its stub says int
            t=t_ms,
            t_end=self.t_end_ms,
            rate=0.0,
            left="estimating the time left",
        )
        return self

    def steps_per_second(self, step: int) -> float:
        """Steps per second, smoothed over the last updates (the first, with compilation, drops out)."""
        now = self.clock()
        last_t, last_step = self._last
        self._last = (now, step)
        if now <= last_t or step <= last_step:
            return self._rate
        rate = (step - last_step) / (now - last_t)
        self._rate = rate if self._rate == 0.0 else 0.7 * self._rate + 0.3 * rate
        return self._rate

    @staticmethod
    def left_text(seconds: float) -> str:
        """``about 2 min 10 s left``, ``done``, or ``estimating the time left``."""
        if seconds == 0.0:
            return "done"
        return "estimating the time left" if math.isnan(seconds) else f"about {format_duration(seconds)} left"

    def update(self, t_ms: float, step: int) -> None:
        if self.quiet:
            return
        rate = self.steps_per_second(step)
        left = self.left_text(self.left.frame(t_ms))
        if self._bar is not None and self._task is not None:
            self._bar.update(self._task, completed=min(t_ms, self.t_end_ms), t=t_ms, rate=rate, left=left)
            return
        frac = t_ms / self.t_end_ms if self.t_end_ms else 1.0
        if frac + 1e-12 >= self._next_log:
            log.info("t = %.4g / %.4g ms (%.0f%%), %.0f steps/s, %s", t_ms, self.t_end_ms, 100 * frac, rate, left)
            while self._next_log <= frac + 1e-12:
                self._next_log += self.log_every

    def stop(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


def track(
    items: Iterable[T], what: str, *, total: int | None = None, enabled: bool = True, console: Console | None = None, log_every: float = 0.1
) -> Iterator[T]:
    """Iterate over ``items`` and show how far it got: a bar with the count and the time left on a
    terminal, a log line every ``log_every`` of the items elsewhere, nothing when not ``enabled``.

    Parameters
    ----------
    items : iterable
    what : str
        What is being done, e.g. ``"analysing runs"``.
    total : int, optional
        The number of items (default ``len(items)``; without it, off a terminal, nothing is logged).
    enabled : bool
        Show anything (library calls pass False by default, the command line True).
    console : rich.console.Console, optional
        Where the bar goes (default: standard error).
    log_every : float
        Off a terminal, the fraction of the items between log lines.
    """
    if total is None and isinstance(items, Sized):
        total = len(items)
    if not enabled:
        yield from items
        return
    console = console or Console(stderr=True)
    if not console.is_terminal:
        next_log = log_every
        for k, item in enumerate(items, 1):
            yield item
            if total and k / total + 1e-12 >= next_log:
                log.info("%s: %d of %d", what, k, total)
                while next_log <= k / total + 1e-12:
                    next_log += log_every
        return
    bar = Progress(TextColumn(what), BarColumn(bar_width=24), MofNCompleteColumn(), TimeRemainingColumn(), console=console, transient=True)
    with bar:
        task = bar.add_task(what, total=total)
        for item in items:
            yield item
            bar.advance(task)
