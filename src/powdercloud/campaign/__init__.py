"""The paper's campaign: its ensembles, run on Dask, summarised compactly, and reported against every
number of the paper (``powdercloud reproduce``).

The campaign is an ensemble (:mod:`powdercloud.ensemble`) of the three set-ups × three particle
sizes × K replicas (the paper's K = 20, N = 2000, its end times 20, 10, 5 ms;
:mod:`powdercloud.facts`) and, on top, the same nine cases again with C confirmation replicas
(replicas K to K + C − 1, so their seeds are disjoint from the first K: the held-out set that tests
the rules frozen after the first K were seen; :mod:`.freeze`).  Besides the paper's cases it runs

* the no-drag controls (kernel ``none``) of the three set-ups at a_p = 5 mm and explicit Euler at its
  stable step for the rectangle and the triangle at 5 mm, :data:`~powdercloud.campaign.design.CHECK_REPLICAS` replicas each, from
  the packings of their drag runs;
* the step's convergence: the rectangle and the triangle at 5 mm with half the default displacement
  bound of the integrator, :data:`~powdercloud.campaign.design.CONVERGENCE_REPLICAS` replicas from the packings of the first ones
  (can the step change a verdict?);
* the set-up readings: the rectangle with W its full width and the triangle with D its base, at each
  size, :data:`~powdercloud.campaign.design.SETUP_READING_REPLICAS` replicas each (their own packings).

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
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import facts
from ..analysis.readings import DEFAULT, Readings
from ..ensemble import EnsembleSpec, run_ensemble
from ..progress import track
from .design import CONFIRMATION_REPLICAS, MASTER_SEED, paper_campaign
from .summary import load_summary, summary_path, write_summary

__all__ = ["MASTER_SEED", "CONFIRMATION_REPLICAS", "paper_campaign", "reproduce", "CampaignResult"]

log = logging.getLogger("powdercloud")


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
        status = run_ensemble(
            spec,
            Path(runs_dir) / spec.name,
            scheduler=scheduler,
            workers=workers,
            threads_per_run=threads_per_run,
            progress=progress,
            console=console,
            after=after,
            only=todo,
        )
        failed = tuple(s.member.key for s in status.members if s.state == "failed")
    done = [m for m in members if summary_path(summaries_dir, m.key).exists()]
    loaded = [load_summary(summary_path(summaries_dir, m.key)) for m in track(done, "reading summaries", enabled=progress)]
    report = write_report(loaded, report_dir, spec=spec, discovery=replicas, readings=readings, workers=workers, progress=progress) if done else None
    return CampaignResult(spec, len(have), len(done) - len(have), failed, report)
