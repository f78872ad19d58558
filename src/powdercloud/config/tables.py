"""The three tables of a run configuration (``[setup]``, ``[physics]``, ``[run]``), and its external
forces (``[[forces]]``), validated.

Each field is written once, here: its type, range, default, unit and description, the command-line
option it has (:func:`option_name`; ``powdercloud run`` builds its options from these fields) and,
for set-up fields, the set-ups it applies to (:func:`applies_to`).  :func:`config_from_dict`
validates data into a :class:`RunConfig`; :func:`apply_overrides` sets dotted fields, the one way
runs, ensembles and the command line change a configuration.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic.fields import FieldInfo

from ..external import Force, ForceError
from ..integrators import DEFAULT_INTEGRATOR, INTEGRATORS, get_integrator
from ..mobility import BACKENDS, DEFAULT_BACKEND, KERNELS, backend_option_names
from ..params import PhysicalParams
from ..setups import SETUPS
from .errors import ConfigError, describe_errors

__all__ = [
    "SetupConfig",
    "PhysicsConfig",
    "RunSettings",
    "ForceConfig",
    "RunConfig",
    "TABLES",
    "SETUP_NAMES",
    "config_from_dict",
    "apply_overrides",
    "fields",
    "option_name",
    "applies_to",
]

SETUP_NAMES = (*SETUPS, "file")
"""The values of ``[setup] name``: the named set-ups and ``"file"`` (an initial-state file)."""
NAMED = tuple(SETUPS)
"""The named set-ups (every set-up but a file)."""


def _field(
    default: Any = None,
    description: str = "",
    *,
    flag: str | None = None,
    short: str | None = None,
    applies_to: tuple[str, ...] | None = None,
    **kw: Any,
) -> Any:
    """A config field: its command-line option (default ``--<name>``, ``""`` for none), a short form,
    and the set-ups it applies to (set-up fields)."""
    extra = {k: v for k, v in (("flag", flag), ("short", short), ("applies_to", applies_to)) if v is not None}
    if "default_factory" not in kw:
        kw["default"] = default
    return Field(description=description, json_schema_extra=extra or None, **kw)  # type: ignore[arg-type]  # str and tuple values are JSON


def _one_of(names, what: str):
    """A field validator accepting only the keys of ``names``, listing them otherwise."""

    def check(cls, v: str) -> str:
        if v not in names:
            raise ValueError(f"unknown {what}; choose one of {', '.join(names)}")
        return v

    return classmethod(check)


class _Table(BaseModel):
    # strict: a TOML boolean or string is never taken for a number (n = true is not N = 1)
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=True, strict=True)


class SetupConfig(_Table):
    """The initial state: one of the paper's set-ups, a 3D cloud, or a file."""

    name: str = _field(
        "circle",
        "set-up: circle, rectangle, triangle (the paper's), cap, box, prism (3D), sphere (a falling cloud in unbounded fluid), or file",
        flag="",
    )
    n: int | None = _field(None, "Number of particles N, >= 1. Default 2000.", short="-n", applies_to=NAMED, ge=1)
    seed: int = _field(0, "Random seed of the packing, >= 0. Default 0.", applies_to=NAMED, ge=0)
    replica: int = _field(0, "Replica: an independent packing for the same seed, >= 0. Default 0.", applies_to=NAMED, ge=0)
    size_mm: float | None = _field(
        None,
        "Set-up size [mm]: circle, cap or sphere radius R, rectangle or box width W, triangle or prism depth D. "
        "Default the paper's for a_p (R 340, W 1700, D 600 mm at 5 mm; sizes in units of a_p as at 5 mm for other "
        "radii), scaled to keep the area fraction when N is not 2000; for the sphere the radius at volume fraction 0.05.",
        applies_to=NAMED,
        gt=0,
    )
    reading: Literal["half", "full"] = _field(
        "half",
        "Rectangle only: W is the half-width ('half': y in [-W, W], length 20 a_p) or the full width ('full': "
        "length for area fraction 0.5). Default half.",
        applies_to=("rectangle",),
    )
    aspect: Literal["front", "base"] = _field(
        "front",
        "Triangle only: D is the height of the front face ('front': base 2D) or the base ('base': front face 2D). Default front.",
        applies_to=("triangle",),
    )
    path: str | None = _field(None, "initial-state file (name = 'file'): columns x y [z] radius", flag="", applies_to=("file",))
    plane: Literal["xy", "xz", "xyz", "free"] = _field(
        "xy",
        "Initial-state file only: the file's coordinates, 'xy' (in the slope's plane) or 'xz' (cross-section, "
        "slope z = 0 a wall), 'xyz' (3D above the slope) or 'free' (3D in unbounded fluid, gravity along -z). Default xy.",
        applies_to=("file",),
    )
    units: Literal["m", "a_p"] = _field("m", "Initial-state file only: its length unit, 'm' or 'a_p'. Default m.", applies_to=("file",))

    _known_setup = field_validator("name")(_one_of(SETUP_NAMES, "set-up"))

    @model_validator(mode="after")
    def _file_needs_path(self) -> SetupConfig:
        if self.name == "file" and not self.path:
            raise ValueError("set-up 'file' needs path = the initial-state file")
        if self.name != "file" and self.path:
            raise ValueError(f"path is only used with name = 'file', not with set-up {self.name!r}")
        return self


