"""Frontal angle (paper §4.3, Fig. 10) and head–tail thickness (§3.3) in the x–z plane."""

from __future__ import annotations

import math

import numpy as np
import pytest

from powdercloud.analysis import angle


def wedge(alpha_deg: float, height: float = 30.0, length: float = 60.0, toe=(0.0, 1.0), spacing: float = 2.0) -> np.ndarray:
    """Hexagonally packed wedge on the slope whose front face rises at ``alpha_deg`` from the toe.

    The lattice is oriented with one lattice direction along the face, so the face is a row of
    touching particles; the packing fills the region behind the face (x below the face line), above
    the slope (z >= 1, the particles' radius) and below ``height``.
    """
    a = math.radians(alpha_deg)
    d = np.array([-math.cos(a), math.sin(a)])  # up the face
    e2 = np.array([d[0] * math.cos(math.pi / 3) - d[1] * math.sin(math.pi / 3), d[0] * math.sin(math.pi / 3) + d[1] * math.cos(math.pi / 3)])
    normal = np.array([-d[1], d[0]])  # into the flow (behind the face)
    k = np.arange(-80, 81)
    i, j = np.meshgrid(k, k)
    pts = np.asarray(toe) + spacing * (i.ravel()[:, None] * d + j.ravel()[:, None] * e2)
    behind = (pts - np.asarray(toe)) @ normal >= -1e-9
    keep = behind & (pts[:, 1] >= 1.0 - 1e-9) & (pts[:, 1] <= height) & (pts[:, 0] >= toe[0] - length)
    return pts[keep]


@pytest.mark.parametrize("alpha", [30.0, 60.0, 90.0])
def test_packed_wedges_give_their_frontal_angle(alpha):
    pos = wedge(alpha)
    fa = angle.frontal_angle(pos)
    assert fa.phi_f == pytest.approx(alpha, abs=2.0)
    assert len(fa.chain) >= 5
    # the chain climbs the face: every step rises, and it ends near the top of the wedge
    z = pos[fa.chain, 1]
    assert np.all(np.diff(z) > 0)
    assert z[-1] > 30.0 - 2.0


@pytest.mark.parametrize("alpha", [30.0, 60.0, 90.0])
def test_rough_wedges_give_their_frontal_angle(alpha):
    rng = np.random.default_rng(int(alpha))
    pos = wedge(alpha)
    pos = pos + rng.uniform(-0.1, 0.1, size=pos.shape)  # positions off the lattice by up to 0.1 a_p
    toe = int(np.argmin(np.linalg.norm(pos - [0.0, 1.0], axis=1)))
    if alpha == 90.0:
        # on a vertical rough face the forefront particle could be anywhere up the face (the chain
        # then starts there); put the toe ahead so the whole face is measured
        pos[toe, 0] += 0.2
    fa = angle.frontal_angle(pos)
    assert fa.chain[0] == toe
    assert fa.phi_f == pytest.approx(alpha, abs=2.0)


def test_rough_vertical_face_starts_where_the_forefront_particle_is():
    pos = wedge(90.0)
    face = np.flatnonzero(np.abs(pos[:, 0]) < 1e-6)
    mid = face[np.argsort(pos[face, 1])[len(face) // 2]]
    pos[mid, 0] += 0.02  # the forefront particle half-way up the face
    fa = angle.frontal_angle(pos)
    assert fa.chain[0] == mid
    assert np.all(pos[fa.chain, 1] >= pos[mid, 1])
    # half the face, plus the steps the chain takes back over the jagged top: still near 90 deg
    assert fa.phi_f == pytest.approx(90.0, abs=5.0)


def test_raised_nose_leaves_the_particles_below_out():
    # a 60 deg wedge whose two lowest rows are cut back 3 a_p: the forefront particle sits above the slope
    pos = wedge(60.0)
    low = pos[:, 1] < 4.0
    pos = np.vstack([pos[~low], pos[low] - [3.0, 0.0]])
    fa = angle.frontal_angle(pos)
    tip = pos[fa.chain[0]]
    assert tip[1] > 3.0
    assert fa.chain[0] == int(np.argmax(pos[:, 0]))
    assert np.all(pos[fa.chain, 1] >= tip[1])
    assert len(fa.excluded) > 0 and np.all(pos[fa.excluded, 1] < tip[1])
    assert not set(fa.excluded) & set(fa.chain)
    assert fa.phi_f == pytest.approx(60.0, abs=2.0)


def test_chain_rule_takes_the_outermost_higher_neighbour_and_stops_at_the_top():
    pos = np.array(
        [
            [0.0, 0.0],  # the start, given explicitly
            [math.sqrt(3), 1.0],  # A: 30 deg, r = 2
            [0.0, 2.0],  # B: 90 deg, r = 2
            [-math.sqrt(3), 1.0],  # C: 150 deg, r = 2
            [6.0, 0.5],  # D: furthest ahead, isolated
            [0.5, -1.0],  # below the start: never taken
        ]
    )
    chain = angle.surface_chain(pos, start=0)
    # from the start: A (smallest angle among higher neighbours within 3); from A: B (C is not higher);
    # from B: nothing higher within 3 a_p
    assert chain.tolist() == [0, 1, 2]
    # by default the chain starts at the particle of largest x (here D), which has no neighbour at all
    assert angle.surface_chain(pos).tolist() == [4]
    assert math.isnan(angle.frontal_angle(pos).phi_f)


def test_fit_handles_vertical_and_overhanging_lines():
    z = np.arange(6.0)
    assert angle.fit_frontal_angle(np.column_stack([np.zeros(6), z]))[0] == pytest.approx(90.0)
    for alpha in (20.0, 45.0, 75.0, 110.0, 150.0):
        a = math.radians(alpha)
        pts = np.column_stack([-z * math.cos(a), z * math.sin(a)])
        phi, centre, direction = angle.fit_frontal_angle(pts[::-1])
        assert phi == pytest.approx(alpha)
        assert direction[1] > 0
    assert math.isnan(angle.fit_frontal_angle([[1.0, 2.0]])[0])


def test_thickness_ratio_of_a_head_and_tail():
    # tail: two layers (top at 4 a_p) over x in [0, 80); head: ten layers (top at 20 a_p) over [80, 100]
    xs = np.arange(0.0, 100.1, 2.0)
    pts = []
    for x in xs:
        layers = 10 if x >= 80 else 2
        pts += [(x, 1.0 + 2.0 * k) for k in range(layers)]
    pos = np.array(pts)
    th = angle.thickness_ratio(pos, np.ones(len(pos)))
    assert th.head == pytest.approx(20.0)
    assert th.tail == pytest.approx(4.0)
    assert th.ratio == pytest.approx(5.0)
    xc, h = angle.top_profile(pos, np.ones(len(pos)))
    assert np.all(np.diff(xc) > 0) and h.max() == pytest.approx(20.0)


@pytest.mark.slow
def test_triangle_initial_state_and_run_give_finite_measurements():
    from powdercloud import setups, simulation
    from powdercloud.params import PhysicalParams

    p = PhysicalParams(a_p=5e-3)
    c = setups.triangle(n=150, params=p, seed=3)
    tr = simulation.simulate(c, p, 1500 * 4 * p.time_unit, 500 * 4 * p.time_unit)
    last = tr.frames[-1].positions
    fa = angle.frontal_angle(last)
    assert fa.chain[0] == int(np.argmax(last[:, 0]))
    th = angle.thickness_ratio(last, c.radii)
    assert th.head > th.tail > 0
