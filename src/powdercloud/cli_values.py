"""The command line's words as configuration values: ``--set TABLE.FIELD=VALUE``, ``KEY=VALUE``
options, readings, the option each field came from (for messages), and the ``powdercloud run``
command recorded in a run's manifest.  Errors are :class:`CliError`: one line and an exit status."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import config, runs
from .config.files import tomllib

if TYPE_CHECKING:  # the analysis is imported when a command needs it
    from .analysis.readings import Readings

__all__ = ["CliError", "EXIT_USAGE", "set_values", "key_values", "readings", "labels", "command_line"]

EXIT_USAGE = 2


class CliError(Exception):
    """An error for the user: a one-line message (what; how to fix) and an exit status."""

    def __init__(self, message: str, code: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.code = code


def set_values(words: list[str]) -> dict[str, Any]:
    """``--set TABLE.FIELD=VALUE`` words as overrides, each value read as a TOML value (a bare word
    that is not one is a string)."""
    out: dict[str, Any] = {}
    for word in words:
        dotted, sep, text = word.partition("=")
        dotted, text = dotted.strip(), text.strip()
        if not sep or not dotted or not text:
            raise CliError(f"--set {word!r}: give TABLE.FIELD=VALUE, e.g. --set physics.rho_p=2000")
        if dotted not in dict(config.fields()):
            raise CliError(f"--set {dotted}: not a config field; the fields are {', '.join(k for k, _ in config.fields())}")
        try:
            out[dotted] = tomllib.loads(f"value = {text}")["value"]
        except tomllib.TOMLDecodeError:
            out[dotted] = text
    return out


def key_values(pairs: list[str] | None, option: str) -> dict[str, float | int | str] | None:
    """``KEY=VALUE`` words as a dict; values that read as numbers become numbers."""
    if not pairs:
        return None
    out: dict[str, float | int | str] = {}
    for word in pairs:
        key, sep, value = word.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise CliError(f"{option} {word!r}: give KEY=VALUE, e.g. {option} name=value")
        value = value.strip()
        try:
            number = float(value)
        except ValueError:
            out[key.strip()] = value
            continue
        out[key.strip()] = int(number) if number.is_integer() and "." not in value and "e" not in value.lower() else number
    return out


def readings(pairs: list[str] | None) -> Readings:
    """``NAME=VALUE`` words as :class:`~powdercloud.analysis.readings.Readings`."""
    from .analysis.readings import Readings

    try:
        return Readings.from_mapping(key_values(pairs, "--reading") or {})
    except ValueError as exc:
        raise CliError(f"--reading: {exc}") from None


def labels(given: dict[str, Any], by_set: dict[str, Any]) -> dict[str, str]:
    """The option each given config field came from, for messages."""
    labels = {"setup.name": "set-up", **{k: config.option_name(k) or k for k in given}, "run.force": "--force"}
    return labels | {k: f"--set {k}" for k in by_set}


def command_line(target: str | None, given: dict[str, Any], run_dir: Path, checkpoint_every: float) -> str:
    """The ``powdercloud run`` command line equivalent to this invocation."""
    words = ["powdercloud", "run", *([str(target)] if target is not None else [])]
    for key, value in given.items():
        flag = config.option_name(key)
        if flag is None:  # a field set with --set only
            words += ["--set", f"{key}={value}"]
        elif value is True:
            words.append(flag)
        elif isinstance(value, dict):
            for k, v in value.items():
                words += [flag, f"{k}={v}"]
        else:
            words += [flag, str(value)]
    words += ["--out", str(run_dir)]
    if checkpoint_every != runs.DEFAULT_CHECKPOINT_EVERY:
        words += ["--checkpoint-every", f"{checkpoint_every:g}"]
    return shlex.join(words)