def _default(name: str) -> Any:
    return PhysicalParams.__dataclass_fields__[name].default


class PhysicsConfig(_Table):
    """Material parameters, SI except the radius in mm; the defaults are :class:`PhysicalParams`' (the
    paper's, §2.3), and :class:`PhysicalParams` checks them."""

    a_p_mm: float = _field(_default("a_p") * 1e3, "Mean particle radius a_p [mm], > 0. Default 5 (the paper runs 1, 2.5 and 5).", gt=0)
    rho_p: float = _field(_default("rho_p"), "Particle density rho_p [kg/m^3], > rho_f. Default 20.", gt=0)
    rho_f: float = _field(_default("rho_f"), "Fluid density rho_f [kg/m^3], >= 0. Default 1.2.", ge=0)
    mu: float = _field(_default("mu"), "Fluid viscosity mu [Pa s], > 0. Default 1.82e-5.", gt=0)
    k_n: float = _field(_default("k_n"), "Contact spring constant k_n [N/m], > 0. Default 10.", gt=0)
    g: float = _field(_default("g"), "Gravitational acceleration g [m/s^2], > 0. Default 9.81.", gt=0)
    theta_deg: float = _field(_default("theta_deg"), "Slope angle theta [deg], strictly between 0 and 90. Default 45.", gt=0, lt=90)
    polydispersity: float = _field(_default("polydispersity"), "Radii uniform in a_p (1 +- this), in [0, 1). Default 0.05.", ge=0, lt=1)
    slope_friction: float | None = _field(
        None,
        "Coulomb friction coefficient of the slope contact, >= 0 (beyond the paper; a particle on the slope is held "
        "until the force along it exceeds this times its normal load, then driven by the excess). Default none: the "
        "paper's frictionless slope.",
        ge=0,
    )

    @model_validator(mode="after")
    def _physical(self) -> PhysicsConfig:
        self.params()  # PhysicalParams' own checks (e.g. rho_p > rho_f)
        return self

    def params(self) -> PhysicalParams:
        """The :class:`PhysicalParams` (SI) of this table."""
        return PhysicalParams(
            a_p=self.a_p_mm * 1e-3,
            rho_p=self.rho_p,
            rho_f=self.rho_f,
            mu=self.mu,
            k_n=self.k_n,
            g=self.g,
            theta_deg=self.theta_deg,
            polydispersity=self.polydispersity,
            slope_friction=self.slope_friction or 0.0,
        )


