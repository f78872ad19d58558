"""The ``"auto"`` back end: the direct sum below a measured crossover N, the FMM above it.

The crossover is where the FMM (the PyPI wheel of fmm3dpy, one core, the default tolerance 1e-6)
becomes faster than the default direct sum (mixed precision, two cores): measured, 26.0 s against
10.4 s at N = 2 x 10^5, 32.6 s against 24.9 s at 3 x 10^5, 46.7 s against 67.4 s at 5 x 10^5, so
they cross near N = 4 x 10^5 (benchmarks/scaling.py; docs/performance.md).
With fmm3dpy built with OpenMP (tools/build_fmm3dpy_openmp.sh) or a looser tolerance it comes
earlier: ``crossover`` sets it per run.  Operators on subsets (the integrator's
spectral estimate over the touching particles) choose again by their own size.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .base import MobilityOperator
from .direct import DEFAULT_PRECISION, DirectMobility
from .fmm import DEFAULT_TOLERANCE, FmmMobility, checked_tolerance

__all__ = ["AutoMobility", "FMM_CROSSOVER_N"]

FMM_CROSSOVER_N = 400_000
"""Particles from which ``"auto"`` uses the FMM (monolayer, paper kernel, PyPI wheel, against the mixed
direct sum; docs/performance.md)."""


class AutoMobility(MobilityOperator):
    """Delegates to ``"numba"`` (``precision``) below ``crossover`` particles (default
    :data:`FMM_CROSSOVER_N`), to ``"fmm"`` (``tolerance``) from it on, or to ``"numba"`` when fmm3dpy
    is not installed.  The crossover depends on the machine and on the fmm3dpy build (an OpenMP build
    crosses over earlier, docs/performance.md): ``--backend-option crossover=N``."""

    name = "auto"

    def __init__(
        self,
        radii,
        dim: int,
        kernel="paper",
        precision: str = DEFAULT_PRECISION,
        tolerance: float = DEFAULT_TOLERANCE,
        crossover: int = FMM_CROSSOVER_N,
        **options: Any,
    ) -> None:
        super().__init__(radii, dim, kernel, **options)
        if isinstance(crossover, bool) or not isinstance(crossover, (int, np.integer)) or crossover < 1:
            raise ValueError(f"crossover must be a whole number of particles >= 1, got {crossover!r}")
        tolerance = checked_tolerance(tolerance)  # checked even where the FMM is not chosen: a run of more particles would
        self.options = {"precision": precision, "tolerance": tolerance, "crossover": int(crossover)}
        use_fmm = self.n >= crossover
        if use_fmm:
            try:
                import fmm3dpy  # noqa: F401
            except ImportError:
                use_fmm = False
        self.delegate: MobilityOperator
        if use_fmm:
            self.delegate = FmmMobility(self.radii, dim, self.kernel, plane=self.plane, tolerance=tolerance)
        else:
            self.delegate = DirectMobility(self.radii, dim, self.kernel, plane=self.plane, precision=precision)

    def subset(self, indices: ArrayLike) -> MobilityOperator:
        """A subset of a direct sum is its delegate's subset (fewer particles choose it again); one of
        the FMM chooses again by its own size."""
        if not isinstance(self.delegate, DirectMobility):
            return super().subset(indices)
        sub = self._sliced(np.asarray(indices))
        sub.delegate = self.delegate.subset(indices)
        return sub

    def _product(self, positions: NDArray[np.float64], forces: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.delegate._product(positions, forces)

    def describe(self) -> dict[str, Any]:
        return {**super().describe(), "chosen": self.delegate.name}
