"""The bitset broadcast exchange and the region-merge kernel against their references.

Both kernels keep per-agent cell bitsets (64 cells a word) next to the maps, so the random cases
vary the grid size around word boundaries (fewer than 64 cells, exact multiples, ragged tails),
the number of agents (agents sharing a cell included), the ranges and the active runs.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from mazex.core.regions import merge_groups
from mazex.kernels import region_merge
from mazex.kernels import reference as ref

from conftest import broadcast_exchange, broadcast_ref


VALUES = np.array([-1, 0, 1, 2], dtype=np.int8)
SHAPES = ((1, 1), (1, 5), (3, 7), (8, 8), (4, 16), (1, 64), (5, 13), (9, 9), (8, 17), (31, 31))


def _merge_groups_numpy(region, in_range, active):
    """The batched numpy formulation merge_groups had before its kernel (a second oracle)."""
    b, a = region.shape[:2]
    if a < 2:
        return
    for i in range(a):
        g = np.zeros((b, a), dtype=bool)
        g[:, i] = True
        for k in range(a):
            if k == i:
                continue
            ok = (in_range[:, :, k] | ~g).all(axis=1) & in_range[:, i, k]
            g[:, k] |= ok
        g &= active[:, None]
        multi = g.sum(axis=1) > 1
        if not multi.any():
            continue
        sel = np.nonzero(multi)[0]
        gm = g[sel][:, :, None, None]
        union = (region[sel] & gm).any(axis=1)
        region[sel] = np.where(gm, union[:, None], region[sel])


def _random_known(rng, n, a, h, w):
    p = rng.dirichlet(np.ones(4))  # from nearly all unknown to nearly all known
    return rng.choice(VALUES, size=(n, a, h, w), p=p)


def _random_pos(rng, n, a, h, w, crowded=False):
    if crowded:  # few distinct cells: many agents on the same cell
        rows = rng.integers(0, min(h, 2), (n, a))
        cols = rng.integers(0, min(w, 2), (n, a))
    else:
        rows = rng.integers(0, h, (n, a))
        cols = rng.integers(0, w, (n, a))
    return np.stack([rows, cols], 2)


# ---------------------------------------------------------------- broadcast exchange
@pytest.mark.parametrize("seed", range(6))
def test_broadcast_matches_reference_on_random_cases(seed):
    rng = np.random.default_rng(100 + seed)
    for case in range(40):
        h, w = SHAPES[case % len(SHAPES)]
        n = int(rng.integers(1, 5))
        a = int(rng.integers(1, 9))
        kn = _random_known(rng, n, a, h, w)
        pos = _random_pos(rng, n, a, h, w, crowded=case % 5 == 0)
        comm_range = int(rng.choice([0, 1, 2, int(rng.integers(0, h + w)), h + w + 5]))
        active = None if case % 3 == 0 else rng.random(n) < 0.7
        kn_ref = kn.copy()
        pairs = broadcast_exchange(kn, pos, comm_range, active)
        pairs_ref = broadcast_ref(kn_ref, pos, comm_range, active)
        assert np.array_equal(pairs, pairs_ref), (seed, case)
        assert np.array_equal(kn, kn_ref), (seed, case)


def test_broadcast_repeated_calls_match_reference():
    # calls in a row, as in a run: the maps carry the previous call's marks and copies
    rng = np.random.default_rng(5)
    n, a, h, w = 3, 12, 31, 31
    kn = _random_known(rng, n, a, h, w)
    kn_ref = kn.copy()
    for step in range(12):
        pos = _random_pos(rng, n, a, h, w)
        active = np.array([1, step % 2, 1], dtype=bool)
        p1 = broadcast_exchange(kn, pos, 7, active)
        p2 = broadcast_ref(kn_ref, pos, 7, active)
        assert np.array_equal(p1, p2) and np.array_equal(kn, kn_ref), step
        # some sensing-like writes between the calls
        kn[rng.random(kn.shape) < 0.05] = 0
        kn_ref[:] = kn


def test_broadcast_chain_within_one_call_hand_case():
    # 1 x 6 grid, agents at columns 0, 2, 4, range 2: pairs (0,1), (1,0), (1,2), (2,1) in that
    # order; agent 2 learns agent 0's wall at column 5 through agent 1 within the same call, while
    # agent 0 (processed first) does not learn agent 2's cell
    kn = np.array([[[[2, -1, -1, -1, -1, 1]],
                    [[-1, 0, -1, 2, -1, -1]],
                    [[1, -1, -1, -1, 0, -1]]]], dtype=np.int8)
    pos = np.array([[[0, 0], [0, 2], [0, 4]]])
    pairs = broadcast_exchange(kn, pos, 2)
    assert pairs.tolist() == [4]
    assert kn[0, 0, 0].tolist() == [2, 0, 2, 0, -1, 1]
    assert kn[0, 1, 0].tolist() == [2, 0, 2, 0, 2, 1]
    # agent 2 keeps its wall where agent 0 stands (out of its range), takes the rest from agent 1
    assert kn[0, 2, 0].tolist() == [1, 0, 2, 0, 2, 1]


def test_broadcast_shared_cell_and_known_partner_cell_hand_cases():
    # both agents on one cell: they exchange even with range 0
    kn = np.array([[[[-1, 1, -1]], [[0, -1, 2]]]], dtype=np.int8)
    pairs = broadcast_exchange(kn, np.array([[[0, 1], [0, 1]]]), 0)
    assert pairs.tolist() == [2]
    assert kn[0, 0, 0].tolist() == [0, 2, 0] and kn[0, 1, 0].tolist() == [0, 2, 0]
    # a's map holds a wall where b stands: the mark overwrites it; b's unknown cell takes a's mark
    kn = np.array([[[[-1, 1]], [[-1, -1]]]], dtype=np.int8)
    pairs = broadcast_exchange(kn, np.array([[[0, 0], [0, 1]]]), 1)
    assert pairs.tolist() == [2]
    assert kn[0, 0, 0].tolist() == [2, 2] and kn[0, 1, 0].tolist() == [2, 2]


def test_broadcast_leaves_inactive_runs_alone():
    rng = np.random.default_rng(9)
    kn = _random_known(rng, 3, 4, 5, 13)
    before = kn.copy()
    pos = _random_pos(rng, 3, 4, 5, 13)
    pairs = broadcast_exchange(kn, pos, 100, np.array([False, True, False]))
    assert pairs[0] == 0 and pairs[2] == 0 and pairs[1] == 12
    assert np.array_equal(kn[0], before[0]) and np.array_equal(kn[2], before[2])


def test_broadcast_rejects_non_contiguous_maps():
    kn = np.zeros((2, 2, 3, 3), dtype=np.int8)[:, :, :, ::-1]
    with pytest.raises(TypeError):
        broadcast_exchange(kn, np.zeros((2, 2, 2), dtype=np.int32), 3)


# ---------------------------------------------------------------- region merging
def _random_regions(rng, n, a, h, w):
    region = rng.random((n, a, h, w)) < rng.random()
    in_range = rng.random((n, a, a)) < rng.random()  # not symmetric: j reaches k, or not
    if rng.random() < 0.5:
        in_range |= in_range.transpose(0, 2, 1)
    return region, in_range


@pytest.mark.parametrize("seed", range(6))
def test_region_merge_matches_references_on_random_cases(seed):
    rng = np.random.default_rng(200 + seed)
    for case in range(40):
        h, w = SHAPES[case % len(SHAPES)]
        n = int(rng.integers(1, 5))
        a = int(rng.integers(1, 10))
        region, in_range = _random_regions(rng, n, a, h, w)
        active = rng.random(n) < 0.75
        r_kernel, r_ref, r_np = region.copy(), region.copy(), region.copy()
        region_merge(r_kernel, in_range, active)
        ref.region_merge_ref(r_ref, in_range, active)
        _merge_groups_numpy(r_np, in_range, active)
        assert np.array_equal(r_ref, r_np), (seed, case)
        assert np.array_equal(r_kernel, r_ref), (seed, case)
        r_groups = region.copy()
        merge_groups(r_groups, in_range, active)
        assert np.array_equal(r_groups, r_ref), (seed, case)


def test_region_merge_directed_range_hand_case():
    # one cell per agent; in_range[j, k]: j reaches k. Agent 0's group {0, 1} (2: 0 does not reach
    # it; 3: 0 does not reach it); agent 1's {1, 0} (no change); agent 2's {2, 1}; agent 3's
    # {3, 0} (3 reaches 0; 3 reaches neither 1 nor 2)
    region = np.eye(4, dtype=bool)[None, :, None, :]  # (1, 4, 1, 4)
    region = np.ascontiguousarray(region)
    in_range = np.array([[[1, 1, 0, 0],
                          [1, 1, 1, 0],
                          [0, 1, 1, 0],
                          [1, 0, 0, 1]]], dtype=bool)
    merge_groups(region, in_range, np.array([True]))
    assert region[0, 0, 0].tolist() == [True, True, False, True]
    assert region[0, 1, 0].tolist() == [True, True, True, False]
    assert region[0, 2, 0].tolist() == [True, True, True, False]
    assert region[0, 3, 0].tolist() == [True, True, False, True]


def test_merge_groups_on_a_non_contiguous_view():
    rng = np.random.default_rng(4)
    base, in_range = _random_regions(rng, 3, 5, 7, 9)
    in_range[:] = True
    view = base[:, :, :, ::2]  # not C-contiguous: merged on a copy and written back
    expected = view.copy()
    ref.region_merge_ref(expected, in_range, np.ones(3, dtype=bool))
    untouched = base[:, :, :, 1::2].copy()
    merge_groups(view, in_range, np.ones(3, dtype=bool))
    assert np.array_equal(view, expected)
    assert np.array_equal(base[:, :, :, 1::2], untouched)


def test_region_merge_single_agent_and_rejects_non_bool():
    region = np.ones((2, 1, 3, 3), dtype=bool)
    region_merge(region, np.ones((2, 1, 1), dtype=bool), np.ones(2, dtype=bool))
    assert region.all()
    with pytest.raises(TypeError):
        region_merge(np.zeros((1, 2, 3, 3), dtype=np.int8), np.ones((1, 2, 2), dtype=bool),
                     np.ones(1, dtype=bool))


# ---------------------------------------------------------------- one thread (serialised loops)
_SERIAL_CHECK = """
import numpy as np
from mazex.kernels import exchange_maps, region_merge
from mazex.kernels import reference as ref
rng = np.random.default_rng(11)
for case in range(30):
    n, a, h, w = 4, int(rng.integers(2, 9)), int(rng.integers(1, 12)), int(rng.integers(1, 40))
    kn = rng.choice(np.array([-1, 0, 1, 2], dtype=np.int8), size=(n, a, h, w))
    pos = np.stack([rng.integers(0, h, (n, a)), rng.integers(0, w, (n, a))], 2)
    act = rng.random(n) < 0.7
    k2 = kn.copy()
    inr = rng.random((n, a, a)) < 0.5
    assert np.array_equal(exchange_maps(kn, pos, inr, act), ref.exchange_ref(k2, pos, inr, act))
    assert np.array_equal(kn, k2)
    reg = rng.random((n, a, h, w)) < 0.3
    inr = rng.random((n, a, a)) < 0.6
    r2 = reg.copy()
    region_merge(reg, inr, act)
    ref.region_merge_ref(r2, inr, act)
    assert np.array_equal(reg, r2)
print("ok")
"""


def test_kernels_match_references_on_one_thread():
    env = dict(os.environ, MAZEX_THREADS="1")
    out = subprocess.run([sys.executable, "-c", _SERIAL_CHECK], env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("ok")
