"""Run configuration: validation messages, TOML round trip, examples, resolution of defaults."""

from __future__ import annotations

from pathlib import Path

import pytest

from powdercloud.config import ConfigError, RunConfig, config_from_dict, dump_config, load_config, resolve
from powdercloud.integrators import INTEGRATORS, ExplicitEuler
from powdercloud.mobility import KERNELS
from powdercloud.runs.manifest import ResolvedRecord

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def error_of(data: dict) -> str:
    with pytest.raises(ConfigError) as info:
        config_from_dict(data, "run.toml")
    msg = str(info.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize(
    "data, field, value, allowed",
    [
        ({"physics": {"a_p_mm": -1}}, "physics.a_p_mm", "-1", "> 0"),
        ({"physics": {"a_p_mm": 0}}, "physics.a_p_mm", "0", "> 0"),
        ({"physics": {"theta_deg": 95}}, "physics.theta_deg", "95", "(0, 90)"),
        ({"physics": {"theta_deg": 0}}, "physics.theta_deg", "0", "(0, 90)"),
        ({"physics": {"polydispersity": 1.5}}, "physics.polydispersity", "1.5", "[0, 1)"),
        ({"setup": {"n": 0}}, "setup.n", "0", ">= 1"),
        ({"setup": {"seed": -3}}, "setup.seed", "-3", ">= 0"),
        ({"setup": {"size_mm": -5.0}}, "setup.size_mm", "-5.0", "> 0"),
        ({"run": {"t_end_ms": 0}}, "run.t_end_ms", "0", "> 0"),
        ({"run": {"dt_s": -1e-9}}, "run.dt_s", "-1e-09", "> 0"),
    ],
)
def test_range_errors_name_field_value_and_range(data, field, value, allowed):
    msg = error_of(data)
    assert msg.startswith("run.toml: ")
    assert f"{field} = {value}" in msg
    assert f"allowed range: {allowed}" in msg


def test_choice_errors_list_the_choices():
    msg = error_of({"run": {"kernel": "stokeslet", "integrator": "leapfrog"}, "setup": {"name": "blob"}})
    assert "run.kernel = 'stokeslet'" in msg and ", ".join(KERNELS) in msg
    assert "run.integrator = 'leapfrog'" in msg and ", ".join(INTEGRATORS) in msg
    assert "setup.name = 'blob'" in msg and "circle, rectangle, triangle" in msg
    assert "'half' or 'full'" in error_of({"setup": {"name": "rectangle", "reading": "quarter"}})


def test_unknown_fields_and_types():
    assert "unknown field 'physics.a_pmm'" in error_of({"physics": {"a_pmm": 5}})
    assert "allowed: setup, physics, run" in error_of({"output": {}})
    assert "setup.n = 2.5" in error_of({"setup": {"n": 2.5}})
    assert "physics.mu = 'thick'" in error_of({"physics": {"mu": "thick"}})
    assert "rho_p" in error_of({"physics": {"rho_p": 1.0, "rho_f": 1.2}})
    assert "needs path" in error_of({"setup": {"name": "file"}})


@pytest.mark.parametrize(
    "data, words",
    [
        ({"setup": {"n": True}}, "setup.n = True: must be a valid integer"),
        ({"setup": {"n": "300"}}, "setup.n = '300': must be a valid integer"),
        ({"setup": {"seed": 1.0}}, "setup.seed = 1.0: must be a valid integer"),
        ({"physics": {"rho_p": "20"}}, "physics.rho_p = '20': must be a valid number"),
        ({"physics": {"theta_deg": False}}, "physics.theta_deg = False: must be a valid number"),
        ({"run": {"force": "yes"}}, "run.force = 'yes'"),
        ({"run": {"kernel": 1}}, "run.kernel = 1"),
    ],
)
def test_types_are_strict_nothing_is_coerced(data, words):
    """A TOML boolean or string is never read as a number, nor a number as a flag or a name."""
    assert words in error_of(data)


def test_an_integer_is_a_valid_real():
    assert config_from_dict({"physics": {"rho_p": 20, "theta_deg": 30}}).physics.theta_deg == 30.0


def test_malformed_and_missing_toml(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[setup]\nname = circle\n")
    with pytest.raises(ConfigError, match="malformed TOML.*line 2"):
        load_config(bad)
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_config(tmp_path / "missing.toml")


def test_round_trip(tmp_path):
    cfg = config_from_dict({"setup": {"name": "triangle", "n": 60, "aspect": "base"}, "run": {"t_end_ms": 0.5}})
    path = tmp_path / "c.toml"
    dump_config(cfg, path, header="a header")
    again = load_config(path)
    assert again == cfg
    assert path.read_text().startswith("# a header")
    assert "reading" not in path.read_text()  # not the triangle's option


def test_relative_file_path_is_relative_to_the_config(tmp_path):
    (tmp_path / "sub").mkdir()
    path = tmp_path / "sub" / "c.toml"
    path.write_text('[setup]\nname = "file"\npath = "state.txt"\n')
    assert Path(load_config(path).setup.path) == (tmp_path / "sub" / "state.txt").resolve()


@pytest.mark.parametrize("name", ["circle", "rectangle", "triangle", "from_file"])
def test_examples_are_valid(name):
    cfg = load_config(EXAMPLES / f"{name}.toml")
    resolved = resolve(cfg)
    assert resolved.config.run.t_end_ms > 0
    if name != "from_file":
        assert cfg.setup.name == name and cfg.setup.n == 2000 and cfg.physics.a_p_mm == 5.0


def test_defaults_resolve_to_the_papers_main_run():
    r = resolve(RunConfig())
    assert r.config.setup.name == "circle" and r.config.setup.n == 2000
    assert r.config.physics.a_p_mm == 5.0 and r.config.run.t_end_ms == 5.0
    assert r.config.run.frame_interval_ms == pytest.approx(0.05)
    assert r.n_frames == 100
    assert r.config.run.integrator == "rkc" and r.dt is None and r.dt_used is None and r.steps_per_frame is None
    euler = resolve(config_from_dict({"run": {"integrator": "euler"}}))
    assert euler.dt == pytest.approx(ExplicitEuler.default_dt("xy"))
    assert euler.dt_used <= euler.dt and euler.steps_per_frame * euler.dt_used == pytest.approx(euler.frame_interval)
    record = ResolvedRecord.of(r)
    assert record.gamma == pytest.approx(4.61e-4, rel=1e-3)
    assert record.dimensionless.gamma == record.gamma


@pytest.mark.parametrize("a_p_mm, t_end_ms", [(1.0, 20.0), (2.5, 10.0), (5.0, 5.0), (3.0, 5.0)])
def test_default_end_time_per_radius(a_p_mm, t_end_ms):
    r = resolve(config_from_dict({"physics": {"a_p_mm": a_p_mm}}))
    assert r.config.run.t_end_ms == t_end_ms


def test_time_step_rule():
    base = ExplicitEuler.default_dt("xz")
    tu = RunConfig().physics.params().time_unit
    pile = {"setup": {"name": "triangle"}}  # the cross-section: the slope stiffens the contacts
    ok = config_from_dict({**pile, "run": {"integrator": "euler", "dt_s": 1.9 * base * tu}})
    assert resolve(ok).dt == pytest.approx(1.9 * base)
    too_big = config_from_dict({**pile, "run": {"integrator": "euler", "dt_s": 2.1 * base * tu}})
    with pytest.raises(ConfigError, match="above the stability limit.*force"):
        resolve(too_big)
    forced = config_from_dict({**pile, "run": {"integrator": "euler", "dt_s": 2.1 * base * tu, "force": True}})
    assert resolve(forced).dt == pytest.approx(2.1 * base)
    # the adaptive integrator takes dt as a bound of its step, with no limit
    bound = config_from_dict({**pile, "run": {"integrator": "rkc", "dt_s": 100 * base * tu}})
    assert resolve(bound).dt == pytest.approx(100 * base) and resolve(bound).dt_limit is None


def test_integrator_options_are_checked_against_the_integrator():
    r = resolve(config_from_dict({"run": {"integrator_options": {"delta": 0.05}}}))
    assert r.config.run.integrator_options == {"delta": 0.05}
    with pytest.raises(ConfigError, match="integrator 'euler' has no option delta"):
        config_from_dict({"run": {"integrator": "euler", "integrator_options": {"delta": 0.05}}})


def test_frame_interval_longer_than_the_run():
    with pytest.raises(ConfigError, match="exceeds"):
        resolve(config_from_dict({"run": {"t_end_ms": 1.0, "frame_interval_ms": 2.0}}))
