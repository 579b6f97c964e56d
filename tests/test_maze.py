"""The generator of SPEC section 2 and random starts."""

from collections import deque

import numpy as np
import pytest

from mazex.core import ExploreError, generate_maze, grid_shape, make_run


def reachable_all(g):
    free = np.argwhere(g == 0)
    seen = {tuple(free[0])}
    q = deque([tuple(free[0])])
    while q:
        r, c = q.popleft()
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (r + dr, c + dc)
            if 0 <= n[0] < g.shape[0] and 0 <= n[1] < g.shape[1] and g[n] == 0 and n not in seen:
                seen.add(n)
                q.append(n)
    return len(seen) == len(free)


@pytest.mark.parametrize("size,shape", [(5, (5, 5)), (15, (15, 15)), (30, (31, 31)), (50, (51, 51))])
def test_grid_shape(size, shape):
    assert grid_shape(size) == shape
    g = generate_maze(size, size, 0.85, np.random.default_rng(0))
    assert g.shape == shape


@pytest.mark.parametrize("p", [0.0, 0.15, 0.85, 1.0])
def test_walled_border_and_everything_reachable(p):
    for seed in range(30):
        g = generate_maze(30, 30, p, np.random.default_rng(seed))
        assert g[0].all() and g[-1].all() and g[:, 0].all() and g[:, -1].all()
        assert reachable_all(g)


def test_no_interior_cell_walled_in_on_four_sides():
    for seed in range(20):
        g = generate_maze(15, 15, 1.0, np.random.default_rng(seed))
        four = g[2:, 1:-1] & g[:-2, 1:-1] & g[1:-1, 2:] & g[1:-1, :-2]
        assert not four.any()


def test_dense_is_denser_and_matches_reference_density():
    dense = np.mean([(generate_maze(30, 30, 0.85, np.random.default_rng(s)) == 0).mean() for s in range(100)])
    open_ = np.mean([(generate_maze(30, 30, 0.15, np.random.default_rng(s)) == 0).mean() for s in range(100)])
    assert dense < open_
    # the reference's means over 300 mazes: 0.584 and 0.862
    assert abs(dense - 0.584) < 0.01 and abs(open_ - 0.862) < 0.01


def test_same_seed_same_maze_and_starts():
    a = make_run(42, 30, 0.85, 6)
    b = make_run(42, 30, 0.85, 6)
    c = make_run(43, 30, 0.85, 6)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_starts_distinct_and_free():
    g, st = make_run(3, 15, 0.85, 20)
    assert len({tuple(x) for x in st}) == 20
    assert all(g[r, c] == 0 for r, c in st)


def test_too_many_agents_for_free_cells():
    with pytest.raises(ExploreError, match="free cells"):
        make_run(0, 5, 1.0, 9)


def test_mazes_are_those_of_the_original_generator():
    """Digests of mazes made by the first (element-by-element numpy) generator: the faster one
    must draw the same random numbers in the same order and build the same grids."""
    import hashlib

    from mazex.core.maze import generate_maze

    expected = {(0, 0.85): "9b2a5afcd757fc60", (0, 0.15): "7972d94f96f2c790",
                (1, 0.85): "2dfd628f91c09049", (1, 0.15): "95c159c674b6f8ad",
                (2, 0.85): "10e2ddc3866560ee", (2, 0.15): "4e62341e98844a7e"}
    for (seed, p), digest in expected.items():
        g = generate_maze(30, 30, p, np.random.default_rng(seed))
        assert hashlib.sha256(g.tobytes()).hexdigest()[:16] == digest, (seed, p)


@pytest.mark.parametrize("reenter", [True, False])
def test_walk_and_untrap_kernels_match_the_python_steps(reenter):
    from mazex.kernels import reference as ref
    from mazex.kernels.maze import untrap, walk

    rng = np.random.default_rng(11)
    for h, w in ((1, 5), (4, 3), (7, 7), (15, 15), (25, 6)):
        steps = 2 * (h * w - (0 if reenter else 1)) + 1
        perms = rng.permuted(np.tile(np.arange(4), (steps, 1)), axis=1)
        g = walk(perms, h, w, reenter_start=reenter)
        assert np.array_equal(g, ref.walk_ref(perms, h, w, reenter))
        g[rng.random(g.shape) < 0.3] = 0  # loops, and cells walled in on four sides
        for enabled in (True, False):
            want = ref.untrap_ref(g, enabled)
            got = g.copy()
            untrap(got, enabled=enabled)
            assert np.array_equal(got, want)
    with pytest.raises(AssertionError, match="steps"):
        walk(np.zeros((3, 4), dtype=np.int32), 4, 4, reenter_start=True)  # too few steps


def test_a_process_first_small_mazes_take_the_python_steps_with_the_same_result(monkeypatch):
    """First result fast (issue 11): a process's first few small calls of the maze kernels and
    the BFS take their Python twins (``mazex.kernels.tiers``), later and larger calls the
    kernels; the mazes, starts and distances are the same either way."""
    from mazex.kernels import maze as kmaze, ops
    from mazex.kernels.tiers import PythonFirst

    seeds = range(12)
    want = [make_run(s, 30, 0.85, 4) for s in seeds] + [make_run(5, 40, 0.5, 4)]
    grid = want[0][0]
    want_dist = ops.bfs(grid[None] == 0, want[0][1][:1])
    monkeypatch.setenv("MAZEX_PYTHON_FIRST", "1")
    for name in ("_walk_in_python", "_untrap_in_python"):
        monkeypatch.setattr(kmaze, name, PythonFirst())
    monkeypatch.setattr(ops, "_bfs_in_python", PythonFirst())
    took = []
    kernel_walk = kmaze._build()["walk"]
    monkeypatch.setitem(kmaze._K, "walk", lambda *a: (took.append("kernel"), kernel_walk(*a)))
    got = [make_run(s, 30, 0.85, 4) for s in seeds] + [make_run(5, 40, 0.5, 4)]
    assert took == ["kernel"] * 9  # 4 small mazes in Python, then 8 small and 1 large by kernel
    for (g1, s1), (g2, s2) in zip(want, got):
        assert np.array_equal(g1, g2) and np.array_equal(s1, s2)
    assert ops._bfs_in_python.calls_left == 4
    assert np.array_equal(ops.bfs(grid[None] == 0, want[0][1][:1]), want_dist)
    assert ops._bfs_in_python.calls_left == 3
    big = np.zeros((1, 40, 40), dtype=bool)
    assert ops._bfs_in_python(big.size) is False  # larger than 32 x 32 cells: the kernel
