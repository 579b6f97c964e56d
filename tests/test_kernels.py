"""Taichi kernels against their plain numpy references, and hand-worked cases."""

import numpy as np
import pytest

from mazex.kernels import bfs, heat_field, trace_path, trace_sums
from mazex.kernels import reference as ref

from conftest import broadcast_exchange, broadcast_ref


from conftest import grid_from


def test_bfs_hand_case():
    g = grid_from("""
        #####
        #...#
        #.#.#
        #...#
        #####
    """)
    d = bfs((g == 0)[None], np.array([[1, 1]]))[0]
    assert d[1, 1] == 0 and d[1, 3] == 2 and d[3, 3] == 4 and d[3, 1] == 2
    assert d[2, 2] == -1 and d[0, 0] == -1


def test_bfs_source_below_zero_leaves_grid_unreachable():
    d = bfs(np.ones((2, 4, 4), dtype=np.int8), np.array([[0, 0], [-1, -1]]))
    assert (d[1] == -1).all() and d[0, 3, 3] == 6


@pytest.mark.parametrize("seed", range(5))
def test_bfs_matches_reference(seed):
    rng = np.random.default_rng(seed)
    n, h, w = 6, 9 + seed, 13
    passable = (rng.random((n, h, w)) > 0.35).astype(np.int8)
    src = np.stack([rng.integers(0, h, n), rng.integers(0, w, n)], 1)
    assert np.array_equal(bfs(passable, src), ref.bfs_ref(passable, src))


def test_trace_prefers_down_up_right_left():
    # open 3x3: from (0,0) to (2,2); tracing back from (2,2) takes "up" first (depth-1 neighbour
    # in order down, up, right, left), so the path runs down the right column
    d = bfs(np.ones((1, 3, 3), dtype=np.int8), np.array([[0, 0]]))
    path, first = trace_path(d, np.array([[2, 2]]))
    assert {tuple(x) for x in np.argwhere(path[0])} == {(2, 2), (1, 2), (0, 2), (0, 1), (0, 0)}
    assert tuple(first[0]) == (0, 1)
    sums, first2 = trace_sums(d, np.array([[[2, 2], [0, 0], [0, 1]]]), np.ones((1, 3, 3)))
    assert sums.tolist() == [[5, 1, 2]]
    assert first2[0].tolist() == [[0, 1], [0, 0], [0, 1]]


@pytest.mark.parametrize("seed", range(4))
def test_trace_sums_match_reference(seed):
    rng = np.random.default_rng(100 + seed)
    n, h, w, k = 5, 11, 12, 7
    passable = (rng.random((n, h, w)) > 0.3).astype(np.int8)
    src = np.stack([rng.integers(0, h, n), rng.integers(0, w, n)], 1)
    d = bfs(passable, src)
    tg = np.stack([rng.integers(0, h, (n, k)), rng.integers(0, w, (n, k))], 2)
    tg[0, 0] = -1
    vals = rng.integers(0, 9, (n, h, w))
    s1, f1 = trace_sums(d, tg, vals)
    s2, f2 = ref.trace_sums_ref(d, tg, vals)
    assert np.array_equal(s1, s2) and np.array_equal(f1, f2)


def test_heat_field_hand_case():
    # 1x3 strip: unknown in the middle, free at both ends, alpha 1, S 2, one sweep from 0:
    # middle = (0 + 0 + 2) / (2 + 1); ends = (0 + 0) / (1 + 1)
    m = np.array([[[0, -1, 0]]], dtype=np.int8)
    u = heat_field(m, np.array([2.0]), 1.0, 1)
    assert np.allclose(u[0, 0], [0.0, 2.0 / 3.0, 0.0])
    # second sweep: ends get (2/3) / 2, the middle (0 + 0 + 2) / 3
    u = heat_field(m, np.array([2.0]), 1.0, 2)
    assert np.allclose(u[0, 0], [1.0 / 3.0, 2.0 / 3.0, 1.0 / 3.0])


