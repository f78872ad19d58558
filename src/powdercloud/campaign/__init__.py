"""The paper's campaign: its ensembles, run on Dask, summarised compactly, and reported against every
number of the paper (``powdercloud reproduce``).

The campaign is an ensemble (:mod:`powdercloud.ensemble`) of the three set-ups × three particle
sizes × K replicas (the paper's K = 20, N = 2000, its end times 20, 10, 5 ms;
:mod:`powdercloud.facts`) and, on top, the same nine cases again with C confirmation replicas
(replicas K to K + C − 1, so their seeds are disjoint from the first K: the held-out set that tests
the rules frozen after the first K were seen; :mod:`.freeze`).  Besides the paper's cases it runs

* the no-drag controls (kernel ``none``) of the three set-ups at a_p = 5 mm and explicit Euler at its
  stable step for the rectangle and the triangle at 5 mm, :data:`CHECK_REPLICAS` replicas each, from
  the packings of their drag runs;
* the step's convergence: the rectangle and the triangle at 5 mm with half the default displacement
  bound of the integrator, :data:`CONVERGENCE_REPLICAS` replicas from the packings of the first ones
  (can the step change a verdict?);
* the set-up readings: the rectangle with W its full width and the triangle with D its base, at each
  size, :data:`SETUP_READING_REPLICAS` replicas each (their own packings).

Each finished run leaves a summary (:mod:`.summary`) in a folder meant to be committed; a campaign
continued on a new machine skips every member that has one, so the hours already spent survive
without the trajectories.  :mod:`.report` turns the summaries into ``report.md`` and a
self-contained ``report.html``.
"""

from __future__ import annotations

import fnmatch
import functools
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from .. import facts
from ..analysis.readings import DEFAULT, Readings
from ..integrators.rkc import DEFAULT_DELTA
from ..ensemble import EnsembleSpec, run_ensemble
from ..progress import track
from .summary import load_summary, summary_path, write_summary

__all__ = ["MASTER_SEED", "CONFIRMATION_REPLICAS", "paper_campaign", "reproduce", "CampaignResult"]

log = logging.getLogger("powdercloud")

MASTER_SEED = 20200211
"""The campaign's master seed (every member's packing seed derives from it)."""
CONTROL_SIZE_MM = 5.0
"""The no-drag controls and the explicit-Euler comparison run at this particle radius [mm]."""
CHECK_REPLICAS = 5
"""Replicas of each no-drag control and of each explicit-Euler case (replicas 0-4 of the drag runs'
packings)."""
EULER_SETUPS = ("rectangle", "triangle")
"""The set-ups run again with explicit Euler."""
CONFIRMATION_REPLICAS = facts.REPLICAS
"""Confirmation replicas of each of the paper's cases (replicas K .. K + C - 1 after the K discovery
replicas: seeds disjoint from theirs)."""
CONVERGENCE_REPLICAS = 10
"""Replicas of the rectangle and the triangle at 5 mm run again with half the default displacement
bound (replicas 0-9 of the drag runs' packings)."""
CONVERGENCE_OPTIONS = {"delta": DEFAULT_DELTA / 2}
"""The integrator options of the convergence runs: half the default largest relative displacement per step."""
SETUP_READINGS = ({"setup.name": ["rectangle"], "setup.reading": ["full"]}, {"setup.name": ["triangle"], "setup.aspect": ["base"]})
"""The other readings of the set-ups' sizes (W the rectangle's full width, D the triangle's base), run at every size."""
SETUP_READING_REPLICAS = 2
"""Replicas of each set-up reading at each size."""


def paper_campaign(
    replicas: int = facts.REPLICAS,
    sizes: Sequence[float] = facts.RADII_MM,
    setups: Sequence[str] = facts.SETUPS,
    controls: bool = True,
    master_seed: int = MASTER_SEED,
    base: dict[str, Any] | None = None,
    euler: bool = True,
    confirmation: int = 0,
    diagnostics: bool = False,
) -> EnsembleSpec:
    """The paper's campaign as an ensemble: setups × sizes × (replicas + confirmation), plus the
    no-drag controls and the explicit-Euler comparison (:data:`CHECK_REPLICAS` replicas each, at most
    ``replicas``) and, with ``diagnostics``, the convergence runs and the set-up readings (module
    docstring).

    Every run uses the paper's N = 2000, its end time for the size, 100 frames, the paper kernel and
    the default integrator; ``base`` (run configuration tables) changes that for every run (e.g. a
    small N and a short end time for a quick check; the name then says so).  A campaign with fewer
    replicas is the first replicas of a larger one (replica k's seed does not depend on the number
    of replicas), so the confirmation replicas ``replicas .. replicas + confirmation - 1`` never share
    a seed with the first ``replicas``.
    """
    if replicas < 1 or confirmation < 0:
        raise ValueError(f"replicas = {replicas}, confirmation = {confirmation}: give replicas >= 1 and confirmation >= 0")
    paper: dict[str, Any] = {"setup.name": list(setups), "physics.a_p_mm": [float(s) for s in sizes]}
    sweeps: list[dict[str, Any]] = [paper]
    checks = min(CHECK_REPLICAS, replicas)
    if controls:
        sweeps.append({"setup.name": list(setups), "physics.a_p_mm": [CONTROL_SIZE_MM], "run.kernel": ["none"], "replicas": checks})
    euler_setups = [s for s in EULER_SETUPS if s in setups]
    if euler and euler_setups:
        sweeps.append({"setup.name": euler_setups, "physics.a_p_mm": [CONTROL_SIZE_MM], "run.integrator": ["euler"], "replicas": checks})
    if diagnostics:
        if euler_setups:
            sweeps.append({"setup.name": euler_setups, "physics.a_p_mm": [CONTROL_SIZE_MM], "run.integrator_options": [dict(CONVERGENCE_OPTIONS)],
                           "replicas": min(CONVERGENCE_REPLICAS, replicas)})
        for reading in SETUP_READINGS:
            if reading["setup.name"][0] in setups:
                sweeps.append({**reading, "physics.a_p_mm": paper["physics.a_p_mm"], "replicas": min(SETUP_READING_REPLICAS, replicas)})
    if confirmation:
        sweeps[0] = {**paper, "replicas": replicas + confirmation}
    tag = (f"r{replicas}" + (f"c{confirmation}" if confirmation else "") + "-" + "-".join(f"{float(s):g}" for s in sizes) + "mm-"
           + "-".join(setups) + ("" if controls else "-nocontrols") + ("" if euler else "-noeuler") + ("-diagnostics" if diagnostics else ""))
    tables: dict[str, Any] = {"setup": {"n": facts.N}}
    for table, fields in (base or {}).items():
        tables.setdefault(table, {}).update(fields)
    name = f"paper-{tag}" if base is None else f"custom-{tag}"
    return EnsembleSpec(name=name, master_seed=master_seed, replicas=replicas, base=tables, sweeps=tuple(sweeps))


