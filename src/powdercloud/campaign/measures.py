"""Measurements the paper's analysis does not make, taken once per run when its summary is written.

:func:`measure_extras` works on a few frames of a run (t = 0, the 20 sample times, the last frame):
both readings of the head sizes (between centres, to the outer edges), both starts of the
frontal-angle chain (the flow's forefront, the first layer's forefront) and the chains' lengths,
the local order ψ6 of the heads, and the shape's radius of gyration (the no-drag control).  The
rules are in docs/model.md (Analysis §5).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..analysis import angle as angle_mod
from ..analysis import front, heads, order

__all__ = ["measure_extras"]


def _gyration(p: np.ndarray) -> tuple[float, float]:
    d = p - p.mean(axis=0)
    ev = np.linalg.eigvalsh(d.T @ d / len(d))
    return float(np.sqrt(ev.sum())), float(np.sqrt(ev[-1] / max(ev[0], 1e-300)))


def measure_extras(
    positions: Mapping[int, np.ndarray], times_s: Mapping[int, float], samples: Sequence[int], radii: np.ndarray, plane: str
) -> dict[str, Any]:
    """The extra measurements of one run.

    Parameters
    ----------
    positions : mapping
        Frame index to positions [a_p], for frame 0, every sample frame and the last frame.
    times_s : mapping
        Frame index to time [s].
    samples : sequence of int
        The sample frames (k t_end / 20, k = 1..20).
    radii : ndarray
        [a_p]
    plane : {"xy", "xz"}

    Returns
    -------
    dict
        ``times`` [s] of the samples; ``gyration`` (start, end, aspect_start, aspect_end [a_p]); in the
        plane of the slope per sample ``w_h``, ``l_h`` (between centres), ``w_h_edges``, ``l_h_edges``
        of the largest head and ``psi6_head``, and ``final_w_h_edges``; in the cross-section, at t = 0
        and every sample (``angle_times``), ``phi_first_layer``, ``chain_first_layer``,
        ``chain_forefront``, and ``psi6_head`` per sample.
    """
    r = np.asarray(radii, dtype=np.float64)
    samples = [int(k) for k in samples]
    last = max(positions)
    out: dict[str, Any] = {"times": [float(times_s[k]) for k in samples]}
    g0, g1 = _gyration(positions[0]), _gyration(positions[last])
    out["gyration"] = {"start": g0[0], "end": g1[0], "aspect_start": g0[1], "aspect_end": g1[1]}
    if plane == "xy":
        w_edge: list[float] = []
        l_edge: list[float] = []
        w_c: list[float] = []
        l_c: list[float] = []
        psi: list[float] = []
        for k in samples:
            p = positions[k]
            det = heads.find_heads(p)
            shapes = heads.measure_heads(p, det)
            main = max(shapes, key=lambda h: h.n_particles) if shapes else None
            if main is None:
                for series in (w_edge, l_edge, w_c, l_c):
                    series.append(math.nan)
            else:
                t = main.targets
                w_c.append(main.w_h)
                l_c.append(main.l_h)
                w_edge.append(main.w_h + r[t.left] + r[t.right])
                l_edge.append(main.l_h + r[t.outer] + r[t.inner])
            psi.append(order.mean_psi6(p, det.in_head) if det.n_heads else math.nan)
        out.update(w_h=w_c, l_h=l_c, w_h_edges=w_edge, l_h_edges=l_edge, psi6_head=psi)
        final = positions[last]
        shapes = heads.measure_heads(final, heads.find_heads(final))
        out["final_w_h_edges"] = [h.w_h + r[h.targets.left] + r[h.targets.right] for h in shapes]
    else:
        phi_first, len_first, len_front, psi = [], [], [], []
        for k in [0, *samples]:
            p = positions[k]
            chain = angle_mod.surface_chain(p, front.forefront_index(p, r, plane))
            phi_first.append(angle_mod.fit_frontal_angle(p[chain])[0])
            len_first.append(len(chain))
            len_front.append(len(angle_mod.frontal_angle(p).chain))
            psi.append(order.mean_psi6(p, angle_mod.head_region(p, r)))
        out.update(
            phi_first_layer=phi_first,
            chain_first_layer=len_first,
            chain_forefront=len_front,
            psi6_head=psi[1:],
            angle_times=[float(times_s[0]), *out["times"]],
        )
    return out
