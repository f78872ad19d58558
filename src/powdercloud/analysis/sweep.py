"""A sweep as a table: one row per group of replicas (one point of a sweep), the parameters in which
the groups differ, and the main observables as means over replicas with 95 % bootstrap intervals.

Each run contributes one number per observable (:func:`run_observables`), so an interval resamples
whole replicas (:func:`powdercloud.analysis.verdicts.bootstrap`), never heads or samples of one run.
The observables, dimensionless as in the paper (lengths in a_p, speeds over v_s, angles in degrees):

==================  ==========================================================================
``v_f_peak``        the largest front speed v_f/v_s of the run
``v_f_end``         v_f/v_s at the last frame where it is defined
``front_travel``    the forefront's travel down the slope from t = 0 to the end [a_p]
``heads_end``       the number of heads at the last frame (plane of the slope)
``w_h_end``         the mean head width at the last frame [a_p] (plane of the slope)
``aspect_late``     w_h/l_h of the largest head, mean over the last three quarters of the samples
``phi_f_late``      the frontal angle φ_f [deg], mean over the last half of the samples (section)
``thickness_end``   the head-to-tail thickness ratio at the last sample (section)
``fall_speed``      the falling cloud's initial speed over U_s (over its first 5 R0 of fall; free)
``leaked_end``      the share of its particles leaked by the end (free)
``torus_fall``      its fall at the torus [R0] (free; NaN if none formed)
``breakup_fall``    its fall at the breakup [R0] (free; NaN if none)
==================  ==========================================================================

A set-up has only the observables of its plane; a row leaves the others NaN.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .falling import initial_speed
from .results import GroupAnalysis, RunAnalysis
from .series import SectionMeasures, SlopeMeasures
from .verdicts import bootstrap

__all__ = ["OBSERVABLES", "run_observables", "swept", "sweep_rows", "as_table", "write_csv", "format_table"]

OBSERVABLES: dict[str, str] = {
    "v_f_peak": "peak v_f/v_s",
    "v_f_end": "final v_f/v_s",
    "front_travel": "front travel [a_p]",
    "heads_end": "heads at the end",
    "w_h_end": "final w_h [a_p]",
    "aspect_late": "late w_h/l_h",
    "phi_f_late": "late φ_f [deg]",
    "thickness_end": "final thickness ratio",
    "fall_speed": "initial fall speed [U_s]",
    "leaked_end": "leaked share at the end",
    "torus_fall": "fall at the torus [R0]",
    "breakup_fall": "fall at the breakup [R0]",
}
"""Observable name -> its label with unit (the table's columns, the figure's panels)."""


def _last_finite(values: Any) -> float:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(v[-1]) if len(v) else math.nan


def _mean_from(values: Any, fraction: float) -> float:
    """The mean of the finite values from ``fraction`` of the series to its end."""
    v = np.asarray(values, dtype=np.float64)
    v = v[int(len(v) * fraction) :]
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else math.nan


def run_observables(analysis: RunAnalysis) -> dict[str, float]:
    """The observables of one run (:data:`OBSERVABLES`) from its :class:`~.results.RunAnalysis`; NaN
    where the run's plane has none."""
    out = dict.fromkeys(OBSERVABLES, math.nan)
    m = analysis.measures
    if analysis.falling is None:  # a cloud in unbounded fluid has no front down a slope
        v_f, x = m.front.v_f_over_v_s, m.front.x_front
        out["v_f_peak"] = float(np.nanmax(v_f)) if np.isfinite(v_f).any() else math.nan
        out["v_f_end"] = _last_finite(v_f)
        out["front_travel"] = float(x[-1] - x[0]) if len(x) else math.nan
    if isinstance(m, SlopeMeasures):
        fin = m.final_heads
        out["heads_end"] = float(fin.count)
        out["w_h_end"] = float(np.mean(fin.w_h)) if len(fin.w_h) else math.nan
        out["aspect_late"] = _mean_from(m.heads.aspect, 0.25)
    if isinstance(m, SectionMeasures):
        out["phi_f_late"] = _mean_from(m.angle.phi_f[1:], 0.5)  # [0] is t = 0
        out["thickness_end"] = _last_finite(m.thickness.ratio)
    if analysis.falling is not None:
        fall = analysis.falling
        out["fall_speed"] = initial_speed(fall)
        out["leaked_end"] = _last_finite(fall.leaked)
        out["torus_fall"] = float(fall.events.torus_fall)
        out["breakup_fall"] = float(fall.events.breakup_fall)
    return out


def _nanmean(values: Sequence[float]) -> float:
    v = np.asarray(values, dtype=np.float64)
    return float(v[np.isfinite(v)].mean()) if np.isfinite(v).any() else math.nan


MIN_INTERVAL_REPLICAS = 3
"""The fewest replicas an interval is given from: with two, a bootstrap interval is only their two values."""


