"""The integrators side by side: explicit Euler (its default step dt and dt/2) against the default,
damped Runge-Kutta-Chebyshev (RKC), on the paper's three set-ups at the three particle sizes.

    python benchmarks/integrators.py                      # N = 500, shortened runs (about 20 min)
    python benchmarks/integrators.py --n 2000 --sizes 5   # the paper's N at a_p = 5 mm

Per case it prints far-field evaluations per 1000 time units (mu a_p / k_n), the gain of RKC over
Euler at its default step in evaluations and in wall time, the front-speed RMS deviation from Euler at
dt/2 (relative to its mean; Euler dt against dt/2 for scale), the largest overlap during the run and at
frames, the contact number at the end, and RKC in mixed precision (float32 pair geometry) against
float64: the front-speed RMS between them and their wall-time ratio; to set it against, Euler's own
dt/2 spread (the rule for making it the default) and the spread of float64 RKC itself from a start
moved by 1e-9 a_p (how far the flow's sensitivity alone carries a rounding-sized difference).  Then a
convergence check: RKC's RMS deviation as delta shrinks (``--deltas`` with no value skips it).  Every run of a case starts from the same packing; times are wall-clock seconds of
``Simulation.run`` after a warm-up that compiles everything.  Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import numba
import numpy as np

from powdercloud import setups
from powdercloud.analysis.front import front_position, front_speed
from powdercloud.facts import paper_sizes
from powdercloud.integrators import ExplicitEuler
from powdercloud.method import Method
from powdercloud.params import PhysicalParams
from powdercloud.simulation import Simulation
from powdercloud.state import Configuration

F64 = {"precision": "double"}
"""Every run but the mixed-precision one is in float64 (the library's default is mixed)."""

# run lengths as fractions of the paper's t_end (20, 10, 5 ms): Euler at 1 mm is 10^5-10^6 steps
FRACTION = {1.0: 0.2, 2.5: 0.5, 5.0: 1.0}


def contact_number(positions: np.ndarray, radii: np.ndarray) -> float:
    """Touching particle pairs per particle, times 2 (the mean coordination number)."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(positions).query_pairs(2 * radii.max(), output_type="ndarray")
    d = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
    return 2.0 * float(np.sum(d < radii[pairs[:, 0]] + radii[pairs[:, 1]])) / len(positions)


def run(config, params, t_end: float, frames: int, dt: float | None = None, **kw) -> dict:
    """A run of ``Method(**kw)``, with the dimensionless step ``dt`` if given."""
    sim = Simulation(config, params, Method(dt_s=None if dt is None else dt * params.time_unit, **kw))
    rec: list = []

    def writer(frame) -> None:
        rec.append((frame.time, front_position(frame.positions, config.radii, config.plane), frame.max_overlap, sim.integrator.peak_overlap))

    t0 = time.perf_counter()
    sim.run(t_end, t_end / frames, writers=[writer])
    wall = time.perf_counter() - t0
    t, x, at_frames, peak = (np.array(c) for c in zip(*rec))
    v = front_speed(t, x)
    return {
        "n_far": sim.integrator.n_far,
        "wall": wall,
        "t": t,
        "v": v,
        "ov_frames": at_frames[1:].max(),
        "ov_run": peak[1:].max(),
        "z_end": contact_number(sim.positions, config.radii),
        "counters": sim.integrator.counters(),
        "positions": sim.positions,
        "height": height_profile(sim.positions, config.radii) if config.plane == "xz" else None,
    }


def nudged(config: Configuration, size: float, seed: int) -> Configuration:
    """``config`` with every centre moved by a random ``size`` [a_p] in each coordinate."""
    moved = config.positions + size * np.random.default_rng(seed).standard_normal(config.positions.shape)
    return dataclasses.replace(config, positions=moved)


def height_profile(positions: np.ndarray, radii: np.ndarray, length: float = 60.0, width: float = 2.0) -> np.ndarray:
    """The flow height behind the front in the cross-section: the top (z + a) of the highest particle in
    each bin of ``width`` [a_p] over ``length`` [a_p] behind the forefront (0 where a bin is empty)."""
    x_front = positions[:, 0].max()
    k = np.floor((x_front - positions[:, 0]) / width).astype(int)
    top = np.zeros(int(length / width))
    inside = k < len(top)
    np.maximum.at(top, k[inside], positions[inside, 1] + radii[inside])
    return top


def cases(args):
    """(set-up, a_p [mm], t [ms], params, t_end [mu a_p / k_n], packing) of every case asked for."""
    for a_p_mm in args.sizes:
        params = PhysicalParams(a_p=a_p_mm * 1e-3)
        t_ms = FRACTION.get(a_p_mm, 1.0) * paper_sizes(a_p_mm).t_end * 1e3
        for name in args.setups:
            yield name, a_p_mm, t_ms, params, t_ms * 1e-3 / params.time_unit, setups.make_setup(name, n=args.n, params=params, seed=args.seed)


def rms(a: dict, ref: dict) -> float:
    """RMS of the front-speed difference over the frames after the first, relative to the mean speed of ``ref``."""
    d = (a["v"] - ref["v"])[1:]
    return float(np.sqrt(np.mean(d**2)) / np.mean(np.abs(ref["v"][1:])))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--sizes", type=float, nargs="*", default=[5.0, 2.5, 1.0])
    ap.add_argument("--setups", nargs="*", default=["circle", "rectangle", "triangle"])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--deltas", type=float, nargs="*", default=[0.04, 0.02, 0.01, 0.005], help="convergence check")
    ap.add_argument("--convergence-case", default="circle:1.0", help="SETUP:A_P_MM of the convergence check")
    ap.add_argument(
        "--candidates",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="RKC options to test as a new default (e.g. power_stages=4): only the candidate table is printed",
    )
    args = ap.parse_args()
    if args.candidates:
        candidates(args)
        return
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, numba threads {numba.get_num_threads()}, "
        f"numpy {np.__version__}, numba {numba.__version__}; N = {args.n}"
    )
    warm = setups.circle(60, params=PhysicalParams(), seed=0)
    for name in ("euler", "rkc"):
        Simulation(warm, PhysicalParams(), Method(integrator=name, backend_options=F64)).run(200.0, 100.0)
    Simulation(warm, PhysicalParams(), Method(backend_options={"precision": "mixed"})).run(200.0, 100.0)
    print()
    print(
        "| set-up | a_p [mm] | t [ms] | Euler dt | far/10^3 t: Euler, RKC | gain evals | gain wall | RMS v_f RKC | RMS v_f Euler dt | "
        "overlap run: Euler, RKC | overlap frames: Euler, RKC | contacts end: Euler, RKC | RKC steps, stages/step | "
        "RMS v_f mixed vs f64 | RMS v_f f64 moved 1e-9 | wall f64/mixed |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, a_p_mm, t_ms, params, t_end, config in cases(args):
        dt = ExplicitEuler.default_dt(config.plane)
        euler = run(config, params, t_end, args.frames, integrator="euler", backend_options=F64)
        half = run(config, params, t_end, args.frames, integrator="euler", dt=dt / 2, backend_options=F64)
        rkc = run(config, params, t_end, args.frames, backend_options=F64)
        mixed = run(config, params, t_end, args.frames, backend_options={"precision": "mixed"})
        moved = run(nudged(config, 1e-9, args.seed), params, t_end, args.frames, backend_options=F64)
        c = rkc["counters"]
        print(
            f"| {name} | {a_p_mm:g} | {t_ms:g} | {dt:g} | {1e3 * euler['n_far'] / t_end:.1f}, {1e3 * rkc['n_far'] / t_end:.2f} | "
            f"{euler['n_far'] / rkc['n_far']:.1f}x | {euler['wall'] / rkc['wall']:.1f}x | {100 * rms(rkc, half):.2f} % | "
            f"{100 * rms(euler, half):.2f} % | {euler['ov_run']:.2g}, {rkc['ov_run']:.2g} | {euler['ov_frames']:.2g}, "
            f"{rkc['ov_frames']:.2g} | {euler['z_end']:.2f}, {rkc['z_end']:.2f} | {c['n_steps']}, {c['n_stages'] / c['n_steps']:.1f} | "
            f"{100 * rms(mixed, rkc):.2f} % | {100 * rms(moved, rkc):.2f} % | {rkc['wall'] / mixed['wall']:.2f}x |",
            flush=True,
        )
    if not args.deltas:
        return
    name, a_p_mm = args.convergence_case.split(":")
    params = PhysicalParams(a_p=float(a_p_mm) * 1e-3)
    t_end = FRACTION.get(float(a_p_mm), 1.0) * paper_sizes(float(a_p_mm)).t_end / params.time_unit
    config = setups.make_setup(name, n=args.n, params=params, seed=args.seed)
    ref = run(config, params, t_end, args.frames, integrator="euler", dt=ExplicitEuler.default_dt(config.plane) / 2, backend_options=F64)
    print()
    print(f"convergence ({name}, a_p = {a_p_mm} mm, against Euler at dt/2):")
    print("| delta [a_p] | far-field evaluations | RMS v_f | max position difference at the end [a_p] |")
    print("|---|---|---|---|")
    for delta in args.deltas:
        res = run(config, params, t_end, args.frames, integrator_options={"delta": delta}, backend_options=F64)
        print(
            f"| {delta:g} | {res['n_far']:.0f} | {100 * rms(res, ref):.3f} % | {np.abs(res['positions'] - ref['positions']).max():.3g} |", flush=True
        )


def candidates(args) -> None:
    """Is a change of RKC's options safe as the default?  Per case: the front-speed RMS from Euler at
    dt/2 of the default and of each candidate, and of the candidate from the default (it passes where
    that is within the default's own step error, its RMS from Euler at dt/2; the spread of a start
    moved by 1e-9 a_p shows how much of any difference the flow's sensitivity alone makes),
    far-field evaluations, wall time against the default's, and for the cross-section the RMS
    difference of the flow-height profile behind the front from Euler's at dt/2 [a_p] (of the default,
    the candidate, and the default from a start moved by 1e-9 a_p: the flow's own spread)."""
    options = [dict([word.split("=", 1)]) for word in args.candidates]
    options = [{k: float(v) if "." in v or "e" in v.lower() else int(v) for k, v in o.items()} for o in options]
    print()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, numba threads {numba.get_num_threads()}; N = {args.n}")
    print(
        "| set-up | a_p [mm] | t [ms] | candidate | RMS v_f default | RMS v_f candidate | RMS v_f candidate from default | "
        "spread moved 1e-9 | evaluations: default, candidate | wall candidate/default | height RMS [a_p]: default, candidate, moved 1e-9 | "
        "passes |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, a_p_mm, t_ms, params, t_end, config in cases(args):
        half = run(config, params, t_end, args.frames, integrator="euler", dt=ExplicitEuler.default_dt(config.plane) / 2, backend_options=F64)
        base = run(config, params, t_end, args.frames, backend_options=F64)
        moved = run(nudged(config, 1e-9, args.seed), params, t_end, args.frames, backend_options=F64)
        heights = lambda r: (
            float(np.sqrt(np.mean((r["height"] - half["height"]) ** 2)))  # noqa: E731
            if r["height"] is not None
            else float("nan")
        )
        for opt in options:
            cand = run(config, params, t_end, args.frames, integrator_options=opt, backend_options=F64)
            passes = rms(cand, base) <= rms(base, half)  # it moves the result by less than the default's own step error
            label = ", ".join(f"{k}={v}" for k, v in opt.items())
            print(
                f"| {name} | {a_p_mm:g} | {t_ms:g} | {label} | {100 * rms(base, half):.2f} % | {100 * rms(cand, half):.2f} % | "
                f"{100 * rms(cand, base):.2f} % | {100 * rms(moved, base):.2f} % | {base['n_far']:.0f}, {cand['n_far']:.0f} | {cand['wall'] / base['wall']:.2f} | "
                f"{heights(base):.2f}, {heights(cand):.2f}, {heights(moved):.2f} | {'yes' if passes else 'no'} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
