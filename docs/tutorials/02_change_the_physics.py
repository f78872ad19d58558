"""
Change the physics
==================

Every physical and numerical parameter of a run is a config field: the slope angle
``physics.theta_deg``, the densities ``physics.rho_p`` and ``physics.rho_f``, the viscosity
``physics.mu``, the spring ``physics.k_n``, ``physics.g``, the polydispersity, and the hydrodynamic
kernel ``run.kernel``.  Here the circle runs four times from the same packing: as in the paper, on
a gentler slope, with heavier particles, and without the drag interaction (the paper's control).
On the command line: ``powdercloud run circle --theta-deg 30``, or any field as
``--set physics.rho_p=40``.
"""

# %%
# What a change resolves to
# -------------------------
# :func:`powdercloud.runs.plan` resolves a run and writes nothing; its text is what
# ``powdercloud run --dry-run`` prints, every parameter included (γ and v_s follow from them).
import tempfile
from pathlib import Path

from powdercloud import runs

small = {"setup.n": 300}
print(runs.plan("circle", {**small, "physics.theta_deg": 30.0}).settings_text("(not written)"))

# %%
# Four runs
# ---------
# The same seed gives the same packing, so the runs differ by their physics alone.
root = Path(tempfile.mkdtemp(prefix="powdercloud-tutorial-"))
variants = {
    "the paper's (θ = 45°)": {},
    "θ = 30°": {"physics.theta_deg": 30.0},
    "ρ_p = 40 kg/m³": {"physics.rho_p": 40.0},
    "no drag interaction": {"run.kernel": "none"},
}
done = {label: runs.start("circle", root / f"run{k}", overrides={**small, **change}) for k, (label, change) in enumerate(variants.items())}
for label, run in done.items():
    print(f"{label:24s} gamma = {run.params.gamma:.3g}, v_s = {run.params.v_s:.3g} m/s")

# %%
# The front speed, in m/s and over v_s
# ------------------------------------
# v_s (Eq. 5) grows with sin θ and ρ_p - ρ_f, so the front is faster in m/s for the heavier
# particles but not over v_s: the collective speed-up v_f/v_s comes from the drag interaction,
# and without it the front moves at about v_s.
import matplotlib.pyplot as plt

fig, (ax_si, ax_vs) = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
for label, run in done.items():
    obs = run.observables()
    ax_si.plot(obs["time_s"] * 1e3, obs["front_speed_m_s"], label=label)
    ax_vs.plot(obs["time_s"] * 1e3, obs["front_speed_over_v_s"], label=label)
ax_si.set(xlabel="t [ms]", ylabel="v_f [m/s]")
ax_vs.set(xlabel="t [ms]", ylabel="v_f / v_s")
ax_vs.legend(fontsize="small")

# %%
# The same in memory
# ------------------
# Without a run folder, :class:`~powdercloud.params.PhysicalParams` (SI) and
# :func:`~powdercloud.simulation.simulate` do the same (no checkpoints, nothing written).
from powdercloud import PhysicalParams, setups
from powdercloud.method import Method
from powdercloud.simulation import simulate

params = PhysicalParams(a_p=5e-3, theta_deg=30.0)
config = setups.circle(n=300, params=params)
traj = simulate(config, params, t_end=1e-3, frame_interval=1e-4, method=Method(kernel="rpy"))
print(len(traj.frames), "frames; last front x =", traj.positions[-1, :, 0].max(), "m")