def sweep_rows(groups: Sequence[GroupAnalysis], per_group: Sequence[Sequence[RunAnalysis]], differing: Sequence[str]) -> list[dict[str, Any]]:
    """One row per group: ``setup``, ``a_p_mm``, ``kernel``, ``n_replicas``, each differing parameter
    under its dotted name (:func:`swept`), and per observable ``<name>`` (the mean over replicas),
    ``<name>_sd`` (the standard deviation across replicas; NaN with one), ``<name>_low`` and
    ``<name>_high`` (its 95 % bootstrap interval over replicas; NaN with fewer than
    :data:`MIN_INTERVAL_REPLICAS`).

    Parameters
    ----------
    groups : sequence of GroupAnalysis
    per_group : sequence of sequences of RunAnalysis
        The replicas' analyses of each group, in the order of ``groups``.
    differing : sequence of str
        The parameters in which the groups differ.
    """
    rows = []
    for group, analyses in zip(groups, per_group, strict=True):
        row: dict[str, Any] = {"setup": group.setup, "a_p_mm": group.a_p_mm, "kernel": group.kernel, "n_replicas": group.n_replicas}
        row.update({name: group.parameters.get(name) for name in swept(differing)})
        values = [run_observables(a) for a in analyses]
        for name in OBSERVABLES:
            sample = np.array([v[name] for v in values], dtype=np.float64)
            finite = sample[np.isfinite(sample)]
            est = bootstrap(list(sample), _nanmean)
            wide = len(finite) >= MIN_INTERVAL_REPLICAS
            row.update(
                {
                    name: est.value,
                    f"{name}_sd": float(finite.std(ddof=1)) if len(finite) > 1 else math.nan,
                    f"{name}_low": est.low if wide else math.nan,
                    f"{name}_high": est.high if wide else math.nan,
                }
            )
        rows.append(row)
    return rows


def swept(differing: Sequence[str]) -> list[str]:
    """The parameters in which the groups differ, less those the rows name anyway (the set-up and
    a_p, given as ``setup`` and ``a_p_mm``)."""
    return [name for name in differing if name not in ("setup", "physics.a_p")]


def _columns(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    return list(dict.fromkeys(k for row in rows for k in row))


def as_table(rows: Sequence[Mapping[str, Any]]) -> Any:
    """The rows as a pandas DataFrame where pandas is installed, else as a numpy structured array
    (text columns as Unicode strings, numbers as float64)."""
    columns = _columns(rows)
    try:
        import pandas as pd
    except ImportError:

        def kind(name: str) -> Any:
            values = [row.get(name) for row in rows]
            if all(isinstance(v, (int, float, np.number)) and not isinstance(v, bool) for v in values):
                return np.float64
            return f"U{max(len(str(v)) for v in values)}"

        dtype = [(name, kind(name)) for name in columns]
        return np.array([tuple(row.get(name) if kind_ is np.float64 else str(row.get(name)) for name, kind_ in dtype) for row in rows], dtype=dtype)
    return pd.DataFrame([{name: row.get(name) for name in columns} for row in rows], columns=columns)


def write_csv(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike) -> Path:
    """Write the rows to a CSV file (a header of column names, NaN as empty); return its path."""
    path = Path(path)
    columns = _columns(rows)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow(["" if isinstance(v, float) and math.isnan(v) else ("" if v is None else v) for v in (row.get(name) for name in columns)])
    path.write_text(buffer.getvalue())
    return path


def format_table(rows: Sequence[Mapping[str, Any]], parameters: Sequence[str]) -> str:
    """A plain-text table for a terminal: the group (set-up, a_p, the differing parameters), the
    replicas, and each observable that some row has, as ``mean [low, high]`` (``mean ± sd`` with fewer
    than :data:`MIN_INTERVAL_REPLICAS` replicas, no interval).  The rows may come from JSON
    (``analysis.json``'s ``table``), where NaN is null."""
    number = lambda v: math.nan if v is None else float(v)  # noqa: E731
    shown = [name for name in OBSERVABLES if any(math.isfinite(number(row[name])) for row in rows)]

    def cell(row: Mapping[str, Any], name: str) -> str:
        value, lo, hi = (number(row[k]) for k in (name, f"{name}_low", f"{name}_high"))
        sd = number(row.get(f"{name}_sd"))
        if not math.isfinite(value):
            return "-"
        if math.isfinite(lo):
            return f"{value:.3g} [{lo:.3g}, {hi:.3g}]"
        return f"{value:.3g}" + (f" ± {sd:.2g}" if math.isfinite(sd) else "")

    header = ["setup", "a_p [mm]", *parameters, "replicas", *(OBSERVABLES[n] for n in shown)]
    body = [
        [row["setup"], f"{row['a_p_mm']:g}", *(f"{row[p]}" for p in parameters), str(row["n_replicas"]), *(cell(row, n) for n in shown)]
        for row in rows
    ]
    widths = [max(len(line[k]) for line in [header, *body]) for k in range(len(header))]
    table = "\n".join("  ".join(text.ljust(w) for text, w in zip(line, widths)).rstrip() for line in [header, *body])
    if any(int(row["n_replicas"]) < MIN_INTERVAL_REPLICAS for row in rows):
        table += f"\n(a row of fewer than {MIN_INTERVAL_REPLICAS} replicas: mean ± sd across them, no interval)"
    return table