@pytest.mark.parametrize("iterations", [1, 2, 7, 100])
def test_heat_field_identical_to_reference(iterations):
    rng = np.random.default_rng(iterations)
    m = rng.integers(-1, 3, (4, 8, 10)).astype(np.int8)
    src = rng.integers(1, 60, 4).astype(float)
    active = np.array([1, 1, 0, 1])
    a = heat_field(m, src, 10.0, iterations, active)
    b = ref.heat_field_ref(m, src, 10.0, iterations, active)
    assert np.array_equal(a, b)  # bit-for-bit


def test_broadcast_matches_reference():
    rng = np.random.default_rng(7)
    kn = rng.integers(-1, 3, (5, 4, 9, 9)).astype(np.int8)
    pos = np.stack([rng.integers(0, 9, (5, 4)), rng.integers(0, 9, (5, 4))], 2)
    kn2 = kn.copy()
    active = np.array([1, 0, 1, 1, 1])
    p1 = broadcast_exchange(kn, pos, 5, active)
    p2 = broadcast_ref(kn2, pos, 5, active)
    assert np.array_equal(p1, p2) and np.array_equal(kn, kn2)


def test_broadcast_rejects_non_int8():
    with pytest.raises(TypeError):
        broadcast_exchange(np.zeros((1, 2, 3, 3), dtype=np.int32), np.zeros((1, 2, 2)), 3)


def test_trace_order_ulrd_takes_the_smallest_predecessor():
    d = bfs(np.ones((1, 3, 3), dtype=np.int8), np.array([[2, 2]]))
    p_spec, f_spec = trace_path(d, np.array([[0, 0]]))              # down, up, right, left
    p_ref, f_ref = trace_path(d, np.array([[0, 0]]), order="ulrd")  # up, left, right, down
    assert {tuple(x) for x in np.argwhere(p_spec[0])} == {(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)}
    assert {tuple(x) for x in np.argwhere(p_ref[0])} == {(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)}
    assert tuple(f_spec[0]) == (2, 1) and tuple(f_ref[0]) == (1, 2)
    rng = np.random.default_rng(5)
    passable = (rng.random((4, 9, 9)) > 0.25).astype(np.int8)
    src = np.array([[4, 4]] * 4)
    dist = bfs(passable, src)
    tg = np.stack([rng.integers(0, 9, (4, 6)), rng.integers(0, 9, (4, 6))], 2)
    order = ((-1, 0), (0, -1), (0, 1), (1, 0))
    s1, f1 = trace_sums(dist, tg, np.ones((4, 9, 9)), order="ulrd")
    s2, f2 = ref.trace_sums_ref(dist, tg, np.ones((4, 9, 9)), order)
    assert np.array_equal(s1, s2) and np.array_equal(f1, f2)


@pytest.mark.parametrize("view_range", [1, 2, 3])
def test_unex_kernel_matches_reference(view_range):
    from mazex.kernels import unex

    rng = np.random.default_rng(view_range)
    known = rng.integers(-1, 3, (3, 9, 11)).astype(np.int8)
    assert np.array_equal(unex(known, view_range), ref.unex_ref(known, view_range))


def test_group_merge_matches_reference():
    from mazex.kernels import group_merge

    rng = np.random.default_rng(3)
    known = rng.integers(-1, 3, (4, 4, 7, 8)).astype(np.int8)
    pos = np.stack([rng.integers(0, 7, (4, 4)), rng.integers(0, 8, (4, 4))], 2)
    members = rng.random((4, 4)) < 0.6
    members[:, 2] = [True, True, False, True]
    a, b = known.copy(), known.copy()
    group_merge(a, members, pos, 2)
    ref.group_merge_ref(b, members, pos, 2)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("limit", [None, 0, 2])