@dataclass(frozen=True)
class CampaignResult:
    """What :func:`reproduce` did: members summarised before and now, those that failed, the report."""

    spec: EnsembleSpec
    summarised: int
    ran: int
    failed: tuple[str, ...]
    report: dict | None


def reproduce(
    *,
    replicas: int = facts.REPLICAS,
    confirmation: int = CONFIRMATION_REPLICAS,
    sizes: Sequence[float] = facts.RADII_MM,
    setups: Sequence[str] = facts.SETUPS,
    controls: bool = True,
    euler: bool = True,
    diagnostics: bool = True,
    base: dict[str, Any] | None = None,
    cases: Sequence[str] = (),
    runs_dir: str | os.PathLike = "runs/campaign",
    summaries_dir: str | os.PathLike = "docs/campaign",
    report_dir: str | os.PathLike = "docs",
    run: bool = True,
    scheduler: str | None = None,
    workers: int | None = None,
    threads_per_run: int = 1,
    progress: bool = False,
    console: Any = None,
    readings: Readings = DEFAULT,
) -> CampaignResult:
    """Run what is missing of the paper's campaign and write its report.

    Parameters
    ----------
    replicas, confirmation, sizes, setups, controls, euler, diagnostics, base
        The campaign (:func:`paper_campaign`): ``replicas`` discovery replicas per case and
        ``confirmation`` more, held out (default 20 and 20).
    cases : sequence of str
        Run only the members of the cases matching one of these patterns (``fnmatch``, e.g.
        ``"*-integrator_options-*"``); default every case.  The report still reads every summary.
    runs_dir : path
        Where the ensemble's run folders go (``<runs_dir>/<ensemble name>``; not committed).
    summaries_dir : path
        Where each finished run's summary goes (``<case>/r<k>.npz``; commit it).  Members with a
        summary are not run again.
    report_dir : path
        Where ``report.md``, ``report.html`` and ``report_figures/`` go.
    run : bool
        Run the missing members (False: report from the summaries there are).
    scheduler, workers, threads_per_run, progress, console
        As for :func:`powdercloud.ensemble.run_ensemble`.
    readings : Readings
        The readings of the report's verdict column (:mod:`powdercloud.analysis.readings`).
    """
    from .report import write_report

    spec = paper_campaign(replicas, sizes, setups, controls, base=base, euler=euler, confirmation=confirmation, diagnostics=diagnostics)
    members = spec.members()
    have = {m.key for m in members if summary_path(summaries_dir, m.key).exists()}
    wanted = [m for m in members if not cases or any(fnmatch.fnmatchcase(m.case, pattern) for pattern in cases)]
    # replica-major: a campaign stopped early leaves every case with about as many replicas as the others
    todo = [m.key for m in sorted(wanted, key=lambda m: m.replica) if m.key not in have]
    failed: tuple[str, ...] = ()
    log.info("campaign %s: %d runs, %d summarised, %d to run", spec.name, len(members), len(have), len(todo))
    if run and todo:
        after = functools.partial(write_summary, root=str(summaries_dir))
        status = run_ensemble(spec, Path(runs_dir) / spec.name, scheduler=scheduler, workers=workers,
                              threads_per_run=threads_per_run, progress=progress, console=console, after=after, only=todo)
        failed = tuple(s.member.key for s in status.members if s.state == "failed")
    done = [m for m in members if summary_path(summaries_dir, m.key).exists()]
    loaded = [load_summary(summary_path(summaries_dir, m.key)) for m in track(done, "reading summaries", enabled=progress)]
    report = write_report(loaded, report_dir, spec=spec, discovery=replicas, readings=readings) if done else None
    return CampaignResult(spec, len(have), len(done) - len(have), failed, report)
