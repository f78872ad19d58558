"""The measurements of the campaign's summaries, computed once: cached by content, computed in parallel.

A summary is measured under a grid of readings (:func:`~.cases.measure_summary`) in a few tenths of
a second; the report measures some four hundred summaries under up to 64 readings each.  So each
summary's measurements are kept in a cache file named by a digest of

* the summary file's bytes (``RunSummary.digest``),
* the readings measured (their changed options, sorted), and
* the code that measures (:func:`code_digest`: the source of the analysis modules and the
  package's version),

so that a changed summary, grid or analysis is measured again and nothing else is.  The files are
JSON (never pickles: a cache is data, and may be shared); one that cannot be read is measured
again.  The summaries not in the cache are measured in worker processes, one per core.

The cache lives in ``$POWDERCLOUD_CACHE`` or ``~/.cache/powdercloud`` (:func:`default_cache`).
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import inspect
import json
import logging
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from threadpoolctl import threadpool_limits

from .. import __version__
from ..analysis import angle, front, graph, heads, headshape, readings, replicas, series
from ..analysis.readings import Readings
from ..analysis.series import RunMeasurements
from ..progress import track
from ..runs.files import atomic_write
from .cases import Case, measure_summary
from .summary import RunSummary, load_summary

__all__ = ["CACHE_FORMAT", "default_cache", "code_digest", "measure_cases", "ONE_BLAS_THREAD", "one_blas_thread", "worker_pool"]

log = logging.getLogger("powdercloud")

CACHE_FORMAT = 1
"""The format of a cache file."""
_MODULES = (heads, headshape, graph, angle, front, readings, replicas, series)
"""The modules whose code makes the measurements (their source keys the cache)."""


def default_cache() -> Path:
    """``$POWDERCLOUD_CACHE``, or ``~/.cache/powdercloud`` (``$XDG_CACHE_HOME/powdercloud``)."""
    if os.environ.get("POWDERCLOUD_CACHE"):
        return Path(os.environ["POWDERCLOUD_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "powdercloud"


def code_digest() -> str:
    """A digest of the measuring code: the source of the analysis modules and the package version."""
    h = hashlib.sha256(__version__.encode())
    for module in _MODULES:
        h.update(inspect.getsource(module).encode())
    return h.hexdigest()


ONE_BLAS_THREAD = {"limits": 1, "user_api": "blas"}
"""The report's limit on BLAS (the arguments of ``threadpoolctl.threadpool_limits``): one thread per
process.  The report's processes take a core each and its products are small, so BLAS's own threads
only contend for the cores (with them, the pooled widths' rule took 10x longer on a busy machine:
docs/performance.md).  No product's value depends on it."""


def one_blas_thread() -> threadpool_limits:
    """Limit this process's BLAS to :data:`ONE_BLAS_THREAD` (until the returned object's
    ``restore_original_limits``; also a context manager)."""
    return threadpool_limits(**ONE_BLAS_THREAD)


def _start_worker(initializer: Callable[..., object] | None, initargs: tuple) -> None:
    one_blas_thread()
    if initializer is not None:
        initializer(*initargs)


@contextmanager
def worker_pool(
    workers: int, initializer: Callable[..., object] | None = None, initargs: tuple = ()
) -> Iterator[concurrent.futures.ProcessPoolExecutor]:
    """``workers`` spawned processes (no fork of a process that may hold threads), each limited to
    one BLAS thread (:func:`one_blas_thread`) and started with ``initializer(*initargs)``."""
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=context, initializer=_start_worker, initargs=(initializer, initargs)) as pool:
        yield pool


def _grid_text(grid: Sequence[Readings]) -> str:
    return json.dumps(sorted(json.dumps(r.changed(), sort_keys=True) for r in grid))


def _cache_file(root: Path, summary: RunSummary, grid: Sequence[Readings], code: str) -> Path:
    digest = hashlib.sha256(f"{summary.digest}\n{_grid_text(grid)}\n{code}".encode()).hexdigest()
    return root / "measures" / digest[:2] / f"{digest[2:34]}.json"


def _read(path: Path) -> RunMeasurements | None:
    try:
        data = json.loads(path.read_text())
        if data.get("format") != CACHE_FORMAT:
            return None
        return RunMeasurements.from_dict(data["measures"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _measure_file(path: str, grid: list[dict]) -> dict:
    """In a worker: one summary measured under the grid (readings as their changed options)."""
    return measure_summary(load_summary(path), [Readings.from_mapping(r) for r in grid]).to_dict()


def measure_cases(
    cases: Sequence[Case],
    grids: dict[str, Sequence[Readings]],
    *,
    cache: str | os.PathLike | None = None,
    workers: int | None = None,
    progress: bool = False,
) -> None:
    """Measure every summary of ``cases`` under the readings of its set-up (``grids``: set-up to
    readings), filling each case's ``measures``.

    Parameters
    ----------
    cases : sequence of Case
    grids : dict
        Set-up name to the readings to measure its summaries under.
    cache : path, optional
        The cache folder (default :func:`default_cache`).
    workers : int, optional
        Processes for the summaries not in the cache (default one per core; 1: in this process).
    progress : bool
        Show how many summaries are measured and the time left.
    """
    root = Path(cache) if cache is not None else default_cache()
    code = code_digest()
    todo: list[tuple[Case, int, list[Readings], Path]] = []
    found = 0
    for case in cases:
        grid = list(dict.fromkeys(grids[case.setup]))
        case.measures = [None] * case.n  # type: ignore[list-item]
        for k, summary in enumerate(case.summaries):
            path = _cache_file(root, summary, grid, code)
            got = _read(path) if path.is_file() else None
            if got is not None:
                case.measures[k] = got
                found += 1
            else:
                todo.append((case, k, grid, path))
    log.info("measuring %d summaries (%d from the cache)", len(todo), found)

    def keep(item: tuple[Case, int, list[Readings], Path], data: dict) -> None:
        case, k, _, path = item
        case.measures[k] = RunMeasurements.from_dict(data)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, json.dumps({"format": CACHE_FORMAT, "measures": data}).encode())

    n_workers = min(workers or os.cpu_count() or 1, len(todo))
    if n_workers <= 1:
        with one_blas_thread():
            for item in track(todo, "measuring summaries", enabled=progress):
                keep(item, measure_summary(item[0].summaries[item[1]], item[2]).to_dict())
        return
    with worker_pool(n_workers) as pool:
        futures = {pool.submit(_measure_file, str(item[0].summaries[item[1]].path), [r.changed() for r in item[2]]): item for item in todo}
        for future in track(concurrent.futures.as_completed(futures), "measuring summaries", total=len(futures), enabled=progress):
            keep(futures[future], future.result())
