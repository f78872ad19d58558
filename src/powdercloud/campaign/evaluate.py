"""Every claim on every case it is about and every replica set, each row computed once: cached by
content, the rows not in the cache computed in parallel.

The report evaluates each claim of :mod:`~powdercloud.campaign.claims` on the discovery replicas (0 .. K-1), the
confirmation replicas (K and later) and all of them (:data:`SETS`), under every combination of its
readings.  A row is kept in the cache (:mod:`.cache`'s folder) under a digest of the claim, the base
readings, the set's summaries (their file digests) and the code that decides it (the measurement code
and the claims, verdicts and statistics modules), so that a report rebuilt from the same summaries
reads its rows back and a changed rule or summary is evaluated again.  The rows not in the cache are
shared among worker processes (one per core), each of which reads the summaries and their
measurements (from the measurement cache) itself.
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import inspect
import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..analysis import stats, verdicts
from ..analysis.readings import DEFAULT, Readings
from ..progress import track
from ..runs.files import atomic_write
from . import claims
from .cache import code_digest, default_cache, measure_cases, one_blas_thread, worker_pool
from .cases import Case, group_cases
from .claims import CLAIMS, Claim, evaluate, grid_of
from .outcomes import Row
from .summary import load_summary

__all__ = ["SETS", "RowSets", "split", "evaluate_all", "cached_row"]

log = logging.getLogger("powdercloud")

SETS = ("discovery", "confirmation", "pooled")
"""The replica sets a claim is evaluated on."""


@dataclass(frozen=True)
class RowSets:
    """The rows of the report on each replica set: row key to :class:`~.outcomes.Row` (empty where a set has no replicas)."""

    discovery: dict[str, Row]
    confirmation: dict[str, Row]
    pooled: dict[str, Row]

    def items(self) -> list[tuple[str, dict[str, Row]]]:
        """(set name, rows) of each set, in the order of :data:`SETS`."""
        return [(name, getattr(self, name)) for name in SETS]


def split(case: Case, discovery: int) -> dict[str, Case]:
    """The case's discovery, confirmation and pooled replica sets (those with replicas)."""
    sets = {"discovery": case.subset(lambda r: r < discovery), "confirmation": case.subset(lambda r: r >= discovery), "pooled": case}
    return {name: c for name, c in sets.items() if c.n}


def _rules_digest() -> str:
    h = hashlib.sha256(code_digest().encode())
    for module in (claims, verdicts, stats):
        h.update(inspect.getsource(module).encode())
    return h.hexdigest()


def _row_file(root: Path, claim: str, part: Case, base: Readings, code: str) -> Path:
    text = json.dumps([claim, part.name, sorted(s.digest for s in part.summaries), base.changed(), code], sort_keys=True)
    digest = hashlib.sha256(text.encode()).hexdigest()
    return root / "rows" / digest[:2] / f"{digest[2:34]}.json"


def _read_row(path: Path) -> Row | None:
    try:
        return Row.from_dict(json.loads(path.read_text()))
    except (OSError, ValueError, KeyError, TypeError):
        return None


Task = tuple[str, str, str]
"""(claim key, case name, set name)."""


_WORKER: dict[str, Any] = {}
"""In a worker of :func:`evaluate_all`: the measured cases, the base readings and the discovery size."""


def _load_worker(paths: dict[str, list[str]], discovery: int, base: dict[str, Any], cache: str) -> None:
    """A worker's start: the summaries read and measured from the cache, once for all its rows."""
    readings = Readings.from_mapping(base)
    cases = group_cases([load_summary(p) for case in paths.values() for p in case])
    measure_cases(list(cases.values()), {s: grid_of(s, readings) for s in {c.setup for c in cases.values()}}, cache=cache, workers=1)
    _WORKER.update(cases=cases, readings=readings, discovery=discovery)


def _evaluate_task(task: Task, cases: dict[str, Case], discovery: int, readings: Readings) -> Row:
    """One row: the task's claim on its case's replica set."""
    claim, case, part = task
    return evaluate(next(c for c in CLAIMS if c.key == claim), split(cases[case], discovery)[part], readings)


