"""Inputs that would hang, overflow or mislead are refused before they are read or computed, each on
one line that names the file or the field and what to give instead (every test under a timeout)."""

from __future__ import annotations

import os

import pytest
from helpers import invoke

from powdercloud import inputs
from powdercloud.ensemble import EnsembleSpecError, load_spec
from powdercloud.ensemble.execute import SchedulerError, connect

pytestmark = pytest.mark.timeout(60)


def one_line_error(result, words: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "internal error" not in lines[0], result.output


def test_a_device_or_a_fifo_is_not_read_as_a_config(tmp_path):
    one_line_error(invoke("run", "/dev/zero", "--dry-run"), "/dev/zero is a character device, not a file")
    fifo = tmp_path / "config.toml"
    os.mkfifo(fifo)
    one_line_error(invoke("run", fifo, "--dry-run"), "is a FIFO, not a file")
    one_line_error(invoke("ensemble", fifo), "is a FIFO, not a file")
    state = tmp_path / "state.txt"
    os.mkfifo(state)
    one_line_error(invoke("run", state, "--dry-run"), "is a FIFO, not a file")


def test_a_file_larger_than_its_kind_may_be_is_not_read(tmp_path, monkeypatch):
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * 200 + "\n")
    monkeypatch.setattr(inputs, "TEXT_LIMIT", 100)
    with pytest.raises(inputs.InputError, match="has 203 bytes, more than a config file may have"):
        inputs.read_input(big, "config file", inputs.TEXT_LIMIT)


def test_an_ensemble_spec_that_is_not_text_names_its_file(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_bytes(b"\xff\xfe[ensemble]\n")
    with pytest.raises(EnsembleSpecError, match=f"{spec}: not a text \\(UTF-8\\) file"):
        load_spec(spec)
    one_line_error(invoke("ensemble", spec), "not a text (UTF-8) file")


@pytest.mark.parametrize(
    "options, words",
    [
        (["--a-p-mm", "1e200"], "these physics give gamma = inf"),
        (["--a-p-mm", "1e300"], "these physics give"),
        (["--polydispersity", "0.9999999"], "too spread for the random packing"),
        (["--dt", "1e-30"], "which no machine finishes"),
        (["--t-end-ms", "0.105", "--frame-interval-ms", "0.01"], "give 0.1 ms or 0.11 ms"),
    ],
)
def test_numbers_that_would_overflow_or_never_end_are_refused(options, words):
    one_line_error(invoke("run", "circle", "--n", "100", *options, "--dry-run"), words)


@pytest.mark.parametrize("address", ["file:///tmp/scheduler.json", "", "localhost", "http://host:8786", "tcp://host:port"])
def test_a_scheduler_address_that_is_not_one_is_said_so_at_once(address):
    with pytest.raises(SchedulerError, match="is not a scheduler's address; give tcp://HOST:PORT"):
        connect(address, timeout_s=1.0)