class RunSettings(_Table):
    """Time span, step and numerical method."""

    t_end_ms: float | None = _field(None, "Simulated time [ms], > 0. Default the paper's for a_p: 5, 10, 20 ms for 5, 2.5, 1 mm; else 5 ms.", gt=0)
    frame_interval_ms: float | None = _field(None, "Time between saved frames [ms], > 0 and <= t_end. Default t_end / 100.", gt=0)
    trajectory_every: int | None = _field(
        None,
        "Keep every k-th frame, and the last, in trajectory.gsd (large runs); observables.csv and the checkpoints have every frame. >= 1, default 1.",
        ge=1,
    )
    dt_s: float | None = _field(
        None,
        "Time step [s], > 0. For rkc an upper bound of its adaptive step (default none on the slope; in unbounded "
        "fluid, set-up sphere, euler's default step). For euler the step, "
        "shortened to divide the frame interval; default half the measured stability limit (9.1e-8 s for circle and "
        "rectangle, 3.6e-8 s for the triangle at a_p = 5 mm; it scales with a_p), and a step above 2 x the default "
        "(the stability limit) is refused unless --force.",
        flag="--dt",
        gt=0,
    )
    kernel: str = _field(
        "paper",
        f"Hydrodynamic kernel: {', '.join(KERNELS)} (paper: the paper's Eq. 3 tensor; rpy: symmetric "
        "Rotne-Prager-Yamakawa; none: no drag coupling, the paper's control; rpy-wall: RPY with the no-slip slope; "
        "rpy-wall-lub: rpy-wall with the exact near-wall self-mobilities, gaps below 0.01 a_p as 0.01 a_p). Default paper.",
    )
    backend: str = _field(
        DEFAULT_BACKEND,
        f"Mobility back end: {', '.join(BACKENDS)} (numba: compiled, threaded direct sum; numpy: the "
        "dense NumPy reference, slow, for checks; fmm: fast multipole method, O(N); jax: JAX, CPU or GPU; auto: numba "
        "below the measured crossover N, fmm above). Default auto.",
    )
    backend_options: dict[str, float | int | str] = _field(
        description="An option of the mobility back end, KEY=VALUE, repeatable; e.g. precision=double (numba, auto: "
        "float64 throughout; the default is precision=mixed, float32 pair geometry and kernel in float64 sums) or "
        "tolerance=1e-4 (fmm, auto: requested relative precision; default 1e-6) or crossover=150000 (auto: particles "
        "from which the FMM is used; default 400000).",
        flag="--backend-option",
        default_factory=dict,
    )
    integrator: str = _field(
        DEFAULT_INTEGRATOR,
        f"Time integrator: {', '.join(INTEGRATORS)} (rkc: damped Runge-Kutta-Chebyshev, its step "
        "set by the flow; euler: explicit Euler at the stable step). Default rkc.",
    )
    integrator_options: dict[str, float | int] = _field(
        description="An option of the integrator, KEY=VALUE, repeatable, dimensionless; e.g. delta=0.05 (rkc: largest "
        "relative displacement of neighbours per step [a_p], default 0.02).",
        flag="--integrator-option",
        default_factory=dict,
    )
    force: bool = _field(
        False,
        "Run anyway where a check refuses what is almost certainly a mistake: --dt above the integrator's "
        "stability limit (euler: 2 x the default; may become unstable), contacts that cannot hold the particles "
        "apart (a resting overlap of a_p or more), or an estimated 1e9 steps or more.",
    )

    _known_kernel = field_validator("kernel")(_one_of(KERNELS, "kernel"))

    _known_backend = field_validator("backend")(_one_of(BACKENDS, "back end"))

    _known_integrator = field_validator("integrator")(_one_of(INTEGRATORS, "integrator"))

    @model_validator(mode="after")
    def _known_options(self) -> RunSettings:
        for what, name, given, allowed in (
            ("integrator", self.integrator, self.integrator_options, get_integrator(self.integrator).options()),
            ("back end", self.backend, self.backend_options, backend_option_names(self.backend, self.kernel)),
        ):
            unknown = sorted(set(given) - set(allowed))
            if unknown:
                raise ValueError(f"{what} {name!r} has no option {', '.join(unknown)} (its options: {', '.join(allowed) or 'none'})")
        return self


class ForceConfig(_Table):
    """One external force (:mod:`powdercloud.external`), a ``[[forces]]`` table: a function named by
    import path, and its parameters (``[forces.params]``) in the units their names say."""

    function: str = _field(
        ...,
        "The force: module:function, e.g. powdercloud.external:cylinder (a function of "
        "positions [m], radii [m], time [s] and params returning forces [N]).",
    )
    params: dict[str, Any] = _field(description="The force's parameters, e.g. radius_mm = 15.0.", default_factory=dict)

    @field_validator("function", mode="before")
    @classmethod
    def _import_path(cls, v: Any) -> Any:
        """A function given from Python is recorded by its import path, which must find it again."""
        if not callable(v):
            return v
        path = Force(v).path
        try:
            found = Force.imported(path)
        except ForceError:
            found = None
        if found is not v:
            raise ValueError(
                f"the force {path} cannot be found again by its import path (a resume needs it); define it at the "
                "top level of an importable module and give 'module:function'"
            )
        return path

    @field_validator("function")
    @classmethod
    def _module_and_name(cls, v: str) -> str:
        module, colon, name = v.partition(":")
        if not (module and colon and name):
            raise ValueError("give the force as module:function, e.g. powdercloud.external:cylinder")
        return v


