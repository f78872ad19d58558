"""
Your own shape
==============

An initial state need not be one of the paper's set-ups.  Here two disks lie one behind the
other on the slope: does the one behind catch up, in the wake of the first?  The state is
packed with the set-ups' own helper and run in memory, then as a run folder (which
``powdercloud info``, ``analyze`` and ``--resume`` take like any other), from Python and from a
file.
"""

# %%
# Packing a shape
# ---------------
# :func:`~powdercloud.setups.random_packing` places spheres at random, without overlap, with their
# centres inside any shape given as a test on points; :func:`~powdercloud.setups.random_radii`
# draws the radii as the set-ups do.  Everything here is in units of a_p; x points down the slope.
import numpy as np

from powdercloud import setups
from powdercloud.state import Configuration

centres = np.array([[0.0, 0.0], [-60.0, 0.0]])  # the leading disk, and one 60 a_p behind it
radius = 19.0  # 150 particles each, at the circle's area fraction


def inside(points):
    return (np.linalg.norm(points[:, None, :] - centres[None], axis=2) < radius).any(axis=1)


rng = np.random.default_rng(1)
radii = setups.random_radii(300, polydispersity=0.05, rng=rng)
lo, hi = np.array([-60.0 - radius, -radius]), np.array([radius, radius])  # a box around the shape
positions = setups.random_packing(inside, lo, hi, radii, rng)
config = Configuration(positions, radii, plane="xy", name="two disks")
setups.check_configuration(config)  # raises if anything overlaps
fraction = setups.area_fraction(config, 2 * np.pi * radius**2)
print(config.n, "particles, area fraction", round(fraction, 2))

# %%
# Run it in memory
# ----------------
# The particles that started in the leading disk are drawn blue, those of the disk behind orange.
from powdercloud import PhysicalParams
from powdercloud.figures import Snapshot, fig_snapshots
from powdercloud.simulation import simulate

params = PhysicalParams(a_p=5e-3)
traj = simulate(config, params, t_end=5e-3, frame_interval=1.25e-3)
lead = positions[:, 0] > -30
colors = np.where(lead, "tab:blue", "tab:orange")
snapshots = [Snapshot(traj.frames[k].positions, config.radii, traj.times[k], colours=colors) for k in (0, 2, 4)]
fig = fig_snapshots(snapshots, a_p=params.a_p, columns=3)

# %%
# The disk behind catches up: the distance between the two forefronts shrinks, and its particles
# run into the wake of the leading disk, through its middle, while both stretch down the slope.
gap = [f.positions[lead, 0].max() - f.positions[~lead, 0].max() for f in traj.frames]
print("distance between the forefronts [a_p]:", np.round(gap, 1))

# %%
# As a run folder
# ---------------
# :func:`powdercloud.runs.start` takes the configuration itself: the folder keeps the initial state,
# so that the run resumes, repeats from its manifest and is analysed like any other.
import tempfile
from pathlib import Path

from powdercloud import runs

root = Path(tempfile.mkdtemp(prefix="powdercloud-tutorial-"))
run = runs.start(config, root / "two-disks")
print(run.describe())

# %%
# From a file
# -----------
# A text file of columns ``x y radius`` (``x y z radius`` in 3D) is a set-up of its own, for the
# command line too (``powdercloud run two_disks.txt --units a_p``); say its unit (``setup.units``:
# ``"a_p"`` or ``"m"``) and its plane (``setup.plane``, default ``"xy"``).
state = root / "two_disks.txt"
np.savetxt(state, np.column_stack([positions, radii]), header="x y radius [a_p]")
run = runs.start(state, root / "two-disks-from-file", overrides={"setup.units": "a_p"})
print(run.setup.name, run.setup.n, run.state)
