"""The readings: how the analysis reads each point the paper leaves open, as named options.

Every measurement that depends on a point the paper does not settle takes a :class:`Readings`.  Its
defaults are argued from the paper's text, never from how well a number then matches the paper's
(docs/model.md, "Readings", quotes the words and gives each argument); :data:`ALTERNATIVES` names
the other readings.  The campaign's report measures a claim under **every combination** of the
options it depends on (:func:`combinations`), not one change at a time.

==================  ==================  ===========================================================
option              default             other readings (the paper's words they read)
==================  ==================  ===========================================================
``aggregation``     ``"parts"``         ``"flow"``: n′_max "calculated at each aggregation part"
                                        (§4.1), with the parts the connected components of Eq. 6's
                                        graph, or the whole flow taken as one part
``min_head``        13                  1 (no minimum): a head is "a large dense particle cluster at
                                        the moving front" (§1); Eq. 6 itself sets no size
``front_test``      ``"on"``            ``"off"``: a head is "at the moving front" (§1): a candidate
                                        hidden behind other material over more than half its width
                                        is not one; or every candidate is at the front
``merge_distance``  8.0                 0.0: groups of head particles of one part closer than the
                                        reach of n′ (2 × 4 a_p) are one head; or no joining
``self_count``      ``"included"``      ``"excluded"``: Eq. 6's sums run over all N particles, i
                                        itself among them (r_ii = 0 < 4 a_p); or over j ≠ i
``chain``           ``"outermost"``     ``"nearest"``: "the neighbor particle is selected within 3 a_p
                                        and φ = 0°–180°" (Fig. 10): the candidate of smallest angle
                                        from the downslope direction, or the nearest one
``speed_window``    ``"frame"``         ``"sample"``: "according to the displacement of the forefront"
                                        (§3.1), over one frame interval (t_end/100) or over the
                                        analysis's sample interval (t_end/20)
``front``           ``"paper"``         ``"flow"``: the forefront of the first layer in the cross-
                                        section (§3.3: "the forefront particle on the slope (i.e.
                                        first layer)"), or of the whole flow there too
``sizes``           ``"centres"``       ``"edges"``: w_h and l_h between the target particles' centres,
                                        or to their outer edges (Fig. 8c)
==================  ==================  ===========================================================

The options fall into what they change: :data:`HEAD_OPTIONS` the heads found (Eq. 6 and the
head tests), ``sizes`` only the sizes of the heads found, ``chain`` the frontal angle,
:data:`SPEED_OPTIONS` the front speed.  A measurement is computed once per distinct value of the
options it depends on (:meth:`Readings.only`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

from .heads import MERGE_DISTANCE, MIN_HEAD_SIZE

__all__ = ["Readings", "ALTERNATIVES", "DEFAULT", "HEAD_OPTIONS", "SPEED_OPTIONS", "OPTIONS", "combinations", "speed_half_window"]


@dataclass(frozen=True)
class Readings:
    """How the analysis reads the points the paper leaves open (module table; docs/model.md).

    Parameters
    ----------
    aggregation : {"parts", "flow"}
        Where the head criterion's n′_max is taken: per connected component of Eq. 6's neighbour
        graph, or over the whole flow.
    min_head : int
        Smallest head [particles], >= 1 (1: no minimum).
    front_test : {"on", "off"}
        Whether a head candidate must be at the moving front (unhidden over half its lateral bins).
    merge_distance : float
        Groups of head particles of one aggregation part closer than this are one head [a_p], >= 0
        (0: no joining).
    self_count : {"included", "excluded"}
        Whether n_i and n′_i of Eq. 6 count particle i itself.
    chain : {"outermost", "nearest"}
        The next particle of the frontal-angle chain: the candidate of smallest angle from the
        downslope direction, or the nearest candidate.
    speed_window : {"frame", "sample"}
        The front speed's centred difference spans two frames (``"frame"``) or about one sample
        interval of the analysis (``"sample"``).
    front : {"paper", "flow"}
        The forefront whose displacement gives the front speed in the cross-section: the first
        layer's (the paper's words) or the whole flow's.  In the plane of the slope both are the flow's.
    sizes : {"centres", "edges"}
        Head sizes between the target particles' centres or to their outer edges.

    Raises
    ------
    ValueError
        For a value not among those above.
    """

    aggregation: Literal["parts", "flow"] = "parts"
    min_head: int = MIN_HEAD_SIZE
    front_test: Literal["on", "off"] = "on"
    merge_distance: float = MERGE_DISTANCE
    self_count: Literal["included", "excluded"] = "included"
    chain: Literal["outermost", "nearest"] = "outermost"
    speed_window: Literal["frame", "sample"] = "frame"
    front: Literal["paper", "flow"] = "paper"
    sizes: Literal["centres", "edges"] = "centres"

    def __post_init__(self) -> None:
        for name, allowed in _CHOICES.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"reading {name} = {getattr(self, name)!r}: choose one of {', '.join(allowed)}")
        if isinstance(self.min_head, bool) or not isinstance(self.min_head, int) or self.min_head < 1:
            raise ValueError(f"reading min_head = {self.min_head!r}: give a whole number of particles >= 1 (1: no minimum)")
        d = self.merge_distance
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not d >= 0 or d == float("inf"):
            raise ValueError(f"reading merge_distance = {d!r}: give a distance >= 0 [a_p] (0: no joining)")
        object.__setattr__(self, "merge_distance", float(d))

    def changed(self) -> dict[str, Any]:
        """The options that differ from the defaults."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) != getattr(DEFAULT, f.name)}

    @property
    def label(self) -> str:
        """``default``, or the changed options: ``min_head=1, chain=nearest``."""
        changed = self.changed()
        return ", ".join(f"{k}={v}" for k, v in changed.items()) or "default"

    def only(self, options: Sequence[str]) -> Readings:
        """These readings with every option not in ``options`` at its default: the key under which a
        measurement that depends on ``options`` alone is computed once."""
        return replace(DEFAULT, **{name: getattr(self, name) for name in options})

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Readings:
        """Readings from names and values (a ``[readings]`` table, ``--reading NAME=VALUE``).

        Raises
        ------
        ValueError
            For an unknown name (listing the known ones) or value.
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown reading {', '.join(unknown)}; the readings are {', '.join(sorted(known))}")
        return cls(**dict(values))


_CHOICES = {
    "aggregation": ("parts", "flow"),
    "front_test": ("on", "off"),
    "self_count": ("included", "excluded"),
    "chain": ("outermost", "nearest"),
    "speed_window": ("frame", "sample"),
    "front": ("paper", "flow"),
    "sizes": ("centres", "edges"),
}

DEFAULT = Readings()
"""The default readings."""

ALTERNATIVES: dict[str, tuple[Any, ...]] = {
    "aggregation": ("flow",),
    "min_head": (1,),
    "front_test": ("off",),
    "merge_distance": (0.0,),
    "self_count": ("excluded",),
    "chain": ("nearest",),
    "speed_window": ("sample",),
    "front": ("flow",),
    "sizes": ("edges",),
}
"""The other readings the report measures, per option."""

OPTIONS = tuple(f.name for f in fields(Readings))
"""Every option, in the order of :class:`Readings`."""
HEAD_OPTIONS = ("aggregation", "min_head", "front_test", "merge_distance", "self_count")
"""The options that change which heads are found (the sizes of the heads found change with ``sizes`` alone)."""
SPEED_OPTIONS = ("speed_window", "front")
"""The options of the front speed."""


def combinations(options: Sequence[str], base: Readings = DEFAULT) -> Iterator[Readings]:
    """Every combination of the values of ``options`` (the default and :data:`ALTERNATIVES` of each),
    the other options as in ``base``; ``base`` itself first.

    Raises
    ------
    ValueError
        For an option that is not a reading.
    """
    unknown = [name for name in options if name not in ALTERNATIVES]
    if unknown:
        raise ValueError(f"unknown reading {', '.join(unknown)}; the readings are {', '.join(OPTIONS)}")
    names = list(dict.fromkeys(options))
    values = [list(dict.fromkeys((getattr(base, n), getattr(DEFAULT, n), *ALTERNATIVES[n]))) for n in names]
    for combo in itertools.product(*values):
        yield replace(base, **dict(zip(names, combo)))


def speed_half_window(n_frames: int, readings: Readings = DEFAULT, samples: int = 20) -> int:
    """Half-width of the front speed's centred difference in frames: one frame either side for
    ``"frame"`` (at least 1 % of the frames), half a sample interval (rounded up) for ``"sample"``."""
    if readings.speed_window == "frame":
        return max(1, int(round(0.01 * n_frames)))
    return max(1, -(-(n_frames - 1) // (2 * samples)))