@pytest.mark.parametrize("order", ["durl", "ulrd"])
def test_plan_matches_reference(limit, order):
    from mazex.kernels import plan
    from mazex.kernels.ops import TRACE_ORDERS

    rng = np.random.default_rng(11)
    n, a, h, w = 8, 3, 10, 12
    known = rng.choice(np.array([-1, 0, 0, 1, 2], dtype=np.int8), size=(n, a, h, w))
    steps = rng.integers(0, 4, (n, a, h, w)).astype(np.int32)
    pos = np.stack([rng.integers(0, h, (n, a)), rng.integers(0, w, (n, a))], 2).astype(np.int32)
    goal = np.stack([rng.integers(0, h, (n, a)), rng.integers(0, w, (n, a))], 2).astype(np.int32)
    goal[0, 1] = pos[0, 1]
    active = np.ones(n, dtype=bool)
    active[3] = False
    got = plan(known, steps, pos, goal, 1, limit, active, order)
    want = ref.plan_ref(known, steps, pos, goal, 1, limit, active, TRACE_ORDERS[order])
    assert np.array_equal(got, want)


def test_repeated_launches_take_the_fast_path_and_match_references():
    # the first call compiles through ti.kernel; later calls fill the launch context directly
    from mazex.kernels import ops, unex

    rng = np.random.default_rng(42)
    for n, h, w in ((3, 7, 9), (1, 5, 5), (4, 12, 6)):
        passable = np.ones((n, h, w), dtype=np.int8)  # every cell enqueued: the queue fills up
        passable[0] = rng.random((h, w)) > 0.3
        src = np.stack([rng.integers(0, h, n), rng.integers(0, w, n)], 1)
        for _ in range(2):
            assert np.array_equal(bfs(passable, src), ref.bfs_ref(passable, src))
        masked = rng.integers(-1, 3, (n, h, w)).astype(np.int8)
        for it in (0, 1, 6, 7):
            got = heat_field(masked, np.full(n, 50.0), 4.0, it)
            assert np.array_equal(got, ref.heat_field_ref(masked, np.full(n, 50.0), 4.0, it))
        for vr in (1, 4, 20):
            assert np.array_equal(unex(masked, vr), ref.unex_ref(masked, vr))
    assert ops._K["bfs"].fast is not None


def test_plan_with_a_rank_matches_reference():
    from mazex.kernels import plan

    rng = np.random.default_rng(21)
    n, a, h, w = 6, 2, 9, 11
    known = rng.choice(np.array([-1, 0, 0, 0, 1], dtype=np.int8), size=(n, a, h, w))
    steps = np.zeros((n, a, h, w), dtype=np.int32)
    pos = np.stack([rng.integers(0, h, (n, a)), rng.integers(0, w, (n, a))], 2).astype(np.int32)
    goal = np.stack([rng.integers(0, h, (n, a)), rng.integers(0, w, (n, a))], 2).astype(np.int32)
    rank = np.stack([rng.permutation(h * w).reshape(h, w) for _ in range(n)]).astype(np.int32)
    active = np.ones(n, dtype=bool)
    got = plan(known, steps, pos, goal, 0, None, active, rank=rank)
    assert np.array_equal(got, ref.plan_ref(known, steps, pos, goal, 0, None, active, rank=rank))
    # an open 3x3 from (0,0) to (2,2): the rank decides which of the two first steps is taken
    open3 = np.zeros((1, 1, 3, 3), dtype=np.int8)
    start, target = np.array([[[0, 0]]], np.int32), np.array([[[2, 2]]], np.int32)
    r1 = np.arange(9, dtype=np.int32).reshape(1, 3, 3)      # lowest ranks on the top row
    r2 = np.arange(9, dtype=np.int32).reshape(1, 3, 3).transpose(0, 2, 1).copy()  # left column
    steps1 = np.zeros((1, 1, 3, 3), np.int32)
    assert tuple(plan(open3, steps1, start, target, 0, None, np.array([True]), rank=r1)[0]) == (0, 1)
    assert tuple(plan(open3, steps1, start, target, 0, None, np.array([True]), rank=r2)[0]) == (1, 0)
