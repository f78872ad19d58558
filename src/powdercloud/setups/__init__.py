"""Initial conditions: the paper's three set-ups (§2.3, Fig. 3), other sizes, and states read from files.

=======================  ==================================================================
:func:`circle`           disk in the plane of the slope (Fig. 3a)
:func:`rectangle`        band across the slope in its plane (Fig. 3b)
:func:`triangle`         right triangle in the vertical cross-section, on the slope (Fig. 3c)
:func:`cap`              3D clouds above the slope (:mod:`.clouds`): a hemispherical cap,
:func:`box`              a lock-release box,
:func:`prism`            the triangle extruded across the slope
:func:`sphere`           a ball in unbounded fluid, no slope: the falling cloud (:mod:`.falling`)
:func:`from_file`        columns ``x y [z] radius`` from a text file
:func:`make_setup`       a named set-up with keyword options
=======================  ==================================================================

Every function returns a :class:`powdercloud.state.Configuration` in units of a_p.  For a shape of
your own, pack it with the same helpers (:mod:`.packing` has an example) and give the Configuration
to :func:`powdercloud.runs.start`:

==============================  ==================================================================
:func:`random_radii`            radii uniform in a_p (1 ± p)
:func:`random_packing`          random sequential addition, without overlap, inside any shape
:func:`area_fraction`           the fraction of an area the particles' cross-sections cover
:func:`check_configuration`     the checks every initial state passes (no overlaps, clear of the slope)
:func:`configuration_text`      a Configuration as the text :func:`from_file` reads back, exactly
==============================  ==================================================================
"""

from __future__ import annotations

from collections.abc import Callable

from ..state import Configuration
from .clouds import box, cap, prism
from .falling import sphere
from .files import check_configuration, configuration_text, from_file
from .packing import area_fraction, random_packing, random_radii
from .shapes import circle, rectangle, triangle

__all__ = [
    "SETUPS",
    "circle",
    "rectangle",
    "triangle",
    "cap",
    "box",
    "prism",
    "sphere",
    "PLANE_OF",
    "SIZE_ARGUMENT",
    "make_setup",
    "from_file",
    "configuration_text",
    "check_configuration",
    "random_packing",
    "random_radii",
    "area_fraction",
]

SETUPS: dict[str, Callable[..., Configuration]] = {
    "circle": circle,
    "rectangle": rectangle,
    "triangle": triangle,
    "cap": cap,
    "box": box,
    "prism": prism,
    "sphere": sphere,
}
"""The named set-ups and their factories (the paper's three, the 3D clouds of :mod:`.clouds`, the
falling cloud of :mod:`.falling`)."""
PLANE_OF = {"circle": "xy", "rectangle": "xy", "triangle": "xz", "cap": "xyz", "box": "xyz", "prism": "xyz", "sphere": "free"}
"""The simulated plane of each named set-up."""
SIZE_ARGUMENT = {"circle": "radius", "rectangle": "width", "triangle": "depth", "cap": "radius", "box": "width", "prism": "depth", "sphere": "radius"}
"""The keyword of each set-up's size (R, W or D)."""


def make_setup(name: str, **kwargs) -> Configuration:
    """Build a named set-up (``"circle"``, ``"rectangle"`` or ``"triangle"``) with keyword options."""
    try:
        factory = SETUPS[name]
    except KeyError:
        raise ValueError(f"unknown set-up {name!r}; choose one of {', '.join(SETUPS)}") from None
    return factory(**kwargs)
