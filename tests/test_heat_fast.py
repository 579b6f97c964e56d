"""The hedac heat field at the agent's neighbours (:func:`mazex.kernels.heat_cone.heat_at`):
bit-identical to the full field of the reference at those cells, and hedac's choices unchanged
against its former full-field implementation, on random maps and on whole runs."""

import numpy as np
import pytest

from mazex.core import AGENT, UNKNOWN, WALL, ExperimentConfig, ModelOptions, MoveContext, run_batch
from mazex.core.api import Kernels, first_by_order
from mazex.kernels import heat_field
from mazex.kernels import reference as ref
from mazex.kernels.heat_cone import heat_at

from conftest import PROFILE, examples
from invariants import strip_timing

NEIGH = np.array(((1, 0), (-1, 0), (0, 1), (0, -1)), dtype=np.int32)


def _masked(known, blocked, region):
    return np.where(blocked | ~region, WALL, known).astype(np.int8)


def _reference(known, blocked, region, here, targets, alpha, iterations, active):
    """The full field of the numpy reference at ``targets`` (0 where skipped or unreachable)."""
    masked = _masked(known, blocked, region)
    n = masked.shape[0]
    source = (masked >= 0).reshape(n, -1).sum(axis=1).astype(np.float64)
    dist = ref.bfs_ref((masked != WALL) & (masked != AGENT), np.where(active[:, None], here, -1))
    reach = ((masked == UNKNOWN) & (dist >= 0)).reshape(n, -1).any(axis=1)
    u = ref.heat_field_ref(masked, source, alpha, iterations, active=active & reach)
    t = np.maximum(targets, 0)
    vals = u[np.arange(n)[:, None], t[..., 0], t[..., 1]]
    return np.where(targets[..., 0] >= 0, vals, 0.0), reach


def _neighbours(here, h, w):
    nbr = here[:, None, :] + NEIGH[None]
    inb = (nbr[..., 0] >= 0) & (nbr[..., 0] < h) & (nbr[..., 1] >= 0) & (nbr[..., 1] < w)
    return np.where(inb[..., None], nbr, -1).astype(np.int32)


