"""The registry of mobility back ends, and the factory that prepares an operator from it.

A back end is a name (``[run] backend``, ``--backend``, the manifest's ``backend``) and the
operator classes that implement it, each listed in :data:`BACKENDS` as ``"module:Class"`` and
imported on first use, so that an optional dependency (fmm3dpy, JAX) stays optional.  One rule, the
same for every entry, picks the class for a kernel: the first of the back end's classes whose
:attr:`~.base.MobilityOperator.kernels` lists it.  The wall-corrected direct sum (:mod:`.wall`, the
one implementation of ``rpy-wall``) is thus the second class of ``numba`` and of ``auto``, and its
near-wall variant (:mod:`.wall_lub`, ``rpy-wall-lub``) the third; the other back ends have no class
for them and say so.

A back end's options (``[run.backend_options]``) are those of its first class, and for a kernel that
another class serves, that class's own too (``rpy-wall-lub``'s roughness ``min_gap``).  Another class
of the back end takes those among them that it declares and ignores the rest, which set up what it
does not do (the wall sum takes ``numba``'s precision, not ``auto``'s crossover); an option neither
class knows is an error (:func:`backend_option_names`).  What the geometry gives, the plane the positions lie in, is not an option: every operator
takes it (:class:`~.base.MobilityOperator`), and the kernels that do not feel the slope ignore it.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

from numpy.typing import ArrayLike

from .base import MobilityOperator
from .kernels import Kernel, get_kernel

__all__ = ["BACKENDS", "DEFAULT_BACKEND", "backend_class", "backend_option_names", "make_mobility", "resolved_options"]

BACKENDS: dict[str, tuple[str, ...]] = {
    "numba": (
        "powdercloud.mobility.direct:DirectMobility",
        "powdercloud.mobility.wall:WallMobility",
        "powdercloud.mobility.wall_lub:LubricatedWallMobility",
    ),
    "numpy": ("powdercloud.mobility.reference:DenseMobility",),
    "fmm": ("powdercloud.mobility.fmm:FmmMobility",),
    "jax": ("powdercloud.mobility.jaxback:JaxMobility",),
    "auto": (
        "powdercloud.mobility.auto:AutoMobility",
        "powdercloud.mobility.wall:WallMobility",
        "powdercloud.mobility.wall_lub:LubricatedWallMobility",
    ),
}
"""Mobility back ends by name: the ``"module:Class"`` of each :class:`MobilityOperator` subclass that
implements it, the one whose options are the back end's first."""
DEFAULT_BACKEND = "auto"
"""The back end of a run, a model or a product that names none: the direct sum below the FMM crossover."""


def _load(backend: str, target: str) -> type[MobilityOperator]:
    module, _, cls = target.partition(":")
    try:
        return getattr(importlib.import_module(module), cls)
    except ImportError as exc:
        raise ValueError(f"mobility back end {backend!r} needs {exc.name or 'a missing package'}: {exc}") from None


def _serves(backend: str, kernel: Kernel) -> bool:
    """Whether some class of ``backend`` evaluates ``kernel`` (False where it cannot be imported)."""
    try:
        return any(kernel.name in _load(backend, target).kernels for target in BACKENDS[backend])
    except ValueError:
        return False


def backend_class(name: str, kernel: str | Kernel | None = None) -> type[MobilityOperator]:
    """The operator class of back end ``name`` for ``kernel``: the first of its classes that lists the
    kernel; without a kernel, its first class (whose options are the back end's).

    Raises
    ------
    ValueError
        For an unknown name or kernel (listing the choices), a back end whose dependencies are
        missing, or a back end with no class for the kernel (naming those that have one).
    """
    try:
        targets = BACKENDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown mobility back end {name!r}; choose one of {', '.join(BACKENDS)}") from None
    if kernel is None:
        return _load(name, targets[0])
    k = get_kernel(kernel)
    for target in targets:
        cls = _load(name, target)
        if k.name in cls.kernels:
            return cls
    others = [b for b in BACKENDS if b != name and _serves(b, k)]
    raise ValueError(f"kernel {k.name!r} is not available with back end {name!r}; back ends that have it: {', '.join(others) or 'none'}")


def backend_option_names(backend: str, kernel: str | Kernel) -> dict[str, Any]:
    """The options a run of ``kernel`` may give back end ``backend``, with their defaults: its first
    class's, and those of the class that serves the kernel (module docstring).  A kernel the back end
    does not serve leaves its first class's (the kernel's own check says what is wrong)."""
    names = dict(backend_class(backend).option_names())
    try:
        names.update(backend_class(backend, kernel).option_names())
    except ValueError:
        pass
    return names


def _taken(backend: str, cls: type[MobilityOperator], options: Mapping[str, Any]) -> dict[str, Any]:
    """``options`` without the back end's options that ``cls`` does not take (module docstring)."""
    ignored = set(backend_class(backend).option_names()) - set(cls.option_names())
    return {key: value for key, value in options.items() if key not in ignored}


def resolved_options(backend: str, kernel: str | Kernel, options: Mapping[str, Any]) -> dict[str, Any]:
    """The options an operator of ``backend`` and ``kernel`` is made with, as a manifest records them:
    the defaults (those not None) of the class that serves the kernel, updated by the ``options`` it
    takes (for the wall kernels, whose direct sum has one, the precision)."""
    cls = backend_class(backend, kernel)
    defaults = {k: v for k, v in cls.option_names().items() if v is not None}
    return {**defaults, **_taken(backend, cls, options)}


def make_mobility(
    radii: ArrayLike, dim: int, kernel: str | Kernel = "paper", backend: str = DEFAULT_BACKEND, *, plane: str | None = None, **options: Any
) -> MobilityOperator:
    """Prepare the mobility operator of back end ``backend`` for ``kernel``.

    Parameters
    ----------
    radii : array_like, shape (N,)
        Radii in units of a_p, positive.
    dim : {2, 3}
        Number of coordinates of the positions.
    kernel : str or Kernel
        Pair kernel (:data:`~powdercloud.mobility.kernels.KERNELS`).
    backend : str
        Back end (:data:`BACKENDS`); the class that serves the kernel is taken (module docstring).
    plane : {"xy", "xz", "xyz", "free"}, optional
        The plane the positions lie in (:data:`powdercloud.state.PLANES`); needed by the kernels that
        feel the slope (for the wall kernels with 3 coordinates, default "xyz").
    **options
        The back end's options, e.g. ``precision="double"`` for ``numba``.

    Returns
    -------
    MobilityOperator
        Velocities in units of k_n / mu from positions in a_p and forces in k_n a_p.
    """
    cls = backend_class(backend, kernel)
    return cls(radii, dim, kernel, plane=plane, **_taken(backend, cls, options))
