"""The README's Python snippets run as written, at small N: each ```python block is extracted, its
particle counts and end times shrunk by the substitutions below (and nothing else), and executed
in a fresh folder that holds a copy of the repository's examples/, as from the repository's root."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"

SMALL = [  # (pattern, replacement): the README's sizes, shrunk
    (r"\bn=2000\b", "n=60"),
    (r"t_end=5e-3, frame_interval=5e-5", "t_end=2e-5, frame_interval=1e-5"),
    (r'"setup\.n": 300, "run\.t_end_ms": 0\.5', '"setup.n": 40, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.01'),
    (r"t_end_ms=1\.0\b", "t_end_ms=0.04"),
]


def snippets() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def shrink(code: str) -> str:
    for pattern, replacement in SMALL:
        code = re.sub(pattern, replacement, code)
    return code


def test_the_readme_has_snippets_and_every_size_in_them_is_shrunk():
    codes = snippets()
    assert len(codes) >= 3
    for code in map(shrink, codes):
        assert "n=2000" not in code and "t_end=5e-3" not in code and '"setup.n": 300' not in code and "t_end_ms=1.0" not in code


def _sweep_folder(root: Path) -> None:
    """The ensemble folder the sweep snippet reads: two points of a θ sweep, one replica each."""
    from powdercloud import runs

    for theta in (30.0, 60.0):
        runs.start(
            "circle",
            root / f"circle-theta-{theta:g}" / "r00",
            overrides={"setup.n": 40, "physics.theta_deg": theta, "run.t_end_ms": 0.02, "run.frame_interval_ms": 0.01},
        )


@pytest.mark.parametrize("k", range(len(snippets())))
def test_each_readme_snippet_runs(k, tmp_path, monkeypatch):
    shutil.copytree(README.parent / "examples", tmp_path / "examples")  # the snippets run from the repository's root
    monkeypatch.chdir(tmp_path)
    code = shrink(snippets()[k])
    if "runs/ensembles/theta" in code:
        _sweep_folder(tmp_path / "runs" / "ensembles" / "theta")
    exec(compile(code, f"README.md python block {k + 1}", "exec"), {"__name__": "__readme__"})
