"""How a run is integrated: the six numerical choices, as one object.

    >>> from powdercloud.method import Method
    >>> Method()                                   # the defaults: paper kernel, auto back end, RKC
    >>> Method(integrator="euler", dt_s=5e-8)      # explicit Euler at a fixed step of 50 ns
    >>> Method(kernel="rpy", backend_options={"precision": "double"})

A :class:`Method` is built once (from a run's configuration, :attr:`powdercloud.config.ResolvedRun.method`,
or by hand) and handed whole to :class:`~powdercloud.model.Model`,
:class:`~powdercloud.simulation.Simulation` and :func:`~powdercloud.simulation.simulate`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from .integrators import DEFAULT_INTEGRATOR, INTEGRATORS
from .mobility import BACKENDS, DEFAULT_BACKEND, KERNELS

__all__ = ["Method"]


def _frozen(options: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(options or {}))


@dataclass(frozen=True)
class Method:
    """The numerical method of a run.

    Parameters
    ----------
    kernel : str
        Hydrodynamic pair kernel (:data:`powdercloud.mobility.KERNELS`): ``"paper"`` (Eq. 3),
        ``"rpy"``, ``"none"`` (no drag coupling), ``"rpy-wall"`` or ``"rpy-wall-lub"`` (the wall kernels).
    backend : str
        Mobility back end (:data:`powdercloud.mobility.BACKENDS`); ``"auto"`` takes the direct sum
        below the FMM crossover.
    backend_options : mapping
        Keyword options of the back end, e.g. ``{"precision": "double"}``.
    integrator : str
        Time integrator (:data:`powdercloud.integrators.INTEGRATORS`).
    integrator_options : mapping
        Keyword options of the integrator (dimensionless), e.g. ``{"delta": 0.02}`` for RKC.
    dt_s : float or None
        Time step [s] as the integrator reads it: Euler's fixed step, or the upper bound of RKC's
        adaptive step; None takes the integrator's default for the plane (none for RKC).

    Raises
    ------
    ValueError
        For an unknown kernel, back end or integrator, or a step that is not positive.
    """

    kernel: str = "paper"
    backend: str = DEFAULT_BACKEND
    backend_options: Mapping[str, Any] = field(default_factory=dict)
    integrator: str = DEFAULT_INTEGRATOR
    integrator_options: Mapping[str, Any] = field(default_factory=dict)
    dt_s: float | None = None

    def __post_init__(self) -> None:
        for what, name, known in (
            ("kernel", self.kernel, KERNELS),
            ("back end", self.backend, BACKENDS),
            ("integrator", self.integrator, INTEGRATORS),
        ):
            if name not in known:
                raise ValueError(f"unknown {what} {name!r}; choose one of {', '.join(known)}")
        if self.dt_s is not None and not (isinstance(self.dt_s, (int, float)) and self.dt_s > 0):
            raise ValueError(f"dt_s = {self.dt_s!r}: the time step must be a positive number of seconds, or None")
        object.__setattr__(self, "backend_options", _frozen(self.backend_options))
        object.__setattr__(self, "integrator_options", _frozen(self.integrator_options))

    def dt(self, time_unit: float) -> float | None:
        """The step in units of ``time_unit`` (μ a_p / k_n [s], :attr:`~powdercloud.params.PhysicalParams.time_unit`), or None."""
        return None if self.dt_s is None else self.dt_s / time_unit
