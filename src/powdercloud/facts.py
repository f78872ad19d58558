"""The paper's facts, each once: what Niiya, Awazu & Nishimori (2020, Geosciences 10(2), 69) set up
and what it reports.

The bottom of the house: this module imports nothing of powdercloud, and everything that needs one
of the paper's numbers (the set-ups, the parameters' defaults, the run configuration, the analysis,
the campaign and its report) takes it from here.  Sections and figures are the paper's: §2.3 the
simulation set-up, §3.1–3.3 the circle, rectangle and triangle, §4.2 the head sizes, §4.3 the
frontal angle, §4.4 the dimensionless form.

=============================  ==================================================================
:data:`N`                      particles per run (§2.3)
:data:`RADII_MM`               the three particle radii a_p [mm] (§2.3)
:data:`SETUPS`                 the three set-ups, in the order of Fig. 3 (a–c)
:data:`REPLICAS`               simulations per set-up and radius (§2.3)
:data:`SAMPLES`                sample times per run of the head sizes and the angle (§4.2)
:data:`THETA_DEG` …            the slope and the materials (§2.3)
:data:`RECTANGLE_LENGTH`       the rectangle's length along the slope [a_p] (§2.3)
:data:`FIGURE_A_P_MM`          the radius of the paper's snapshot figures (Figs. 4–7, 9b)
:data:`SIZES`                  R, W, D and t_end per radius (§2.3, §3): :class:`PaperSizes`
:data:`REPORTED`               the numbers the paper reports, where and in which words: :class:`Reported`
=============================  ==================================================================
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "N",
    "RADII_MM",
    "SETUPS",
    "REPLICAS",
    "SAMPLES",
    "THETA_DEG",
    "POLYDISPERSITY",
    "RHO_P",
    "RHO_F",
    "MU",
    "K_N",
    "RECTANGLE_LENGTH",
    "FIGURE_A_P_MM",
    "PaperSizes",
    "SIZES",
    "paper_sizes",
    "setup_order",
    "Reported",
    "REPORTED",
]

# ----------------------------------------------------------------------------- the set-up (§2.3)

N = 2000
"""Particles per run: "the number of particles is set as N = 2000" (§2.3)."""
RADII_MM: tuple[float, ...] = (1.0, 2.5, 5.0)
"""The three mean particle radii a_p [mm], the one control parameter (§2.3)."""
SETUPS: tuple[str, ...] = ("circle", "rectangle", "triangle")
"""The three initial set-ups, in the order of Fig. 3 (a) circle, (b) rectangle, (c) triangle."""
REPLICAS = 20
"""Simulations per set-up and radius: "we performed 20 simulations at each initial condition and each
particle radius" (§2.3)."""
SAMPLES = 20
"""Sample times per run of the head sizes (and of the frontal angle): Δt = 1, 0.5, 0.25 ms for
t_end = 20, 10, 5 ms, "the number of data is fixed as 20" (§4.2, Figs. 9a, 10c)."""

THETA_DEG = 45.0
"""Incline angle of the slope [degrees] (§2.3, Fig. 3)."""
POLYDISPERSITY = 0.05
"""Half-width of the uniform radius distribution as a fraction of a_p: "a polydispersity of ±5 %" (§2.3)."""
RHO_P = 20.0
"""True density of the particles [kg m^-3] (§2.3)."""
RHO_F = 1.2
"""Density of the ambient fluid, air [kg m^-3] (§2.3)."""
MU = 1.82e-5
"""Dynamic viscosity of the fluid [Pa s] (§2.3)."""
K_N = 10.0
"""Linear spring constant of the contact repulsion [N m^-1] (§2.3)."""

RECTANGLE_LENGTH = 20.0
"""The rectangle's length along the slope [a_p]: "fixed as 10 particles" (§2.3, Fig. 3b)."""
FIGURE_A_P_MM = 5.0
"""The radius of the paper's snapshot figures (Figs. 4, 5b, 6a–c, 7a–c: "with a_p = 5 mm") and of the
Gaussian fitted in Fig. 9b [mm]."""


@dataclass(frozen=True)
class PaperSizes:
    """The set-up sizes of §2.3 and the run length of §3 for one particle radius (SI, for :data:`N` particles).

    Attributes
    ----------
    a_p : float
        Mean particle radius [m].
    circle_radius : float
        Circle radius R [m].
    rectangle_width : float
        Rectangle width W [m].
    triangle_depth : float
        Triangle depth D [m].
    t_end : float
        Simulated time of the paper's runs [s].
    """

    a_p: float
    circle_radius: float
    rectangle_width: float
    triangle_depth: float
    t_end: float


SIZES: Mapping[float, PaperSizes] = {
    1.0: PaperSizes(1e-3, 0.065, 0.35, 0.115, 20e-3),
    2.5: PaperSizes(2.5e-3, 0.17, 0.85, 0.3, 10e-3),
    5.0: PaperSizes(5e-3, 0.34, 1.7, 0.6, 5e-3),
}
"""Per radius a_p [mm]: R = 0.065, 0.17, 0.34 m, W = 0.35, 0.85, 1.7 m, D = 0.115, 0.3, 0.6 m (§2.3)
and t_end = 20, 10, 5 ms (§3.1–3.3)."""


