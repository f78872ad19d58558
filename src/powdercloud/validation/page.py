"""docs/validation.md: every check's rows, its figure and the sources, from one call.

:func:`validate` runs the fast checks (seconds), takes the long ones (cloud ensembles up to
N = 10^5, minutes with the FMM) from the JSON file they were kept in, or measures them again
(``recompute``), and writes the page and its figures under ``out``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from . import checks, plots, wallpairs
from .checks import Family, Row
from .clouds import LONG_ENSEMBLES, measure_ensembles, read_ensembles, write_ensembles
from .references import SOURCES

__all__ = ["Validation", "validate", "write_page", "LONG_RESULTS", "WALL_PAIR_RESULTS"]

LONG_RESULTS = Path("validation") / "clouds.json"
WALL_PAIR_RESULTS = Path("validation") / "wall_pairs.json"
"""The multiblob references of the two spheres near the wall (:mod:`.wallpairs`), kept like the clouds' long rows."""
"""Where, under the output folder, the long rows' per-seed results are kept."""
FIGURES = {"clouds": plots.cloud_figure, "two_spheres": plots.two_sphere_figure, "wall": plots.wall_figure}
"""The figure of each family that has one, by the family's key."""


@dataclass(frozen=True)
class Validation:
    """What :func:`validate` did: the families, the page, the figures."""

    families: list[Family]
    page: Path
    figures: list[Path]

    @property
    def rows(self) -> list[Row]:
        """Every row of every family."""
        return [r for f in self.families for r in f.rows]

    def count(self, status: str) -> int:
        """The number of rows with ``status``."""
        return sum(r.status == status for r in self.rows)

    def summary(self) -> str:
        """One line: rows passed, known limits, failures, and the page."""
        independent = sum(r.status == checks.PASS and r.kind == "independent" for r in self.rows)
        return (
            f"{len(self.rows)} rows: {self.count(checks.PASS)} pass ({independent} against independent results), "
            f"{self.count(checks.LIMIT)} known limits, {self.count(checks.FAIL)} fail; wrote {self.page}"
        )


def validate(
    out: Path, *, fast: bool = False, recompute: bool = False, command: str = "powdercloud validate", progress: Callable[[str], None] | None = None
) -> Validation:
    """Run the checks and write ``out/validation.md`` and its figures under ``out/validation/``.

    Parameters
    ----------
    out : Path
        The documentation folder (docs in the repository).
    fast : bool
        Only the fast checks: the long rows are left out of the page.
    recompute : bool
        Measure the long rows again (minutes) and keep them in ``out/validation/clouds.json`` and
        ``out/validation/wall_pairs.json``; without it they are read from there.
    command : str
        The command line the page names as its source.
    progress : callable, optional
        Called with a line of text as the checks go.

    Raises
    ------
    ValueError
        If the long rows are asked for, not recomputed, and a file of them is missing;
        or if both ``fast`` and ``recompute`` are given.
    """
    if fast and recompute:
        raise ValueError("fast leaves the long rows out and recompute measures them again; ask for one of them")
    kept = out / LONG_RESULTS
    for path in (kept, out / WALL_PAIR_RESULTS):
        if not (fast or recompute or path.is_file()):
            raise ValueError(f"no kept long results at {path}; measure them (powdercloud validate --recompute, minutes) or leave them out (--fast)")
    say = progress or (lambda line: None)
    say("fast checks: clouds up to N = 1000, two spheres, the wall, the paper's kernel")
    families = checks.fast_families()
    if not fast:
        if recompute:
            write_ensembles(kept, measure_ensembles(LONG_ENSEMBLES, progress=say))
            wallpairs.write_references(out / WALL_PAIR_RESULTS, wallpairs.measure_references(progress=say))
        long_rows = checks.cloud_family(read_ensembles(kept))
        families[0].rows.extend(long_rows.rows)
        for shape, points in long_rows.curves.items():
            families[0].curves[shape].extend(points)
        families.append(wallpairs.wall_pair_family(wallpairs.read_references(out / WALL_PAIR_RESULTS)))
    say("figures")
    figures = [FIGURES[f.key](f.curves, out / "validation" / f.key) for f in families if f.key in FIGURES]
    page = write_page(out / "validation.md", families, {f.stem: f.relative_to(out) for f in figures}, command, fast)
    return Validation(families, page, figures)


