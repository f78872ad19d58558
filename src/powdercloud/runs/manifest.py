"""The manifest of a run (``manifest.json``): one reader, one writer, and the record that holds it.

A :class:`Manifest` says what was run, with what, where, and how it stands: ids and the command,
the resolved configuration, and the records of :mod:`.records` (:class:`~.records.SetupRecord`,
:class:`~.records.ResolvedRecord` with its :class:`~.records.ForceRecord` of each external force,
:class:`~.records.Status`) and :mod:`.provenance`
(:class:`~.provenance.Environment`).  Records are frozen and validated when read, strictly (a
string is never taken for a number).  :func:`read_manifest` is the only reader and
:func:`write_manifest` the only writer; the reader converts manifests of format 1 (written before
the records existed), so nothing outside this module knows about older formats or reads a
manifest by key.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import uuid
from pathlib import Path
from typing import Any, Final, Literal

from pydantic import Field, ValidationError, field_serializer

from ..config import ResolvedRun, RunConfig, config_from_dict
from ..inputs import InputError, read_input
from ..method import Method
from ..mobility import resolved_options
from ..mobility.kernels import WALL_KERNELS
from .errors import RunFolderError
from .files import CHECKPOINT, CONFIG, MANIFEST, OBSERVABLES, RUN_LOG, TRAJECTORY, atomic_write
from .provenance import Environment, environment, fingerprint, source_hash
from .records import (
    Batch,
    Extension,
    ForceRecord,
    PhysicsRecord,
    Record,
    Reduced,
    Repeats,
    ResolvedRecord,
    SetupRecord,
    State,
    Status,
    Thinning,
    Units,
    info_si,
    now,
)

__all__ = [
    "MANIFEST_FORMAT",
    "MANIFEST_VERSION",
    "Manifest",
    "read_manifest",
    "write_manifest",
    # the records a manifest holds, and provenance, from .records and .provenance
    "State",
    "SetupRecord",
    "Reduced",
    "Units",
    "PhysicsRecord",
    "ResolvedRecord",
    "ForceRecord",
    "Status",
    "Thinning",
    "Extension",
    "Repeats",
    "Batch",
    "Environment",
    "environment",
    "source_hash",
    "fingerprint",
    "now",
]

log = logging.getLogger("powdercloud")

MANIFEST_FORMAT: Final = "powdercloud-run"
MANIFEST_VERSION: Final = 2
"""The format written.  Format 1 (no records; optional fields missing) is converted when read."""


TRAJECTORY_LAYOUT = {
    "particles/position": "m, (N, 3); plane xy: (x, y, 0); plane xz: (x, 0, z); x down the slope",
    "particles/velocity": "m/s, (N, 3), mapped like positions",
    "particles/diameter": "m (2 a_i), frame 0",
    "configuration/step": "integration steps so far",
    "configuration/box": "m, centred on the origin, enclosing every particle (2D, L_z = 0, for plane xy)",
    "log/powdercloud/time": "s",
    "log/powdercloud/time_reduced": "units of mu a_p / k_n",
    "log/powdercloud/max_overlap": "m (largest overlap a_i + a_j - r_ij, or with the slope)",
}
"""What the trajectory file holds, recorded in every manifest."""

RUN_FILES_RECORD = {"trajectory": TRAJECTORY, "observables": OBSERVABLES, "config": CONFIG, "checkpoint": CHECKPOINT, "log": RUN_LOG}


class Manifest(Record):
    """A run's manifest.

    A summary of a run (the campaign's) keeps a manifest without the fields that describe its
    folder (command, files, layout): those have defaults here.  ``batch`` is set for a member of a
    batched ensemble only (manifests written before it read as computed alone).
    """

    format: Literal["powdercloud-run"] = MANIFEST_FORMAT
    format_version: Literal[2] = MANIFEST_VERSION
    run_id: str
    created: str | None = None
    command: str | None = None
    argv: tuple[str, ...] = ()
    cwd: str | None = None
    repeat: str | None = None
    config: RunConfig
    setup: SetupRecord
    resolved: ResolvedRecord
    files: dict[str, str] = Field(default_factory=lambda: dict(RUN_FILES_RECORD))
    trajectory_layout: dict[str, str] = Field(default_factory=lambda: dict(TRAJECTORY_LAYOUT))
    observables_columns: tuple[str, ...] = ()
    environment: Environment = Field(default_factory=Environment)
    status: Status
    repeats: Repeats | None = None
    thinned: tuple[Thinning, ...] = ()
    extended: tuple[Extension, ...] = ()
    batch: Batch | None = None

    @field_serializer("config")
    def _dump_config(self, config: RunConfig) -> dict[str, Any]:
        return config.to_dict()

    # ------------------------------------------------------------------ making one

    @classmethod
    def new(
        cls,
        resolved: ResolvedRun,
        configuration,
        run_dir: Path,
        *,
        command: str | None,
        observable_columns: tuple[str, ...],
        repeats: Manifest | None = None,
        batch: Batch | None = None,
    ) -> Manifest:
        """The manifest of a new run, status ``running``.

        Parameters
        ----------
        resolved : ResolvedRun
            The run's configuration with every default filled in; its set-up ``path`` is the copy
            in the run folder for a file set-up.
        configuration : powdercloud.state.Configuration
            The initial state.
        run_dir : Path
        command : str or None
            The ``powdercloud run`` command line that started it (None from Python).
        observable_columns : tuple of str
            The columns of its observables table.
        repeats : Manifest, optional
            The manifest of the run this one repeats.
        batch : Batch, optional
            The group and slot that compute it, for a member of a batched ensemble.
        """
        config = resolved.config
        setup = config.setup
        info = dict(configuration.info)
        named = setup.name != "file"
        return cls(
            run_id=uuid.uuid4().hex,
            created=now(),
            command=command,
            argv=tuple(sys.argv),
            cwd=os.getcwd(),
            repeat=f"powdercloud run {run_dir / MANIFEST} --out NEW_DIR",
            config=config,
            setup=SetupRecord(
                name=configuration.name if named else "file",
                plane=configuration.plane,
                n=configuration.n,
                seed=setup.seed if named else None,
                replica=setup.replica if named else None,
                info=info,
                info_si=info_si(info, resolved.params.a_p),
                initial_state_sha256=fingerprint(configuration.positions, configuration.radii),
                initial_state_file=None if named else setup.path,
                label=None if named else configuration.name,
            ),
            resolved=ResolvedRecord.of(resolved),
            observables_columns=tuple(observable_columns),
            environment=environment(),
            status=Status.start(),
            repeats=None if repeats is None else Repeats(run_id=repeats.run_id, created=repeats.created),
            batch=batch,
        )

    # ------------------------------------------------------------------ changing one

    def with_status(self, status: Status) -> Manifest:
        """This manifest with another status."""
        return self.model_copy(update={"status": status})

    def extended_to(self, config: RunConfig, resolved: ResolvedRecord) -> Manifest:
        """This manifest with a later end: ``config`` (its own with another ``run.t_end_ms``) and its
        resolved record, the extension recorded; a finished status becomes interrupted, so that a
        resume continues it."""
        status = self.status
        if status.state == "finished":
            status = status.interrupt(f"extended to t = {config.run.t_end_ms:g} ms")
        record = Extension(at=now(), from_t_end_ms=self.config.t_end_ms, to_t_end_ms=config.t_end_ms)
        return self.model_copy(update={"config": config, "resolved": resolved, "status": status, "extended": (*self.extended, record)})

    def thinned_to(self, every: int, frames_before: int, frames_after: int) -> Manifest:
        """This manifest after its trajectory was thinned to one frame in ``every``."""
        run = self.config.run.model_copy(update={"trajectory_every": every})
        config = self.config.model_copy(update={"run": run})
        record = Thinning(every=every, at=now(), frames_before=frames_before, frames_after=frames_after)
        return self.model_copy(update={"config": config, "thinned": (*self.thinned, record)})

    # ------------------------------------------------------------------ reading it

    @property
    def method(self) -> Method:
        """How the run was integrated: its kernel, back end and the options it resolved, integrator and
        options, and step."""
        r = self.config.run
        return Method(r.kernel, r.backend, dict(self.resolved.backend_options), r.integrator, r.integrator_options, r.dt_s)

    @property
    def forces(self) -> tuple[dict[str, Any], ...]:
        """The run's external forces as ``{"function": ..., "params": {...}}`` (its ``[[forces]]`` tables)."""
        return tuple(f.model_dump(mode="json") for f in self.config.forces)

    @property
    def trajectory_every(self) -> int:
        """The trajectory keeps one frame in this many, and the last."""
        return self.config.run.trajectory_every or 1

    def config_in(self, run_dir: str | os.PathLike, *, recorded_options: bool = False) -> RunConfig:
        """The run's configuration with a file set-up's copy of the initial state found in ``run_dir``.

        With ``recorded_options``, the back-end options are those the run resolved and used, so that
        a continuation never changes with a later default (what a resume needs); without, they are
        as configured (what a repeat with other settings needs).
        """
        setup = self.config.setup
        if setup.path and not Path(setup.path).is_absolute():
            setup = setup.model_copy(update={"path": str((Path(run_dir) / setup.path).resolve())})
        run = self.config.run
        if recorded_options:
            run = run.model_copy(update={"backend_options": dict(self.resolved.backend_options)})
        return self.config.model_copy(update={"setup": setup, "run": run})

    def to_dict(self) -> dict[str, Any]:
        """The manifest as JSON-ready data (what :func:`write_manifest` writes)."""
        return self.model_dump(mode="json", exclude_none=False)

    @classmethod
    def from_dict(cls, data: Any, source: str = "manifest") -> Manifest:
        """Validate manifest data (of this format or format 1, which is converted).

        Raises
        ------
        RunFolderError
            For data that is not a powdercloud manifest, of a newer format, or invalid, naming
            ``source`` and the bad field.
        """
        if not isinstance(data, dict):
            raise RunFolderError(f"{source} is not a powdercloud manifest (not a JSON object)")
        if data.get("format", MANIFEST_FORMAT) != MANIFEST_FORMAT:
            raise RunFolderError(f'{source} is not a powdercloud manifest (no "format": "{MANIFEST_FORMAT}")')
        version = data.get("format_version", 1)
        if version == 1:
            data = _from_format_1(data, source)
        elif version == MANIFEST_VERSION:
            data = _wall_sum_in_double(data)
        else:
            raise RunFolderError(
                f"{source} has manifest format {version!r}, which this powdercloud (format {MANIFEST_VERSION}) "
                "does not know; upgrade powdercloud to read it"
            )
        try:
            text = json.dumps(data, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise RunFolderError(f"{source} is not a valid run manifest ({exc})") from None
        try:  # as JSON: strict types, and arrays for tuples
            return cls.model_validate_json(text)
        except ValidationError as exc:
            raise RunFolderError(f"{source} is not a valid run manifest: {_describe(exc)}") from None


def _describe(exc: ValidationError) -> str:
    """The bad fields of a manifest, on one line: ``status.state: input should be ...``."""
    parts = []
    for err in exc.errors():
        where = ".".join(str(x) for x in err["loc"]) or "manifest"
        msg = "missing" if err["type"] == "missing" else f"{err['msg'][:1].lower()}{err['msg'][1:]} (got {err.get('input')!r})"
        parts.append(f"{where}: {msg}")
    return "; ".join(parts[:5]) + (f"; and {len(parts) - 5} more" if len(parts) > 5 else "")


def _wall_sum_in_double(data: dict[str, Any]) -> dict[str, Any]:
    """A wall kernel's run recorded before its sum had a precision to choose ran it in double: say so,
    so that it continues in double (not in today's default)."""
    resolved = data.get("resolved")
    if not (isinstance(resolved, dict) and resolved.get("kernel") in WALL_KERNELS and isinstance(resolved.get("backend_options"), dict)):
        return data
    if "precision" in resolved["backend_options"] or resolved.get("backend") not in ("numba", "auto"):
        return data
    return {**data, "resolved": {**resolved, "backend_options": {**resolved["backend_options"], "precision": "double"}}}


_FORMAT_1_NOTED: list[bool] = []


def _from_format_1(data: dict, source: str) -> dict:
    """Format 1 as format 2: the back-end options a run used where it did not record them (float64 for
    the direct sum, then the default), areas and volumes in SI, a state for a status without one."""
    if not _FORMAT_1_NOTED:
        _FORMAT_1_NOTED.append(True)
        log.info("reading run manifests of format 1 (converted on reading; a resumed run is rewritten as format 2)")
    out = {k: v for k, v in data.items()}
    out["format"], out["format_version"] = MANIFEST_FORMAT, MANIFEST_VERSION
    try:
        config = config_from_dict(data.get("config", {}), f"{source}: config")
        resolved = dict(data["resolved"])
        setup = dict(data["setup"])
    except (KeyError, TypeError):
        return out  # let validation name what is missing
    except ValueError as exc:
        raise RunFolderError(str(exc)) from None
    if "backend_options" not in resolved:
        options = dict(config.run.backend_options)
        if config.run.backend in ("numba", "auto"):
            options.setdefault("precision", "double")
        resolved["backend_options"] = resolved_options(config.run.backend, config.run.kernel, options)
    out["resolved"] = resolved
    if isinstance(setup.get("info"), dict):
        setup["info_si"] = info_si(setup["info"], config.physics.a_p_mm * 1e-3)
    out["setup"] = setup
    status = dict(data.get("status") or {})
    status.setdefault("state", "interrupted")
    out["status"] = status
    return out


# ----------------------------------------------------------------------------- the file


def write_manifest(run_dir: str | os.PathLike, manifest: Manifest) -> None:
    """Write ``manifest.json`` atomically."""
    text = json.dumps(manifest.to_dict(), indent=2, allow_nan=False) + "\n"
    atomic_write(Path(run_dir) / MANIFEST, text.encode())


def read_manifest(path: str | os.PathLike) -> Manifest:
    """Read a run's manifest (``path`` is the run folder or the manifest file).

    Raises
    ------
    RunFolderError
        If it is missing, malformed, not a powdercloud manifest, or invalid.
    """
    path = Path(path)
    if path.is_dir():
        path = path / MANIFEST
    try:
        data = json.loads(read_input(path, "manifest"))
    except FileNotFoundError:
        raise RunFolderError(f"{path.parent} is not a powdercloud run folder (no {MANIFEST})") from None
    except InputError as exc:
        raise RunFolderError(str(exc)) from None
    except UnicodeDecodeError:
        raise RunFolderError(f"{path} is not a manifest (not UTF-8 text); give a run folder that powdercloud wrote") from None
    except (OSError, ValueError) as exc:
        raise RunFolderError(f"{path} is unreadable or malformed ({exc}); give a run folder that powdercloud wrote") from None
    return Manifest.from_dict(data, str(path))
