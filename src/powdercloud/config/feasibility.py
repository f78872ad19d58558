"""Whether a resolved run makes physical sense and can finish: checks of the derived quantities
that no single field's range can make.

Two kinds of verdict.  A run that **cannot** be computed (a derived quantity that overflows or is
not finite) is refused.  A run that is legal but almost certainly a mistake is refused too, with
``run.force`` (``--force``) to run it anyway:

- **contacts that cannot hold the particles apart**: a particle resting on the slope under its own
  buoyant weight compresses the slope spring by δ = (4π/3) γ cos θ a_p (Eqs. 1, 2 and 11); from
  δ ≥ :data:`OVERLAP_REFUSED` a_p the linear spring no longer keeps the spheres apart and the
  model has no meaning; from :data:`OVERLAP_WARNED` a_p it is warned of (the paper's runs have
  δ ≈ 10⁻³ a_p);
- **a step count no machine reaches**: explicit Euler takes exactly its steps; the adaptive RKC
  takes about :data:`RKC_STEPS_PER_TRAVEL` steps per time a_p / v_s (measured on the paper's runs:
  7071 steps for t_end v_s / a_p = 39.8 at 5 mm, 5425 for 31.8 at 1 mm); from
  :data:`STEPS_REFUSED` steps a run is refused, from :data:`STEPS_WARNED` warned of.
"""

from __future__ import annotations

import math
from typing import Any

from .errors import ConfigError

__all__ = [
    "resting_overlap",
    "estimated_steps",
    "check_feasible",
    "OVERLAP_WARNED",
    "OVERLAP_REFUSED",
    "STEPS_WARNED",
    "STEPS_REFUSED",
    "RKC_STEPS_PER_TRAVEL",
]

OVERLAP_WARNED = 0.1
"""Resting overlap [a_p] from which a run is warned of."""
OVERLAP_REFUSED = 1.0
"""Resting overlap [a_p] from which a run is refused without ``force``."""
STEPS_WARNED = 1e7
"""Estimated steps from which a run is warned of (days of computing at N = 2000)."""
STEPS_REFUSED = 1e9
"""Estimated steps from which a run is refused without ``force``."""
RKC_STEPS_PER_TRAVEL = 175.0
"""RKC steps per time a_p / v_s, measured on the paper's runs (module docstring)."""


def resting_overlap(gamma: float, theta_deg: float) -> float:
    """Overlap [a_p] of a particle resting on the slope under its buoyant weight: (4π/3) γ cos θ."""
    return 4.0 * math.pi / 3.0 * gamma * math.cos(math.radians(theta_deg))


def estimated_steps(resolved: Any) -> float:
    """The steps a run (a :class:`~.resolve.ResolvedRun`) takes: exactly, for a fixed-step integrator; about
    :data:`RKC_STEPS_PER_TRAVEL` per a_p / v_s of simulated time for an adaptive one, at least one a
    frame, and at least t_end over the step's bound where one is given."""
    if resolved.steps_per_frame is not None:
        return float(resolved.n_frames) * resolved.steps_per_frame
    p = resolved.params
    bound = resolved.t_end / resolved.dt if resolved.dt else 0.0
    return max(float(resolved.n_frames), RKC_STEPS_PER_TRAVEL * resolved.t_end * p.time_unit * p.v_s / p.a_p, bound)


def check_feasible(resolved: Any) -> list[str]:
    """Check the derived quantities of a resolved run (a :class:`~.resolve.ResolvedRun`, which calls
    this, hence no annotation); return the warnings (one line each).

    Raises
    ------
    ConfigError
        For a derived quantity that is not finite, and, unless ``run.force``, for a resting overlap
        of :data:`OVERLAP_REFUSED` a_p or more or :data:`STEPS_REFUSED` estimated steps or more.
    """
    p = resolved.params
    derived = {"gamma": p.gamma, "v_s [m/s]": p.v_s, "time unit mu a_p / k_n [s]": p.time_unit}
    bad = [f"{name} = {value!r}" for name, value in derived.items() if not (math.isfinite(value) and value > 0)]
    if bad:
        raise ConfigError(f"the physics gives {', '.join(bad)}, which cannot be computed; check the [physics] values")
    force = resolved.config.run.force
    overlap = resting_overlap(p.gamma, p.theta_deg)
    steps = estimated_steps(resolved)
    warnings: list[str] = []
    if overlap >= OVERLAP_WARNED:
        text = (
            f"gamma = {p.gamma:.3g}: a particle at rest on the slope overlaps it by {overlap:.3g} a_p under its own "
            "weight (the paper's runs: about 0.001 a_p)"
        )
        if overlap >= OVERLAP_REFUSED and not force:
            raise ConfigError(
                f"{text}, so the linear springs cannot keep particles apart; raise k_n or lower rho_p, g or a_p, or pass --force to run anyway"
            )
        warnings.append(f"{text}: the linear springs hardly keep particles apart")
    if steps >= STEPS_WARNED:
        text = f"the run takes about {steps:.3g} steps ({resolved.config.run.integrator})"
        if steps >= STEPS_REFUSED and not force:
            raise ConfigError(f"{text}, which no machine finishes; shorten t_end_ms or check the physics, or pass --force")
        warnings.append(f"{text}: expect a long run")
    return warnings