def paper_sizes(a_p_mm: float) -> PaperSizes:
    """The paper's set-up sizes and run length for ``a_p_mm`` [mm], one of :data:`RADII_MM`.

    Raises
    ------
    ValueError
        If the radius is not one of the paper's three.
    """
    try:
        return SIZES[float(a_p_mm)]
    except KeyError:
        raise ValueError(
            f"the paper gives set-up sizes only for a_p in {RADII_MM} mm, got {a_p_mm!r}; give the size (R, W or D) explicitly for other radii"
        ) from None


def setup_order(name: str) -> int:
    """Where set-up ``name`` comes in the paper's order (:data:`SETUPS`); any other set-up after the three."""
    return SETUPS.index(name) if name in SETUPS else len(SETUPS)


# ----------------------------------------------------------------------------- what the paper reports

Value = float | tuple[float, float]
"""A reported number, or a pair: (low, high) for a range, (mean, std) over the paper's replicas."""


@dataclass(frozen=True)
class Reported:
    """A number the paper reports, where, and in which words.

    Attributes
    ----------
    value : float, pair of float, or mapping
        The number; (low, high) for a ``"range"``; (mean, std) over :data:`REPLICAS` runs for a
        ``"mean ± std"``; where the paper gives one per radius, a mapping from a_p [mm] to it.
    form : {"about", "range", "mean ± std", "above", "toward"}
        How the paper states it: ≈ value, from low to high, mean ± standard deviation, more than
        value, approaching value as time goes on.
    where : str
        Section and figure, e.g. ``"§3.1, Fig. 5a"``.
    words : str
        The paper's words.
    """

    value: Value | Mapping[float, Value]
    form: Literal["about", "range", "mean ± std", "above", "toward"]
    where: str
    words: str

    def at(self, a_p_mm: float) -> Value | None:
        """The value for particle radius ``a_p_mm`` [mm]: the one value, or that radius's (None where
        the paper gives none for it)."""
        if isinstance(self.value, Mapping):
            return self.value.get(float(a_p_mm))
        return self.value

    def number(self, a_p_mm: float | None = None) -> float:
        """The value as one number (that of ``a_p_mm`` [mm] where the paper gives one per radius).

        Raises
        ------
        ValueError
            If it is a pair or the paper gives none for that radius.
        """
        v = self.at(a_p_mm) if a_p_mm is not None else self.value
        if isinstance(v, (int, float)):
            return float(v)
        raise ValueError(f"the paper's {self.words!r} is not one number here ({v!r})")

    def pair(self, a_p_mm: float | None = None) -> tuple[float, float]:
        """The value as a pair: (low, high) of a range, (mean, std) of a mean ± std.

        Raises
        ------
        ValueError
            If it is one number or the paper gives none for that radius.
        """
        v = self.at(a_p_mm) if a_p_mm is not None else self.value
        if isinstance(v, tuple) and len(v) == 2:
            return float(v[0]), float(v[1])
        raise ValueError(f"the paper's {self.words!r} is not a pair here ({v!r})")


REPORTED: Mapping[str, Reported] = {
    "gamma": Reported(
        {1.0: 1.8e-5, 2.5: 1.2e-4, 5.0: 4.6e-4}, "about", "§4.4, Eq. 11", "γ = 1.8 × 10^-5, 1.2 × 10^-4, and 4.6 × 10^-4 (a_p = 1, 2.5, and 5 mm)"
    ),
    "circle_v_f_over_v_s": Reported((30.0, 70.0), "range", "§3.1, Fig. 5a", "ṽ_f ranges from 30 to 70 independent of a_p"),
    "rectangle_v_f_over_v_s": Reported((20.0, 28.0), "range", "§3.2, Fig. 6d", "ṽ_f ranges from 20 to 28 independent of a_p"),
    "triangle_thickness_ratio": Reported(
        2.0, "above", "§3.3, Fig. 7b", "the thickness in the z direction of the front part is more than twice that of the rear part"
    ),
    "circle_w_h_over_l_h": Reported(
        4.0,
        "about",
        "§4.2, Fig. 9a",
        "during the head shrinkage, the ratio between width and layer thickness is maintained (w̃_h / l̃_h = 4) except in the early stage",
    ),
    "rectangle_head_count": Reported(
        {1.0: (17.20, 1.69), 2.5: (13.95, 1.94), 5.0: (14.85, 1.35)},
        "mean ± std",
        "§4.2, the heads of Fig. 6c",
        "for the number of heads, the mean and standard deviation of 20 simulations at a_p = 1, 2.5, and "
        "5 mm are 17.20 ± 1.69, 13.95 ± 1.94, and 14.85 ± 1.35",
    ),
    "triangle_phi_f_start_deg": Reported(90.0, "about", "§4.3, Fig. 10c", "in the initial condition, φ_f is estimated as approximately 90°"),
    "triangle_phi_f_end_deg": Reported(60.0, "toward", "§4.3, Fig. 10c", "φ_f approaches 60° from the larger angle as time progresses"),
}
"""The numbers the paper reports, by name; radii as a_p [mm] (float) wherever a value is per radius."""
