"""A configuration or an ensemble specification received from someone else runs no code of theirs
unless the command line or the Python call allows its module: not when planned, not under
--dry-run, not in an ensemble's workers; an allowed module is a module:function pair with no
attribute walk, never taken from the current folder; a run of allowed code resumes only with the
same permission and the same source."""

from __future__ import annotations

import sys
import uuid
from pathlib import Path

import pytest
from helpers import disk_full_at_frame, invoke

from powdercloud import runs
from powdercloud.config import ConfigError
from powdercloud.ensemble import EnsembleSpec, run_member
from powdercloud.external import Force, ForceError

pytestmark = pytest.mark.timeout(300)

BASE = {"setup": {"name": "circle", "n": 30}, "run": {"t_end_ms": 0.05, "frame_interval_ms": 0.005}}


@pytest.fixture
def module(tmp_path, monkeypatch) -> tuple[str, Path, Path]:
    """A module of a force whose import leaves a mark (a file), on sys.path; its name, file and mark."""
    name = f"received_{uuid.uuid4().hex[:8]}"
    mark = tmp_path / "imported.txt"
    source = tmp_path / "code" / f"{name}.py"
    source.parent.mkdir()
    source.write_text(
        f"from pathlib import Path\nPath({str(mark)!r}).write_text('ran')\n"
        "import numpy as np\n\ndef push(positions_m, radii_m, time_s, params):\n    return np.zeros_like(positions_m)\n"
    )
    monkeypatch.syspath_prepend(str(source.parent))
    yield name, source, mark
    sys.modules.pop(name, None)


def with_force(function: str) -> dict:
    return {**BASE, "forces": [{"function": function}]}


def test_a_received_config_imports_nothing_unasked(module, tmp_path):
    name, _, mark = module
    with pytest.raises(ConfigError, match=f"it is not imported unless you allow it: powdercloud run ... --allow-code {name}"):
        runs.plan(with_force(f"{name}:push"))
    config = tmp_path / "received.toml"
    config.write_text(f'[setup]\nname = "circle"\nn = 30\n[[forces]]\nfunction = "{name}:push"\n')
    result = invoke("run", config, "--dry-run")
    assert result.exit_code == 2 and f"--allow-code {name}" in result.output and f"'{name}:push'" in result.output
    assert not mark.exists()  # its import-time code never ran
    result = invoke("run", config, "--dry-run", "--allow-code", name)
    assert result.exit_code == 0, result.output
    assert mark.exists() and f"forces     {name}:push" in result.output


@pytest.mark.parametrize(
    "function, allow, words",
    [
        ("os:system", ["os"], "defines no function 'system'"),  # os.system is posix's, re-exported
        ("os:path.os.system", ["os"], "name it as module:function"),  # no attribute walk
        ("shutil:rmtree", [], "outside powdercloud's built-in forces"),
        ("os:_exit", [], "outside powdercloud's built-in forces"),
        ("powdercloud.external:Force", [], "outside powdercloud's built-in forces"),  # only the listed built-ins
    ],
)
def test_dangerous_names_do_not_resolve(function, allow, words):
    with pytest.raises(ForceError, match=words):
        Force.from_path(function, allow_code=allow)


def test_the_current_folder_is_not_searched(tmp_path, monkeypatch):
    name = f"here_{uuid.uuid4().hex[:8]}"
    (tmp_path / f"{name}.py").write_text("def push(positions_m, radii_m, time_s, params):\n    return 0 * positions_m\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", ["", *sys.path])  # as python -m puts it
    monkeypatch.delenv("PYTHONPATH", raising=False)
    with pytest.raises(ForceError, match=f"cannot import module '{name}'"):
        Force.from_path(f"{name}:push", allow_code=[name])
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))  # asked for: found
    assert Force.from_path(f"{name}:push", allow_code=[name]).path == f"{name}:push"
    sys.modules.pop(name, None)


def test_an_ensemble_member_imports_only_what_the_call_allows(module, tmp_path):
    name, _, mark = module
    spec = EnsembleSpec.from_dict({"ensemble": {"name": "received", "replicas": 1}, "base": with_force(f"{name}:push")})
    (member,) = spec.members()
    with pytest.raises(ConfigError, match=f"--allow-code {name}"):
        run_member(str(tmp_path / "ens"), member.to_dict(), spec.base)
    assert not mark.exists()
    result = run_member(str(tmp_path / "ens"), member.to_dict(), spec.base, allow_code=[name])
    assert result["state"] == "finished" and mark.exists()


def test_a_run_of_allowed_code_resumes_only_with_the_permission_and_the_same_source(module, tmp_path, monkeypatch):
    name, source, _ = module
    out = tmp_path / "run"
    disk_full_at_frame(monkeypatch, 6)
    with pytest.raises(runs.RunError, match="no space left"):
        runs.start(with_force(f"{name}:push"), out, checkpoint_every=0, allow_code=[name])
    monkeypatch.undo()
    monkeypatch.syspath_prepend(str(source.parent))
    with pytest.raises(runs.RunFolderError, match=f"--allow-code {name}"):
        runs.resume(out)
    original = source.read_text()
    source.write_text(original + "\n# changed\n")
    with pytest.raises(runs.RunFolderError, match=f"the source of force {name}:push changed since the run started"):
        runs.resume(out, allow_code=[name])
    source.write_text(original)
    assert runs.resume(out, allow_code=[name]).state == "finished"
