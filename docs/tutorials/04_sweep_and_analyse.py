"""
Sweep and analyse
=================

A sweep runs the same set-up at several values of a parameter, with replicas at each: here the
slope angle θ = 30° and 60°, two replicas each.  The analysis groups runs that differ only in
their random packing (the replicas) and keeps the points of the sweep apart: one row per θ, each
observable with a 95 % interval over the replicas.  The command line does the same with
``powdercloud ensemble theta.toml`` and ``powdercloud analyze runs/ensembles/theta``.
"""

# %%
# The ensemble file
# -----------------
# A base configuration, the sweep (any dotted config field, each a list of values) and the
# replicas, as in ``examples/ensemble.toml``.
import tempfile
from pathlib import Path

from powdercloud.ensemble import load_spec

root = Path(tempfile.mkdtemp(prefix="powdercloud-tutorial-"))
(root / "theta.toml").write_text("""
[ensemble]
name = "theta"
replicas = 2

[base.setup]
n = 200

[[sweep]]
"physics.theta_deg" = [30.0, 60.0]
""")
spec = load_spec(root / "theta.toml")
for member in spec.members():
    print(member.key, member.overrides)

# %%
# Running it
# ----------
# :func:`~powdercloud.ensemble.run_ensemble` runs the members on Dask: by default a cluster of
# worker processes on this machine (or ``scheduler=`` any Dask scheduler); here one worker thread
# in this process.  Running it again skips the finished members and resumes interrupted ones.
from distributed import Client

from powdercloud.ensemble import run_ensemble

with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=":0") as client:
    status = run_ensemble(spec, root / "theta", client=client)
print([m.state for m in status.members])

# %%
# The sweep as a table
# --------------------
# :func:`~powdercloud.analysis.analyze_runs` reads every run folder of the ensemble;
# :meth:`~powdercloud.analysis.RunsAnalysis.table` has one row per point of the sweep, the swept
# parameter under its dotted name, and per observable its mean over the replicas with the bounds
# ``_low`` and ``_high`` of its 95 % bootstrap interval (a pandas DataFrame where pandas is
# installed, as here; a numpy structured array otherwise).  The observables and their units:
# :data:`powdercloud.analysis.sweep.OBSERVABLES`.
from powdercloud import runs
from powdercloud.analysis import analyze_runs

analysis = analyze_runs(runs.find_run_folders([root / "theta"]))
table = analysis.table()
columns = ["physics.theta_deg", "n_replicas", "v_f_peak", "v_f_peak_low", "v_f_peak_high", "front_travel"]
print(table[columns].to_string())

# %%
# Each observable against θ:
import matplotlib.pyplot as plt

from powdercloud.analysis.sweep import OBSERVABLES

shown = ["v_f_peak", "v_f_end", "front_travel", "w_h_end"]
fig, axes = plt.subplots(1, len(shown), figsize=(12, 3), layout="constrained")
for ax, name in zip(axes, shown):
    theta, mean, low, high = (table[c] for c in ("physics.theta_deg", name, f"{name}_low", f"{name}_high"))
    ax.errorbar(theta, mean, yerr=[mean - low, high - mean], fmt="o-", capsize=3)
    ax.set(xlabel="θ [deg]", title=OBSERVABLES[name])
