"""
Analyse in Python
=================

The measurements of the paper come in two layers (:mod:`powdercloud.analysis`).  On a run, in SI:
:func:`~powdercloud.analysis.front_of`, :func:`~powdercloud.analysis.heads_of`,
:func:`~powdercloud.analysis.frontal_angle_of` and :func:`~powdercloud.analysis.thickness_of`
return lengths in m, times in s and speeds in m/s, and each result's ``reduced()`` the same in the
flow's units (a_p, v_s, a_p / v_s), those of the paper's figures.  Underneath, pure functions of
arrays in units of a_p do the work (the front and its speed, the heads of Eq. 6 with their width
w_h and layer thickness l_h, the frontal angle φ_f of the cross-section); call them yourself for
frames of your own or for the figures.  :func:`~powdercloud.analysis.analyze_runs` (and
``powdercloud analyze``) applies all of them to any number of runs.
"""

# %%
# Two runs
# --------
import tempfile
from pathlib import Path

from powdercloud import runs

root = Path(tempfile.mkdtemp(prefix="powdercloud-tutorial-"))
circle = runs.start("circle", root / "circle", overrides={"setup.n": 400}).trajectory()
triangle = runs.start("triangle", root / "triangle", overrides={"setup.n": 300}).trajectory()

# %%
# The front
# ---------
# :func:`~powdercloud.analysis.front_of` takes the run (a trajectory, a run or its folder) and gives
# the front at every frame in SI; ``reduced()`` in a_p and v_s.
from powdercloud.analysis import front_of, front_positions

front = front_of(circle)
print(
    f"front travelled {1e3 * (front.x[-1] - front.x[0]):.1f} mm "
    f"({front.reduced().x[-1] - front.reduced().x[0]:.0f} a_p) in {1e3 * front.times[-1]:.1f} ms"
)
print(f"v_f/v_s from {front.speed_over_v_s[1]:.1f} to {front.speed_over_v_s[-1]:.1f}")

# %%
# The same from the arrays: a trajectory's positions are in m (shape (frames, N, 2)); divided by
# a_p they are what the pure functions take.
a_p = circle.params.a_p
x_front = front_positions(circle.positions / a_p)  # [a_p]
assert abs(x_front[-1] - front.reduced().x[-1]) < 1e-9

# %%
# Heads
# -----
# :func:`~powdercloud.analysis.heads_of` applies the head criterion of Eq. 6 to one frame (the
# last by default; how it reads the paper: :doc:`/docs/model`) and sizes each head from its four
# target particles (Fig. 8c).
from powdercloud.analysis import find_heads, heads_of, measure_heads
from powdercloud.figures import fig8_heads

found = heads_of(circle)
for k, (h, r) in enumerate(zip(found.heads, found.reduced().heads)):
    print(f"head {k}: {len(h.particles)} particles, w_h = {1e3 * h.w_h:.1f} mm = {r.w_h:.1f} a_p, l_h = {1e3 * h.l_h:.1f} mm = {r.l_h:.1f} a_p")

# %%
# The figure of Fig. 8 draws the detection itself, from the pure functions on the frame in a_p.
last = circle.frames[-1].positions  # [a_p]: circle.positions[-1] / a_p
by_n_prime, by_n = find_heads(last), find_heads(last, index="n")
shapes = measure_heads(last, by_n_prime)  # each head's HeadShape: w_h, l_h [a_p] and its four target particles
fig = fig8_heads(last, circle.config.radii, by_n.labels >= 0, by_n_prime.labels >= 0, shapes, a_p=a_p, behind=60)

# %%
# The frontal angle
# -----------------
# In the cross-section (x, z) the flow grows a raised head; φ_f is the angle of a line fitted to
# the chain of particles up its front (Fig. 10), and the head-to-tail thickness ratio compares
# the flow's height at its front and its rear.  With 300 particles the head is only a few
# particles high, so the chain is short: φ_f is noisy, and undefined (NaN, a gap in the curve)
# where the chain is a single particle; the paper's N = 2000 settles it.
import matplotlib.pyplot as plt
import numpy as np

from powdercloud.analysis import frontal_angle_of, thickness_of

angles = [frontal_angle_of(triangle, k) for k in range(1, len(triangle.frames))]
phi = np.array([a.phi_f for a in angles])
ratio = thickness_of(triangle).ratio
print(
    f"phi_f over the second half: {np.nanmean(phi[len(phi) // 2 :]):.0f} deg (chains of "
    f"{min(len(a.chain) for a in angles)} to {max(len(a.chain) for a in angles)} particles); "
    f"head / tail thickness at the end: {ratio:.2f}"
)
fig_angle, ax = plt.subplots(figsize=(6, 3), layout="constrained")
ax.plot(1e3 * np.array([a.time for a in angles]), phi)
ax.set(xlabel="t [ms]", ylabel="φ_f [deg]", title="triangle, N = 300")