class RunConfig(_Table):
    """A whole run: ``[setup]``, ``[physics]`` and ``[run]`` tables, and its ``[[forces]]``."""

    model_config = ConfigDict(extra="forbid", validate_default=True)  # its tables come as dicts; each table is strict

    setup: SetupConfig = Field(default_factory=SetupConfig)
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)
    run: RunSettings = Field(default_factory=RunSettings)
    forces: list[ForceConfig] = Field(default_factory=list)

    @property
    def t_end_ms(self) -> float:
        """The end time of a resolved configuration [ms] (:func:`~powdercloud.config.resolve` fills it in).

        Raises
        ------
        ValueError
            For a configuration not resolved (no end time yet).
        """
        if self.run.t_end_ms is None:
            raise ValueError("the configuration has no end time yet: resolve it first (powdercloud.config.resolve)")
        return float(self.run.t_end_ms)

    @property
    def n(self) -> int:
        """The particles of a resolved configuration (:func:`~powdercloud.config.resolve` fills it in).

        Raises
        ------
        ValueError
            For a configuration not resolved.
        """
        if self.setup.n is None:
            raise ValueError("the configuration has no particle count yet: resolve it first (powdercloud.config.resolve)")
        return int(self.setup.n)

    @property
    def state_path(self) -> Path:
        """The initial-state file of a ``file`` set-up.

        Raises
        ------
        ValueError
            For another set-up.
        """
        if self.setup.path is None:
            raise ValueError(f"set-up {self.setup.name!r} has no initial-state file")
        return Path(self.setup.path)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict, as written to TOML and manifests: no unset (None) fields, no ``forces`` when there
        are none, and no set-up fields that do not apply to the set-up (``reading`` is the rectangle's,
        ``aspect`` the triangle's, ``path``, ``plane`` and ``units`` a file's; a file has no seed or replica)."""
        out = self.model_dump(mode="json", exclude_none=True)
        if not out["forces"]:
            del out["forces"]
        name = self.setup.name
        for key in list(out["setup"]):
            owners = applies_to(f"setup.{key}")
            if owners is not None and name not in owners and key != "n":
                out["setup"].pop(key)
        return out


TABLES: dict[str, type[_Table]] = {"setup": SetupConfig, "physics": PhysicsConfig, "run": RunSettings}
"""The tables of a :class:`RunConfig`, by name."""


# ----------------------------------------------------------------------------- the fields


def fields() -> Iterator[tuple[str, FieldInfo]]:
    """Every config field as (dotted name, its pydantic field), table by table."""
    for table, model in TABLES.items():
        for name, info in model.model_fields.items():
            yield f"{table}.{name}", info


def _extra(dotted: str) -> dict[str, Any]:
    table, name = dotted.split(".")
    extra = TABLES[table].model_fields[name].json_schema_extra
    return dict(extra) if isinstance(extra, dict) else {}


def option_name(dotted: str) -> str | None:
    """The command-line option of a config field (``"--a-p-mm"`` for ``physics.a_p_mm``), None if it has none."""
    flag = _extra(dotted).get("flag", "--" + dotted.split(".")[1].replace("_", "-"))
    return flag or None


def applies_to(dotted: str) -> tuple[str, ...] | None:
    """The set-ups a set-up field applies to (None: every set-up)."""
    return _extra(dotted).get("applies_to") if dotted.startswith("setup.") else None


# ----------------------------------------------------------------------------- validation and overrides


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars made Python numbers (a sweep of ``np.arange`` values is valid, and
    messages print 5.0, not ``np.float64(5.0)``), mappings made dicts."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value.item() if isinstance(value, np.generic) else value


def config_from_dict(data: Mapping[str, Any], source: str = "config", labels: Mapping[str, str] | None = None) -> RunConfig:
    """Validate ``data`` as a :class:`RunConfig`.

    Raises
    ------
    ConfigError
        Naming every bad field, its value and the allowed range (prefixed by ``source`` if given).
    """
    try:
        return RunConfig.model_validate(_plain(data))
    except ValidationError as exc:
        message = describe_errors(exc, TABLES, RunConfig, labels)
        raise ConfigError(f"{source}: {message}" if source else message) from None


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any], labels: Mapping[str, str] | None = None) -> dict[str, Any]:
    """A copy of config data with dotted fields set (``{"setup.n": 500, "run.t_end_ms": 1.0}``); None values
    are left out.

    Raises
    ------
    ConfigError
        For a name that is not ``table.field`` of a known table.
    """
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in data.items()}
    for dotted, value in overrides.items():
        if value is None:
            continue
        table, dot, name = str(dotted).partition(".")
        if not dot or table not in TABLES or not name or "." in name:
            label = (labels or {}).get(dotted, dotted)
            raise ConfigError(f"{label!r} is not a config field; give table.field with a table among {', '.join(TABLES)}, e.g. setup.n")
        out.setdefault(table, {})[name] = value
    return out
