"""What an ensemble is: a base configuration, sweeps over config fields, replicas, one master seed.

An ensemble file (TOML)::

    [ensemble]
    name = "sizes"
    master_seed = 2020          # every member's seed derives from it
    replicas = 5                # per case (a sweep may say otherwise)
    executor = "dask"           # or "batched" (see below)

    [base.run]                  # a run configuration applied to every member (see powdercloud.config)
    t_end_ms = 5.0

    [[sweep]]                   # a Cartesian product of dotted config fields; the ensemble is the union
    "setup.name" = ["circle", "rectangle", "triangle"]
    "physics.a_p_mm" = [1.0, 2.5, 5.0]

    [[sweep]]                   # the no-drag controls
    "setup.name" = ["circle"]
    "run.kernel" = ["none"]
    replicas = 2

Each (case, replica) is a member with its own run folder ``<case>/r<replica>`` and manifest.

Seeds: ``SeedSequence(master_seed).spawn(R)`` gives replica k its child; a case's packing seed
is that child extended by a key of what shapes the initial state (the set-up table, a_p and the
polydispersity), so members that differ only in physics or method (a kernel, θ, k_n, the
integrator) start from the same packing (paired comparisons, e.g. the no-drag control), while
different set-ups and sizes are independent.  The member's run gets ``setup.seed`` = that seed and
``setup.replica`` = k.

Executors: ``"dask"`` (the default) runs every member as its own task on the CPU engine
(:mod:`.execute`); ``"batched"`` runs the members whose configurations are equal but for
``setup.seed`` and ``setup.replica`` (:meth:`EnsembleSpec.groups`) together, in one JAX program
(:mod:`.batched`).  A batched ensemble integrates with explicit Euler in JAX, so each of its
members must say ``run.integrator = "euler"`` and ``run.backend = "jax"``, with a kernel of the
separation alone (paper, rpy, none), no external forces (``[[base.forces]]``) and no slope friction;
one that does not is refused, naming what to set.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..batched import BATCHED_KERNELS
from ..config import ConfigError, RunConfig, apply_overrides, config_from_dict
from ..inputs import InputError, read_input

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["EnsembleSpec", "Member", "load_spec", "member_seed", "EnsembleSpecError", "EXECUTORS", "MAX_MEMBERS"]

MAX_MEMBERS = 100_000
"""The most runs an ensemble may have (each is a run folder; split larger ones)."""
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
"""An ensemble name: a folder name, never a path."""

EXECUTORS = ("dask", "batched")
"""How an ensemble's members run: a Dask task each (CPU engine), or in groups in one JAX program."""

# config fields that shape the initial state (with the set-up table): they key the packing seed
_PACKING_FIELDS = ("physics.a_p_mm", "physics.polydispersity")


class EnsembleSpecError(ConfigError):
    """An ensemble specification is invalid; the message names the field and what is allowed."""


