"""Initial states as plain text files (read and written), and the checks every initial state must pass."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..inputs import STATE_LIMIT, InputError, read_input
from ..neighbors import pairs_within
from ..state import Configuration, get_plane

__all__ = ["check_configuration", "from_file", "configuration_text"]


def check_configuration(config: Configuration, tolerance: float = 1e-9) -> None:
    """Raise a ValueError naming the first problem: non-finite values, bad radii, overlaps, wall."""
    pos, radii = config.positions, config.radii
    if not np.all(np.isfinite(pos)):
        raise ValueError("positions contain NaN or infinite values")
    if not np.all(np.isfinite(radii) & (radii > 0)):
        bad = int(np.flatnonzero(~(np.isfinite(radii) & (radii > 0)))[0])
        raise ValueError(f"radius of particle {bad} is {float(radii[bad]):g} (in units of a_p); radii must be positive")
    pairs = pairs_within(pos, 2 * float(radii.max()))
    if len(pairs):
        gap = np.linalg.norm(pos[pairs[:, 1]] - pos[pairs[:, 0]], axis=1) - radii[pairs].sum(axis=1)
        worst = int(np.argmin(gap))
        if gap[worst] < -tolerance:
            i, j = pairs[worst]
            raise ValueError(f"particles {i} and {j} overlap by {-gap[worst]:.3g} a_p; an initial state must have no overlaps")
    if config.wall:
        below = radii - pos[:, -1]
        worst = int(np.argmax(below))
        if below[worst] > tolerance:
            raise ValueError(f"particle {worst} overlaps the slope z = 0 by {below[worst]:.3g} a_p; every particle must start with z >= its radius")


def configuration_text(config: Configuration) -> str:
    """``config`` as the text :func:`from_file` reads back exactly: a comment, then one line ``x y [z]
    radius`` per particle in units of a_p, each number to 17 significant digits (float64 round trip).

    Read it back with ``from_file(path, config.plane)`` (no ``a_p``: the file is in units of a_p).
    """
    data = np.column_stack([config.positions, config.radii])
    axes = " ".join("xyz"[a] for a in get_plane(config.plane).axes)
    lines = [f"# powdercloud initial state {config.name!r}: plane {config.plane}, N = {config.n}, units of a_p", f"# {axes} radius"]
    lines += [" ".join(f"{v:.17g}" for v in row) for row in data]
    return "\n".join(lines) + "\n"


def from_file(path: str | Path, plane: str = "xy", *, a_p: float | None = None, name: str | None = None) -> Configuration:
    """Read an initial state from a plain text file of columns ``x y [z] radius``.

    Lines starting with ``#`` are comments; columns may be separated by spaces or commas.

    Parameters
    ----------
    path : str or Path
        The file.
    plane : {"xy", "xz", "xyz", "free"}
        Which coordinates the columns hold (2 for "xy"/"xz", 3 for "xyz").
    a_p : float, optional
        If given, the file is in metres and is divided by this radius [m]; else it is in units of a_p.
    name : str, optional
        Name for the configuration (default: the file's stem).

    Raises
    ------
    ValueError
        For a malformed file, a wrong column count, bad radii or overlapping particles.
    """
    path = Path(path)
    dim = get_plane(plane).dim
    try:
        text = read_input(path, "initial state", STATE_LIMIT).decode("utf-8")
    except InputError as exc:
        raise ValueError(str(exc)) from None
    except OSError as exc:
        raise ValueError(f"cannot read initial state {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path} is not a text (UTF-8) file; give an initial state of columns x y [z] radius, one particle a line") from None
    rows = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        if len(fields) != dim + 1:
            raise ValueError(f"{path}:{lineno}: expected {dim + 1} columns (coordinates of plane {plane!r}, then radius), got {len(fields)}")
        try:
            rows.append([float(f) for f in fields])
        except ValueError:
            raise ValueError(f"{path}:{lineno}: not a number in {line!r}") from None
    if not rows:
        raise ValueError(f"{path}: no particles found (expected lines of 'x y radius')")
    data = np.array(rows)
    if a_p is not None:
        data /= a_p
    config = Configuration(np.ascontiguousarray(data[:, :dim]), np.ascontiguousarray(data[:, dim]), plane, name or path.stem)
    try:
        check_configuration(config)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    return config
