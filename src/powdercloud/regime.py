"""How far a speed of the model is from the model's own assumptions: Stokes drag and no inertia.

The model (Eqs. 3–4) is overdamped Stokes flow: the drag on a particle is Stokes' and its inertia is
neglected.  Both hold when, at the particle's speed v,

* the particle Reynolds number ``Re_p = 2 a ρ_f v / μ`` is small (Stokes drag: Re_p ≪ 1),
* the Stokes number ``St = τ_p v / a`` is small, with ``τ_p = 2 ρ_p a² / (9 μ)`` the particle's
  response time: the particle forgets its velocity within a small part of the time it takes to move
  its own radius (no inertia), and
* the Mach number ``Ma = v / c`` is small (incompressible fluid; c of air by default).

:func:`regime` gives the three for a speed in m/s; ``powdercloud info`` prints them beside every
speed, and the campaign's report beside its front speeds.  The dimensionless model (γ → 0) does not
depend on them: they say which real fluid and particles the speeds could describe.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import PhysicalParams

__all__ = ["SOUND_SPEED_AIR", "FRONT_SPEEDUP", "Regime", "regime", "response_time", "largest_stokesian_radius"]

SOUND_SPEED_AIR = 343.0
"""Speed of sound in dry air at 20 °C [m/s] (the paper's fluid is air)."""


def response_time(params: PhysicalParams) -> float:
    """τ_p = 2 ρ_p a_p² / (9 μ) [s]: the time in which a particle's velocity relaxes to its drag's."""
    return 2.0 * params.rho_p * params.a_p**2 / (9.0 * params.mu)


@dataclass(frozen=True)
class Regime:
    """The dimensionless numbers of one speed (module docstring).

    Attributes
    ----------
    speed : float
        [m/s]
    reynolds, stokes, mach : float
        Re_p, St and Ma at that speed.
    """

    speed: float
    reynolds: float
    stokes: float
    mach: float

    @property
    def stokesian(self) -> bool:
        """Whether Re_p and St are both below 0.1 (where the model's drag and overdamping hold)."""
        return self.reynolds < 0.1 and self.stokes < 0.1

    def text(self) -> str:
        """``Re_p 4.1e+02, St 1.2e+03, Ma 0.02``."""
        return f"Re_p {self.reynolds:.2g}, St {self.stokes:.2g}, Ma {self.mach:.2g}"


def regime(params: PhysicalParams, speed: float, sound_speed: float = SOUND_SPEED_AIR) -> Regime:
    """Re_p, St and Ma of particles of ``params`` moving at ``speed`` [m/s] (the magnitude is used)."""
    v = abs(float(speed))
    return Regime(v, 2.0 * params.a_p * params.rho_f * v / params.mu, response_time(params) * v / params.a_p, v / sound_speed)


FRONT_SPEEDUP = 60.0
"""The largest mean front speed of the paper's circle over v_s (about 60: docs/report.md)."""


def largest_stokesian_radius(
    rho_p: float, rho_f: float, mu: float, theta_deg: float = 45.0, speedup: float = FRONT_SPEEDUP, limit: float = 0.1, g: float = 9.81
) -> float:
    """The largest particle radius [m] for which Re_p and St stay below ``limit`` at ``speedup`` × v_s.

    At v = s v_s with v_s = (2/9) g Δρ sin θ a² / μ (Eq. 5), Re_p = (4 s/9) ρ_f g Δρ sin θ a³ / μ² and
    St = (4 s/81) ρ_p g Δρ sin θ a³ / μ², both as a³, so the radius is the smaller of the two roots.
    """
    k = g * (rho_p - rho_f) * math.sin(math.radians(theta_deg)) / mu**2
    coefficient = max(4 * speedup / 9 * rho_f * k, 4 * speedup / 81 * rho_p * k)
    return (limit / coefficient) ** (1 / 3)