def _task_in_worker(task: Task) -> dict:
    """In a worker: one row evaluated (as a dict)."""
    return _evaluate_task(task, _WORKER["cases"], _WORKER["discovery"], _WORKER["readings"]).to_dict()


def _cost(task: Task, cases: dict[str, Case]) -> float:
    """A rough cost of a row: combinations × replicas (the pooled widths' rule five times more)."""
    claim = next(c for c in CLAIMS if c.key == task[0])
    return 2 ** len(claim.readings) * cases[task[1]].n * (5 if claim.key.endswith("gauss") else 1)


def evaluate_all(
    cases: dict[str, Case],
    discovery: int,
    readings: Readings = DEFAULT,
    *,
    cache: str | os.PathLike | None = None,
    workers: int | None = None,
    progress: bool = False,
) -> RowSets:
    """Every claim on every paper case it is about, on each replica set (:data:`SETS`).

    Parameters
    ----------
    cases : dict
        The campaign's cases, measured (:func:`~.cache.measure_cases`) under :func:`~.claims.grid_of`.
    discovery : int
        Replicas 0 .. discovery - 1 are the discovery set.
    readings : Readings
        The base readings.
    cache, workers, progress
        As for :func:`~.cache.measure_cases`; rows read from and written to ``cache``.

    Returns
    -------
    RowSets
    """
    root = Path(cache) if cache is not None else default_cache()
    code = _rules_digest()
    out: dict[str, dict[str, Row]] = {name: {} for name in SETS}
    todo: list[tuple[Task, Path]] = []
    for claim in CLAIMS:
        for case in cases.values():
            if case.paper and case.setup == claim.setup:
                for name, part in split(case, discovery).items():
                    path = _row_file(root, claim.key, part, readings, code)
                    row = _read_row(path) if path.is_file() else None
                    if row is not None:
                        out[name][row.key] = row
                    else:
                        todo.append(((claim.key, case.name, name), path))
    log.info("report: %d rows to evaluate (%d from the cache)", len(todo), sum(map(len, out.values())))
    n_workers = min(workers or os.cpu_count() or 1, len(todo))
    results: list[tuple[Task, Row]] = []
    if n_workers <= 1:
        with one_blas_thread():
            for task, _ in track(todo, "evaluating the claims", enabled=progress):
                results.append((task, _evaluate_task(task, cases, discovery, readings)))
    else:
        paths = {name: [str(s.path) for s in c.summaries] for name, c in cases.items() if c.paper}
        with worker_pool(n_workers, _load_worker, (paths, discovery, readings.changed(), str(root))) as pool:
            # the largest first, each to the next free worker
            futures = {pool.submit(_task_in_worker, task): task for task, _ in sorted(todo, key=lambda t: -_cost(t[0], cases))}
            for future in track(concurrent.futures.as_completed(futures), "evaluating the claims", total=len(futures), enabled=progress):
                results.append((futures[future], Row.from_dict(future.result())))
    files = dict(todo)
    for task, row in results:
        out[task[2]][row.key] = row
        files[task].parent.mkdir(parents=True, exist_ok=True)
        atomic_write(files[task], json.dumps(row.to_dict()).encode())
    order = {c.key: k for k, c in enumerate(CLAIMS)}
    position = {name: k for k, name in enumerate(cases)}
    ranked = lambda row: (order[row.key.rsplit("-", 1)[0]], position[row.case])  # noqa: E731  (the paper's order of claims and cases)
    return RowSets(**{name: {r.key: r for r in sorted(rows.values(), key=ranked)} for name, rows in out.items()})


def cached_row(claim: Claim, part: Case, readings: Readings = DEFAULT, cache: str | os.PathLike | None = None) -> Row:
    """:func:`~.claims.evaluate` of one claim on one set of replicas (measured), read from the cache of
    rows where it holds it (the same key as :func:`evaluate_all`'s), else evaluated and kept there."""
    path = _row_file(Path(cache) if cache is not None else default_cache(), claim.key, part, readings, _rules_digest())
    row = _read_row(path) if path.is_file() else None
    if row is None:
        row = evaluate(claim, part, readings)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, json.dumps(row.to_dict()).encode())
    return row
