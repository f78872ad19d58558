"""
Read the GSD in OVITO
=====================

Every run writes its frames to ``trajectory.gsd``, the HOOMD-blue schema of the GSD format, in SI
and double precision: ``particles/position`` [m], ``particles/velocity`` [m/s],
``particles/diameter`` [m], a box around the particles, and the time of each frame in the log.
Any GSD reader opens it: the ``gsd`` package from Python, OVITO to look at it.
"""

# %%
# A run to read
# -------------
import tempfile
from pathlib import Path

from powdercloud import runs

root = Path(tempfile.mkdtemp(prefix="powdercloud-tutorial-"))
run = runs.start("rectangle", root / "rectangle", overrides={"setup.n": 400})
path = run.path / "trajectory.gsd"
print(path, f"{path.stat().st_size / 1e6:.1f} MB")

# %%
# Reading it with ``gsd``
# -----------------------
# A monolayer in the plane of the slope ("xy") is stored as 2D frames (z = 0); the
# cross-section ("xz") as 3D frames with y = 0.
import gsd.hoomd

with gsd.hoomd.open(path, "r") as frames:
    print(len(frames), "frames")
    last = frames[-1]
    print("dimensions", last.configuration.dimensions, "box [m]", last.configuration.box[:3])
    print("t =", last.log["powdercloud/time"][0], "s;", list(last.log))
    positions, diameters = last.particles.position, frames[0].particles.diameter  # [m]
    speeds = (last.particles.velocity**2).sum(axis=1) ** 0.5  # [m/s]

# %%
# The last frame, each particle coloured by its speed:
import matplotlib.pyplot as plt
from matplotlib.collections import EllipseCollection

fig, ax = plt.subplots(figsize=(8, 3.5), layout="constrained")
disks = EllipseCollection(diameters, diameters, 0, units="xy", offsets=positions[:, :2], offset_transform=ax.transData, array=speeds, cmap="viridis")
ax.add_collection(disks)
ax.autoscale_view()
ax.set(aspect="equal", xlabel="x [m] (down the slope)", ylabel="y [m]")
fig.colorbar(disks, label="speed [m/s]")

# %%
# In OVITO
# --------
# OVITO (the desktop program, or its Python module ``ovito``) reads GSD files as they are: open
# ``trajectory.gsd`` with *File → Load File*; it finds every frame, takes the radii from
# ``particles/diameter`` and the velocities from ``particles/velocity`` (in m/s), loads the
# logged ``powdercloud/time`` [s] as a global attribute, and plays the run with the animation
# slider.  A *Color coding* modifier on the velocity magnitude colours the
# particles as above.  From OVITO's Python module (not run here)::
#
#     from ovito.io import import_file
#
#     pipeline = import_file("runs/rectangle-5mm-seed0/trajectory.gsd")
#     print(pipeline.source.num_frames)
#     data = pipeline.compute(frame=pipeline.source.num_frames - 1)
#     print(data.particles.positions[:5])   # [m]
#
# A large run keeps fewer frames with ``run.trajectory_every`` or, afterwards,
# ``powdercloud thin DIR --every K``.
