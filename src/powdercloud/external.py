"""Extra forces on the particles, in SI: the extension point for obstacles, boundaries and fields.

A force is a plain function of the particles at one instant, in SI and in the slope's 3D frame
(x down the slope, y across it, z away from it; docs/external.md)::

    def my_force(positions_m, radii_m, time_s, params):   # -> forces_N, shape (N, 3)
        ...

==================  ==========================================================================
``positions_m``     ndarray (N, 3) [m]: the centres; the axis a plane does not simulate is 0 (z = 0
                    in the plane of the slope, ``xy``; y = 0 in the cross-section, ``xz``)
``radii_m``         ndarray (N,) [m]
``time_s``          float [s]: the simulated time of the evaluation
``params``          :class:`ForceParams`: the force's own parameters (its ``[forces.params]``
                    table, as given) and ``params.physics``, the run's
                    :class:`~powdercloud.params.PhysicalParams` (SI)
returns             array_like (N, 3) [N]: the force on each particle; the components on an axis the
                    plane does not simulate are dropped
==================  ==========================================================================

It is added to the buoyant gravity and the contact springs before the mobility acts (Eq. 4):
``v = M (F^g + F^r + F^ext)``.  A force that acts as a spring (an obstacle) also shortens the
stable step; mark it with :func:`stiff`, naming a function of the same arguments that returns which
particles it pushes, and the RKC integrator's spectral estimate includes it (its stiffness from a
finite difference of the force).  A force without the mark is taken to add no stiffness.

A run names its forces by import path in its configuration, so that the run repeats and resumes::

    [[forces]]
    function = "powdercloud.external:cylinder"
    [forces.params]
    centre_mm = [60.0, 0.0]
    radius_mm = 15.0

Code runs only when asked.  A configuration names the built-in forces (:data:`BUILT_IN`) freely; a
function of any other module is imported only when that module is allowed on the command line
(``--allow-code MODULE``) or in the Python call (``allow_code=["MODULE"]``): a configuration or an
ensemble specification received from someone else then runs no code of theirs unasked, not even
under ``--dry-run``, which says what it would import.  The path is ``module:function``, a function
defined in that module (no attribute walk, nothing re-exported), and the module is never taken from
the current folder unless that folder is on ``PYTHONPATH``.  A run records the module's source hash,
and resuming it needs the same permission and refuses a changed source.

In Python, :class:`Force` (``Force.from_path(...)`` or ``Force(function, params)``) goes to
:func:`powdercloud.simulation.simulate` and :class:`~powdercloud.simulation.Simulation`.
:class:`ExternalForces` converts between SI and the engine's units (paper §4.4) once, for the model.

Built in: :func:`cylinder` (a rigid vertical cylinder standing on the slope) and
:func:`slope_change` (the slope angle changes at a point down the slope: a run-out zone).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import math
import os
import sys
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .params import PhysicalParams
from .state import get_plane

__all__ = [
    "Force",
    "ForceParams",
    "ForceError",
    "ExternalForces",
    "stiff",
    "cylinder",
    "cylinder_touching",
    "slope_change",
    "FD_STEP",
    "BUILT_IN",
    "is_allowed",
]

BUILT_IN = ("powdercloud.external:cylinder", "powdercloud.external:slope_change")
"""The forces a configuration may name without permission."""

ForceFunction = Callable[[NDArray[np.float64], NDArray[np.float64], float, "ForceParams"], Any]
"""``f(positions_m, radii_m, time_s, params) -> forces_N`` (module docstring)."""

FD_STEP = 1e-6
"""Largest displacement [a_p] of the finite difference that gives a stiff force's stiffness ``K u``."""


class ForceError(ValueError):
    """An external force cannot be found, or returned what a force cannot be; the message says what to do."""


