"""How long ``powdercloud reproduce --report-only`` takes to rebuild the report from the committed run
summaries, with every combination of readings: from a cold measurement cache, then warm, side by side.

    python benchmarks/report.py [--summaries docs/campaign] [--workers N] [--cache DIR]

Each try is the command as a user runs it (a fresh interpreter: imports and compiled code loaded as
they are), writing into a temporary folder with its own cache (``POWDERCLOUD_CACHE``), so nothing of
the repository is touched.  The table gives the wall time of each, the ratio, and whether the two
reports are byte-identical apart from the line that says when they were generated.  Time it on an
idle machine: nothing else on its cores.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGETS = {"cold": 180.0, "warm": 30.0}
"""The report's goals on two cores [s]."""


def build(out: Path, cache: Path, summaries: Path, workers: int | None) -> float:
    """Rebuild the report into ``out`` with the cache ``cache``; its wall time [s]."""
    command = [sys.executable, "-m", "powdercloud", "reproduce", "--report-only", "--quiet", "--summaries", str(summaries), "--report-dir", str(out)]
    command += ["--workers", str(workers)] if workers else []
    start = time.perf_counter()
    subprocess.run(command, check=True, env={**os.environ, "POWDERCLOUD_CACHE": str(cache), "MPLBACKEND": "Agg"}, cwd=ROOT)
    return time.perf_counter() - start


def same_apart_from_the_date(a: Path, b: Path) -> tuple[bool, list[str]]:
    """Whether every file under ``a`` equals its twin under ``b`` but for lines that say when they were generated."""
    differ = []
    for path in sorted(p for p in a.rglob("*") if p.is_file()):
        twin = b / path.relative_to(a)
        if not twin.is_file():
            differ.append(f"{path.relative_to(a)} (missing)")
            continue
        strip = lambda data: b"\n".join(line for line in data.split(b"\n") if b"Generated" not in line and b'"generated"' not in line)  # noqa: E731
        if strip(path.read_bytes()) != strip(twin.read_bytes()):
            differ.append(str(path.relative_to(a)))
    return not differ, differ


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--summaries", type=Path, default=ROOT / "docs" / "campaign")
    ap.add_argument("--workers", type=int, default=None, help="processes (default one per core)")
    ap.add_argument("--cache", type=Path, default=None, help="the cache to fill (default a temporary one; it must be empty)")
    args = ap.parse_args()
    if args.cache is not None and args.cache.exists() and any(args.cache.iterdir()):
        raise SystemExit(f"--cache {args.cache} is not empty: a cold build needs an empty cache")
    n = len(list(args.summaries.glob("*/r*.npz")))
    with tempfile.TemporaryDirectory(prefix="powdercloud-report-") as tmp:
        root = Path(tmp)
        cache = args.cache or root / "cache"
        times = {phase: build(root / phase, cache, args.summaries, args.workers) for phase in ("cold", "warm")}
        same, differ = same_apart_from_the_date(root / "cold", root / "warm")
    print(f"{n} summaries, {os.cpu_count()} cores, workers {args.workers or 'one per core'}")
    print("| build | wall [s] | goal [s] | within |")
    print("|---|---|---|---|")
    for phase, seconds in times.items():
        print(f"| {phase} | {seconds:.1f} | {TARGETS[phase]:.0f} | {'yes' if seconds <= TARGETS[phase] else 'no'} |")
    print(
        f"cold / warm = {times['cold'] / times['warm']:.1f}; reports byte-identical apart from the date: {'yes' if same else 'no: ' + ', '.join(differ)}"
    )


if __name__ == "__main__":
    main()
