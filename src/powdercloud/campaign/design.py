"""The campaign's design: the paper's cases, the held-out confirmation replicas and the diagnostics,
as one ensemble (:func:`paper_campaign`; the package docstring says what each part is for)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .. import facts
from ..ensemble import EnsembleSpec
from ..integrators.rkc import DEFAULT_DELTA

__all__ = [
    "MASTER_SEED",
    "CONTROL_SIZE_MM",
    "CHECK_REPLICAS",
    "EULER_SETUPS",
    "CONFIRMATION_REPLICAS",
    "CONVERGENCE_REPLICAS",
    "CONVERGENCE_OPTIONS",
    "SETUP_READINGS",
    "SETUP_READING_REPLICAS",
    "paper_campaign",
]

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
            sweeps.append(
                {
                    "setup.name": euler_setups,
                    "physics.a_p_mm": [CONTROL_SIZE_MM],
                    "run.integrator_options": [dict(CONVERGENCE_OPTIONS)],
                    "replicas": min(CONVERGENCE_REPLICAS, replicas),
                }
            )
        for reading in SETUP_READINGS:
            if reading["setup.name"][0] in setups:
                sweeps.append({**reading, "physics.a_p_mm": paper["physics.a_p_mm"], "replicas": min(SETUP_READING_REPLICAS, replicas)})
    if confirmation:
        sweeps[0] = {**paper, "replicas": replicas + confirmation}
    tag = (
        f"r{replicas}"
        + (f"c{confirmation}" if confirmation else "")
        + "-"
        + "-".join(f"{float(s):g}" for s in sizes)
        + "mm-"
        + "-".join(setups)
        + ("" if controls else "-nocontrols")
        + ("" if euler else "-noeuler")
        + ("-diagnostics" if diagnostics else "")
    )
    tables: dict[str, Any] = {"setup": {"n": facts.N}}
    for table, fields in (base or {}).items():
        tables.setdefault(table, {}).update(fields)
    name = f"paper-{tag}" if base is None else f"custom-{tag}"
    return EnsembleSpec(name=name, master_seed=master_seed, replicas=replicas, base=tables, sweeps=tuple(sweeps))
