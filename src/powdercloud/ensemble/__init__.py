"""Ensembles: many runs (replicas × sweeps over config fields) on Dask distributed, or batched in JAX.

=========================  ============================================================================
:class:`EnsembleSpec`      base configuration, sweeps, replicas, master seed, executor (:func:`load_spec`
                           for TOML)
:func:`run_ensemble`       run every member on a LocalCluster or any Dask scheduler; finished members are
                           skipped, interrupted ones resumed, failures retried and reported; a batched
                           ensemble goes to :func:`run_batched`
:func:`run_batched`        run the members in groups of replicas, each group one JAX program (a GPU)
:func:`ensemble_status`    how an ensemble stands, from its folder alone
=========================  ============================================================================

Modules: :mod:`.spec`, :mod:`.folder` (the ensemble's manifest, what a session does),
:mod:`.execute` (Dask), :mod:`.batched` (the batched executor), :mod:`.status`, :mod:`.record`
(``ensemble.json``: one record, one reader, one writer).
"""

from __future__ import annotations

from .batched import run_batched
from .execute import default_slots, local_cluster, run_ensemble, run_member
from .folder import prepare_folder
from .record import ENSEMBLE_MANIFEST, EnsembleRecord, read_ensemble
from .spec import EXECUTORS, EnsembleSpec, EnsembleSpecError, Member, load_spec, member_seed
from .status import EnsembleStatus, MemberStatus, ensemble_status

__all__ = [
    "EnsembleSpec",
    "EnsembleSpecError",
    "Member",
    "load_spec",
    "member_seed",
    "run_ensemble",
    "run_batched",
    "run_member",
    "EXECUTORS",
    "prepare_folder",
    "local_cluster",
    "default_slots",
    "ensemble_status",
    "read_ensemble",
    "EnsembleRecord",
    "EnsembleStatus",
    "MemberStatus",
    "ENSEMBLE_MANIFEST",
]
