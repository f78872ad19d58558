"""The compiled passes of the RKC step give exactly the numbers of the array expressions they replace.

Each pass (powdercloud.integrators.fused, the contacts' overlap and mask in powdercloud.forces, the
Verlet list's test in powdercloud.neighbors, the sliced subset of a mobility operator) claims the
same operations in the same order as the numpy code it stands for, so that a run in a plane is the same to
the last bit.  The references here are those numpy expressions, compared with ``array_equal``, not
within a tolerance (with squared lengths summed in coordinate order, as the passes and the former
compiled loops do; numpy's einsum, which the former step rule used, adds three as (x + z) + y).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from powdercloud.arrays import rows_at
from powdercloud.forces import contact_forces, in_contact, max_overlap
from powdercloud.integrators.fused import near_pair_displacement, stage_combination
from powdercloud.mobility import make_mobility
from powdercloud.mobility.direct import _split
from powdercloud.neighbors import VerletList, _moved_beyond, pairs_within

seeds = st.integers(0, 2**32 - 1)


def packed(rng: np.random.Generator, n: int, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """n particles of radius about 1 in a box small enough that many touch (some touch z = 0)."""
    side = (n * 3.0) ** (1.0 / dim)
    return rng.uniform(0, side, size=(n, dim)), 1.0 + 0.05 * rng.uniform(-1, 1, n)


@given(seed=seeds, dim=st.sampled_from([1, 2, 3, 4]))
@settings(max_examples=20)
def test_stage_combination_is_the_array_expression(seed, dim):
    rng = np.random.default_rng(seed)
    y1, y2 = rng.normal(size=(50, dim)), rng.normal(size=(50, dim))
    f = np.ascontiguousarray(rng.normal(size=(dim, 50))).T  # velocities come component-major
    a, b, c = rng.normal(size=3)
    out, finite = stage_combination(a, y1, b, y2, c, f)
    assert np.array_equal(out, a * y1 + b * y2 + c * f) and finite


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_stage_combination_reports_a_non_finite_entry(bad):
    y = np.ones((10, 2))
    f = np.zeros((10, 2))
    f[7, 1] = bad
    assert stage_combination(1.0, y, 0.0, y, 1.0, f)[1] is False
    assert stage_combination(1.0, y, 0.0, y, 1.0, np.zeros((10, 2)))[1] is True


def squared_lengths(v):
    """``sum_k v[:, k]**2`` added in coordinate order."""
    out = v[:, 0] * v[:, 0]
    for k in range(1, v.shape[1]):
        out = out + v[:, k] * v[:, k]
    return out


def reference_displacement(at, y0, y1, pairs, reach):
    """The step rule's former numpy code, its squared lengths summed in coordinate order: near pairs by
    distance at ``at``, then the largest |d_j - d_i|."""
    near = pairs[squared_lengths(at[pairs[:, 1]] - at[pairs[:, 0]]) < reach**2]
    if not len(near):
        return 0.0
    d = y1 - y0
    dd = d[near[:, 1]] - d[near[:, 0]]
    return float(np.sqrt(np.max(squared_lengths(dd))))


@given(seed=seeds, dim=st.sampled_from([2, 3]))
@settings(max_examples=20)
def test_near_pair_displacement_is_the_array_expression(seed, dim):
    rng = np.random.default_rng(seed)
    y0, _ = packed(rng, 60, dim)
    y1 = y0 + 0.05 * rng.normal(size=y0.shape)
    pairs = pairs_within(y0, 3.0)
    for at in (y0, y1):
        assert near_pair_displacement(at, y0, y1, pairs, 2.1) == reference_displacement(at, y0, y1, pairs, 2.1)
    assert near_pair_displacement(y0, y0, y1, pairs, 1e-9) == 0.0  # no pair is that close


def test_rows_at_is_fancy_assignment():
    rng = np.random.default_rng(3)
    idx = np.sort(rng.choice(40, 15, replace=False))
    values = rng.normal(size=(15, 3))
    expected = np.zeros((40, 3))
    expected[idx] = values
    assert np.array_equal(rows_at(values, idx, 40), expected)


def reference_in_contact(pos, radii, pairs, wall):
    """The mask's former numpy code."""
    out = np.zeros(len(pos), dtype=bool)
    r2 = squared_lengths(pos[pairs[:, 1]] - pos[pairs[:, 0]])
    touch = r2 < (radii[pairs[:, 0]] + radii[pairs[:, 1]]) ** 2
    out[pairs[touch, 0]] = out[pairs[touch, 1]] = True
    if wall:
        out |= pos[:, -1] < radii
    return out


def reference_overlap(pos, radii, wall):
    """The largest overlap by brute force over all pairs, in numpy."""
    d = np.sqrt(np.sum((pos[:, None, :] - pos[None, :, :]) ** 2, axis=-1))
    reach = radii[:, None] + radii[None, :]
    i, j = np.triu_indices(len(pos), 1)
    touching = d[i, j] < reach[i, j]
    largest = float(np.max(reach[i, j][touching] - d[i, j][touching], initial=0.0))
    if wall:
        largest = max(largest, float(np.max(radii - pos[:, -1], initial=0.0)))
    return largest


