"""Physical parameters of the model (SI) and their dimensionless form.

The paper (Niiya, Awazu & Nishimori 2020, §2 and §4.4) states every input in SI units.  The engine
works in the units of §4.4 (Eqs. 7-11): lengths in the mean radius ``a_p``, speeds in
``beta = k_n / mu``, times in ``mu a_p / k_n`` and forces in ``k_n a_p``.  In these units the model
has a single parameter, ``gamma = g (rho_p - rho_f) a_p**2 / k_n`` (Eq. 11).  The paper's values and
set-up sizes are in :mod:`powdercloud.facts`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from . import facts

__all__ = ["PhysicalParams"]


@dataclass(frozen=True)
class PhysicalParams:
    """Material and flow parameters in SI units (the paper's §2.3 values by default, :mod:`powdercloud.facts`).

    Parameters
    ----------
    a_p : float
        Mean particle radius [m].
    rho_p : float
        True density of the particles [kg m^-3].
    rho_f : float
        Density of the ambient fluid [kg m^-3].
    mu : float
        Dynamic viscosity of the fluid [Pa s].
    k_n : float
        Linear spring constant of the contact repulsion [N m^-1].
    g : float
        Gravitational acceleration [m s^-2].
    theta_deg : float
        Incline angle of the slope [degrees], strictly between 0 and 90.
    polydispersity : float
        Half-width of the uniform radius distribution as a fraction of ``a_p``; radii are drawn from
        ``a_p (1 ± polydispersity)``. Must lie in [0, 1).
    slope_friction : float
        Coulomb friction coefficient of the slope contact, >= 0 (:mod:`powdercloud.friction`); 0, the
        default, is the paper's frictionless slope.
    """

    a_p: float = 5e-3
    rho_p: float = facts.RHO_P
    rho_f: float = facts.RHO_F
    mu: float = facts.MU
    k_n: float = facts.K_N
    g: float = 9.81
    theta_deg: float = facts.THETA_DEG
    polydispersity: float = facts.POLYDISPERSITY
    slope_friction: float = 0.0

    def __post_init__(self) -> None:
        positive = {"a_p": "m", "mu": "Pa s", "k_n": "N/m", "g": "m/s^2", "rho_p": "kg/m^3"}
        for name, unit in positive.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number [{unit}], got {value!r}")
        if not (math.isfinite(self.rho_f) and self.rho_f >= 0):
            raise ValueError(f"rho_f must be a non-negative density [kg/m^3], got {self.rho_f!r}")
        if not self.rho_p > self.rho_f:
            raise ValueError(
                f"rho_p ({self.rho_p} kg/m^3) must exceed rho_f ({self.rho_f} kg/m^3): buoyant particles do not flow down the slope in this model"
            )
        if not (0.0 < self.theta_deg < 90.0):
            raise ValueError(f"theta_deg must lie strictly between 0 and 90 degrees, got {self.theta_deg!r}")
        if not (0.0 <= self.polydispersity < 1.0):
            raise ValueError(f"polydispersity must lie in [0, 1), got {self.polydispersity!r}")
        if not (math.isfinite(self.slope_friction) and self.slope_friction >= 0.0):
            raise ValueError(f"slope_friction must be a friction coefficient >= 0 (0: the paper's frictionless slope), got {self.slope_friction!r}")
        for name in ("gamma", "v_s", "time_unit", "velocity_unit", "force_unit"):
            try:
                value = getattr(self, name)
            except (OverflowError, ZeroDivisionError):
                value = math.inf
            if not (math.isfinite(value) and value > 0):
                raise ValueError(
                    f"these physics give {name} = {value!r} (a_p = {self.a_p!r} m, mu = {self.mu!r} Pa s, k_n = {self.k_n!r} N/m): "
                    "out of the range floating point holds; give physical values"
                )

    @property
    def theta(self) -> float:
        """Incline angle [rad]."""
        return math.radians(self.theta_deg)

    @property
    def gamma(self) -> float:
        """The model's single dimensionless parameter, Eq. (11): g (rho_p - rho_f) a_p^2 / k_n."""
        return self.g * (self.rho_p - self.rho_f) * self.a_p**2 / self.k_n

    @property
    def v_s(self) -> float:
        """Stokes speed of one isolated particle of radius a_p along the slope, Eq. (5) [m s^-1]."""
        return 2.0 / 9.0 * self.g * (self.rho_p - self.rho_f) * math.sin(self.theta) * self.a_p**2 / self.mu

    @property
    def u_s(self) -> float:
        """Stokes settling speed of one particle of radius a_p under its full buoyant weight,
        (2/9) g (rho_p - rho_f) a_p^2 / mu = v_s / sin(theta) [m s^-1]: the speed unit of a cloud in
        unbounded fluid (plane "free")."""
        return 2.0 / 9.0 * self.g * (self.rho_p - self.rho_f) * self.a_p**2 / self.mu

    @property
    def length_unit(self) -> float:
        """Unit of length of the dimensionless form, a_p [m]."""
        return self.a_p

    @property
    def velocity_unit(self) -> float:
        """Unit of speed of the dimensionless form, beta = k_n / mu [m s^-1]."""
        return self.k_n / self.mu

    @property
    def time_unit(self) -> float:
        """Unit of time of the dimensionless form, mu a_p / k_n [s]."""
        return self.mu * self.a_p / self.k_n

    @property
    def force_unit(self) -> float:
        """Unit of force of the dimensionless form, k_n a_p [N]."""
        return self.k_n * self.a_p

    @property
    def v_s_dimensionless(self) -> float:
        """Eq. (5) in units of beta: (2/9) gamma sin(theta)."""
        return 2.0 / 9.0 * self.gamma * math.sin(self.theta)

    def to_dict(self) -> dict[str, float]:
        """SI inputs plus the derived dimensionless quantities, for manifests."""
        out: dict[str, float] = asdict(self)
        out.update(gamma=self.gamma, v_s=self.v_s, time_unit=self.time_unit, velocity_unit=self.velocity_unit, force_unit=self.force_unit)
        return out
