"""First-order damped Runge–Kutta–Chebyshev (RKC1) with a step set by the flow: the default integrator.

Why.  ``dr/dt = M(r) F(r)`` is stiff because of the contact springs: near a state it linearises to
``d(dr)/dt = -M K dr`` (K the contact Hessian, slope springs included) with rates up to
``lambda_max(M K)`` ≈ 0.05–0.3 (units k_n / mu a_p), while the flow evolves over 10^4–10^6 of those
units.  Explicit Euler needs ``h < 2 / lambda_max`` whatever the flow does.  The stiff modes are the
contact-normal ones, whose relaxation the flow does not need resolved, only kept stable; a Chebyshev
stage sequence does that with s stages for ``h lambda_max <= beta(s) ≈ 1.5 s^2`` at damping 0.5, so a
step of length h costs ~sqrt(h lambda) evaluations instead of h lambda (docs/performance.md).

Method (Verwer, Hundsdorfer & Sommeijer 1990, Numer. Math. 57, 157; the first-order damped member
of the RKC family, Sommeijer, Shampine & Verwer 1998, J. Comput. Appl. Math. 88, 315).  With the
Chebyshev polynomials T_j, damping eta > 0 and

    w0 = 1 + eta / s^2,    w1 = T_s(w0) / T_s'(w0),    b_j = 1 / T_j(w0),

the stability polynomial is ``P_s(z) = b_s T_s(w0 + w1 z)``: ``P_s(0) = 1``, ``P_s'(0) = 1`` (first
order) and ``|P_s(z)| <= b_s < 1`` for ``z`` in ``[-beta, -(w0 - 1)/w1]``, ``beta = (1 + w0)/w1``.
Asking every stage to be a consistent first-order state, ``Y_j = b_j T_j(w0 + w1 z) y_n`` on
``y' = lambda y``, and using ``T_j = 2x T_{j-1} - T_{j-2}`` gives the three-term recurrence

    Y_0 = y_n,   Y_1 = Y_0 + mu~_1 h F(Y_0),   mu~_1 = w1 / w0,
    Y_j = mu_j Y_{j-1} + nu_j Y_{j-2} + mu~_j h F(Y_{j-1}),   j = 2..s,
    mu_j = 2 w0 b_j / b_{j-1},   nu_j = -b_j / b_{j-2},   mu~_j = 2 w1 b_j / b_{j-1},

and ``y_{n+1} = Y_s``; ``mu_j + nu_j = 1``.  A step costs s velocity evaluations (F(Y_0) is shared
with the frame written at y_n).  s = 1 is explicit Euler.  Stage j is a first-order state at
``t_n + c_j h`` with ``c_j = w1 T_j'(w0) / T_j(w0)`` (``c_0 = 0``, ``c_s = 1``; on ``y' = f`` constant,
``Y_j = y_n + c_j h f``), the time at which F(Y_j) is evaluated (:func:`stage_times`; it matters
only for a force that depends on time, :mod:`powdercloud.external`).

Stage count.  ``lambda_hat`` ≈ lambda_max(M K) by power iteration warm-started from the previous
eigenvector, one product per step; s is the smallest with ``beta(s, eta) >= h max(safety
lambda_hat, lambda_floor)``.  The floor covers the contact-free start (lambda_hat = 0) and contacts
that form within a step.  The products need the mobility of the touching particles only: K is zero
outside the set C of particles in contact (with each other or the slope), so the nonzero
eigenvalues of M K are those of ``K_CC M_CC`` and the iteration ``v <- M_CC K_CC v`` runs on C
alone, at a cost of (|C|/N)^2 of a full product (what ``n_far`` counts for it).

Step.  h is set by the flow: the largest relative displacement of neighbouring particles (pairs
closer than the contact range at the start or the end of the step), and the wall-normal
displacement of particles within ``wall_band`` of the slope, should stay near ``delta`` [a_p] per
step; the next h is ``h min(growth, delta / D)``, at most ``dt`` (the run's bound, default none).
Since beta grows like s^2, the wanted step usually falls between the reach of s - 1 and s stages;
the step taken is the longest of s - 1 stages when that costs less per unit time than s stages
over the wanted step (at s ≈ 3, a third of a step's cost).
Safety net: a step is rejected and h halved when D > ``reject_factor`` delta, when the overlap at
its end exceeds both ``overlap_factor`` times the start's and ``overlap_floor`` (default twenty
times the overlap one particle's weight makes against a spring, so that the test scales with γ;
the internal stages, which are not states of the flow, are only held to MAX_OVERLAP), or when a
stage is unphysical; when the flow's step falls below ``h_min`` the run stops with a
:class:`~.base.SimulationError` that says so (a step cut short to land on a frame may be shorter).
:meth:`RKC.advance` lands exactly on the frame time by shortening the last step; the shortening
does not change the adaptive h of the next interval.

Unbounded fluid.  The step is read from touching neighbours, and a dilute cloud in unbounded fluid
(plane "free", the falling cloud) has almost none: nothing would hold h back while the cloud
deforms.  There the default bound ``dt`` is explicit Euler's step for that plane
(:meth:`RKC.default_dt`), which keeps the relative displacement of neighbours per step well below
``delta`` at the cloud's internal shear (docs/model.md, "The falling cloud").

Everything that determines the future of a run (h, lambda_hat and its vector, counters) is in
:meth:`RKC.state`, so a checkpointed run resumes bit for bit.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from ..arrays import rows_at
from ..state import get_plane
from .base import MAX_OVERLAP, Integrator, SimulationError
from .dynamics import Dynamics
from .euler import ExplicitEuler
from .fused import near_pair_displacement, stage_combination

__all__ = ["RKC", "beta", "damping", "rkc_coefficients", "stage_times", "stability_polynomial", "DEFAULT_DELTA"]

DEFAULT_DELTA = 0.02
"""Default largest relative displacement of neighbours per step [a_p] (benchmarks/integrators.py)."""


def _chebyshev(s: int, w0: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """T_j(w0) and T_j'(w0) for j = 0..s by the three-term recurrences."""
    t = np.empty(s + 1)
    dt = np.empty(s + 1)
    t[0], dt[0] = 1.0, 0.0
    t[1], dt[1] = w0, 1.0
    for j in range(2, s + 1):
        t[j] = 2.0 * w0 * t[j - 1] - t[j - 2]
        dt[j] = 2.0 * t[j - 1] + 2.0 * w0 * dt[j - 1] - dt[j - 2]
    return t, dt


