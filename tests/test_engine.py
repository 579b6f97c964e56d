"""The engine: invariants over random runs, determinism, batch independence, hand cases."""

import numpy as np
import pytest

from mazex.core import ExperimentConfig, ExploreError, ModelOptions, PluginError, run_batch

from conftest import grid_from
from invariants import check_batch_independence, check_runs


def test_nf_invariants_over_random_runs():
    check_runs("nf", seeds=range(8))


def test_nf_without_partition():
    for r in run_batch(ExperimentConfig(selector="nf", partitioner="none", agents=3, size=15), range(5)):
        assert r["completed"] and r["partitioner"] == "none"


def test_determinism_and_batch_independence():
    check_batch_independence("nf")
    check_batch_independence("nf", agents=1, p=0.15)


def test_single_agent_corridor_hand_case(registry):
    # a straight corridor: the agent at the left end sees 2 cells ahead, walks right; every
    # round it moves one cell; the run ends when the last cell is known
    g = grid_from("""
        #########
        #.......#
        #########
    """)
    cfg = ExperimentConfig(selector="nf", agents=1)
    row = run_batch(cfg, [0], maze_factory=lambda s: (g, np.array([[1, 1]])))[0]
    # initially known: columns 1-3 (own + 2); each move reveals one more: column 7 known after
    # moving to column 5, i.e. after 4 moves
    assert row["rounds"] == 4 and row["exploration_cost"] == 4 and row["completed"]
    assert row["map_quality"] == 1.0
    assert row["exploration_efficiency"] == (7 * 1) / 4  # interior is 1 x 7


def test_two_agents_never_share_a_cell_in_a_corridor():
    g = grid_from("""
        #######
        #.....#
        #######
    """)
    seen = []

    def on_step(engine, i, moved):
        pos = engine.s.pos[0]
        seen.append(tuple(map(tuple, pos.tolist())))
        assert tuple(pos[0]) != tuple(pos[1]), f"agents share {tuple(pos[0])} after agent {i}'s step"

    cfg = ExperimentConfig(selector="nf", agents=2)
    row = run_batch(cfg, [0], maze_factory=lambda s: (g, np.array([[1, 1], [1, 2]])), on_step=on_step)[0]
    assert row["completed"] and len(seen) == 2 * row["rounds"]


def test_a_step_onto_another_agent_is_refused(registry):
    """A move selector that always steps onto the other agent: the engine refuses every such
    step, so neither agent ever moves and the run ends after its first idle round."""
    from mazex.core import GoalSelector
    from mazex.core.plugins import Entry

    class Chaser(GoalSelector):
        name = "chaser"
        mode = "move"

        def next_cells(self, ctx):
            return ctx.pos[:, 1 - ctx.agent].copy()  # the neighbour's cell

    g = grid_from("""
        #######
        #.....#
        #######
    """)
    positions = []
    registry.entries["selector"]["chaser"] = Entry("selector", "chaser", Chaser, "test", "0")
    try:
        row = run_batch(ExperimentConfig(selector="chaser", agents=2), [0], registry=registry,
                        maze_factory=lambda s: (g, np.array([[1, 2], [1, 3]])),
                        on_step=lambda e, i, moved: positions.append(e.s.pos[0].tolist()))[0]
    finally:
        del registry.entries["selector"]["chaser"]
    assert positions and all(p == [[1, 2], [1, 3]] for p in positions)
    assert row["exploration_cost"] == 0 and row["rounds"] == 1


def test_round_cap_reports_incomplete():
    cfg = ExperimentConfig(selector="nf", agents=1, size=15, options=ModelOptions(round_cap=3))
    row = run_batch(cfg, [1])[0]
    assert row["rounds"] == 3 and not row["completed"] and row["map_quality"] < 1.0


def test_bad_sizes_and_counts():
    with pytest.raises(ExploreError):
        run_batch(ExperimentConfig(size=4), [0])
    with pytest.raises(ExploreError):
        run_batch(ExperimentConfig(agents=0), [0])
    with pytest.raises(ExploreError):
        run_batch(ExperimentConfig(obstacle_prob=1.2), [0])
    with pytest.raises(ExploreError, match="unknown selector"):
        run_batch(ExperimentConfig(selector="nope"), [0])


def test_a_plugin_that_raises_is_a_plugin_error(registry):
    from mazex.core import GoalSelector
    from mazex.core.plugins import Entry

    class Broken(GoalSelector):
        name = "broken"

        def select(self, ctx):
            raise ValueError("boom")

    registry.entries["selector"]["broken"] = Entry("selector", "broken", Broken, "test", "0")
    try:
        with pytest.raises(PluginError, match="boom"):
            run_batch(ExperimentConfig(selector="broken", size=9, agents=2), [0], registry=registry)
    finally:
        del registry.entries["selector"]["broken"]


def test_profile_phases_are_reported():
    prof = {}
    run_batch(ExperimentConfig(selector="nf", size=15, options=ModelOptions(fused=False)), [0, 1],
              profile=prof)
    assert {"sensing", "communication", "regions", "group maps", "distance fields", "selection"} <= set(prof)
    assert all(v >= 0 for v in prof.values())
    # fused: the start and every round in one launch, one phase
    fused = {}
    run_batch(ExperimentConfig(selector="nf", size=15), [0, 1], profile=fused)
    assert set(fused) == {"whole rounds (fused)"} and fused["whole rounds (fused)"] > 0


@pytest.mark.parametrize("fused", [True, False])
def test_a_maze_with_an_open_outer_ring_is_refused(fused):
    # every map holds the outer ring as walls and the kernels' searches step to neighbours
    # without bounds checks: a maze whose ring has a free cell gets a one-line error, not a
    # search that walks off the grid
    g = grid_from("""
        #####
        #...#
        #....
        #####
    """)
    cfg = ExperimentConfig(selector="nf", agents=1, options=ModelOptions(fused=fused))
    with pytest.raises(ExploreError, match="outer ring"):
        run_batch(cfg, [0], maze_factory=lambda s: (g, np.array([[1, 1]])))
