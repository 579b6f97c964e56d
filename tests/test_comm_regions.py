"""The broadcast model and the voronoi partitioner on hand-worked cases."""

import numpy as np

from mazex.core.regions import label_map, merge_groups, voronoi_owner


def test_broadcast_two_agents_hand_case(registry):
    comm = registry.create("comm", "broadcast")
    comm.setup(7, 7)
    assert comm.range == 1  # max(7, 7) // 4
    known = np.full((1, 2, 7, 7), -1, dtype=np.int8)
    known[0, 0, 1, 1] = 0
    known[0, 1, 5, 5] = 1
    known[0, 1, 1, 1] = 1  # conflicting: agent 0 already knows (1, 1), so it keeps its value
    pos = np.array([[[2, 2], [2, 3]]])
    bits = comm.exchange(known, pos, np.array([True]))
    # both ordered pairs exchange: 2 * (2 bits * 49 cells) = 4 * rows * cols
    assert bits.tolist() == [4 * 7 * 7]
    assert known[0, 0, 5, 5] == 1 and known[0, 0, 1, 1] == 0
    assert known[0, 1, 1, 1] == 1
    for a in range(2):
        assert known[0, a, 2, 2] == 2 and known[0, a, 2, 3] == 2
    # out of range: no exchange, no cost, each only marks itself
    pos = np.array([[[1, 1], [5, 5]]])
    bits = comm.exchange(known, pos, np.array([True]))
    assert bits.tolist() == [0]
    assert known[0, 0, 2, 2] == 0 and known[0, 0, 1, 1] == 2 and known[0, 0, 5, 5] == 1


def test_broadcast_range_parameter(registry):
    comm = registry.create("comm", "broadcast", {"range": "3"})
    comm.setup(31, 31)
    assert comm.range == 3
    comm = registry.create("comm", "broadcast")
    comm.setup(31, 31)
    assert comm.range == 7


def test_voronoi_start_regions_hand_case():
    interior = np.zeros((5, 7), dtype=bool)
    interior[1:-1, 1:-1] = True
    owner = voronoi_owner(interior, np.array([[[1, 1], [3, 5]]]))[0]
    expected = np.array([
        [-1, -1, -1, -1, -1, -1, -1],
        [-1, 0, 0, 0, 0, 1, -1],   # (1,4): distance 3 to both -> lowest index 0? no: 3 vs 3 -> 0
        [-1, 0, 0, 0, 1, 1, -1],   # (2,3): 3 vs 3 -> 0; (2,4): 4 vs 2 -> 1
        [-1, 0, 0, 1, 1, 1, -1],   # (3,2): 3 vs 3 -> 0; (3,3): 4 vs 2 -> 1
        [-1, -1, -1, -1, -1, -1, -1],
    ])
    assert np.array_equal(owner, expected)


def test_merge_groups_hand_case():
    # three agents; 0-1 in range, 1-2 in range, 0-2 not: agent 0's group {0, 1}; agent 1's group
    # {1, 0} ({2} is not in range of 0); agent 2's group {2, 1} (1 in range of 2)
    region = np.zeros((1, 3, 1, 3), dtype=bool)
    region[0, 0, 0, 0] = region[0, 1, 0, 1] = region[0, 2, 0, 2] = True
    inr = np.array([[[1, 1, 0], [1, 1, 1], [0, 1, 1]]], dtype=bool)
    merge_groups(region, inr, np.array([True]))
    # after agent 0: 0 and 1 hold {0, 1}; after agent 1: same; after agent 2: 1 and 2 hold {0,1,2}
    assert region[0, 0, 0].tolist() == [True, True, False]
    assert region[0, 1, 0].tolist() == [True, True, True]
    assert region[0, 2, 0].tolist() == [True, True, True]
    labels = label_map(region, np.array([[[0, 1, 2]]], dtype=np.int16))
    assert labels[0, 0].tolist() == [0, 0, 1]


def test_merge_skips_inactive_runs():
    region = np.zeros((2, 2, 1, 2), dtype=bool)
    region[:, 0, 0, 0] = region[:, 1, 0, 1] = True
    inr = np.ones((2, 2, 2), dtype=bool)
    merge_groups(region, inr, np.array([True, False]))
    assert region[0].all() and region[1].sum() == 2
