"""Heads (paper §4.1, Eq. 6, Fig. 8): indices, criterion, separate heads, sizes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from powdercloud.analysis import heads


def hex_patch(rows: int, cols: int, spacing: float, origin=(0.0, 0.0)) -> np.ndarray:
    """Hexagonal lattice with rows along x (spacing ``spacing``), stacked in y at spacing*sqrt(3)/2."""
    pts = []
    for j in range(rows):
        for i in range(cols):
            pts.append((origin[0] + spacing * (i + 0.5 * (j % 2)), origin[1] + spacing * math.sqrt(3) / 2 * j))
    return np.array(pts)


def hex_columns(n_x: int, n_y: int, spacing: float, origin=(0.0, 0.0)) -> np.ndarray:
    """Hexagonal lattice with columns along y (spacing ``spacing``): y extent is exactly
    (n_y - 1) * spacing + spacing / 2, x extent (n_x - 1) * spacing * sqrt(3)/2."""
    pts = []
    for i in range(n_x):
        for j in range(n_y):
            pts.append((origin[0] + spacing * math.sqrt(3) / 2 * i, origin[1] + spacing * (j + 0.5 * (i % 2))))
    return np.array(pts)


def nearest(pos: np.ndarray, point) -> int:
    return int(np.argmin(np.linalg.norm(pos - np.asarray(point), axis=1)))


# ----------------------------------------------------------------------------- Eq. 6


def test_hexagonal_interior_values_by_hand():
    # spacing 2.02 a_p (just apart): shells at 2.02 (6), 3.50 (6), 4.04 (6, outside r < 4):
    # n = 1 + 6 + 6 = 13 and, deep inside, n' = 13 * 13 = 169.
    pos = hex_patch(21, 21, 2.02)
    n, n_prime, _ = heads.density_indices(pos)
    centre = nearest(pos, pos.mean(axis=0))
    assert n[centre] == 13
    assert n_prime[centre] == 169
    # the particle itself left out: 12 neighbours, each with 12
    assert heads.neighbour_counts(pos, include_self=False)[centre] == 12
    assert heads.quasi_local_density(pos, include_self=False)[centre] == 144


def test_hexagonal_compressed_values_by_hand():
    # spacing 1.98 a_p (slightly overlapping, as in a head): the third shell at 3.96 < 4 counts too:
    # n = 1 + 6 + 6 + 6 = 19 and n' = 19 * 19 = 361.
    pos = hex_patch(21, 21, 1.98)
    n, n_prime, _ = heads.density_indices(pos)
    centre = nearest(pos, pos.mean(axis=0))
    assert (n[centre], n_prime[centre]) == (19, 361)


def test_hexagonal_straight_edge_values_by_hand():
    # Edge row of a patch (rows along x, patch below): self + 2 in the row + 2 below at 2.02 + 3 below
    # at 3.50 -> n = 8.  n' = 8 (self) + 2*8 (row) + 4*12 (second row, each n = 12) + 13 (third row) = 85.
    pos = hex_patch(21, 31, 2.02)
    n, n_prime, _ = heads.density_indices(pos)
    top = pos[:, 1].max()
    edge = np.flatnonzero(np.isclose(pos[:, 1], top))
    mid = edge[np.argmin(np.abs(pos[edge, 0] - pos[edge, 0].mean()))]
    assert n[mid] == 8
    assert n_prime[mid] == 85


def test_counting_radius_is_strict():
    pos = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.999]])
    n = heads.neighbour_counts(pos)
    assert n.tolist() == [2, 1, 2]


# ----------------------------------------------------------------------------- criterion and parts


def test_criterion_is_relative_to_each_part():
    # a dense patch and, far away, a sparse line: each part has its own maximum
    dense = hex_patch(9, 9, 2.0)
    line = np.column_stack([np.arange(5) * 3.0 + 200.0, np.zeros(5)])
    pos = np.vstack([dense, line])
    n, n_prime, pairs = heads.density_indices(pos)
    parts = heads.aggregation_parts(len(pos), pairs)
    assert len(np.unique(parts)) == 2
    crit = heads.relative_criterion(n_prime, parts)
    assert crit[len(dense) :].all()  # the line's own maximum is small
    manual = np.zeros(len(pos), bool)
    for p in np.unique(parts):
        m = parts == p
        manual[m] = n_prime[m] / n_prime[m].max() > 0.25
    assert np.array_equal(crit, manual)


def test_two_separated_blobs_give_two_heads_with_their_widths():
    s = 2.02
    a = hex_columns(6, 10, s, origin=(100.0, 0.0))  # width 9.5 s
    b = hex_columns(6, 15, s, origin=(100.0, 60.0))  # width 14.5 s
    pos = np.vstack([a, b])
    det = heads.find_heads(pos)
    assert det.n_heads == 2
    shapes = heads.measure_heads(pos, det)  # ordered by mean y: a then b
    assert shapes[0].w_h == pytest.approx(9.5 * s, abs=1e-9)
    assert shapes[1].w_h == pytest.approx(14.5 * s, abs=1e-9)
    # flat rear edge: the layer thickness is the x extent of the blob
    assert shapes[0].l_h == pytest.approx(5 * s * math.sqrt(3) / 2, abs=1e-9)
    assert shapes[0].n_particles == len(a) and shapes[1].n_particles == len(b)


def crescent(r_in: float, r_out: float, half_angle_deg: float, dr: float = 2.0, ds: float = 2.05) -> np.ndarray:
    """Crescent facing +x: particles on concentric arcs r_in, r_in + dr, ..., r_out, each spanning
    angles -half..+half at spacing about ``ds`` (arc ends and the nose, angle 0, included exactly).
    Built width 2 r_out sin(half); thickness at the nose r_out - r_in."""
    pts = []
    k_max = int(round((r_out - r_in) / dr))
    h = math.radians(half_angle_deg)
    for k in range(k_max + 1):
        r = r_in + k * (r_out - r_in) / k_max
        m = int(2 * h * r / ds) + 1
        m -= 1 - m % 2  # odd, so that angle 0 is included
        for a in np.linspace(-h, h, m):
            pts.append((r * math.cos(a), r * math.sin(a)))
    return np.array(pts)


@pytest.mark.parametrize("r_in, r_out, half", [(20.0, 30.0, 60.0), (20.0, 30.0, 45.0), (30.0, 40.0, 40.0)])
def test_crescent_measures_back_its_width_and_thickness(r_in, r_out, half):
    pos = crescent(r_in, r_out, half)
    det = heads.find_heads(pos)
    assert det.n_heads == 1
    shape = heads.measure_heads(pos, det)[0]
    assert shape.w_h == pytest.approx(2 * r_out * math.sin(math.radians(half)), abs=1e-6)
    # the inner forefront is the rearmost particle of a 4 a_p bin, up to 4 a_p off the centre line, where
    # the concave edge has sagged back by at most 4^2 / (2 r_in) < 0.5 a_p
    assert shape.l_h == pytest.approx(r_out - r_in, abs=0.5)
    inner = pos[shape.targets.inner]
    assert np.linalg.norm(inner) == pytest.approx(r_in)
    assert pos[shape.targets.outer].tolist() == pytest.approx([r_out, 0.0])
    assert shape.aspect == pytest.approx(shape.w_h / shape.l_h)


def test_horn_cut_off_by_a_density_dip_stays_part_of_the_head():
    # a crescent whose horn is separated from the body by a gap wider than 4 a_p but under 8 a_p:
    # one head (the dip is narrower than the reach of n'), not two
    # (only the outermost arc bridges the gap, a sparse chain that keeps one aggregation part)
    pos = crescent(20.0, 30.0, 60.0)
    ang = np.degrees(np.arctan2(pos[:, 1], pos[:, 0]))
    r = np.linalg.norm(pos, axis=1)
    cut = (ang > 36.0) & (ang < 47.0) & (r < 29.0)
    pos = pos[~cut]
    n, n_prime, pairs = heads.density_indices(pos)
    assert heads.aggregation_parts(len(pos), pairs).max() == 0  # one aggregation part
    split = heads.group_components(heads.relative_criterion(n_prime, np.zeros(len(pos), int)), pairs)
    assert split.max() == 1  # the criterion alone splits it in two groups...
    det = heads.find_heads(pos)
    assert det.n_heads == 1  # ...which are one head
    assert heads.find_heads(pos, merge_distance=0).n_heads == 2


def test_tail_fragments_and_small_clusters_are_not_heads():
    s = 2.02
    head = crescent(20.0, 30.0, 60.0) + np.array([100.0, 0.0])
    # tail fragments: dense patches of 24 particles behind the head, in its lateral band, each its own part
    frags = [hex_columns(4, 6, s, origin=(60.0 - 25.0 * k, -10.0 + 7.0 * k)) for k in range(3)]
    # small clusters (< 13 particles) beside the front: too small to be heads
    small = [hex_columns(3, 3, s, origin=(120.0, 60.0)), hex_columns(2, 4, s, origin=(125.0, -70.0))]
    pos = np.vstack([head] + frags + small)
    det = heads.find_heads(pos)
    assert det.n_heads == 1
    assert set(det.heads[0]) <= set(range(len(head))) and len(det.heads[0]) > 0.95 * len(head)
    reasons = sorted(det.rejected.values())
    assert reasons.count("behind") == 3 and reasons.count("small") == 2
    # a per-cluster threshold alone (no size or front test) would call every cluster a head
    naive = heads.find_heads(pos, min_size=0, front_share=0)
    assert naive.n_heads == 6


def test_front_test_tolerates_a_neighbour_head_overlapping_an_edge():
    s = 2.02
    lead = hex_columns(6, 12, s, origin=(120.0, 20.0))  # y in [20, 43]
    lag = hex_columns(6, 12, s, origin=(90.0, -2.0))  # y in [-2, 21]: two lateral bins under the leader
    pos = np.vstack([lead, lag])
    det = heads.find_heads(pos)
    assert det.n_heads == 2


def test_heads_by_n_and_by_n_prime_differ_on_a_sparse_trail():
    # A dense blob with a loose two-line trail attached behind it (Fig. 8a vs 8b).  Trail particles
    # have n = 6 (> 1/4 of the blob's n_max = 13) but n' of about 36 (< 1/4 of n'_max = 169): by n the
    # head extends backward along the trail, by n' it stays at the front.
    s = 2.02
    blob = hex_columns(8, 12, s, origin=(100.0, 0.0))
    xs = 100.0 - 3.0 * np.arange(1, 25)
    trail = np.vstack([np.column_stack([xs, np.full(len(xs), 9.0)]), np.column_stack([xs, np.full(len(xs), 11.5)])])
    pos = np.vstack([blob, trail])
    by_n = heads.find_heads(pos, index="n")
    by_np = heads.find_heads(pos, index="n_prime")
    assert by_n.n_heads == 1 and by_np.n_heads == 1
    far = len(blob) + np.flatnonzero(trail[:, 0] < 88.0)
    assert by_n.in_head[far].all()
    assert not by_np.in_head[far].any()
    assert by_np.in_head[: len(blob)].mean() > 0.9


def test_head_shape_of_a_single_particle_and_errors():
    pos = np.array([[0.0, 0.0], [5.0, 5.0]])
    s = heads.head_shape(pos, [1])
    assert (s.w_h, s.l_h, s.n_particles) == (0.0, 0.0, 1)
    with pytest.raises(ValueError):
        heads.head_shape(pos, [])
    with pytest.raises(ValueError):
        heads.find_heads(np.zeros((3, 3)))
    with pytest.raises(ValueError):
        heads.find_heads(pos, index="density")


# ----------------------------------------------------------------------------- a real run


def test_circle_run_forms_one_head_at_every_frame():
    from powdercloud import setups, simulation
    from powdercloud.params import PhysicalParams

    p = PhysicalParams(a_p=5e-3)
    c = setups.circle(n=300, params=p, seed=2)
    tr = simulation.simulate(c, p, 4000 * 10 * p.time_unit, 1000 * 10 * p.time_unit)
    counts, aspects, sizes = [], [], []
    for f in tr.frames:
        det = heads.find_heads(f.positions)
        counts.append(det.n_heads)
        shape = heads.measure_heads(f.positions, det)[0]
        sizes.append(shape.n_particles)
        aspects.append(shape.aspect)
    assert counts == [1] * len(tr.frames)
    # the head loses particles to the tail as it runs (§3.1) and flattens from the round initial disk
    # towards a crescent, wider than thick
    assert sizes[-1] < 0.8 * sizes[0]
    assert aspects[0] < 1.3 < aspects[-1]


# ----------------------------------------------------------------------------- the vectorised forms against direct codings


def _direct_leads_front(pos, members, others, tolerance=4.0, share=0.5, width=4.0):
    """leads_front written out per bin, as first implemented: the reference for the range-maximum form."""
    oth = np.setdiff1d(others, members)
    origin = pos[members, 1].min()
    b_mem = np.floor((pos[members, 1] - origin) / width).astype(int)
    nb = b_mem.max() + 1
    front = np.full(nb, -np.inf)
    np.maximum.at(front, b_mem, pos[members, 0])
    ahead = np.full(nb, -np.inf)
    b_oth = np.floor((pos[oth, 1] - origin) / width).astype(int)
    inside = (b_oth >= 0) & (b_oth < nb)
    np.maximum.at(ahead, b_oth[inside], pos[oth[inside], 0])
    occupied = np.isfinite(front)
    return np.count_nonzero(occupied & ~(ahead > front + tolerance)) >= share * np.count_nonzero(occupied)


def _direct_head_shape(pos, mem, width=4.0):
    """head_shape per head, as first implemented (the reference for head_shapes)."""
    x, y = pos[mem, 0], pos[mem, 1]
    left, right, outer = mem[np.argmin(y)], mem[np.argmax(y)], mem[np.argmax(x)]
    y_lo, y_hi = y.min(), y.max()
    b = np.floor((y - y_lo) / width).astype(int)
    order = np.lexsort((x, b))
    first = np.ones(len(order), dtype=bool)
    first[1:] = b[order][1:] != b[order][:-1]
    rear = order[first]
    centres = y_lo + (b[rear] + 0.5) * width
    central = (centres >= y_lo + (y_hi - y_lo) / 4) & (centres <= y_hi - (y_hi - y_lo) / 4)
    cand = rear[central] if central.any() else rear
    inner = mem[cand[np.argmax(x[cand])]]
    return y_hi - y_lo, pos[outer, 0] - pos[inner, 0], (left, right, outer, inner)


def test_every_groups_front_test_at_once_equals_the_direct_test():
    rng = np.random.default_rng(11)
    for trial in range(20):
        pos = np.round(rng.uniform(0, 80, (400, 2)) * 64) / 64  # on a grid, so that bin edges are hit exactly too
        groups = rng.integers(-1, 12, 400)
        hiders = rng.random(400) < 0.6
        got = heads.fronting_groups(pos, groups, 12, hiders)
        for g in range(12):
            members = np.flatnonzero(groups == g)
            if len(members):
                assert got[g] == _direct_leads_front(pos, members, np.flatnonzero(hiders)), (trial, g)


def test_every_heads_shape_at_once_equals_the_direct_shape():
    rng = np.random.default_rng(12)
    for _ in range(20):
        pos = np.round(rng.uniform(0, 60, (300, 2)) * 16) / 16  # ties in x and y
        labels = rng.integers(-1, 8, 300)
        labels[labels == 7] = 6  # a head may be large
        n = int(labels.max()) + 1
        if any(not np.any(labels == h) for h in range(n)):
            continue
        for h, shape in enumerate(heads.head_shapes(pos, labels, n)):
            w, l_, (left, right, outer, inner) = _direct_head_shape(pos, np.flatnonzero(labels == h))
            assert (shape.w_h, shape.l_h) == (w, l_)
            assert shape.targets == (left, right, outer, inner)


def test_the_grid_equals_each_setting_alone():
    from itertools import product

    pos = np.vstack(
        [
            hex_columns(8, 12, 2.02),
            hex_columns(3, 3, 2.02, origin=(-30.0, 5.0)),
            np.random.default_rng(2).uniform((-80.0, -20.0), (-20.0, 40.0), (150, 2)),
        ]
    )
    settings = [heads.HeadSettings(*s) for s in product((True, False), ("parts", "flow"), (8.0, 0.0), (13, 1), (0.5, 0.0))]
    for s, det in zip(settings, heads.find_heads_grid(pos, settings)):
        alone = heads.find_heads(
            pos,
            include_self=s.include_self,
            aggregation=s.aggregation,
            merge_distance=s.merge_distance,
            min_size=s.min_size,
            front_share=s.front_share,
        )
        assert np.array_equal(det.labels, alone.labels) and det.rejected == alone.rejected
    assert len({heads.find_heads_grid(pos, [s])[0].n_heads for s in settings}) > 1  # the settings do change the heads


def test_components_equal_scipys_labels():
    """The union–find numbering is scipy's (a second implementation): each component numbered by its
    lowest node, on random graphs with repeated edges, self-loops and isolated nodes."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(0)
    assert len(heads.aggregation_parts(0, np.zeros((0, 2), dtype=np.int64))) == 0
    for _ in range(200):
        n = int(rng.integers(1, 200))
        pairs = rng.integers(0, n, size=(int(rng.integers(0, 2 * n)), 2))
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        np.testing.assert_array_equal(heads.aggregation_parts(n, pairs), connected_components(graph, directed=False)[1])