def damping(s: int, eta: float) -> float:
    """``b_s = 1 / T_s(w0)``: the bound of ``|P_s|`` over the damped part of the stability interval."""
    w0 = 1.0 + eta / (s * s)
    return float(1.0 / _chebyshev(s, w0)[0][s])


def beta(s: int, eta: float) -> float:
    """Length of the real stability interval, (1 + w0) / w1, of RKC1 with s stages and damping eta."""
    w0 = 1.0 + eta / (s * s)
    t, dt = _chebyshev(s, w0)
    return (1.0 + w0) / (t[s] / dt[s])


def betas(s_max: int, eta: float) -> NDArray[np.float64]:
    """``beta(s, eta)`` for s = 1..s_max at once: the same recurrence as :func:`beta`, run for every s
    together (elementwise, in the same order of operations, so each value equals :func:`beta`'s)."""
    s = np.arange(1, s_max + 1, dtype=np.float64)
    w0 = 1.0 + eta / (s * s)
    t_prev, t = np.ones(s_max), w0.copy()  # T_{j-2}, T_{j-1} (j = 2 first)
    d_prev, d = np.zeros(s_max), np.ones(s_max)  # T'_{j-2}, T'_{j-1}
    t_s, d_s = t.copy(), d.copy()  # T_s(w0) and T_s'(w0), filled as j reaches s
    for j in range(2, s_max + 1):
        live = slice(j - 1, None)  # the s >= j still need the recurrence
        w = w0[live]
        t_next = 2.0 * w * t[live] - t_prev[live]
        d_next = 2.0 * t[live] + 2.0 * w * d[live] - d_prev[live]
        t_prev[live], t[live] = t[live], t_next
        d_prev[live], d[live] = d[live], d_next
        t_s[j - 1], d_s[j - 1] = t_next[0], d_next[0]
    return (1.0 + w0) / (t_s / d_s)