def _random_case(rng, n, h, w, p_unknown=0.2, p_wall=0.3, p_agent=0.05, fragmented=False):
    cells = rng.random((n, h, w))
    known = np.zeros((n, h, w), dtype=np.int8)
    known[cells < p_wall] = WALL
    known[(cells >= p_wall) & (cells < p_wall + p_unknown)] = UNKNOWN
    known[(cells >= p_wall + p_unknown) & (cells < p_wall + p_unknown + p_agent)] = AGENT
    blocked = rng.random((n, h, w)) < 0.05
    if fragmented:
        # a region of separate blobs: a checkerboard of 3x3 blocks
        rr, cc = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
        region = np.broadcast_to(((rr // 3) + (cc // 3)) % 2 == 0, (n, h, w)).copy()
    else:
        region = rng.random((n, h, w)) < 0.85
    # agents anywhere, corners and borders included
    here = np.stack([rng.integers(0, h, n), rng.integers(0, w, n)], axis=1).astype(np.int32)
    corners = np.array([[0, 0], [0, w - 1], [h - 1, 0], [h - 1, w - 1], [0, w // 2], [h // 2, 0]])
    k = min(n, len(corners))
    here[:k] = corners[rng.permutation(len(corners))[:k]]
    return known, blocked, region, here


def _assert_bitwise(got, want, mask):
    assert np.array_equal(got.view(np.int64)[mask], want.view(np.int64)[mask])


@pytest.mark.parametrize("iterations", [1, 2, 7, 100])
@pytest.mark.parametrize("fragmented", [False, True])
def test_neighbour_values_bitwise_equal_to_reference(iterations, fragmented):
    rng = np.random.default_rng(1000 * iterations + fragmented)
    for h, w in ((1, 1), (1, 6), (5, 1), (7, 9), (13, 11)):
        for alpha in (10.0, 0.5):
            known, blocked, region, here = _random_case(rng, 6, h, w, fragmented=fragmented)
            targets = _neighbours(here, h, w)
            active = np.array([1, 1, 1, 0, 1, 1], dtype=bool)
            got, reach = heat_at(known, blocked, region, here, targets, alpha, iterations, active)
            want, want_reach = _reference(known, blocked, region, here, targets, alpha, iterations,
                                          active)
            assert np.array_equal(reach, want_reach)
            _assert_bitwise(got, want, targets[..., 0] >= 0)
            assert not got[~active].any() and not got[targets[..., 0] < 0].any()


@pytest.mark.parametrize("iterations", [1, 2, 3, 7, 30, 100])
def test_maze_like_maps_with_far_sources(iterations):
    # corridors and few unknown cells far away: the cones and the fixed point matter here
    rng = np.random.default_rng(iterations)
    n, h, w = 4, 15, 17
    known = np.full((n, h, w), WALL, dtype=np.int8)
    known[:, 1:-1:2, 1:-1] = 0  # horizontal corridors
    for i in range(n):
        for r in range(2, h - 1, 2):
            known[i, r, rng.integers(1, w - 1, 2)] = 0  # openings between them
        known[i, rng.integers(1, h - 1, 2) | 1, rng.integers(1, w - 1, 2)] = UNKNOWN
    blocked = np.zeros((n, h, w), dtype=bool)
    region = np.ones((n, h, w), dtype=bool)
    region[1, :, w // 2:] = False
    here = np.array([[1, 1], [13, 15], [7, 8], [1, 15]], dtype=np.int32)
    # the four neighbours, plus some farther cells as extra targets
    targets = np.concatenate([_neighbours(here, h, w), np.array([[[3, 3], [9, 9]]] * n)], axis=1)
    active = np.ones(n, dtype=bool)
    got, reach = heat_at(known, blocked, region, here, targets, 10.0, iterations)
    want, want_reach = _reference(known, blocked, region, here, targets, 10.0, iterations, active)
    assert np.array_equal(reach, want_reach)
    _assert_bitwise(got, want, targets[..., 0] >= 0)


def test_hand_case():
    # 1x3 strip, the agent on the free middle cell, the left cell unknown; alpha 1, T = 2, S = 2:
    # u1 = [2 / (1 + 1), 0, 0], u2(left) = (u1(middle) + 2) / 2 = 1, u2(right) = u1(middle) / 2 = 0
    known = np.array([[[UNKNOWN, 0, 0]]], dtype=np.int8)
    none = np.zeros(known.shape, bool)
    vals, reach = heat_at(known, none, ~none, np.array([[0, 1]]), np.array([[[0, 0], [0, 2]]]), 1.0, 2)
    assert reach[0]
    want = ref.heat_field_ref(known, np.array([2.0]), 1.0, 2)[0, 0]
    assert vals[0].tolist() == [want[0], want[2]] == [1.0, 0.0]


def test_unreachable_unknown_gives_zero_and_no_reach():
    # the unknown cell lies behind an agent mark: not reachable, values stay 0 (hedac falls back)
    known = np.array([[[UNKNOWN, AGENT, 0, 0]]], dtype=np.int8)
    none = np.zeros(known.shape, bool)
    vals, reach = heat_at(known, none, ~none, np.array([[0, 2]]), np.array([[[0, 1], [0, 3]]]), 10.0, 100)
    assert not reach[0] and not vals.any()


def test_arguments_are_checked():
    known = np.zeros((1, 3, 3), dtype=np.int8)
    none = np.zeros(known.shape, bool)
    with pytest.raises(ValueError):
        heat_at(known, none, ~none, np.array([[1, 1]]), np.full((1, 4, 2), -1), 10.0, 0)
    with pytest.raises(ValueError):
        heat_at(known, none, ~none, np.array([[3, 1]]), np.full((1, 4, 2), -1), 10.0, 5)
    # targets outside the grid are skipped
    vals, _ = heat_at(known, none, ~none, np.array([[1, 1]]), np.array([[[5, 1], [-1, 0]]]), 10.0, 5)
    assert not vals.any()


def test_scratch_fields_grow_and_stay_exact():
    # a call needing more slots than the scratch fields hold rebuilds them (and the kernel),
    # larger; smaller calls then use the larger fields
    from mazex.kernels import heat_cone

    def check(known, blocked, region, here):
        targets = _neighbours(here, *known.shape[1:])
        active = np.ones(len(known), dtype=bool)
        got, reach = heat_at(known, blocked, region, here, targets, 10.0, 7, active)
        want, want_reach = _reference(known, blocked, region, here, targets, 10.0, 7, active)
        assert np.array_equal(reach, want_reach)
        _assert_bitwise(got, want, targets[..., 0] >= 0)

    rng = np.random.default_rng(7)
    small = _random_case(rng, 3, 6, 5)
    check(*small)
    cap = heat_cone._K["heat_at"][1]
    check(*_random_case(rng, cap // (20 * 20 + 4 + 1) + 1, 20, 20))  # 4 targets a grid
    assert heat_cone._K["heat_at"][1] > cap
    check(*small)


# ------------------------------------------------------------------ hedac against its full field

def _full_field_next_cells(params, goal, ctx):
    """hedac's former next_cells: the whole heat field, then the best movable neighbour.

    ``goal`` is the selector's ``(B, A, 2)`` fallback goal state, updated in place."""
    b, h, w = ctx.known.shape
    rows = np.arange(b)
    here = ctx.pos[:, ctx.agent]
    own = ctx.known.copy()
    own[ctx.blocked] = WALL
    masked = own.copy()
    masked[~ctx.region] = WALL
    source = (masked >= 0).reshape(b, -1).sum(axis=1).astype(np.float64)
    k = ctx.kernels
    dist_m = k.bfs(k.planning_passable(masked), np.where(ctx.need[:, None], here, -1))
    reach = ((masked == UNKNOWN) & (dist_m >= 0)).reshape(b, -1).any(axis=1)
    u = heat_field(masked, source, params["alpha"], params["iterations"], active=ctx.need & reach)
    fallback = ctx.need & ~reach
    if fallback.any():
        dist = k.bfs(k.planning_passable(own), np.where(fallback[:, None], here, -1))
        g = goal[:, ctx.agent]
        gg = np.maximum(g, 0)
        keep = fallback & (g[:, 0] >= 0) & (own[rows, gg[:, 0], gg[:, 1]] == UNKNOWN)
        cand = (own == UNKNOWN) & ctx.region & (dist >= 0)
        d = np.where(cand, dist, np.iinfo(np.int32).max)
        dmin = d.reshape(b, -1).min(axis=1)
        new = first_by_order(cand & (d == dmin[:, None, None]), ctx.region, params["tie_order"])
        new = np.where((new[:, 0] >= 0)[:, None], new, here)
        chosen = np.where(keep[:, None], g, new)
        goal[fallback, ctx.agent] = chosen[fallback]
        path, _ = k.trace_path(dist, np.where(fallback[:, None], chosen, -1))
        u = u.copy()
        u[path & fallback[:, None, None]] = np.inf
    movable = own <= 0
    if not params["anti_collision"]:
        movable |= own == AGENT
    best = np.full(b, -np.inf)
    nxt = here.copy()
    for dr, dc in NEIGH:
        r, c = here[:, 0] + dr, here[:, 1] + dc
        inb = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        rc, cc = np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)
        val = u[rows, rc, cc]
        ok = ctx.need & inb & movable[rows, rc, cc] & (val > best)
        best = np.where(ok, val, best)
        nxt[ok] = np.stack([r, c], axis=1)[ok]
    return nxt


@pytest.mark.parametrize("anti_collision", [True, False])
def test_hedac_choices_match_full_field_on_random_contexts(registry, anti_collision):
    rng = np.random.default_rng(5 + anti_collision)
    for alpha, iterations in ((10.0, 100), (2.0, 7), (10.0, 1)):
        params = {"alpha": alpha, "iterations": iterations, "anti_collision": anti_collision}
        for trial in range(6):
            b, a, h, w = 8, 3, 9, 10
            known, blocked, region, here = _random_case(rng, b, h, w, p_unknown=0.1,
                                                        fragmented=trial % 2 == 1)
            pos = np.stack([np.stack([rng.integers(0, h, b), rng.integers(0, w, b)], 1)] * a, 1)
            pos = pos.astype(np.int32)
            pos[:, 1] = here
            known[np.arange(b), here[:, 0], here[:, 1]] = AGENT
            need = rng.random(b) < 0.9
            ctx = MoveContext(agent=1, need=need, known=known, region=region, pos=pos,
                              blocked=blocked, view_range=2, kernels=Kernels())
            sel = registry.create("selector", "hedac", params)
            got = sel.next_cells(ctx)
            goal = np.full((b, a, 2), -1, dtype=np.int32)
            want = _full_field_next_cells(sel.params, goal, ctx)
            assert np.array_equal(got[need], want[need])
            assert np.array_equal(sel._goal, goal)


@pytest.mark.parametrize("agents,obstacle_prob,params", [
    (1, 0.85, {}), (3, 0.85, {}), (4, 0.15, {}), (2, 0.5, {"alpha": 3.0, "iterations": 40}),
    (3, 0.85, {"anti_collision": False}),
])
def test_hedac_choices_match_full_field_over_whole_runs(agents, obstacle_prob, params):
    # every next_cells call of real runs (fallbacks, anti-revisit cells and agent marks included)
    # is checked against the former full-field implementation from the same selector state
    calls = []

    def hook(engine):
        sel = engine.selector
        fast = sel.next_cells

        def checked(ctx):
            b, a = ctx.known.shape[0], ctx.pos.shape[1]
            goal = (np.full((b, a, 2), -1, dtype=np.int32) if sel._goal is None
                    or sel._goal.shape[:2] != (b, a) else sel._goal.copy())
            want = _full_field_next_cells(sel.params, goal, ctx)
            got = fast(ctx)
            assert np.array_equal(got[ctx.need], want[ctx.need])
            assert np.array_equal(sel._goal, goal)
            calls.append(int(ctx.need.sum()))
            return got

        sel.next_cells = checked

    # the step-by-step path, which calls next_cells (the whole-run kernel is checked against it
    # in test_fused.py)
    config = ExperimentConfig(selector="hedac", agents=agents, size=13, obstacle_prob=obstacle_prob,
                              selector_params=params, options=ModelOptions(fused=False))
    rows = run_batch(config, [3, 4, 5], engine_hook=hook)
    assert len(rows) == 3 and sum(calls) > 50


def test_hedac_form_sizes_its_heat_scratch_to_the_grid():
    # the whole-run form takes the smallest heat part that holds the grid, each size its own
    # compiled kernel (cache key); past the largest part the step-by-step path runs (fits)
    from mazex.kernels.heat_cone import HEAT_SLOTS, heat_slot_for
    from mazex.plugins.hedac import Hedac

    form = Hedac().kernel_form()
    assert heat_slot_for(179, 179) == HEAT_SLOTS[0] and heat_slot_for(180, 180) == HEAT_SLOTS[1]
    assert form.for_grid(31, 31) is form and form.fits(31, 31) and not form.fits(512, 512)
    big = form.for_grid(512, 512)
    assert big.heat_slot == 1 << 19 == heat_slot_for(512, 512) and big.fits(512, 512)
    assert big.cache_key() != form.cache_key() and big.plugin is form.plugin
    assert heat_slot_for(1100, 1100) is None and not form.for_grid(1100, 1100).fits(1100, 1100)


@pytest.mark.parametrize("agents,obstacle_prob", [(4, 0.85), (10, 0.15)])
def test_hedac_whole_runs_where_the_nearest_unknown_cell_lies_beyond_the_balls(agents, obstacle_prob):
    # on 31 x 31 mazes about a fifth of the whole-run form's calls find the nearest unknown cell
    # farther from the agent than the second ball's radius plus one, and skip both balls (no
    # ball could settle them: see mazex.kernels.heat_cone); the runs equal the numpy form's
    def rows(fused):
        config = ExperimentConfig(selector="hedac", agents=agents, size=30,
                                  obstacle_prob=obstacle_prob, options=ModelOptions(fused=fused))
        return [strip_timing(r) for r in run_batch(config, [7, 8])]

    assert rows(True) == rows(False)


def _decide_all(known, blocked, region, here, targets, alpha, iterations):
    """heat_one's ``decide`` answer per grid, in a kernel of its own (the whole-run form asks
    it the same): the target holding the first largest of its values (1 at the answer and 0
    elsewhere when a bound settled it, else the exact values), or -1 when no unknown cell is
    reachable. Grids one after another in one part of the heat scratch."""
    import taichi as ti

    from mazex.kernels.heat_cone import HEAT_SLOT, heat_pool

    heat_one, _ = heat_pool(1, HEAT_SLOT)
    i8 = ti.types.ndarray(dtype=ti.i8, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    f64 = ti.types.ndarray(dtype=ti.f64, ndim=1)
    global _DECIDE_K
    if _DECIDE_K is None:
        @ti.kernel
        def decide_k(known: i8, blocked: i8, region: i8, here: i32, targets: i32, vals: f64,
                     found: i32, alpha: ti.f64, big_t: ti.i32, h: ti.i32, w: ti.i32, n: ti.i32):
            ti.loop_config(serialize=True)
            for g in range(n):
                hw = h * w
                found[g] = heat_one(0, 0, known, g * hw, blocked, g * hw, 0, region, g * hw,
                                    here[2 * g], here[2 * g + 1], targets, 8 * g, 4, vals, 4 * g,
                                    alpha, big_t, h, w, True)

        _DECIDE_K = decide_k
    n, h, w = known.shape
    vals = np.zeros(4 * n)
    found = np.zeros(n, dtype=np.int32)
    _DECIDE_K(known.astype(np.int8).reshape(-1), blocked.astype(np.int8).reshape(-1),
              region.astype(np.int8).reshape(-1), here.astype(np.int32).reshape(-1),
              targets.astype(np.int32).reshape(-1).copy(), vals, found, float(alpha),
              int(iterations), h, w, n)
    vals = np.where(targets[..., 0] >= 0, vals.reshape(n, 4), -1.0)
    return np.where(found != 0, np.argmax(vals, axis=1), -1)


_DECIDE_K = None


def _ringed_map(rng, n, h, w, open_ground=False):
    # a map as the whole-run form gets them (the grid's outer ring walls): corridors on the
    # odd rows with random openings between them and a few open rooms (where two neighbours of
    # a cell often read the same cells: twins), or open ground with random walls; few unknown
    # cells, agent marks, the agent on a free cell
    known = np.full((n, h, w), WALL, dtype=np.int8)
    if open_ground:
        known[:, 1:-1, 1:-1] = np.where(rng.random((n, h - 2, w - 2)) < 0.25, WALL, 0)
    else:
        known[:, 1:-1:2, 1:-1] = 0
    for i in range(n):
        for r in range(2, h - 1, 2):
            known[i, r, rng.integers(1, w - 1, 3)] = 0
        for _ in range(2):
            r, c = rng.integers(1, h - 5), rng.integers(1, w - 5)
            known[i, r:r + rng.integers(2, 5), c:c + rng.integers(2, 5)] = 0
        free = np.argwhere(known[i] == 0)
        for r, c in free[rng.choice(len(free), rng.integers(1, 4), replace=False)]:
            known[i, r, c] = UNKNOWN
        for r, c in free[rng.choice(len(free), 2, replace=False)]:
            known[i, r, c] = AGENT
    blocked = rng.random((n, h, w)) < 0.03
    region = np.ones((n, h, w), dtype=bool)
    here = np.zeros((n, 2), dtype=np.int32)
    for i in range(n):
        free = np.argwhere(known[i] == 0)
        here[i] = free[rng.integers(len(free))]
        known[i, here[i, 0], here[i, 1]] = AGENT
    return known, blocked, region, here


@pytest.mark.parametrize("alpha,iterations", [(10.0, 100), (10.0, 30), (2.5, 7), (0.5, 40),
                                              (1.0, 100), (10.0, 4)])
def test_decide_names_the_first_largest_value_of_the_full_field(alpha, iterations):
    # hedac's whole-run form asks only which neighbour holds the largest value (the first of
    # equal ones), and stops as soon as its bounds settle it (the contraction bound, the Green
    # bound, and with alpha 0.5, where the Green weights do not hold, the refined one) or drops
    # a twin: the answer must be the exact values' on maze-like maps with far unknown cells,
    # open rooms (twins) and open ground. The long profile draws 20 times as many maps from a
    # fresh seed (the failure message names it)
    seed = int(alpha * 10) + iterations
    if PROFILE == "long":
        seed = int(np.random.SeedSequence().entropy % 2**32)
    rng = np.random.default_rng(seed)
    cases = [_ringed_map(rng, examples(80), 31, 31), _ringed_map(rng, examples(60), 21, 33),
             _ringed_map(rng, examples(80), 17, 16, open_ground=True)]
    for known, blocked, region, here in cases:
        h, w = known.shape[1:]
        targets = _neighbours(here, h, w)
        want, reach = _reference(known, blocked, region, here, targets, alpha, iterations,
                                 np.ones(len(here), dtype=bool))
        got = _decide_all(known, blocked, region, here, targets, alpha, iterations)
        on = targets[..., 0] >= 0
        first = np.argmax(np.where(on, want, -1.0), axis=1)
        assert np.array_equal(got[reach], first[reach]), f"seed {seed}"
        assert (got[~reach] == -1).all(), f"seed {seed}"


def test_decide_drops_a_twin_and_names_the_first_of_equal_values():
    # the agent at (2, 2), its down (3, 2) and right (2, 3) neighbours both read only (3, 3)
    # (the agent's cell is a mark, up and left are walls), which leads down a corridor to the one
    # unknown cell, 15 steps away (beyond both balls): the two values are equal bit for bit at
    # every sweep, so the answer is the first, down (0); mirrored, up (1) before left (3)
    known = np.full((1, 9, 15), WALL, dtype=np.int8)
    for r, c in [(3, 2), (2, 3), (3, 3), (4, 3), (5, 3)] + [(6, c) for c in range(3, 14)]:
        known[0, r, c] = 0
    known[0, 2, 2] = AGENT
    known[0, 6, 13] = UNKNOWN
    none = np.zeros(known.shape, dtype=bool)
    for flip, here, first in ((False, (2, 2), 0), (True, (6, 12), 1)):
        k = known[:, ::-1, ::-1].copy() if flip else known
        here = np.array([here], dtype=np.int32)
        targets = _neighbours(here, 9, 15)
        want, reach = _reference(k, none, ~none, here, targets, 10.0, 100, np.ones(1, dtype=bool))
        twins = [j for j in range(4) if want[0, j] == want[0].max()]
        assert reach[0] and len(twins) == 2 and twins[0] == first and want[0].max() > 0
        assert _decide_all(k, none, ~none, here, targets, 10.0, 100).tolist() == [first]


def test_decide_far_stage_picks_the_side_nearer_the_unknown_cells():
    # a corridor (row 2, columns 1-31) with the agent at column 16: unknown cells 14 steps to
    # the right (column 30) and 15 to the left (column 1), both beyond the near balls, so the
    # far ball decides (the values are some 12^-14 S): right (2) on the map, left (3) mirrored
    known = np.full((1, 5, 33), WALL, dtype=np.int8)
    known[0, 2, 1:32] = 0
    known[0, 2, 30] = UNKNOWN
    known[0, 2, 1] = UNKNOWN
    known[0, 2, 16] = AGENT
    none = np.zeros(known.shape, dtype=bool)
    for flip, col, first in ((False, 16, 2), (True, 16, 3)):
        k = known[:, :, ::-1].copy() if flip else known
        here = np.array([[2, col]], dtype=np.int32)
        targets = _neighbours(here, 5, 33)
        want, reach = _reference(k, none, ~none, here, targets, 10.0, 100, np.ones(1, dtype=bool))
        assert reach[0] and int(np.argmax(want[0])) == first and want[0, first] > 0
        assert _decide_all(k, none, ~none, here, targets, 10.0, 100).tolist() == [first]
