"""Assignment baselines and other partitions (issue 12, items 3 and 4): the ``minpos`` and
``hungarian`` selectors, the ``geodesic-voronoi`` and ``balanced`` partitioners. Hand-worked
choices, the engine invariants, batch independence, ``explore run`` and ``explore sweep``."""

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from conftest import grid_from
from invariants import check_batch_independence, check_runs
from mazex.cli.app import app
from mazex.core import ExperimentConfig, GoalContext, run_batch
from mazex.core.api import Kernels
from mazex.plugins.balanced import balanced_owner, shares
from mazex.plugins.geodesic_voronoi import geodesic_regions

runner = CliRunner()

# a 1 x 9 corridor inside a wall ring: agents at columns 2 and 7
CORRIDOR = grid_from("""
    ###########
    #.........#
    ###########""")


def context(known, pos, agent, group=None, region=None):
    """A goal context for one run, as the engine builds it."""
    k = Kernels()
    known = known[None].astype(np.int8)
    pos = np.asarray(pos, dtype=np.int32)[None]
    a = pos.shape[1]
    dist = k.bfs(k.planning_passable(known), pos[:, agent])
    region = np.ones_like(known, dtype=bool) if region is None else region[None]
    cand = (known == -1) & region & (dist >= 0)
    grp = np.ones((1, a), dtype=np.int64) if group is None else np.asarray(group)[None]
    grp[0, agent] = 2
    return GoalContext(agent=agent, need=np.ones(1, dtype=bool), known=known, region=region,
                       pos=pos, group=grp, dist=dist, candidates=cand, view_range=2, kernels=k,
                       runs=np.zeros(1, dtype=np.int64), seeds=np.zeros(1, dtype=np.int64),
                       rounds=np.zeros(1, dtype=np.int32))


def corridor_known(*cols):
    """The corridor's map with columns 2-7 known free, 1, 8 and 9 unknown, agents at ``cols``."""
    known = np.where(CORRIDOR == 1, 1, -1).astype(np.int8)
    known[1, 2:8] = 0
    for c in cols:
        known[1, c] = 2
    return known


def test_minpos_by_hand(registry):
    minpos = registry.create("selector", "minpos")
    # agent 0 at column 2, agent 1 at column 7. Unknown: column 1 (agent 0 nearer: its rank 0,
    # distance 1), columns 8 and 9 (agent 1 nearer: agent 0's rank 1). Agent 0 takes column 1,
    # agent 1 column 8 (rank 0, distance 1).
    pos = [[1, 2], [1, 7]]
    assert minpos.select(context(corridor_known(2, 7), pos, 0)).tolist() == [[1, 1]]
    assert minpos.select(context(corridor_known(2, 7), pos, 1)).tolist() == [[1, 8]]
    # agents at columns 3 and 4 (agents block paths): agent 1 cannot reach column 1, agent 0
    # cannot reach 8 or 9; each takes the side it alone reaches
    pos = [[1, 3], [1, 4]]
    assert minpos.select(context(corridor_known(3, 4), pos, 0)).tolist() == [[1, 1]]
    assert minpos.select(context(corridor_known(3, 4), pos, 1)).tolist() == [[1, 8]]
    # without teammates in range (group 0) the rank is 0 everywhere: the nearest. Agent 0 at
    # column 6 with agent 1 at column 7 out of range: column 1 is at 5, 8 and 9 blocked
    pos = [[1, 6], [1, 7]]
    assert minpos.select(context(corridor_known(6, 7), pos, 0, group=[2, 0])).tolist() == [[1, 1]]


def test_minpos_prefers_a_far_cell_it_ranks_first_on():
    """An open room: agent 0 at the left wall, agent 1 in the middle. The unknown cells are the
    room's far right column and its far left column; agent 1 is nearer to both columns' cells on
    the right, agent 0 to the left ones, although for agent 1 the left is not farther."""
    room = grid_from("""
        #########
        #.......#
        #.......#
        #.......#
        #########""")
    known = np.where(room == 1, 1, 0).astype(np.int8)
    known[1:4, 1] = -1    # left column unknown
    known[1:4, 7] = -1    # right column unknown
    from mazex.core import default_registry

    minpos = default_registry().create("selector", "minpos")
    # agent 0 at (2, 3), agent 1 at (2, 4): both columns at distance 2 and 3 from them; agent 0 is
    # nearer on the left (rank 0), agent 1 on the right
    got0 = minpos.select(context(known, [[2, 3], [2, 4]], 0)).tolist()
    got1 = minpos.select(context(known, [[2, 3], [2, 4]], 1)).tolist()
    assert got0 == [[2, 1]] and got1 == [[2, 7]]