@lru_cache(maxsize=4096)
def rkc_coefficients(s: int, eta: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The stage coefficients ``(mu, nu, mu~)`` of s stages (index j = 0..s; module docstring)."""
    w0 = 1.0 + eta / (s * s)
    t, dt = _chebyshev(s, w0)
    w1 = t[s] / dt[s]
    b = 1.0 / t
    mu, nu, mut = np.zeros(s + 1), np.zeros(s + 1), np.zeros(s + 1)
    mut[1] = b[1] * w1
    for j in range(2, s + 1):
        mu[j] = 2.0 * w0 * b[j] / b[j - 1]
        nu[j] = -b[j] / b[j - 2]
        mut[j] = 2.0 * w1 * b[j] / b[j - 1]
    return mu, nu, mut


@lru_cache(maxsize=4096)
def stage_times(s: int, eta: float) -> NDArray[np.float64]:
    """``c_j = w1 T_j'(w0) / T_j(w0)``, j = 0..s: stage j is a state at ``t_n + c_j h`` (module docstring)."""
    w0 = 1.0 + eta / (s * s)
    t, dt = _chebyshev(s, w0)
    return (t[s] / dt[s]) * dt / t


def stability_polynomial(z: NDArray, s: int, eta: float) -> NDArray:
    """``P_s(z)``, computed by running the stage recurrence on ``y' = lambda y`` with ``z = h lambda``
    (real or complex)."""
    mu, nu, mut = rkc_coefficients(s, eta)
    z = np.asarray(z)
    z = z.astype(np.complex128 if np.iscomplexobj(z) else np.float64)
    y2 = np.ones_like(z)
    y1 = y2 + mut[1] * z * y2
    for j in range(2, s + 1):
        y2, y1 = y1, mu[j] * y1 + nu[j] * y2 + mut[j] * z * y1
    return y1


class _Rejected(Exception):
    """A trial step failed a check; it is tried again with half the step."""


class RKC(Integrator):
    """Damped first-order Runge–Kutta–Chebyshev, stage count from a spectral estimate, step from the flow.

    Parameters
    ----------
    model : Dynamics
        What is integrated (:class:`powdercloud.model.Model`).
    dt : float, optional
        Upper bound of the step [mu a_p / k_n]; default none.
    delta : float
        Target largest relative displacement of neighbours per step [a_p].
    eta : float
        Damping: 0.5 gives beta = 1.52 s^2 and damps the fastest modes by at least 0.65 per step.
    safety : float
        Stages are chosen for ``safety * lambda_hat``.
    lambda_floor : float
        Smallest rate the stages are chosen for [k_n / (mu a_p)].
    h0 : float
        First step [mu a_p / k_n].
    h_min : float
        Smallest step before the run stops [mu a_p / k_n].
    growth : float
        Largest growth of h from one step to the next.
    reject_factor : float
        A step whose displacement exceeds ``reject_factor * delta`` is rejected.
    overlap_factor, overlap_floor : float
        A step whose overlap at its end exceeds both ``overlap_factor`` x the start's and
        ``overlap_floor`` [a_p] is rejected; ``overlap_floor`` defaults to 20 x the largest particle
        weight (in units of k_n a_p, i.e. the overlap it makes against one spring).
    wall_band : float
        Particles with ``z - a < wall_band`` [a_p] count with their wall-normal displacement.
    power_every : int
        Steps between updates of ``lambda_hat`` (one product each).
    memory : float
        ``lambda_hat`` is the larger of the new estimate and ``memory`` times the previous one, so that
        it decays over ~1 / (1 - memory) updates instead of dropping when the vector is disturbed.
    s_max : int
        Largest stage count (h is lowered to fit it).
    skin : float
        Verlet skin of the contact list [a_p].
    plane : str
        The simulated plane (unused: the step rule is the same in every plane).
    seed : int
        Seed of the first power-iteration vector.
    """

    name = "rkc"
    fixed_step = False

    @classmethod
    def default_dt(cls, plane: str) -> float | None:
        """No bound on the slope; in unbounded fluid ("free") explicit Euler's step (module docstring)."""
        return None if get_plane(plane).slope else ExplicitEuler.default_dt(plane)

    def __init__(
        self,
        model: Dynamics,
        dt: float | None = None,
        *,
        delta: float = DEFAULT_DELTA,
        eta: float = 0.5,
        safety: float = 1.2,
        lambda_floor: float = 0.05,
        h0: float = 1.0,
        h_min: float = 1e-2,
        growth: float = 1.5,
        reject_factor: float = 3.0,
        overlap_factor: float = 2.0,
        overlap_floor: float | None = None,
        wall_band: float = 0.5,
        power_every: int = 1,
        memory: float = 0.95,
        s_max: int = 1000,
        skin: float = 1.0,
        plane: str = "xy",
        seed: int = 0,
    ) -> None:
        super().__init__(model, dt, skin=skin, plane=plane)
        checks = {"delta": delta, "eta": eta, "safety": safety, "lambda_floor": lambda_floor, "h0": h0, "h_min": h_min}
        for key, value in checks.items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"RKC option {key} must be positive, got {value!r}")
        if not growth >= 1 or not reject_factor > 1 or not overlap_factor >= 1 or power_every < 1 or s_max < 2:
            raise ValueError("RKC needs growth >= 1, reject_factor > 1, overlap_factor >= 1, power_every >= 1, s_max >= 2")
        self.delta, self.eta, self.safety, self.lambda_floor = float(delta), float(eta), float(safety), float(lambda_floor)
        self.h = float(h0)
        """The adaptive step for the next step [mu a_p / k_n]."""
        self.h_max = math.inf if self.dt is None else self.dt
        self.h_min, self.growth = float(h_min), float(growth)
        if overlap_floor is None:
            overlap_floor = 20.0 * model.max_weight
        self.reject_factor, self.overlap_factor, self.overlap_floor = float(reject_factor), float(overlap_factor), float(overlap_floor)
        self.wall_band, self.power_every, self.s_max = float(wall_band), int(power_every), int(s_max)
        if not 0 <= memory < 1:
            raise ValueError(f"RKC option memory must lie in [0, 1), got {memory!r}")
        self.memory = float(memory)
        self._betas = betas(self.s_max, self.eta)
        u = np.random.default_rng(seed).normal(size=model.shape)
        self.u = u / np.linalg.norm(u)
        """The power iteration's vector, of unit norm."""
        self.lambda_hat = 0.0
        """The estimate of lambda_max(M K) [k_n / (mu a_p)]."""
        self.n_power = 0
        self.n_rejected = 0

    def describe_step(self) -> str:
        return f"an adaptive RKC step (h = {self.h:.4g}, delta = {self.delta:g})"

    # ------------------------------------------------------------------ stage count

    def stages_for(self, h: float) -> int:
        """Smallest s with ``beta(s, eta) >= h max(safety lambda_hat, lambda_floor)`` (> s_max if none fits)."""
        need = h * max(self.safety * self.lambda_hat, self.lambda_floor)
        return int(np.searchsorted(self._betas, need)) + 1

    def _h_for(self, s: int) -> float:
        """The longest step s stages keep stable."""
        return self._betas[s - 1] / max(self.safety * self.lambda_hat, self.lambda_floor)

    def _fitted(self, h: float) -> float:
        """The step to take for a wanted step h: h itself, or the longest step of one stage fewer when
        that costs less per unit time (s - 1 stages over their step against s stages over h), and never
        more than s_max stages."""
        s = self.stages_for(h)
        if s > self.s_max:
            return self._h_for(self.s_max)
        if s > 1:
            shorter = self._h_for(s - 1)
            if (s - 1) * h < s * shorter:
                return shorter
        return h

    def power_update(self, positions: NDArray[np.float64], time: float) -> None:
        """One warm-started power-iteration product ``v <- M_CC K_CC v`` on the particles C touching at
        ``positions`` and ``time`` (module docstring); ``lambda_hat = |M K v|`` for ``|v| = 1``."""
        pairs = self.contacts.update(positions)
        sub = np.flatnonzero(self.model.in_contact(positions, pairs, time))
        if not len(sub):
            self.lambda_hat = 0.0  # nothing touches: no product needed
            return
        on_sub = np.take(self.u, sub, axis=0)
        if not np.any(on_sub):  # the contact set moved away from the vector's support: start afresh there
            on_sub = np.ones_like(on_sub)
        u = rows_at(on_sub, sub, len(positions))
        w = self.model.stiffness_product(positions, pairs, u / np.linalg.norm(u), sub, time)
        self.n_far += (len(sub) / len(positions)) ** 2
        self.n_power += 1
        norm = float(np.linalg.norm(w))
        if math.isfinite(norm) and norm > 0:
            self.lambda_hat = max(norm, self.memory * self.lambda_hat)
            self.u = w / norm

    # ------------------------------------------------------------------ one step

    def _wall_band(self, positions: NDArray[np.float64]) -> NDArray[np.bool_] | None:
        """The particles within ``wall_band`` of the slope; None without a slope."""
        gaps = self.model.slope_gaps(positions)
        return None if gaps is None else gaps < self.wall_band

    def _trial(self, y0, v0, ov0, pairs0, band0, h, time):
        """One step of size h from y0 (whose Verlet list is ``pairs0``): (y1, displacement, stages,
        largest overlap), or _Rejected."""
        s = self.stages_for(h)
        mu, nu, mut = rkc_coefficients(s, self.eta)
        c = stage_times(s, self.eta)
        ov = ov0
        y_prev2, y_prev = y0, y0 + (mut[1] * h) * v0
        finite = s > 1 or bool(np.isfinite(y_prev).all())  # with s > 1 the last stage's pass says it
        for j in range(2, s + 1):
            try:
                f = self.velocities(y_prev, time + c[j - 1] * h)
            except SimulationError as exc:
                raise _Rejected(f"stage {j - 1}: {exc}") from None
            ov = max(ov, self.max_overlap)
            y_prev2, (y_prev, finite) = y_prev, stage_combination(mu[j], y_prev, nu[j], y_prev2, mut[j] * h, f)
        y1 = y_prev
        if not finite:
            raise _Rejected("non-finite end state")
        pairs1 = self.contacts.update(y1)
        ov_end = self.model.max_overlap(y1, pairs1)
        ov = max(ov, ov_end)
        if ov > MAX_OVERLAP or (ov_end > self.overlap_factor * ov0 and ov_end > self.overlap_floor):
            raise _Rejected(f"overlap grew from {ov0:.3g} to {ov_end:.3g} over the step")
        reach = self.model.contact_range
        disp = max(near_pair_displacement(y0, y0, y1, pairs0, reach), near_pair_displacement(y1, y0, y1, pairs1, reach))
        if band0 is not None:
            band = band0 | self._wall_band(y1)
            if band.any():
                d = y1[band, -1] - y0[band, -1]
                disp = max(disp, float(np.max(np.abs(d))))
        if disp > self.reject_factor * self.delta:
            raise _Rejected(f"displacement {disp:.3g} > {self.reject_factor:g} delta")
        return y1, disp, s, ov

    def _step(self, y0: NDArray[np.float64], time: float, limit: float) -> tuple[NDArray[np.float64], float]:
        """One accepted step of at most ``limit``: (new positions, its length)."""
        v0 = self.velocities(y0, time)
        ov0 = self.max_overlap
        if self.n_steps % self.power_every == 0:
            self.power_update(y0, time)
        pairs0 = self.contacts.update(y0)
        band0 = self._wall_band(y0)
        while True:
            wanted = min(self.h, self.h_max)
            h_adapt = self._fitted(wanted)
            shortened = limit <= h_adapt
            h = limit if shortened else h_adapt
            if h_adapt < self.h_min:  # the flow's step; a step cut short to land on a frame may be any length
                raise SimulationError(
                    f"the RKC step fell to {h:.3g} (below h_min = {self.h_min:g}) at t = {time:.6g} after "
                    f"{self.n_rejected} rejected steps: the flow is too fast for delta = {self.delta:g}; "
                    "lower delta or check the configuration"
                )
            try:
                y1, disp, s, ov = self._trial(y0, v0, ov0, pairs0, band0, h, time)
                break
            except _Rejected:
                self.n_rejected += 1
                self.h = min(self.h, 0.5 * h)
                if 0.5 * h < self.h_min:
                    raise SimulationError(
                        f"the RKC step fell to {0.5 * h:.3g} (below h_min = {self.h_min:g}) at t = {time:.6g} after "
                        f"{self.n_rejected} rejected steps: the steps keep failing their checks; lower delta or "
                        "check the configuration"
                    ) from None
        ratio = self.delta / disp if disp > 0 else math.inf
        if shortened and h < h_adapt:  # a step cut to land on a frame: only a too-large one lowers h
            if ratio < 1.0:
                self.h = min(self.h, h * ratio)
        else:  # the wanted step grows from itself (not from a stage-fitted shorter step) by at most `growth`
            self.h = min(wanted * self.growth, h * ratio, self.h_max)
        self.n_steps += 1
        self.n_stages += s
        self.peak_overlap = max(self.peak_overlap, ov)
        return y1, h

    def advance(self, positions: NDArray[np.float64], time: float, duration: float) -> NDArray[np.float64]:
        elapsed = 0.0
        y = positions
        while duration - elapsed > 0:
            remaining = duration - elapsed
            y, h = self._step(y, time + elapsed, remaining)
            if h >= remaining:  # the last, shortened step
                break
            elapsed += h
        return y

    # ------------------------------------------------------------------ checkpoints

    def counters(self) -> dict[str, float]:
        return {**super().counters(), "n_power": self.n_power, "n_rejected": self.n_rejected}

    def state(self) -> dict:
        return {**super().state(), "h": self.h, "lambda_hat": self.lambda_hat, "u": self.u.copy()}

    def _vector_shape(self) -> tuple[int, ...]:
        return self.u.shape

    def restore(self, state: dict) -> None:
        super().restore(state)  # checks the whole state (step, estimate, vector, counts) before taking any of it
        self.n_power = int(state["n_power"])
        self.n_rejected = int(state["n_rejected"])
        self.h = float(state["h"])
        self.lambda_hat = float(state["lambda_hat"])
        self.u = np.array(state["u"], dtype=np.float64)
