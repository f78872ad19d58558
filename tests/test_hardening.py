"""Bad input is refused before work starts, with one line that says what is wrong and what to do:
option values the run would reject (also under --dry-run), derived quantities that cannot be
computed or are almost certainly a mistake, runs that do not fit the machine, ensembles that are
paths or too large."""

from __future__ import annotations

import math

import pytest
from typer.testing import CliRunner

from powdercloud.cli import app
from powdercloud.config import config_from_dict, resolve
from powdercloud.config.feasibility import estimated_steps, resting_overlap
from powdercloud.ensemble import EnsembleSpec, EnsembleSpecError
from powdercloud.params import PhysicalParams


def refused(*args: str, tmp_path, monkeypatch) -> str:
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", *args, "--quiet"])
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "internal error" not in lines[0], result.stderr
    assert not (tmp_path / "runs").exists()  # nothing written
    return lines[0]


@pytest.mark.parametrize(
    "args, words",
    [
        (["--integrator-option", "delta=-1"], "RKC option delta must be positive"),
        (["--backend-option", "precision=quad"], "precision must be 'double' or 'mixed'"),
        (["--backend", "fmm", "--backend-option", "tolerance=-1"], "tolerance must lie in (0, 1)"),
        (["--backend-option", "tolerance=2"], "tolerance must lie in (0, 1)"),  # auto checks it below its crossover too
    ],
)
def test_dry_run_refuses_the_options_the_run_refuses(args, words, tmp_path, monkeypatch):
    assert words in refused(*args, "--dry-run", tmp_path=tmp_path, monkeypatch=monkeypatch)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--rho-p", "1e300"], "gamma = 2.45e+295"),
        (["--mu", "1e-300"], "steps (rkc), which no machine finishes"),
        (["--t-end-ms", "1e12"], "which no machine finishes"),
        (["--frame-interval-ms", "1e-9"], "5e+09 steps"),
        (["--k-n", "0.01"], "cannot keep particles apart"),
    ],
)
def test_derived_quantities_that_cannot_run_are_refused(args, words, tmp_path, monkeypatch):
    line = refused(*args, "--dry-run", tmp_path=tmp_path, monkeypatch=monkeypatch)
    assert words in line and ("--force" in line or "check" in line)


def test_force_turns_a_refusal_into_a_warning(caplog):
    config = config_from_dict({"physics": {"k_n": 0.01}, "run": {"force": True}})
    with caplog.at_level("WARNING", logger="powdercloud"):
        resolve(config)
    assert any("hardly keep particles apart" in r.getMessage() for r in caplog.records)


def test_resting_overlap_is_the_weight_over_the_spring():
    """An independent check: (4/3) pi a^3 (rho_p - rho_f) g cos(theta) / k_n, in units of a_p."""
    p = PhysicalParams(a_p=2e-3, rho_p=50.0, k_n=3.0, theta_deg=30.0)
    weight_normal = 4 / 3 * math.pi * p.a_p**3 * (p.rho_p - p.rho_f) * p.g * math.cos(math.radians(30.0))
    assert resting_overlap(p.gamma, p.theta_deg) == pytest.approx(weight_normal / p.k_n / p.a_p, rel=1e-12)


def test_estimated_steps_are_exact_for_euler_and_near_the_measured_rkc_counts():
    euler = resolve(config_from_dict({"run": {"integrator": "euler"}}))
    assert estimated_steps(euler) == euler.n_frames * euler.steps_per_frame
    # the paper's 5 mm circle took 7071 RKC steps and the 1 mm one 5425 (docs/performance.md)
    assert estimated_steps(resolve(config_from_dict({}))) == pytest.approx(7071, rel=0.1)
    assert estimated_steps(resolve(config_from_dict({"physics": {"a_p_mm": 1.0}}))) == pytest.approx(5425, rel=0.1)


def test_a_run_larger_than_the_memory_is_refused_before_its_packing(tmp_path, monkeypatch):
    line = refused("--n", "100000000", "--dry-run", tmp_path=tmp_path, monkeypatch=monkeypatch)
    assert "needs about 100 GB of memory" in line and "available" in line


def test_a_run_larger_than_the_disk_is_refused_before_anything_is_written(tmp_path, monkeypatch):
    from powdercloud.runs import resources

    monkeypatch.setattr(resources, "disk_free", lambda path: 1e5)
    for extra in ([], ["--dry-run"]):
        line = refused("--n", "50", "--t-end-ms", "0.02", *extra, tmp_path=tmp_path, monkeypatch=monkeypatch)
        assert "the run writes about" in line and "--trajectory-every" in line


@pytest.mark.parametrize("name", ["../escape", "/abs/path", "a/b", "..", ""])
def test_an_ensemble_name_is_a_name_not_a_path(name):
    with pytest.raises(EnsembleSpecError, match="must be a name, not a path"):
        EnsembleSpec(name=name)


def test_an_ensemble_of_a_billion_runs_is_refused_at_once():
    with pytest.raises(EnsembleSpecError, match="1000000000 runs"):
        EnsembleSpec(name="big", replicas=10**9)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_closed_scheduler_port_fails_at_once_and_a_silent_one_after_the_timeout():
    import socket
    import time

    from powdercloud.ensemble.execute import SchedulerError, connect

    port = _free_port()
    t0 = time.monotonic()
    with pytest.raises(SchedulerError, match=rf"no Dask scheduler at tcp://127.0.0.1:{port} .*leave out --scheduler"):
        connect(f"tcp://127.0.0.1:{port}")
    assert time.monotonic() - t0 < 5
    with socket.socket() as silent:  # accepts the connection, never answers
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        address = f"127.0.0.1:{silent.getsockname()[1]}"
        t0 = time.monotonic()
        with pytest.raises(SchedulerError, match=rf"at {address} did not answer"):
            connect(address, timeout_s=1.0)
        assert time.monotonic() - t0 < 5


def test_messages_name_the_file_and_the_way_out(tmp_path, monkeypatch):
    (tmp_path / "state.txt").write_bytes(bytes(range(128, 256)))
    assert "not a text (UTF-8) file" in refused(str(tmp_path / "state.txt"), "--dry-run", tmp_path=tmp_path, monkeypatch=monkeypatch)
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere" / "x")
    line = refused("--n", "20", "--t-end-ms", "0.01", "--out", str(tmp_path / "dangling"), tmp_path=tmp_path, monkeypatch=monkeypatch)
    assert "broken symbolic link" in line and "--out" in line


def test_the_python_api_raises_the_projects_errors_with_numbers_as_numbers():
    import numpy as np

    from powdercloud import runs
    from powdercloud.config import ConfigError

    with pytest.raises(ConfigError, match="overrides must map dotted config fields to values"):
        runs.plan("circle", ["setup.n=20"])
    with pytest.raises(ConfigError, match=r"physics.a_p_mm = -1.0: must be greater than 0") as info:
        config_from_dict({"physics": {"a_p_mm": np.float64(-1.0)}})
    assert "np.float64" not in str(info.value)
    assert config_from_dict({"setup": {"n": np.int64(30)}}).setup.n == 30  # numpy integers are integers
