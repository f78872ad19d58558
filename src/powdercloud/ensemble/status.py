"""How an ensemble stands, read from its folder alone (so another process's ensemble can be watched).

The ensemble's manifest (``ensemble.json``) lists its members; each member's run folder has its own
manifest with its status.  Nothing else is needed: a member is ``pending`` until its folder has a
manifest, then whatever its run says (``running``, ``interrupted``, ``failed``, ``finished``).
A member the manifest lists as done elsewhere (a campaign's committed summary, made on another
machine) and without a folder here is ``skipped``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from ..progress import format_duration
from ..runs import RunError, open_run
from ..runs.files import MANIFEST
from .record import read_ensemble
from .spec import Member

__all__ = ["MemberStatus", "EnsembleStatus", "ensemble_status"]


@dataclass(frozen=True)
class MemberStatus:
    """One member's state: ``pending``, ``running``, ``interrupted``, ``failed``, ``finished`` or ``skipped``.

    ``fraction`` is the simulated fraction of its run, ``wall_s`` its computing time so far [s].
    """

    member: Member
    state: str
    fraction: float
    wall_s: float
    message: str | None = None


@dataclass(frozen=True)
class EnsembleStatus:
    """The members' states and what they add up to."""

    path: Path
    name: str
    members: tuple[MemberStatus, ...]
    slots: int

    def count(self, state: str) -> int:
        """Members in ``state``."""
        return sum(m.state == state for m in self.members)

    @property
    def done(self) -> bool:
        """Whether no member is pending, running or interrupted."""
        return all(m.state in ("finished", "failed", "skipped") for m in self.members)

    def eta_s(self) -> float:
        """Wall-clock seconds left, estimated: the remaining work of each member (its own rate when
        running, the mean of finished members of its case, else of all) spread over the slots."""
        finished = [m for m in self.members if m.state == "finished" and m.wall_s > 0]
        if not finished:
            return math.nan
        by_case: dict[str, list[float]] = {}
        for m in finished:
            by_case.setdefault(m.member.case, []).append(m.wall_s)
        overall = sum(m.wall_s for m in finished) / len(finished)
        left = 0.0
        for m in self.members:
            if m.state in ("finished", "failed", "skipped"):
                continue
            typical = sum(by_case.get(m.member.case, [overall])) / len(by_case.get(m.member.case, [overall]))
            if m.fraction > 0.02 and m.wall_s > 0:
                left += m.wall_s * (1 - m.fraction) / m.fraction
            else:
                left += typical * (1 - m.fraction)
        return left / max(1, self.slots)

    def summary(self) -> str:
        """One line: counts by state and the ETA."""
        parts = [f"{self.count(s)} {s}" for s in ("finished", "skipped", "running", "interrupted", "pending", "failed") if self.count(s)]
        eta = self.eta_s()
        return (
            f"{self.name}: {len(self.members)} runs: "
            + ", ".join(parts)
            + (f"; about {format_duration(eta)} left" if math.isfinite(eta) and not self.done else "")
        )

    def table(self) -> str:
        """A line per case: replicas by state (an interrupted one apart from the pending), mean wall
        time of the finished ones."""
        cases: dict[str, list[MemberStatus]] = {}
        for m in self.members:
            cases.setdefault(m.member.case, []).append(m)
        width = max(len(c) for c in cases) if cases else 4
        states = ("finished", "skipped", "running", "interrupted", "failed", "pending")
        lines = [f"{'case':<{width}}  runs  " + "  ".join(states) + "  mean wall"]
        for case, ms in cases.items():
            walls = [m.wall_s for m in ms if m.state == "finished"]
            mean = format_duration(sum(walls) / len(walls)) if walls else "-"
            counts = "  ".join(f"{sum(m.state == s for m in ms):>{len(s)}}" for s in states)
            lines.append(f"{case:<{width}}  {len(ms):>4}  {counts}  {mean:>9}")
        for m in self.members:
            if m.state == "failed":
                lines.append(f"failed: {m.member.key}: {m.message or 'see its run.log'}")
        lines.append(self.summary())
        return "\n".join(lines)


def _member_status(root: Path, member: Member, skipped: bool, error: str | None) -> MemberStatus:
    folder = root / member.key
    if not (folder / MANIFEST).exists():
        if error is not None:  # it failed before its run folder was written (e.g. its force was refused)
            return MemberStatus(member, "failed", 0.0, 0.0, error)
        return MemberStatus(member, "skipped", 1.0, 0.0) if skipped else MemberStatus(member, "pending", 0.0, 0.0)
    try:
        run = open_run(folder)
    except RunError as exc:
        return MemberStatus(member, "interrupted", 0.0, 0.0, str(exc))
    status = run.status
    t_end = run.resolved.t_end_s
    fraction = 1.0 if run.state == "finished" else (status.time_s / t_end if status.time_s is not None and t_end > 0 else 0.0)
    return MemberStatus(member, run.state, fraction, status.wall_s or 0.0, run.message)


def ensemble_status(path: str | os.PathLike) -> EnsembleStatus:
    """Read how the ensemble in ``path`` stands (works while another process runs it)."""
    root = Path(path)
    record = read_ensemble(root)
    skipped = set(record.skipped)
    members = tuple(_member_status(root, m, m.key in skipped, record.errors.get(m.key)) for m in record.members)
    return EnsembleStatus(root, record.name or root.name, members, record.slots)
