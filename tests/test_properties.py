"""Property-based tests of the readers that take a user's input: random and adversarial config
tables, ensemble specifications and initial-state files give a valid object or the project's own
one-line error, never an internal error."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from powdercloud.config import ConfigError, config_from_dict, resolve
from powdercloud.config.tables import TABLES
from powdercloud.ensemble import EnsembleSpec, EnsembleSpecError
from powdercloud.setups import from_file

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# values a TOML file can hold, the awkward ones included
SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.integers(),
    st.text(max_size=12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-300, 1e300, "circle", "rpy", "euler", "half", "xy"]),
)
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3), max_leaves=6)
FIELD_NAMES = {table: sorted(model.model_fields) for table, model in TABLES.items()}


@st.composite
def config_data(draw):
    """Config tables whose keys are mostly real field names (so that values reach their checks)."""
    data = {}
    for table, names in FIELD_NAMES.items():
        if draw(st.booleans()):
            keys = draw(st.lists(st.sampled_from(names) | st.text(max_size=6), max_size=4))
            data[table] = {k: draw(VALUES) for k in keys}
    if draw(st.booleans()):
        data[draw(st.text(max_size=6))] = draw(VALUES)
    return data


def one_line(exc: Exception) -> None:
    text = str(exc)
    assert text and "\n" not in text and "Traceback" not in text, text


@FAST
@given(config_data())
def test_any_config_is_valid_or_refused_in_one_line(data):
    try:
        config = config_from_dict(data)
    except ConfigError as exc:
        one_line(exc)
        return
    if config.setup.name == "file":  # the file's path is random: reading it is not this test's business
        return
    try:
        resolved = resolve(config)
    except ConfigError as exc:
        one_line(exc)
        return
    assert math.isfinite(resolved.t_end) and resolved.n_frames >= 1


@st.composite
def spec_data(draw):
    ensemble = {k: draw(VALUES) for k in draw(st.lists(st.sampled_from(["name", "replicas", "master_seed", "executor", "x"]), max_size=4))}
    sweeps = draw(
        st.lists(
            st.dictionaries(st.sampled_from(["setup.name", "physics.a_p_mm", "run.kernel", "replicas", "setup.seed", "bad"]), VALUES, max_size=3),
            max_size=2,
        )
    )
    return {"ensemble": ensemble, "base": {"setup": {"n": 20}}, "sweep": sweeps}


@FAST
@given(spec_data())
def test_any_ensemble_spec_is_valid_or_refused_in_one_line(data):
    try:
        spec = EnsembleSpec.from_dict(data, "spec.toml")
    except EnsembleSpecError as exc:
        one_line(exc)
        return
    assert len(spec.members()) >= 1


LINES = st.lists(
    st.one_of(
        st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=5).map(lambda v: " ".join(map(str, v))),
        st.text(st.characters(blacklist_categories=("Cs",)), max_size=20),
        st.just("# a comment"),
        st.just(""),
    ),
    max_size=6,
)


@FAST
@given(LINES, st.sampled_from(["xy", "xz", "xyz"]))
def test_any_initial_state_file_is_read_or_refused_in_one_line(tmp_path_factory, lines, plane):
    path = tmp_path_factory.mktemp("state") / "state.txt"
    path.write_text("\n".join(lines), encoding="utf-8")
    try:
        config = from_file(path, plane)
    except ValueError as exc:
        one_line(exc)
        return
    assert config.n >= 1 and np.isfinite(config.positions).all() and (config.radii > 0).all()
