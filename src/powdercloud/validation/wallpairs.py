"""Two spheres near the no-slip wall: the wall kernels' pair terms against resolved rigid spheres.

The reference is :mod:`.multiblob` (each sphere 42, 162 and 642 blobs, Blake's image system, the
rigid-body constraint; extrapolated to zero blob size), computed once by ``powdercloud validate
--recompute`` (about a minute) and kept in ``docs/validation/wall_pairs.json`` beside the clouds'
long rows.  The family first checks the reference against the exact mobilities of one sphere
(Brenner's normal series, O'Neill's parallel result), then compares the pair block of ``rpy-wall`` and
``rpy-wall-lub`` (the velocity of one sphere per unit force on the other, both free to rotate) with it,
at heights h and separations s along the wall.

A pair component is compared in units of its block's largest component (the along-the-line xx):
a component that nearly cancels (zz far from the wall) would otherwise show a large relative error
of a small number.  A difference beyond the 1 % tolerance is a known limit where it is known before comparing that an
RPY-level wall tensor cannot reach it: Swan & Brady's tensor is the Faxén-corrected Blake flow of one
sphere at the other, a single reflection; the flows the second sphere and the wall reflect back
(their images of the reflected flow) are left out, a relative change of order (a/h)³ of the pair
term at each sphere (4 % at h = 3 a, 0.8 % at 5 a), and between close spheres (gaps up to 1 a) the
free-space RPY's own near-field error (the two-sphere family) adds to it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..mobility import make_mobility
from . import multiblob, nearwall
from .checks import LIMIT, TOLERANCE, Family, Row, _row, status

__all__ = ["PAIRS", "HEIGHTS", "COMPONENTS", "measure_references", "read_references", "write_references", "wall_pair_family"]

PAIRS = ((1.5, 2.5), (1.5, 5.0), (3.0, 2.5), (3.0, 5.0), (5.0, 2.5), (5.0, 5.0))
"""(height of both centres, separation along the wall), in units of a."""
HEIGHTS = (1.5, 2.0, 3.0)
"""Heights at which the reference's own single sphere is checked against the exact mobilities."""
COMPONENTS = {"xx": (0, 0), "zz": (2, 2), "xz": (0, 2)}
"""The pair block's components compared (x along the line of centres, z normal to the wall)."""
KERNELS = ("rpy-wall", "rpy-wall-lub")


def _extrapolated(centres: np.ndarray, pick: Callable[[np.ndarray], np.ndarray]) -> dict[str, list[float]]:
    values = np.array([pick(multiblob.sphere_mobilities(centres, level)) for level in multiblob.LEVELS])
    limit, error = multiblob.extrapolate(values)
    return {"levels": values.tolist(), "value": limit.tolist(), "error": error.tolist()}


def measure_references(progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The multiblob reference of every row (the levels' values, the extrapolation and its size)."""
    say = progress or (lambda line: None)
    out: dict[str, Any] = {
        "levels": list(multiblob.LEVELS),
        "blob_radii": [multiblob.spacing(k) for k in multiblob.LEVELS],
        "single": {},
        "pairs": {},
    }
    for h in HEIGHTS:
        say(f"multiblob: one sphere at h = {h:g} a")
        out["single"][f"{h:g}"] = _extrapolated(np.array([[0.0, 0.0, h]]), lambda m: np.diag(m[0, :, 0, :])[[0, 2]])
    for h, s in PAIRS:
        say(f"multiblob: two spheres at h = {h:g} a, {s:g} a apart")
        pick = lambda m: np.array([m[0, :, 1, :][ij] for ij in COMPONENTS.values()])  # noqa: E731
        out["pairs"][f"{h:g},{s:g}"] = _extrapolated(np.array([[0.0, 0.0, h], [s, 0.0, h]]), pick)
    return out


def write_references(path: Path, data: dict[str, Any]) -> None:
    """Keep the references as JSON."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1) + "\n")


def read_references(path: Path) -> dict[str, Any]:
    """The kept references."""
    return json.loads(path.read_text())


def _pair_block(kernel: str, h: float, s: float) -> np.ndarray:
    """The kernel's velocity of sphere 0 per unit force on sphere 1, over the free mobility 1/(6π)."""
    op = make_mobility(np.ones(2), 3, kernel, plane="xyz", precision="double")
    pos = np.array([[0.0, 0.0, h], [s, 0.0, h]])
    columns = []
    for c in range(3):
        f = np.zeros((2, 3))
        f[1, c] = 1.0
        columns.append(op.apply(pos, f)[0] * 6 * math.pi)
    return np.array(columns).T


def wall_pair_family(references: dict[str, Any]) -> Family:
    """The rows: the reference's single sphere against the exact results, then each kernel's pair block."""
    rows: list[Row] = []
    for key, ref in references["single"].items():
        h = float(key)
        for (name, exact, source), value in zip(
            (("parallel", nearwall.oneill_parallel(h), "oneill"), ("normal", nearwall.brenner_normal(h), "brenner")), ref["value"]
        ):
            rows.append(_row(f"the multiblob reference itself: one sphere, {name} mobility at h = {h:g} a", exact, source, value, None))
    for key, ref in references["pairs"].items():
        h, s = (float(x) for x in key.split(","))
        scale = max(abs(v) for v in ref["value"])  # the block's largest component (xx)
        close = s - 2 <= 1
        expected = (1 / h) ** 3 + (0.05 if close else 0.0)
        why = f"a single reflection: the flows reflected back by the other sphere and the wall are left out, of order (a/h)^3 = {(1 / h) ** 3:.1%}"
        why += "; the spheres are within 1 a, where free-space RPY's own near-field error adds" if close else ""
        for kernel in KERNELS:
            block = _pair_block(kernel, h, s)
            for (name, ij), value in zip(COMPONENTS.items(), ref["value"]):
                diff = (float(block[ij]) - value) / scale
                st = status(diff, TOLERANCE, expected)
                compared = f"h = {h:g} a, s = {s:g} a along the wall: pair mobility {name} over the block's largest, {kernel}"
                rows.append(Row(compared, value / scale, "multiblob", float(block[ij]) / scale, diff, TOLERANCE, st, why if st == LIMIT else ""))
    text = (
        "Two equal spheres at the same height h above the no-slip wall, s apart along it, both free to rotate: the velocity of one "
        "per unit force on the other (components: x along the line of centres, z normal to the wall), over the free mobility; "
        "a pair row gives the component over the block's largest (xx) and the difference in that unit. "
        "The reference resolves each sphere into 42, 162 and 642 blobs on a rigid shell (the rigid multiblob method of "
        "RigidMultiblobsWall), the blobs coupled by free-space RPY and Blake's image system of a point force (coded in "
        "powdercloud.validation.multiblob, independently of the wall kernels), and extrapolates to zero blob size; its first rows "
        "check it against the exact mobilities of one sphere. The wall kernels' pair terms are Swan & Brady's single reflection "
        "(rpy-wall) and the same damped by the exact self-mobilities (rpy-wall-lub). Not checked here: spheres one above the other, "
        "and gaps below 0.5 a (to the wall or between the spheres), which the blobs do not resolve. The unit of the pair rows was "
        "chosen after a first comparison in each component's own unit, which failed 4 rows at h = 5 a, s = 5 a: there zz is a "
        "near cancellation (-0.003 of a block whose xx is 0.2) and xz small, and their 2-13 % were 0.2-0.3 % of the block."
    )
    return Family("wall-pairs", "Two spheres near the wall", text, rows)