class ForceParams(Mapping[str, Any]):
    """A force's parameters: its own (read-only, as given) and the run's physics.

    Parameters
    ----------
    values : mapping
        The force's parameters (its ``[forces.params]`` table), in the units their names say.
    physics : PhysicalParams
        The run's physical parameters (SI): ``params.physics.k_n`` [N/m], ``.theta`` [rad], ...
    """

    def __init__(self, values: Mapping[str, Any], physics: PhysicalParams) -> None:
        self._values = dict(values)
        self.physics = physics

    def __getitem__(self, key: str) -> Any:
        try:
            return self._values[key]
        except KeyError:
            raise KeyError(f"{key!r} (the force's parameters are: {', '.join(self._values) or 'none'})") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def number(self, key: str, what: str, default: float | None = None, *, positive: bool = False) -> float:
        """``params[key]`` as a finite float (``default`` if absent and given).

        Raises
        ------
        ValueError
            If it is missing (without a default), not a number, or not positive when it must be;
            the message names the key and ``what`` it means.
        """
        value = self._values.get(key, default)
        if value is None:
            raise ValueError(f"params.{key} is missing: give {what}")
        number = _finite(value, key, what)
        if positive and not number > 0:
            raise ValueError(f"params.{key} = {value!r}: give {what}, > 0")
        return number


def _finite(value: Any, key: str, what: str) -> float:
    """``value`` as a finite float, or a ValueError naming ``params.<key>`` and ``what`` it means."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise ValueError(f"params.{key} = {value!r}: give {what} as a finite number")
    return number


def stiff(touching: ForceFunction) -> Callable[[ForceFunction], ForceFunction]:
    """Mark a force as stiff (a spring, e.g. an obstacle): ``touching(positions_m, radii_m, time_s,
    params)`` returns the boolean mask (N,) of the particles it pushes at that instant.

    The RKC integrator then counts those particles with the contacts in its spectral estimate, with
    the stiffness ``K u`` of the force found by a finite difference of at most :data:`FD_STEP` a_p.
    """

    def mark(function: ForceFunction) -> ForceFunction:
        function.touching = touching  # type: ignore[attr-defined]
        return function

    return mark


@dataclass(frozen=True)
class Force:
    """One external force: the function and its own parameters.

    Attributes
    ----------
    function : callable
        ``f(positions_m, radii_m, time_s, params) -> forces_N`` (module docstring); a run that
        names it in its configuration finds it again by :attr:`path`.
    params : mapping
        Its parameters, in the units their names say (e.g. ``{"radius_mm": 15.0}``).
    """

    function: ForceFunction
    params: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def from_path(cls, path: str, params: Mapping[str, Any] | None = None, allow_code: Collection[str] = ()) -> Force:
        """The force named ``"package.module:function"``: a built-in one (:data:`BUILT_IN`), or a
        function defined in a module that ``allow_code`` names (the module, or a package above it),
        imported.

        Raises
        ------
        ForceError
            If the path is not ``module:function``, names code that is not allowed (saying how to
            allow it), the module cannot be imported, or it defines no such function.
        """
        module_name, name = _split(path)
        if not is_allowed(path, allow_code):
            raise ForceError(
                f"force {path!r} is code of module {module_name!r}, outside powdercloud's built-in forces; it is not imported "
                f"unless you allow it: powdercloud run ... --allow-code {module_name} (in Python: allow_code=[{module_name!r}])"
            )
        try:
            with _without_current_folder():
                module = importlib.import_module(module_name)
        except Exception as exc:  # noqa: BLE001 - any failure to import is the user's module's, said on one line
            raise ForceError(
                f"force {path!r}: cannot import module {module_name!r} ({type(exc).__name__}: {exc}); install it or put its folder on PYTHONPATH"
            ) from None
        function = getattr(module, name, None)
        if not callable(function) or getattr(function, "__module__", None) != module_name:
            raise ForceError(f"force {path!r}: module {module_name!r} defines no function {name!r}; e.g. powdercloud.external:cylinder")
        return cls(function, dict(params or {}))

    @classmethod
    def imported(cls, path: str) -> Callable | None:
        """The function ``path`` names if its module is imported already (nothing is imported), else None."""
        module_name, name = _split(path)
        function = getattr(sys.modules.get(module_name), name, None)
        return function if callable(function) and getattr(function, "__module__", None) == module_name else None

    @property
    def path(self) -> str:
        """The import path ``module:qualname`` of the function."""
        return f"{self.function.__module__}:{self.function.__qualname__}"

    @property
    def built_in(self) -> bool:
        """Whether it is one of powdercloud's own forces (:data:`BUILT_IN`)."""
        return self.path in BUILT_IN

    @property
    def touching(self) -> ForceFunction | None:
        """The mask function of a :func:`stiff` force; None for a force that adds no stiffness."""
        return getattr(self.function, "touching", None)

    @property
    def source_sha256(self) -> str | None:
        """SHA-256 of the source file of the function's module (None where it has none): a run
        records it, and a resume warns when the force's code has changed."""
        module = sys.modules.get(self.function.__module__)
        source = getattr(module, "__file__", None)
        if not source or not Path(source).is_file():
            return None
        return hashlib.sha256(Path(source).read_bytes()).hexdigest()


