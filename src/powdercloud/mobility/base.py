"""The mobility operator interface.

A :class:`MobilityOperator` is prepared once per run from what does not change during it (radii,
dimension, kernel, the plane of the positions, back-end options) and applied to (positions, forces) at every evaluation:
``v = M(positions) . forces`` in the dimensionless units of paper §4.4 (lengths in a_p, forces in
k_n a_p, velocities in k_n / mu).  Per-run work (inverse radii, compiled code, trees, device
arrays) belongs in the constructor.

A back end is one module defining a subclass, which lists the kernels it evaluates
(:attr:`MobilityOperator.kernels`), and an entry in :data:`powdercloud.mobility.registry.BACKENDS`.
"""

from __future__ import annotations

import copy
import inspect
import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..state import get_plane
from .kernels import FREE_SPACE_KERNELS, Kernel, get_kernel

_Operator = TypeVar("_Operator", bound="MobilityOperator")

__all__ = ["MobilityOperator", "SELF_MOBILITY"]

SELF_MOBILITY = 1.0 / (6.0 * math.pi)
"""Stokes self-mobility of a sphere of unit radius in unit viscosity, 1 / (6 pi)."""


class MobilityOperator(ABC):
    """``M(r) . F`` for fixed radii, dimension and kernel.

    Parameters
    ----------
    radii : array_like, shape (N,)
        Radii in units of a_p, positive.
    dim : {2, 3}
        Number of coordinates; 2 is a monolayer, a plane of 3D space (the kernel stays the 3D one).
    kernel : str or Kernel
        Pair kernel (:data:`powdercloud.mobility.kernels.KERNELS`), one of :attr:`kernels`.
    plane : {"xy", "xz", "xyz", "free"}, optional
        The plane the positions lie in (:data:`powdercloud.state.PLANES`), of ``dim`` coordinates:
        where the slope is, for the kernels that feel it; the others ignore it.
    **options
        Back-end options (none for the reference back end).
    """

    name: ClassVar[str] = "base"
    """The back end's name (:data:`~powdercloud.mobility.registry.BACKENDS`)."""
    kernels: ClassVar[tuple[str, ...]] = FREE_SPACE_KERNELS
    """The kernels this class evaluates: by default those that are functions of the separations alone."""

    def __init__(self, radii: ArrayLike, dim: int, kernel: str | Kernel = "paper", *, plane: str | None = None, **options: Any) -> None:
        radii = np.ascontiguousarray(radii, dtype=np.float64)
        if radii.ndim != 1:
            raise ValueError(f"radii must have shape (N,), got {radii.shape}")
        if not np.all(radii > 0):
            raise ValueError("radii must all be positive")
        if dim not in (2, 3):
            raise ValueError(f"the mobility needs positions of 2 or 3 coordinates, got dim={dim!r}")
        if options:
            allowed = ", ".join(self.option_names()) or "none"
            raise ValueError(f"back end {self.name!r} has no option {', '.join(options)} (its options: {allowed})")
        if plane is not None and get_plane(plane).dim != dim:
            raise ValueError(f"plane {plane!r} has {get_plane(plane).dim} coordinates, the positions {dim}")
        self.kernel = get_kernel(kernel)
        if self.kernel.name not in self.kernels:
            raise ValueError(f"{type(self).__name__} does not evaluate kernel {self.kernel.name!r} (it does {', '.join(self.kernels)})")
        self.radii = radii
        self.dim = int(dim)
        self.plane = plane
        """The plane of the positions, or None where it was not given."""
        self.self_mobility = SELF_MOBILITY / radii
        """Self-mobility 1 / (6 pi a_i) of each particle."""
        self.options: dict[str, Any] = {}
        """The back end's options this operator was made with (subclasses fill it)."""

    @classmethod
    def option_names(cls) -> dict[str, Any]:
        """The back end's keyword options and their defaults (``[run.backend_options]``)."""
        params = list(inspect.signature(cls.__init__).parameters.values())[1:]
        skip = ("radii", "dim", "kernel", "plane")
        return {p.name: p.default for p in params if p.name not in skip and p.kind is not p.VAR_KEYWORD}

    per_particle: ClassVar[tuple[str, ...] | None] = None
    """The attributes of a back end that hold one value per particle besides ``radii`` and
    ``self_mobility``, each a function of its own particle's radius alone: its :meth:`subset` is
    then this operator with them sliced, not one built anew (the spectral estimate takes a subset
    at every step).  None: a subset is built from its radii.  A subclass that adds per-particle
    attributes must name them here too."""

    def subset(self, indices: ArrayLike) -> MobilityOperator:
        """The operator of the particles ``indices`` alone, of the same kind, kernel, plane and options."""
        indices = np.asarray(indices)
        if self.per_particle is None:
            return type(self)(self.radii[indices], self.dim, self.kernel, plane=self.plane, **self.options)
        return self._sliced(indices)

    def _sliced(self: _Operator, indices: NDArray[np.intp]) -> _Operator:
        """A copy of this operator with its per-particle values taken at ``indices``."""
        sub = copy.copy(self)
        sub.options = dict(self.options)
        for name in ("radii", "self_mobility", *(self.per_particle or ())):
            setattr(sub, name, getattr(self, name)[indices])
        return sub

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self.radii)

    def apply(self, positions: ArrayLike, forces: ArrayLike) -> NDArray[np.float64]:
        """Velocities ``v_i = F_i / (6 pi a_i) + sum_{j != i} M_ij F_j`` (paper Eqs. 4 and 8-9).

        Parameters
        ----------
        positions : array_like, shape (N, dim)
            Centres in units of a_p.
        forces : array_like, shape (N, dim)
            Forces in units of k_n a_p.

        Returns
        -------
        ndarray, shape (N, dim)
            Velocities in units of k_n / mu.
        """
        pos = np.ascontiguousarray(positions, dtype=np.float64)
        f = np.ascontiguousarray(forces, dtype=np.float64)
        if pos.shape != (self.n, self.dim):
            raise ValueError(f"positions must have shape {(self.n, self.dim)}, got {pos.shape}")
        if f.shape != pos.shape:
            raise ValueError(f"forces must have the shape of positions {pos.shape}, got {f.shape}")
        if not self.kernel.pairwise:
            return f * self.self_mobility[:, None]
        return self._product(pos, f)

    __call__ = apply

    @abstractmethod
    def _product(self, positions: NDArray[np.float64], forces: NDArray[np.float64]) -> NDArray[np.float64]:
        """The full product (self term included) for validated, contiguous float64 arrays."""

    def describe(self) -> dict[str, Any]:
        """What a manifest records of this operator."""
        return {"backend": self.name, "kernel": self.kernel.name, **self.options}