def _number(x: float) -> str:
    """A table number: 5 significant digits, scientific where small or large."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    return f"{x:.5g}" if 1e-3 <= abs(x) < 1e5 else f"{x:.3e}"


def _cell(text: str) -> str:
    """Text for a table cell: its bars escaped."""
    return text.replace("|", "\\|")


def _table(rows: list[Row]) -> list[str]:
    lines = ["| compared | reference | source | kind | ours | difference | tolerance | status |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        state = f"**{r.status}**" + (f": {_cell(r.note)}" if r.note else "")
        lines.append(
            f"| {_cell(r.compared)} | {_number(r.reference)} | [{r.source}](#{r.source}) | {r.kind} | {_number(r.ours)} | "
            f"{r.difference:+.2e} | {_number(r.tolerance)} | {state} |"
        )
    return lines


def _counts(rows: list[Row]) -> str:
    """``52 rows: 30 pass, ...`` per kind of reference."""
    words = {
        "independent": "against independent results",
        "identity": "identity checks (two codings of one formula, or a kernel built from its reference: they check the coding, not the physics)",
        "derived": "against our own derivations",
    }
    parts = []
    for kind in checks.KINDS:
        mine = [r for r in rows if r.kind == kind]
        if mine:
            c = {s: sum(r.status == s for r in mine) for s in (checks.PASS, checks.LIMIT, checks.FAIL)}
            parts.append(f"{len(mine)} {words[kind]}: {c[checks.PASS]} pass, {c[checks.LIMIT]} known limits, {c[checks.FAIL]} fail")
    return "; ".join(parts)


def _slug(title: str) -> str:
    """The anchor a code host and the documentation site (MyST's heading anchors) give a heading."""
    return re.sub(r"[^\w\- ]", "", title.strip().lower()).replace(" ", "-")


def write_page(path: Path, families: list[Family], figures: dict[str, Path], command: str, fast: bool) -> Path:
    """Write the page: how to read it, a summary, each family with its figure and rows, the sources."""
    rows = [r for f in families for r in f.rows]
    count = {s: sum(r.status == s for r in rows) for s in (checks.PASS, checks.LIMIT, checks.FAIL)}
    lines = [
        "# Validation against the literature",
        "",
        f"Written by `{command}`"
        + (" (fast checks only: the long cloud ensembles and the two spheres near the wall are left out)" if fast else "")
        + "; do not edit by hand (`powdercloud validate --write` writes it; without `--write` the page goes to a "
        "temporary or given folder). `powdercloud validate --fast` runs the checks that take seconds (they run in CI, "
        "tests/test_validation.py); the long rows (clouds of 3000 to 100 000 spheres, and the multiblob references of two "
        f"spheres near the wall) are kept in [{LONG_RESULTS}]({LONG_RESULTS}) and [{WALL_PAIR_RESULTS}]({WALL_PAIR_RESULTS}) "
        "and redrawn from them; `--recompute` measures them again (minutes).",
        "",
        "Each row compares one number of ours (the engine's mobility operators, as runs use them, unless the row says "
        "otherwise) with a published result. Units: speeds over the Stokes speed U_s of one sphere, mobilities over "
        "the free mobility 1/(6 pi mu a), lengths in the radius a. The difference is ours/reference - 1 (for a "
        "bound, ours - reference). Kind: independent (a published result computed another way), identity (two codings "
        "of one formula, or a kernel built from the reference: counted apart, as they show the coding, not the physics), "
        "derived (the reference is, or contains, our own derivation). Status:",
        "",
        f"- **pass**: within the tolerance: {checks.TOLERANCE:.0%} for a mobility or a speed, the accuracy a user "
        "should be able to count on; three standard errors (and a quarter of the first-order correction) for an "
        "ensemble mean;",
        "- **known limit**: not within it, where it is known *before the comparison* that the kernel cannot be: its "
        "leading neglected term (from the exact result's far-field expansion) exceeds the tolerance, or the gap is in "
        f"the lubrication layer (<= {checks.LUBRICATION_GAP:g} a), or the paper's tensor differs from RPY by design; "
        "the note says which, with the expected size;",
        "- **fail**: neither; a failure of the engine or of our reading.",
        "",
        f"**{len(rows)} rows: {count[checks.PASS]} pass, {count[checks.LIMIT]} known limits, {count[checks.FAIL]} fail.** "
        f"By what the reference is: {_counts(rows)}.",
        "",
        "| check | rows | pass | known limit | fail |",
        "|---|---|---|---|---|",
    ]
    for i, f in enumerate(families, 1):
        c = {s: sum(r.status == s for r in f.rows) for s in count}
        lines.append(f"| [{f.title}](#{_slug(f'{i}. {f.title}')}) | {len(f.rows)} | {c[checks.PASS]} | {c[checks.LIMIT]} | {c[checks.FAIL]} |")
    for i, f in enumerate(families, 1):
        lines += ["", f"## {i}. {f.title}", "", f.text, ""]
        if f.key in figures:
            lines += [f"![{f.title}]({figures[f.key].as_posix()})", ""]
        lines += _table(f.rows)
    lines += ["", "## Sources"]
    for key in sorted(SOURCES):  # a heading each, so that a row's link is a heading anchor on a code host and on the site
        lines += ["", f"### {key}", "", SOURCES[key]]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path