def test_hungarian_by_hand(registry):
    hung = registry.create("selector", "hungarian")
    # candidates columns 1, 8, 9. Agent 0 (column 2) and agent 1 (column 7): the least total is
    # 0 -> 1 (1) and 1 -> 8 (1)
    pos = [[1, 2], [1, 7]]
    assert hung.select(context(corridor_known(2, 7), pos, 0)).tolist() == [[1, 1]]
    assert hung.select(context(corridor_known(2, 7), pos, 1)).tolist() == [[1, 8]]
    # an open corridor (columns 1-9 known but 1 and 9), agents at columns 5 and 6: nearest
    # frontier would send both... agent 0 (column 5) -> 1 costs 4, agent 1 (column 6) -> 9
    # costs 3: total 7; the other way round is blocked (agents block paths)
    k2 = np.where(CORRIDOR == 1, 1, -1).astype(np.int8)
    k2[1, 2:9] = 0
    k2[1, 5] = k2[1, 6] = 2
    assert hung.select(context(k2, [[1, 5], [1, 6]], 0)).tolist() == [[1, 1]]
    assert hung.select(context(k2, [[1, 5], [1, 6]], 1)).tolist() == [[1, 9]]
    # the assignment is not each one's nearest: three agents in a room, two cells unknown
    room = grid_from("""
        #######
        #.....#
        #######""")
    k3 = np.where(room == 1, 1, 0).astype(np.int8)
    k3[1, 1] = k3[1, 5] = -1
    k3[1, 2] = k3[1, 3] = 2
    # agent 0 at column 2 (1 from column 1), agent 1 at column 3 (blocked from column 1 by agent
    # 0; 2 from column 5): 0 -> 1, 1 -> 5; a third agent out of range does not count
    assert hung.select(context(k3, [[1, 2], [1, 3]], 1)).tolist() == [[1, 5]]
    # more members than candidates: the one left out takes its nearest
    k4 = k3.copy()
    k4[1, 5] = 0
    k4[1, 4] = 2
    # one candidate (column 1) for three agents at columns 2, 3, 4: agent 0 gets it; agent 2,
    # left out, takes its nearest candidate, which is unreachable... it has no candidate: waits
    assert hung.select(context(k4, [[1, 2], [1, 3], [1, 4]], 0)).tolist() == [[1, 1]]


def test_hungarian_limits_candidates(registry):
    with pytest.raises(Exception, match="at least 0"):
        registry.create("selector", "hungarian", {"max_candidates": "-1"})
    full = run_batch(ExperimentConfig(selector="hungarian", agents=3, size=15), range(3))
    some = run_batch(ExperimentConfig(selector="hungarian", agents=3, size=15,
                                      selector_params={"max_candidates": "5"}), range(3))
    assert all(r["completed"] for r in full + some)


@pytest.mark.parametrize("selector", ["minpos", "hungarian"])
def test_selector_invariants(selector):
    check_runs(selector, agents=(1, 4), seeds=range(3))
    check_batch_independence(selector)


def test_minpos_with_one_agent_is_nearest_frontier_with_row_major_ties():
    a = run_batch(ExperimentConfig(selector="minpos", agents=1, size=15), range(3))
    b = run_batch(ExperimentConfig(selector="nf", agents=1, size=15,
                                   selector_params={"path_order": "durl"}), range(3))
    assert [r["rounds"] for r in a] == [r["rounds"] for r in b]
    assert [r["exploration_cost"] for r in a] == [r["exploration_cost"] for r in b]


# --------------------------------------------------------------------------- partitioners
def test_balanced_by_hand():
    interior = np.zeros((5, 7), dtype=bool)
    interior[1:4, 1:6] = True  # 3 x 5 = 15 cells: shares 8 and 7
    owner = balanced_owner(interior, np.array([[[1, 1], [2, 2]]]))[0]
    # pairs by distance, then agent, then row-major (agent 0 at (1,1), agent 1 at (2,2)):
    # d0: 0 (1,1), 1 (2,2). d1: 0 (1,2) (2,1); 1 (2,3) (3,2). d2: 0 (1,3) (3,1); 1 (2,4) (3,3).
    # d3: 0 (1,4); 1 (2,5) (3,4) -> 1 holds 7, its share. d4: 0 (1,5). d5: none free.
    # d6: 0 (3,5) -> 8.
    assert owner[1:4, 1:6].tolist() == [[0, 0, 0, 0, 0], [0, 1, 1, 1, 1], [0, 1, 1, 1, 0]]
    assert ((owner == 0).sum(), (owner == 1).sum()) == (8, 7)
    assert (owner[~interior] == -1).all()
    # far apart, no one fills up before the regions meet: Manhattan Voronoi, lowest index on ties
    from mazex.core.regions import voronoi_owner

    wide = np.zeros((3, 12), dtype=bool)
    wide[1, 1:11] = True
    starts = np.array([[[1, 1], [1, 10]]])
    assert np.array_equal(balanced_owner(wide, starts), voronoi_owner(wide, starts))


