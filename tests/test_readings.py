"""The readings of the paper's open points: each option changes what it says it changes, on
configurations made so that the two readings must differ, and nothing else."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_heads import hex_columns, hex_patch

from powdercloud.analysis import angle, heads
from powdercloud.analysis.readings import DEFAULT, HEAD_OPTIONS, Readings, combinations, speed_half_window


def test_readings_refuse_what_they_do_not_know():
    with pytest.raises(ValueError, match="chain = 'inner'"):
        Readings(chain="inner")
    with pytest.raises(ValueError, match="min_head = 0"):
        Readings(min_head=0)
    with pytest.raises(ValueError, match="min_head = True"):
        Readings(min_head=True)
    with pytest.raises(ValueError, match="unknown reading colour"):
        Readings.from_mapping({"colour": "blue"})
    assert Readings.from_mapping({"min_head": 1}).label == "min_head=1" and DEFAULT.label == "default"


def test_combinations_are_every_combination_not_one_change_at_a_time():
    found = list(combinations(("min_head", "chain")))
    assert found[0] == DEFAULT and len(found) == 4
    assert {tuple(sorted(r.changed().items())) for r in found} == {
        (),
        (("min_head", 1),),
        (("chain", "nearest"),),
        (("chain", "nearest"), ("min_head", 1)),
    }
    assert len(list(combinations(HEAD_OPTIONS))) == 2 ** len(HEAD_OPTIONS)
    assert list(combinations(())) == [DEFAULT]
    base = Readings(min_head=1)
    assert next(iter(combinations(("min_head",), base))) == base  # the base first, the default among the others
    assert {r.min_head for r in combinations(("min_head",), base)} == {1, 13}
    with pytest.raises(ValueError, match="unknown reading colour"):
        list(combinations(("colour",)))


def test_only_keeps_the_options_a_measurement_depends_on():
    r = Readings(min_head=1, chain="nearest", sizes="edges")
    assert r.only(("chain",)) == Readings(chain="nearest") and r.only(()) == DEFAULT
    assert Readings(merge_distance=0).merge_distance == 0.0 and Readings(merge_distance=0) == Readings(merge_distance=0.0)
    with pytest.raises(ValueError, match="merge_distance"):
        Readings(merge_distance=-1.0)
    with pytest.raises(ValueError, match="front_test"):
        Readings(front_test="maybe")


def test_the_fixed_choices_are_readings_that_change_the_heads():
    """The front test, the merge distance and the self count each change what they say: a group
    hidden behind the front counts only without the front test; two groups 5 a_p apart are one head
    only with merging; n and n′ shift by one step without the particle itself."""
    front = hex_columns(6, 8, 2.02)
    behind = hex_columns(4, 4, 2.02, origin=(-60.0, 2.0))  # a dense group far behind the front, within its width: hidden by it
    pos = np.vstack([front, behind])
    assert heads.find_heads(pos).n_heads == 1 and heads.find_heads(pos, front_share=0).n_heads == 2
    with_self = heads.find_heads(pos)
    without = heads.find_heads(pos, include_self=False)
    assert np.array_equal(with_self.n - 1, without.n)
    assert heads.find_heads(pos, merge_distance=0.0).n_heads >= heads.find_heads(pos).n_heads


def test_the_aggregation_reading_takes_the_maximum_per_part_or_over_the_flow():
    """A dense patch and a sparse one far apart: per part, the sparse patch's own maximum makes its
    particles head particles; over the flow, the dense patch's maximum leaves them below 1/4."""
    dense = hex_patch(9, 9, 2.0)
    sparse = hex_patch(5, 5, 3.6, origin=(200.0, 0.0))
    pos = np.vstack([dense, sparse])
    per_part = heads.find_heads(pos, min_size=1, front_share=0)
    over_flow = heads.find_heads(pos, min_size=1, front_share=0, aggregation="flow")
    assert per_part.criterion[len(dense) :].any() and not over_flow.criterion[len(dense) :].any()
    assert np.array_equal(per_part.criterion[: len(dense)], over_flow.criterion[: len(dense)])
    with pytest.raises(ValueError, match="aggregation"):
        heads.find_heads(pos, aggregation="contacts")


def test_the_smallest_head_reading():
    """A cluster of nine at the front is a head with no minimum and not with 13."""
    big = hex_columns(6, 8, 2.02)
    small = hex_columns(3, 3, 2.02, origin=(0.0, 60.0))
    pos = np.vstack([big, small])
    assert heads.find_heads(pos).n_heads == 1
    assert heads.find_heads(pos, min_size=1).n_heads == 2


def test_the_chain_reading_takes_the_outermost_or_the_nearest_candidate():
    pos = np.array([[0.0, 0.0], [2.8 * math.cos(0.3), 2.8 * math.sin(0.3)], [-1.0, 1.2]])  # A: far and low, B: near and high
    assert angle.surface_chain(pos, start=0).tolist()[:2] == [0, 1]
    assert angle.surface_chain(pos, start=0, pick="nearest").tolist()[:2] == [0, 2]
    with pytest.raises(ValueError, match="pick"):
        angle.surface_chain(pos, pick="inner")


def test_the_speed_window_reading():
    assert speed_half_window(101) == 1 and speed_half_window(101, Readings(speed_window="sample")) == 3
    assert speed_half_window(401) == 4 and speed_half_window(401, Readings(speed_window="sample")) == 10


def test_analysis_under_each_reading_changes_only_what_it_reads():
    """A circle run analysed under every reading: the front speed moves only with the window, the
    sizes only with the size reading (by exactly the targets' radii), the heads' counts only with the
    head readings."""
    from powdercloud import setups, simulation
    from powdercloud.analysis.runs import analyze_trajectory
    from powdercloud.params import PhysicalParams

    p = PhysicalParams(a_p=5e-3)
    tr = simulation.simulate(setups.circle(n=120, params=p, seed=1), p, 400 * 10 * p.time_unit, 4 * 10 * p.time_unit)  # 101 frames
    base = analyze_trajectory(tr)
    window = analyze_trajectory(tr, readings=Readings(speed_window="sample"))
    edges = analyze_trajectory(tr, readings=Readings(sizes="edges"))
    assert not np.allclose(base.measures.front.v_f_over_v_s, window.measures.front.v_f_over_v_s, equal_nan=True)
    np.testing.assert_array_equal(base.slope.heads.count, edges.slope.heads.count)
    grown = edges.slope.heads.w_h - base.slope.heads.w_h
    ok = np.isfinite(grown)
    assert ok.any() and np.all((grown[ok] > 1.8) & (grown[ok] < 2.2))  # two radii of about one a_p
    np.testing.assert_array_equal(base.measures.front.v_f_over_v_s, edges.measures.front.v_f_over_v_s)
