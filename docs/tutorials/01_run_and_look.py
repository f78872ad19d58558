"""
Run and look
============

Run the paper's circle, then look at what the run folder holds: its summary, the front speed
v_f/v_s frame by frame, and snapshots of the particles.  The command line does the same with
``powdercloud run circle --n 300 --out DIR`` and ``powdercloud info DIR``.
"""

# %%
# A run from Python
# -----------------
# :func:`powdercloud.runs.start` resolves a set-up with its defaults (the paper's a_p = 5 mm,
# θ = 45°, its end time of 5 ms for that radius), writes the run folder and runs it to its end.
# ``overrides`` take the names of the config fields, each with its unit in its name.
import tempfile
from pathlib import Path

from powdercloud import runs

root = Path(tempfile.mkdtemp(prefix="powdercloud-tutorial-"))
run = runs.start("circle", root / "circle", overrides={"setup.n": 300})
print(sorted(p.name for p in run.path.iterdir()))

# %%
# What ``powdercloud info`` prints:
print(run.describe())

# %%
# The front speed
# ---------------
# ``observables.csv`` has one row per frame; each column's unit is in its name.
from powdercloud.figures import Curve, fig_front_speed

obs = run.observables()
print(list(obs))
curve = Curve(obs["time_s"], obs["front_speed_over_v_s"], label="N = 300")  # times [s], v_f/v_s
fig = fig_front_speed([curve], title="circle, a_p = 5 mm")

# %%
# Snapshots
# ---------
# A run's :class:`~powdercloud.simulation.Trajectory` gives its frames in SI through its properties
# (``times`` [s], ``positions`` [m]) and, frame by frame, in units of a_p, which the analysis and
# the figures take.  The head particles of Eq. 6 (:func:`~powdercloud.analysis.find_heads`, see
# the tutorial "Analyse in Python") are drawn blue; later panels show the 80 a_p behind the front.
from powdercloud.analysis import find_heads
from powdercloud.figures import Snapshot, fig_snapshots

traj = run.trajectory()
last = len(traj.frames) - 1
snapshots = []
for k in (0, last // 5, last // 2, last):
    positions = traj.frames[k].positions
    head = find_heads(positions).labels >= 0
    snapshots.append(Snapshot(positions, traj.config.radii, traj.times[k], head=head))
fig = fig_snapshots(snapshots, a_p=traj.params.a_p, behind=80, columns=4)