@given(seed=seeds, dim=st.sampled_from([1, 2, 3]), wall=st.booleans())
@settings(max_examples=20)
def test_overlap_and_mask_are_those_of_numpy(seed, dim, wall):
    """max_overlap and in_contact against numpy, in every dimension (2 and 3 take the unrolled path, 1
    the general one); the overlap is also contact_forces' second result."""
    rng = np.random.default_rng(seed)
    pos, radii = packed(rng, 40, dim)
    pairs = pairs_within(pos, 2.2)
    assert max_overlap(pos, radii, pairs, wall) == pytest.approx(reference_overlap(pos, radii, wall), rel=1e-12, abs=1e-15)
    assert max_overlap(pos, radii, pairs, wall) == contact_forces(pos, radii, pairs, wall)[1]
    assert np.array_equal(in_contact(pos, radii, pairs, wall), reference_in_contact(pos, radii, pairs, wall))


def test_no_pairs_and_a_position_that_is_not_a_number():
    """With no pairs nothing touches but the slope; a NaN position touches nothing (as numpy's ``<``)."""
    pos = np.array([[0.0, 0.5], [1.5, 1.0], [np.nan, 3.0]])
    radii = np.ones(3)
    none = np.empty((0, 2), dtype=np.int64)
    assert max_overlap(pos, radii, none, False) == 0.0 and not in_contact(pos, radii, none, False).any()
    assert max_overlap(pos, radii, none, True) == 0.5 and in_contact(pos, radii, none, True).tolist() == [True, False, False]
    pairs = np.array([[0, 1], [0, 2], [1, 2]])
    assert in_contact(pos, radii, pairs, False).tolist() == reference_in_contact(pos, radii, pairs, False).tolist() == [True, True, False]
    assert near_pair_displacement(pos, pos, pos + 1.0, none, 2.1) == 0.0


def reference_moved(a, b, limit2):
    """The Verlet list's former test: the smaller of the largest squared distance from the midrange and
    from zero, against the limit."""
    d = a - b
    centre = 0.5 * (d.min(axis=0) + d.max(axis=0))
    return min(float(np.max(np.sum((d - centre) ** 2, axis=1))), float(np.max(np.sum(d * d, axis=1)))) > limit2


@given(seed=seeds, dim=st.sampled_from([2, 3]), scale=st.sampled_from([0.01, 0.2, 1.0, 5.0]))
@settings(max_examples=30)
def test_the_verlet_test_decides_as_before(seed, dim, scale):
    """The half-range shortcut never changes the decision (translations, stretches and single moves)."""
    rng = np.random.default_rng(seed)
    b = rng.uniform(0, 30, size=(80, dim))
    for a in (b + scale * rng.normal(size=b.shape), b + 40.0 + scale * rng.normal(size=b.shape), b * (1 + 0.01 * scale)):
        for limit2 in (0.01, 0.25, 1.0):
            assert _moved_beyond(a, b, limit2) == reference_moved(a, b, limit2)


def test_the_verlet_list_checks_positions_changed_in_place():
    """Asking twice about the same positions does not test or rebuild again; positions changed in place
    since are tested (the list compares values, not the array's identity)."""
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 10, size=(50, 2))
    vl = VerletList(2.1, 0.6)
    first = vl.update(pos)
    assert vl.update(pos) is first and vl.n_builds == 1
    pos[0] += 5.0  # in place, far beyond skin / 2
    vl.update(pos)
    assert vl.n_builds == 2


@pytest.mark.parametrize("backend", ["numba", "auto"])
@pytest.mark.parametrize("kernel", ["paper", "rpy"])
@pytest.mark.parametrize("precision", ["mixed", "double"])
def test_a_sliced_subset_is_the_operator_built_on_it(backend, kernel, precision):
    """The subset of a direct sum (its per-particle values sliced) gives the product of an operator
    built anew on the subset's radii, to the last bit."""
    rng = np.random.default_rng(1)
    pos, radii = packed(rng, 120, 3)
    idx = np.sort(rng.choice(120, 47, replace=False))
    op = make_mobility(radii, 3, kernel, backend, precision=precision)
    fresh = make_mobility(radii[idx], 3, kernel, backend, precision=precision)
    sub = op.subset(idx)
    forces = rng.normal(size=(47, 3))
    assert sub.n == 47 and op.n == 120
    assert np.array_equal(sub.apply(pos[idx], forces), fresh.apply(pos[idx], forces))
    whole = rng.normal(size=(120, 3))
    assert np.array_equal(
        op.apply(pos, whole), make_mobility(radii, 3, kernel, backend, precision=precision).apply(pos, whole)
    )  # the parent is untouched


def test_split_gives_the_high_and_low_parts():
    rng = np.random.default_rng(2)
    pos, forces = rng.uniform(-1e3, 1e3, size=(30, 3)), rng.normal(size=(30, 3))
    high, low, f, f32 = _split(pos, forces)
    assert np.array_equal(high, pos.T.astype(np.float32))
    assert np.array_equal(low, (pos.T - pos.T.astype(np.float32)).astype(np.float32))
    assert np.array_equal(f, forces.T) and np.array_equal(f32, forces.T.astype(np.float32))