def test_balanced_sizes_are_the_shares():
    rng = np.random.default_rng(2)
    interior = np.zeros((31, 31), dtype=bool)
    interior[1:-1, 1:-1] = True
    cells = np.argwhere(interior)
    for agents in (2, 3, 5, 8, 20):
        starts = cells[rng.choice(len(cells), agents, replace=False)][None]
        owner = balanced_owner(interior, starts)[0]
        sizes = [int((owner == a).sum()) for a in range(agents)]
        assert sizes == shares(29 * 29, agents).tolist()
        assert all(owner[r, c] == a for a, (r, c) in enumerate(starts[0]))  # a start is its own


def test_geodesic_regions_by_hand():
    # a wall splits the room: agent 0 at (1, 1), agent 1 at (3, 5); cell (1, 5) is 4 from agent 0
    # by Manhattan and 2 from agent 1: agent 1's. Cell (1, 3) is 2 from agent 0 and 4 from agent 1
    # (Manhattan) but with the known wall column 2 rows 1-2 the path from 0 is 1 -> (3,1)...
    room = grid_from("""
        #######
        #.#...#
        #.#...#
        #.....#
        #######""")
    known = np.where(room == 1, 1, -1).astype(np.int8)[None, None].repeat(2, axis=1)
    pos = np.array([[[1, 1], [3, 5]]], dtype=np.int32)
    together = np.ones((1, 2, 2), dtype=bool)
    reg = geodesic_regions(known, pos, together)[0]
    # path lengths: agent 0 to (1, 3): down 2, right 2, up 2 = 6; agent 1 to (1, 3): 4 -> agent 1
    assert reg[1, 1, 3] and not reg[0, 1, 3]
    assert reg[0, 3, 2] and not reg[1, 3, 2]      # (3, 2): 3 from agent 0, 3 from 1: lowest index
    assert not (reg[0] & reg[1]).any() and not reg[:, room == 1].any()
    # without the wall known (apart from its group) agent 0 only knows the ring: Manhattan
    alone = np.zeros((1, 2, 2), dtype=bool)
    blind = known.copy()
    blind[0, 0] = np.where(room == 1, -1, -1)
    blind[0, 0][[0, -1], :] = 1
    blind[0, 0][:, [0, -1]] = 1
    reg = geodesic_regions(blind, pos, alone)[0]
    assert reg[0, 1, 3]                            # 2 from agent 0 on its map, 4 from agent 1


@pytest.mark.parametrize("partitioner", ["geodesic-voronoi", "balanced"])
def test_partitioners_complete_runs(partitioner):
    for selector in ("nf", "cu-lvp"):
        rows = run_batch(ExperimentConfig(selector=selector, partitioner=partitioner, agents=4,
                                          size=15), range(4))
        assert all(r["completed"] and r["map_quality"] == 1.0 for r in rows)
        one = run_batch(ExperimentConfig(selector=selector, partitioner=partitioner, agents=4,
                                         size=15), [2])
        assert [{k: v for k, v in r.items() if "seconds" not in k and k != "exploration_time"}
                for r in one] == [{k: v for k, v in rows[2].items() if "seconds" not in k
                                   and k != "exploration_time"}]


def test_balanced_is_voronoi_merging_with_its_kernel_form(registry):
    from mazex.core.engine import Engine

    truth = np.ones((1, 9, 9), dtype=np.int8)
    truth[0, 1:8, 1:8] = 0
    starts = np.array([[[1, 1], [7, 7]]], dtype=np.int32)
    engine = Engine(truth, starts, registry.create("selector", "nf"),
                    registry.create("partitioner", "balanced"), registry.create("comm", "broadcast"))
    assert engine._loop is not None  # the whole run in one launch
    from mazex.core import ModelOptions

    config = ExperimentConfig(selector="cu-lvp", partitioner="balanced", agents=4, size=15)
    fused = run_batch(config, range(3))
    plain = run_batch(ExperimentConfig(**{**config.__dict__, "options": ModelOptions(fused=False)}), range(3))
    strip = lambda rows: [{k: v for k, v in r.items() if "seconds" not in k and k != "exploration_time"}
                          for r in rows]
    assert strip(fused) == strip(plain)


def test_explore_run_and_sweep_with_the_new_selectors_and_partitioners(tmp_path):
    for args in (["--selector", "minpos"], ["--selector", "hungarian", "--param", "max_candidates=20"],
                 ["--selector", "nf", "--partitioner", "geodesic-voronoi"],
                 ["--selector", "nf", "--partitioner", "balanced"]):
        r = runner.invoke(app, ["run", "--size", "15", *args])
        assert r.exit_code == 0, r.output
        assert "completed               True" in r.stdout
    out = tmp_path / "baselines"
    r = runner.invoke(app, ["-q", "sweep", "--selector", "nf,minpos,hungarian",
                            "--partitioner", "voronoi,geodesic-voronoi,balanced", "--agents", "3",
                            "--size", "15", "--obstacle-prob", "0.85", "--reps", "2",
                            "--workers", "1", "--out", str(out)])
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(out)
    assert len(df) == 3 * 3 * 2 and df["error"].isna().all() and df["completed"].all()
    assert (df.groupby("rep")["seed"].nunique() == 1).all()
