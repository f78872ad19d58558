"""Run configurations as TOML files: read (validated, with one-line errors) and written."""

from __future__ import annotations

import sys
from pathlib import Path

from ..inputs import InputError, read_input
from .errors import ConfigError
from .tables import RunConfig, config_from_dict

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["load_config", "dump_config"]


def load_config(path: str | Path) -> RunConfig:
    """Read and validate a TOML run configuration.

    A relative ``setup.path`` is taken relative to the configuration file's folder.

    Raises
    ------
    ConfigError
        For an unreadable or malformed file, or an invalid field.
    """
    path = Path(path)
    try:
        raw = read_input(path, "config file")
    except InputError as exc:
        raise ConfigError(str(exc)) from None
    except OSError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.strerror or exc}; check the path") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text (UTF-8) file; give a TOML config like examples/circle.toml") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: malformed TOML: {exc}; fix the syntax (see examples/circle.toml)") from None
    cfg = config_from_dict(data, str(path))
    if cfg.setup.path and not Path(cfg.setup.path).is_absolute():
        cfg.setup.path = str((path.parent / cfg.setup.path).resolve())
    return cfg


def dump_config(config: RunConfig, path: str | Path | None = None, header: str | None = None) -> str:
    """Write ``config`` as TOML (to ``path`` if given) and return the text."""
    import tomli_w

    text = tomli_w.dumps(config.to_dict())
    if header:
        text = "".join(f"# {line}\n" for line in header.splitlines()) + "\n" + text
    if path is not None:
        Path(path).write_text(text)
    return text