def _split(path: str) -> tuple[str, str]:
    """``module:function`` as its two parts, or a ForceError saying how to name a force."""
    module_name, colon, name = str(path).partition(":")
    if not (colon and module_name and name.isidentifier() and all(p.isidentifier() for p in module_name.split("."))):
        raise ForceError(f"force {path!r}: name it as module:function (a function defined in that module), e.g. powdercloud.external:cylinder")
    return module_name, name


def is_allowed(path: str, allow_code: Collection[str]) -> bool:
    """Whether the force ``path`` may be imported: built in, or its module (or a package above it) in ``allow_code``."""
    module_name, _ = _split(path)
    return path in BUILT_IN or any(module_name == m or module_name.startswith(f"{m}.") for m in allow_code)


@contextlib.contextmanager
def _without_current_folder() -> Iterator[None]:
    """Import with the current folder off ``sys.path`` (``python -m`` and an interactive shell put it
    first), unless ``PYTHONPATH`` names it: code is never picked up from where a file was received."""
    here = os.path.realpath(os.getcwd())
    asked = {os.path.realpath(p) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p}
    saved = list(sys.path)
    sys.path[:] = [p for p in sys.path if os.path.realpath(p or ".") != here or here in asked]
    try:
        yield
    finally:
        sys.path[:] = saved