@dataclass(frozen=True)
class Member:
    """One run of an ensemble.

    Attributes
    ----------
    case : str
        The case's label, e.g. ``circle-5mm`` or ``circle-5mm-kernel-none`` (its folder name).
    replica : int
        Replica index k (0-based) within the case.
    seed : int
        The packing seed derived from the master seed.
    overrides : dict
        Dotted config fields that make this member from the base (the case's values, the seed and
        the replica).
    """

    case: str
    replica: int
    seed: int
    overrides: dict[str, Any]

    @property
    def key(self) -> str:
        """``<case>/r<replica>``: the member's name and its folder relative to the ensemble's."""
        return f"{self.case}/r{self.replica:02d}"

    def to_dict(self) -> dict[str, Any]:
        return {"case": self.case, "replica": self.replica, "seed": self.seed, "overrides": dict(self.overrides)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Member:
        return cls(str(d["case"]), int(d["replica"]), int(d["seed"]), dict(d["overrides"]))


def _token(key: str, value: Any) -> str:
    """A folder-safe label piece for one swept value."""
    if key == "setup.name":
        return str(value)
    if key == "physics.a_p_mm":
        return f"{float(value):g}mm"
    if isinstance(value, Mapping):  # run.integrator_options = {delta = 0.01} -> integrator_options-delta-0.01
        value = "-".join(f"{k}-{v}" for k, v in sorted(value.items()))
    text = f"{key.split('.', 1)[1]}-{value}".replace("/", "_").replace(" ", "")
    return text


def _packing_key(config: RunConfig) -> int:
    """A stable 32-bit key of what shapes a member's initial state (not Python's salted hash)."""
    setup = config.setup.model_dump(mode="json", exclude={"seed", "replica"})
    physics = config.physics
    shaped = {"setup": setup, "a_p_mm": physics.a_p_mm, "polydispersity": physics.polydispersity}
    digest = hashlib.sha256(json.dumps(shaped, sort_keys=True).encode()).digest()
    return int.from_bytes(digest[:4], "little")


def member_seed(master_seed: int, replica: int, n_replicas: int, config: RunConfig) -> int:
    """The packing seed of replica ``replica`` of a case (module docstring)."""
    child = np.random.SeedSequence(master_seed).spawn(n_replicas)[replica]
    keyed = np.random.SeedSequence(child.entropy, spawn_key=(*child.spawn_key, _packing_key(config)))
    return int(keyed.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class EnsembleSpec:
    """A validated ensemble specification (module docstring).

    Attributes
    ----------
    name : str
    master_seed : int
    replicas : int
        Replicas per case unless a sweep says otherwise.
    base : dict
        The run configuration tables every member starts from.
    sweeps : list of dict
        Each maps dotted config fields to lists of values (and may hold ``replicas``).
    executor : {"dask", "batched"}
        How the members run (module docstring).
    """

    name: str = "ensemble"
    master_seed: int = 0
    replicas: int = 1
    base: dict[str, Any] = field(default_factory=dict)
    sweeps: tuple[dict[str, Any], ...] = ({},)
    executor: str = "dask"

    def __post_init__(self) -> None:
        if not (isinstance(self.replicas, int) and self.replicas >= 1):
            raise EnsembleSpecError(f"ensemble.replicas = {self.replicas!r}: must be an integer >= 1")
        if not (isinstance(self.master_seed, int) and self.master_seed >= 0):
            raise EnsembleSpecError(f"ensemble.master_seed = {self.master_seed!r}: must be an integer >= 0")
        for k, sweep in enumerate(self.sweeps):
            for key, values in sweep.items():
                if key == "replicas":
                    if not (isinstance(values, int) and values >= 1):
                        raise EnsembleSpecError(f"sweep {k + 1}: replicas = {values!r} must be an integer >= 1")
                    continue
                if key.count(".") != 1 or key.split(".")[0] not in ("setup", "physics", "run"):
                    raise EnsembleSpecError(
                        f"sweep {k + 1}: {key!r} is not a config field; use a dotted name such as 'setup.name', 'physics.a_p_mm' or 'run.kernel'"
                    )
                if key in ("setup.seed", "setup.replica"):
                    raise EnsembleSpecError(f"sweep {k + 1}: {key} is set by the ensemble (master_seed, replicas)")
                if not isinstance(values, list) or not values:
                    raise EnsembleSpecError(f"sweep {k + 1}: {key} must be a non-empty list of values, got {values!r}")
        if self.executor not in EXECUTORS:
            raise EnsembleSpecError(f"ensemble.executor = {self.executor!r}: choose one of {', '.join(EXECUTORS)}")
        if not (isinstance(self.name, str) and NAME.fullmatch(self.name) and ".." not in self.name):
            raise EnsembleSpecError(
                f"ensemble.name = {self.name!r}: must be a name, not a path: letters, digits, '.', '_' and '-', "
                "e.g. 'theta-sweep'; give the folder with --out"
            )
        count = sum(
            int(sweep.get("replicas", self.replicas)) * math.prod(len(v) for key, v in sweep.items() if key != "replicas") for sweep in self.sweeps
        )
        if count > MAX_MEMBERS:
            raise EnsembleSpecError(
                f"the ensemble has {count} runs, more than {MAX_MEMBERS} run folders; split it into smaller ensembles or lower ensemble.replicas"
            )
        self.members()  # every member must be a valid run configuration
        if self.executor == "batched":
            self.groups()  # and batch, if it is to

    # ------------------------------------------------------------------ members

    def members(self) -> list[Member]:
        """Every member, cases in sweep order, replicas 0..R-1 within a case.

        Raises
        ------
        EnsembleSpecError
            If a member's configuration is invalid, or two sweeps make the same case.
        """
        return [m for _, members in self._cases() for m in members]

    def groups(self) -> list[list[Member]]:
        """The members the batched executor computes together: those whose configurations are equal but
        for ``setup.seed`` and ``setup.replica`` (the same set-up, N, plane, physics, times and
        method), each group in member order.  A group is one batched computation.

        Raises
        ------
        EnsembleSpecError
            If a member cannot be batched: its integrator is not ``euler``, its back end not ``jax``,
            its kernel not one of :data:`~powdercloud.batched.BATCHED_KERNELS`, or it has external
            forces or slope friction (the JAX engine computes gravity and frictionless contacts only);
            the message says what to set.
        """
        groups: dict[str, list[Member]] = {}
        for config, members in self._cases():
            run = config.run
            if config.forces:
                raise EnsembleSpecError(
                    f"ensemble.executor = 'batched' computes gravity and contacts only, but case {members[0].case!r} has "
                    f"external forces ({', '.join(f.function for f in config.forces)}); use executor 'dask', or remove "
                    "[[base.forces]]"
                )
            if config.physics.slope_friction:
                raise EnsembleSpecError(
                    f"ensemble.executor = 'batched' has a frictionless slope, but case {members[0].case!r} has "
                    f"physics.slope_friction = {config.physics.slope_friction:g}; use executor 'dask', or remove it"
                )
            for key, value, want in (
                ("integrator", run.integrator, ("euler",)),
                ("backend", run.backend, ("jax",)),
                ("kernel", run.kernel, BATCHED_KERNELS),
            ):
                if value not in want:
                    raise EnsembleSpecError(
                        f"ensemble.executor = 'batched' integrates with explicit Euler in JAX, but case {members[0].case!r} has "
                        f"run.{key} = {value!r}; set {key} = {' or '.join(repr(w) for w in want)} in [base.run] (or in its sweep), "
                        "or use executor 'dask'"
                    )
            shared = config.model_copy(update={"setup": config.setup.model_copy(update={"seed": 0, "replica": 0})})
            groups.setdefault(json.dumps(shared.to_dict(), sort_keys=True), []).extend(members)
        return list(groups.values())

    def _cases(self) -> list[tuple[RunConfig, list[Member]]]:
        """Every case's configuration (before its seed and replica) with its members."""
        out: list[tuple[RunConfig, list[Member]]] = []
        seen: set[str] = set()
        for k, sweep in enumerate(self.sweeps):
            replicas = int(sweep.get("replicas", self.replicas))
            keys = [key for key in sweep if key != "replicas"]
            for values in itertools.product(*(sweep[key] for key in keys)):
                case_values = dict(zip(keys, values))
                try:
                    data = apply_overrides(json.loads(json.dumps(self.base)), case_values)
                    config = config_from_dict(data, f"ensemble member {case_values}")
                except ConfigError as exc:
                    raise EnsembleSpecError(str(exc)) from None
                label = self._label(config, case_values)
                if label in seen:
                    raise EnsembleSpecError(f"sweep {k + 1} makes case {label!r} again; every case must be unique")
                seen.add(label)
                members = []
                for r in range(replicas):
                    seed = member_seed(self.master_seed, r, replicas, config)
                    members.append(Member(label, r, seed, {**case_values, "setup.seed": seed, "setup.replica": r}))
                out.append((config, members))
        return out

    @staticmethod
    def _label(config: RunConfig, case_values: Mapping[str, Any]) -> str:
        parts = [config.setup.name, f"{config.physics.a_p_mm:g}mm"]
        parts += [_token(k, v) for k, v in case_values.items() if k not in ("setup.name", "physics.a_p_mm")]
        return "-".join(parts)

    # ------------------------------------------------------------------ files

    def to_dict(self) -> dict[str, Any]:
        """The specification as plain data (what the ensemble's manifest records)."""
        return {
            "name": self.name,
            "master_seed": self.master_seed,
            "replicas": self.replicas,
            "base": self.base,
            "sweeps": [dict(s) for s in self.sweeps],
            "executor": self.executor,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "ensemble") -> EnsembleSpec:
        """Build from plain data: an ``[ensemble]`` table (or the keys of :meth:`to_dict`), ``base``, ``sweep``."""
        head = dict(data.get("ensemble", {}))
        fields = ("name", "master_seed", "replicas", "executor")
        for key in fields:
            if key in data:
                head.setdefault(key, data[key])
        unknown = set(head) - set(fields)
        if unknown:
            raise EnsembleSpecError(f"{source}: unknown field(s) {', '.join(sorted(unknown))} in [ensemble] (allowed: {', '.join(fields)})")
        extra = set(data) - {"ensemble", "base", "sweep", "sweeps", *fields}
        if extra:
            raise EnsembleSpecError(f"{source}: unknown table(s) {', '.join(sorted(extra))} (allowed: ensemble, base, sweep)")
        sweeps = data.get("sweep", data.get("sweeps", [{}]))
        if isinstance(sweeps, Mapping):
            sweeps = [sweeps]
        try:
            return cls(
                name=str(head.get("name", "ensemble")),
                master_seed=head.get("master_seed", 0),
                replicas=head.get("replicas", 1),
                base=dict(data.get("base", {})),
                sweeps=tuple(dict(s) for s in sweeps) or ({},),
                executor=head.get("executor", "dask"),
            )
        except EnsembleSpecError as exc:
            raise EnsembleSpecError(f"{source}: {exc}") from None


def load_spec(path: str | Path) -> EnsembleSpec:
    """Read and validate an ensemble TOML file.

    Raises
    ------
    EnsembleSpecError
        For an unreadable or malformed file or an invalid field, saying which and how to fix it.
    """
    path = Path(path)
    try:
        data = tomllib.loads(read_input(path, "ensemble file").decode("utf-8"))
    except InputError as exc:
        raise EnsembleSpecError(str(exc)) from None
    except OSError as exc:
        raise EnsembleSpecError(f"cannot read ensemble file {path}: {exc.strerror or exc}; check the path") from None
    except UnicodeDecodeError:
        raise EnsembleSpecError(f"{path}: not a text (UTF-8) file; give an ensemble TOML like examples/ensemble.toml") from None
    except tomllib.TOMLDecodeError as exc:
        raise EnsembleSpecError(f"{path}: malformed TOML: {exc}; fix the syntax (see examples/ensemble.toml)") from None
    return EnsembleSpec.from_dict(data, str(path))
