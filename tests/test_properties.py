"""Property tests (issue 13, item 4) with Hypothesis over generated mazes, random maps and random
plugin combinations: the engine invariants of ``tests/invariants.py`` after every step and round,
batch independence, and the fused path equal to the step-by-step path for every built-in.

The default profile runs ``examples(n)`` = n examples a test (derandomized);
``MAZEX_HYPOTHESIS_PROFILE=long`` runs 20 times as many, freshly drawn."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import examples
from invariants import InvariantChecker, strip_timing
from mazex.core import ExperimentConfig, ModelOptions, run_batch
from mazex.core.maps import largest_component, map_factory
from test_fused import _pair

SELECTORS = ("nf", "cu-mnm", "cu-jgr", "cu-bso", "hedac", "cu-lvp")
SEEDS = st.integers(0, 2**32 - 1)


@st.composite
def configs(draw, selector, max_agents=6):
    """A random plugin combination around ``selector``, with random parameters and options."""
    params = {}
    if draw(st.booleans()):
        params["tie_order"] = draw(st.sampled_from(["set", "row-major"]))
    if selector in ("cu-lvp", "cu-jgr") and draw(st.booleans()):
        # cu-jgr: only a score above -1 can win (SPEC 5), so with lambda >= 1 the farthest
        # candidate can score -1 or less and an agent be left with no goal and a run incomplete:
        # a property of the model, kept out of these draws
        top = [1, 1.5] if selector == "cu-lvp" else [0.8]
        params["lambda"] = str(draw(st.sampled_from([0, 0.2, 0.5] + top)))
    if selector == "cu-mnm" and draw(st.booleans()):
        params["path_order"] = draw(st.sampled_from(["random", "durl", "ulrd"]))
    if selector in ("nf", "cu-jgr") and draw(st.booleans()):
        params["path_order"] = draw(st.sampled_from(["durl", "ulrd"]))
    if selector == "hedac" and draw(st.booleans()):
        params["iterations"] = str(draw(st.integers(5, 60)))
    options = ModelOptions(view_range=draw(st.integers(1, 3)),
                           revisit_limit=draw(st.sampled_from([None, 0, 2, 4])),
                           stop_when_idle=draw(st.booleans()),
                           round_cap=draw(st.sampled_from([None, None, 30])),
                           stall_rounds=draw(st.sampled_from([None, None, None, 2, 6])))
    return ExperimentConfig(selector=selector, partitioner=draw(st.sampled_from(["voronoi", "none"])),
                            comm="broadcast", comm_params={"range": draw(st.integers(0, 8))},
                            agents=draw(st.integers(1, max_agents)), size=draw(st.integers(5, 17)),
                            obstacle_prob=draw(st.sampled_from([0.0, 0.15, 0.5, 0.85, 1.0])),
                            selector_params=params, options=options)


@st.composite
def random_maps(draw):
    """A random grid (walls with a random density, a walled border) with room for 1-4 agents."""
    h, w = draw(st.integers(3, 12)), draw(st.integers(3, 12))
    density = draw(st.sampled_from([0.0, 0.2, 0.4]))
    cells = draw(st.lists(st.floats(0, 1), min_size=h * w, max_size=h * w))
    grid = np.pad((np.array(cells).reshape(h, w) < density).astype(np.int8), 1, constant_values=1)
    room = int(largest_component(grid).sum())
    return grid, draw(st.integers(1, max(1, min(4, room))))


def check_invariants(config, seeds, factory=None):
    chk = InvariantChecker()
    rows = run_batch(config, seeds, maze_factory=factory, on_step=chk.on_step, on_round=chk.on_round)
    assert chk.rounds_seen == max(r["rounds"] for r in rows) + 1
    cap = config.options.round_cap
    for r in rows:
        assert r["rounds"] >= 1 and len(r["coverage_curve"]) == r["rounds"]
        assert cap is None or r["rounds"] <= cap
        assert r["exploration_cost"] == sum(r["agent_distance"])
        assert all(x <= y for x, y in zip(r["coverage_curve"], r["coverage_curve"][1:]))
        if r["completed"]:
            assert r["map_quality"] == 1.0 and r["coverage_curve"][-1] == 1.0
        if config.agents == 1:
            assert r["comm_cost_bits"] == 0
        stall, curve = config.options.stall_rounds, r["coverage_curve"]
        if stall is not None:  # no round before the last had the stall rule's stop
            assert all(curve[i] != curve[i - stall] for i in range(stall, len(curve) - 1))
    return rows


def check_batch_independence(config, seeds, factory=None):
    together = [strip_timing(r) for r in run_batch(config, seeds, maze_factory=factory)]
    alone = [strip_timing(run_batch(config, [s], maze_factory=factory)[0]) for s in seeds]
    assert together == alone


def fits(config) -> bool:
    rows = 2 * (config.size // 2) + 1
    return config.agents <= (rows - 2) ** 2


@pytest.mark.parametrize("selector", SELECTORS)
@settings(max_examples=examples(4))
@given(data=st.data())
def test_generated_mazes_keep_the_invariants(selector, data):
    config = data.draw(configs(selector))
    seeds = data.draw(st.lists(SEEDS, min_size=1, max_size=3, unique=True))
    if not fits(config):
        return
    rows = check_invariants(config, seeds)
    opts = config.options
    if opts.round_cap is None and opts.stall_rounds is None and opts.view_range >= 2:
        # generated mazes are explored fully with the paper's sensor range (with range 1 a run
        # can end idle with cells left: the SPEC's stop rule, not a fault; the stall rule ends
        # runs early by design)
        assert all(r["completed"] for r in rows), [r["seed"] for r in rows if not r["completed"]]


@pytest.mark.parametrize("selector", SELECTORS)
@settings(max_examples=examples(5))
@given(data=st.data())
def test_generated_mazes_fused_equals_step_and_batches_are_independent(selector, data):
    config = data.draw(configs(selector))
    seeds = data.draw(st.lists(SEEDS, min_size=2, max_size=3, unique=True))
    if not fits(config):
        return
    fused, plain = _pair(config, seeds)
    assert fused == plain
    check_batch_independence(config, seeds)


@pytest.mark.parametrize("selector", SELECTORS)
@settings(max_examples=examples(5))
@given(data=st.data())
def test_random_maps_keep_the_invariants_and_both_paths_agree(selector, data):
    from dataclasses import replace

    grid, agents = data.draw(random_maps())
    config = data.draw(configs(selector, max_agents=4))
    seeds = data.draw(st.lists(SEEDS, min_size=2, max_size=3, unique=True))
    config = replace(config, agents=agents, size=max(grid.shape))
    factory = map_factory(grid, agents)
    check_invariants(config, seeds, factory)
    fused, plain = _pair(config, seeds, maze_factory=factory)
    assert fused == plain
    check_batch_independence(config, seeds, factory)
