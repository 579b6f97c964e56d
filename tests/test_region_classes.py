"""Region classes: agents that share one hold the very same region.

The whole-run frame gives each agent's region a class number (``frame.region_class``), and
``voronoi``'s merge skips a group whose members all share one: such a merge would change
nothing. A merge in which no member gains a cell lets its members join the lowest of their
classes instead of taking a new one, so that groups of the same agents stop merging round after
round. Both rest on one invariant, checked here at the end of whole runs: equal classes (not
-1) mean equal regions.
"""

import numpy as np
import pytest

from mazex.core import ExperimentConfig, ModelOptions, run_batch


def _classes(loop, batch, agents):
    at = loop.kernels.layout.seg_at["frame.region_class"]
    start, per_run = (int(v) for v in loop.scratch.layout[2 * at:2 * at + 2])
    pool = loop.scratch.pools["int32"]
    return np.stack([pool[start + n * per_run:start + n * per_run + agents] for n in range(batch)])


@pytest.mark.parametrize("maze,params", [("paper", {}), ("corridors", {"width": 1}), ("rooms", {})])
@pytest.mark.parametrize("cap", [5, 40, 400])
def test_agents_of_one_class_hold_one_region(maze, params, cap):
    agents, seeds = 9, [0, 1, 2, 3]
    config = ExperimentConfig(selector="cu-lvp", partitioner="voronoi", agents=agents, size=30,
                              obstacle_prob=0.85, maze_generator=maze, maze_params=params,
                              options=ModelOptions(round_cap=cap))
    engines = []
    run_batch(config, seeds, engine_hook=engines.append)
    engine = engines[0]
    classes = _classes(engine._loop, len(seeds), agents)
    regions = engine.s.region.reshape(len(seeds), agents, -1)
    shared = 0
    for n in range(len(seeds)):
        for a in range(agents):
            for b in range(a + 1, agents):
                if classes[n, a] >= 0 and classes[n, a] == classes[n, b]:
                    shared += 1
                    assert np.array_equal(regions[n, a], regions[n, b]), (maze, cap, n, a, b)
    if cap == 400:
        assert shared > 0  # merges happened, and their members share classes