class ExternalForces:
    """The external forces of a run in the engine's units (paper §4.4): SI out to the functions, back
    in units of k_n a_p.

    Parameters
    ----------
    forces : sequence of Force
    params : PhysicalParams
        The run's physics (the units, and ``params.physics`` of each force).
    plane : {"xy", "xz", "xyz", "free"}
        The simulated coordinates.
    """

    def __init__(self, forces: Sequence[Force], params: PhysicalParams, plane: str) -> None:
        self.forces = tuple(forces)
        self.params = params
        self.plane = get_plane(plane)
        self._bound = tuple(ForceParams(f.params, params) for f in self.forces)
        self._stiff = tuple(k for k, f in enumerate(self.forces) if f.touching is not None)

    def _si(self, positions: NDArray[np.float64], radii: NDArray[np.float64], time: float):
        length = self.params.length_unit
        return self.plane.to_3d(positions) * length, np.asarray(radii, dtype=np.float64) * length, float(time) * self.params.time_unit

    def _sum(self, which: Sequence[int], positions: NDArray[np.float64], radii: NDArray[np.float64], time: float) -> NDArray[np.float64]:
        """The forces ``which`` at one instant, summed, in units of k_n a_p."""
        r_m, a_m, t_s = self._si(positions, radii, time)
        total = np.zeros((len(positions), 3))
        for k in which:
            force = self.forces[k]
            f = np.asarray(force.function(r_m.copy(), a_m.copy(), t_s, self._bound[k]), dtype=np.float64)
            if f.shape != total.shape:
                raise ForceError(
                    f"force {force.path} returned an array of shape {f.shape}; a force returns newtons of shape "
                    f"(N, 3) = {total.shape} (x down the slope, y across it, z away from it)"
                )
            if not np.all(np.isfinite(f)):
                raise ForceError(f"force {force.path} returned non-finite values at t = {t_s:.6g} s; check its parameters")
            total += f
        return self.plane.from_3d(total) / self.params.force_unit

    def forces_on(self, positions: NDArray[np.float64], radii: NDArray[np.float64], time: float) -> NDArray[np.float64]:
        """Every external force at ``positions`` [a_p] and ``time`` [mu a_p / k_n], summed, shape (N, D)
        [k_n a_p].

        Raises
        ------
        ForceError
            If a force returns an array of the wrong shape or non-finite values.
        """
        return self._sum(range(len(self.forces)), positions, radii, time)

    def touching(self, positions: NDArray[np.float64], radii: NDArray[np.float64], time: float) -> NDArray[np.bool_] | None:
        """The particles a stiff force pushes at ``positions`` [a_p] and ``time`` [mu a_p / k_n] (mask (N,));
        None without a stiff force."""
        return self._mask(self._stiff, positions, radii, time) if self._stiff else None

    def _mask(self, which: Sequence[int], positions: NDArray[np.float64], radii: NDArray[np.float64], time: float) -> NDArray[np.bool_]:
        """The particles the stiff forces ``which`` push."""
        r_m, a_m, t_s = self._si(positions, radii, time)
        mask = np.zeros(len(positions), dtype=bool)
        for k in which:
            touching = self.forces[k].touching
            if touching is None:
                raise ForceError(f"force {self.forces[k].path} is stiff but says no touching particles")
            hit = np.asarray(touching(r_m.copy(), a_m.copy(), t_s, self._bound[k]))
            if hit.shape != mask.shape:
                raise ForceError(f"the touching mask of force {self.forces[k].path} has shape {hit.shape}; it must be (N,) = {mask.shape}")
            mask |= hit.astype(bool)
        return mask

    def stiffness_product(
        self, positions: NDArray[np.float64], radii: NDArray[np.float64], time: float, u: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``K u`` of the stiff forces (K = -dF/dr on the particles they push, zero elsewhere), by a forward
        difference of at most :data:`FD_STEP` a_p along u; shape (N, D) [k_n a_p per a_p of u]."""
        out = np.zeros_like(u, dtype=np.float64)
        mask = self.touching(positions, radii, time)
        scale = float(np.max(np.abs(u))) if u.size else 0.0
        if mask is None or not mask.any() or scale == 0.0:
            return out
        h = FD_STEP / scale
        diff = self._sum(self._stiff, positions, radii, time) - self._sum(self._stiff, positions + h * u, radii, time)
        out[mask] = diff[mask] / h
        return out

    def check(self, positions: NDArray[np.float64], radii: NDArray[np.float64]) -> None:
        """Evaluate every force once at ``positions`` and t = 0, so that a bad force fails before a run starts.

        Raises
        ------
        ForceError
            Naming the force and what went wrong, on one line.
        """
        for k, force in enumerate(self.forces):
            try:
                self._sum((k,), positions, radii, 0.0)
                if force.touching is not None:
                    self._mask((k,), positions, radii, 0.0)
            except ForceError:
                raise
            except Exception as exc:  # noqa: BLE001 - a user's function may raise anything; said on one line
                raise ForceError(f"force {force.path} failed at t = 0: {type(exc).__name__}: {exc}; check its parameters") from None


# ----------------------------------------------------------------------------- built-in forces


def _cylinder_geometry(positions_m: NDArray[np.float64], radii_m: NDArray[np.float64], params: ForceParams):
    """The offset of each centre from the cylinder's axis in the slope's plane [m], its length [m] and the
    overlap ``R + a_i - rho_i`` [m]."""
    centre = params.get("centre_mm")
    what = "the axis' position in the slope's plane, [x, y] in mm"
    if not (isinstance(centre, (list, tuple)) and len(centre) == 2):
        raise ValueError(f"params.centre_mm = {centre!r}: give {what}")
    axis = np.array([_finite(c, "centre_mm", what) for c in centre]) * 1e-3
    radius = params.number("radius_mm", "the cylinder's radius in mm", positive=True) * 1e-3
    offset = positions_m[:, :2] - axis
    rho = np.hypot(offset[:, 0], offset[:, 1])
    return offset, rho, radius + radii_m - rho


def cylinder_touching(positions_m: NDArray[np.float64], radii_m: NDArray[np.float64], time_s: float, params: ForceParams) -> NDArray[np.bool_]:
    """The particles that overlap the :func:`cylinder` (mask (N,))."""
    return _cylinder_geometry(positions_m, radii_m, params)[2] > 0.0


@stiff(cylinder_touching)
def cylinder(positions_m: NDArray[np.float64], radii_m: NDArray[np.float64], time_s: float, params: ForceParams) -> NDArray[np.float64]:
    """A rigid vertical cylinder standing on the slope, its axis along z: a linear spring pushes every
    particle that overlaps it straight out, ``F_i = k delta_i n_i`` with ``delta_i = R + a_i - rho_i``
    the overlap, ``rho_i`` the distance of the centre from the axis and ``n_i`` the unit vector from
    the axis to the centre in the slope's plane (Eq. 10 with the cylinder for the other particle).

    Parameters
    ----------
    positions_m, radii_m, time_s
        The particles [m] and the time [s], as for every force (:mod:`powdercloud.external`).
    params : ForceParams
        ``centre_mm`` ([x, y], mm): the axis' position in the slope's plane (x down the slope);
        ``radius_mm`` (mm, > 0): the radius R; ``stiffness_N_m`` (N/m, optional): the spring
        constant k, default the particles' contact constant k_n.

    Returns
    -------
    ndarray, shape (N, 3)
        Forces [N], in the slope's plane (z component zero).  In the cross-section (plane xz, y = 0)
        the cylinder is the block ``|x - x_c| < sqrt(R^2 - y_c^2)`` across the flow.
    """
    k = params.number("stiffness_N_m", "the spring constant in N/m", params.physics.k_n, positive=True)
    offset, rho, overlap = _cylinder_geometry(positions_m, radii_m, params)
    out = np.zeros((len(positions_m), 3))
    inside = overlap > 0.0
    safe = np.where(rho > 0.0, rho, 1.0)  # a centre on the axis is pushed along +x
    normal = np.where((rho > 0.0)[:, None], offset / safe[:, None], np.array([1.0, 0.0]))
    out[inside, :2] = (k * overlap[inside])[:, None] * normal[inside]
    return out


def slope_change(positions_m: NDArray[np.float64], radii_m: NDArray[np.float64], time_s: float, params: ForceParams) -> NDArray[np.float64]:
    """The slope angle changes from the run's theta_1 to theta_2 at ``x = x0`` down the slope (a run-out
    zone where theta_2 < theta_1): beyond x0 each particle's buoyant weight ``w_i = (rho_p - rho_f) g
    (4/3) pi a_i^3`` acts along ``(sin theta_2, 0, -cos theta_2)`` in the slope's frame instead of
    ``(sin theta_1, 0, -cos theta_1)``, so this force adds the difference
    ``w_i (sin theta_2 - sin theta_1, 0, cos theta_1 - cos theta_2)`` to the particles whose centre has
    ``x > x0``.

    The approximation: the slope stays geometrically planar.  x is read as the distance along the bent
    slope, and the particles keep moving in the plane z = 0 (the slope, where it is a wall, stays
    there): the kink's geometry (the flow's turn, its curvature) is left out, and only the direction
    of gravity relative to the local slope changes, at once at x0.  In the plane of the slope (xy) the
    normal part drops out as gravity's does.

    Parameters
    ----------
    positions_m, radii_m, time_s
        The particles [m] and the time [s], as for every force (:mod:`powdercloud.external`).
    params : ForceParams
        ``x0_mm`` (mm): where the slope changes, x down the slope in the run's coordinates;
        ``theta2_deg`` (deg, in (-90, 90); 0 flat, negative uphill): the slope angle beyond x0.
        theta_1 is the run's ``physics.theta_deg``.

    Returns
    -------
    ndarray, shape (N, 3)
        Forces [N].
    """
    x0 = params.number("x0_mm", "where the slope changes, x in mm") * 1e-3
    theta2_deg = params.number("theta2_deg", "the slope angle beyond x0 in degrees")
    if not -90.0 < theta2_deg < 90.0:
        raise ValueError(f"params.theta2_deg = {theta2_deg!r}: give the slope angle beyond x0 in (-90, 90) degrees")
    p = params.physics
    theta1, theta2 = p.theta, math.radians(theta2_deg)
    weight = (p.rho_p - p.rho_f) * p.g * (4.0 / 3.0) * math.pi * np.asarray(radii_m, dtype=np.float64) ** 3
    out = np.zeros((len(positions_m), 3))
    beyond = positions_m[:, 0] > x0
    out[beyond, 0] = weight[beyond] * (math.sin(theta2) - math.sin(theta1))
    out[beyond, 2] = weight[beyond] * (math.cos(theta1) - math.cos(theta2))
    return out
