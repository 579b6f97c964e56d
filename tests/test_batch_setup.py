"""A batch's set-up and metrics outside the kernels: the process's cache of generated runs, the
target area's searches, and the metrics taken for a whole batch at once."""

import numpy as np
import pytest

from mazex.core import ExperimentConfig, run_batch
from mazex.core.maze import RunCache, generated_run
from mazex.core.metrics import batch_metrics, run_metrics


class Counting:
    """A generator that counts its calls around another."""

    def __init__(self, inner):
        self.inner, self.name, self.params, self.calls = inner, inner.name, inner.params, 0

    def generate(self, ctx, rng):
        self.calls += 1
        return self.inner.generate(ctx, rng)


def test_a_run_is_made_once_and_found_after_with_the_same_arrays(registry):
    paper = Counting(registry.create("maze", "paper", {}))
    cache = RunCache()
    grid, starts = cache.run(paper, 7, 15, 0.85, 3)
    want = generated_run(paper.inner, 7, 15, 0.85, 3)
    assert np.array_equal(grid, want[0]) and np.array_equal(starts, want[1])
    again = cache.run(paper, 7, 15, 0.85, 3)
    assert again[0] is grid and again[1] is starts and paper.calls == 1
    with pytest.raises(ValueError):
        grid[1, 1] = 1  # read-only: a caller cannot change what later batches get


def test_every_input_of_a_run_is_in_its_key(registry):
    paper = Counting(registry.create("maze", "paper", {}))
    cache = RunCache()
    cache.run(paper, 7, 15, 0.85, 3)
    for args in ((8, 15, 0.85, 3), (7, 17, 0.85, 3), (7, 15, 0.5, 3), (7, 15, 0.85, 4)):
        grid, starts = cache.run(paper, *args)
        want = generated_run(paper.inner, *args)
        assert np.array_equal(grid, want[0]) and np.array_equal(starts, want[1])
    assert paper.calls == 5
    rooms3 = Counting(registry.create("maze", "rooms", {"room": 3}))
    rooms5 = Counting(registry.create("maze", "rooms", {"room": 5}))
    a, b = cache.run(rooms3, 7, 21, 0.85, 2), cache.run(rooms5, 7, 21, 0.85, 2)
    assert rooms3.calls == rooms5.calls == 1 and not np.array_equal(a[0], b[0])


def test_the_oldest_runs_go_once_the_cache_is_full(registry):
    paper = Counting(registry.create("maze", "paper", {}))
    one = sum(a.nbytes for a in generated_run(paper.inner, 0, 15, 0.85, 2))
    cache = RunCache(max_bytes=2 * one)
    for seed in (0, 1, 2):
        cache.run(paper, seed, 15, 0.85, 2)
    cache.run(paper, 2, 15, 0.85, 2)
    cache.run(paper, 1, 15, 0.85, 2)
    assert paper.calls == 3
    cache.run(paper, 0, 15, 0.85, 2)  # the oldest, gone
    assert paper.calls == 4


def test_batch_metrics_are_the_rows_of_run_metrics_and_of_single_runs():
    config = ExperimentConfig(selector="cu-lvp", agents=3, size=15, obstacle_prob=0.5)
    seeds = [3, 4, 5, 6]
    rows = run_batch(config, seeds)
    for seed, row in zip(seeds, rows):
        alone = run_batch(config, [seed])[0]
        for key in ("rounds", "exploration_cost", "map_quality", "coverage_curve", "overlap",
                    "rounds_to_90", "rounds_to_99", "agent_distance", "comm_cost_bits"):
            assert row[key] == alone[key], key


def test_run_metrics_is_batch_metrics_row():
    from mazex.core.engine import Engine

    captured = {}
    config = ExperimentConfig(selector="nf", agents=2, size=15)
    run_batch(config, [1, 2, 3], engine_hook=lambda e: captured.setdefault("engine", e))
    state = captured["engine"].s
    rows = batch_metrics(state, 2)
    assert isinstance(captured["engine"], Engine) and len(rows) == 3
    for b in range(3):
        assert run_metrics(state, b, 2) == rows[b]


def test_the_target_area_holds_every_component_a_start_is_in():
    """Two free areas split by a wall column (col 4): run 0 has an agent in each, run 1 both
    agents in the left one (its second start already reached: no search of its own). The
    target is the reached free cells and their 4-neighbours inside the interior."""
    from mazex.core.engine import Engine

    truth = np.ones((2, 7, 9), dtype=np.int8)
    truth[:, 1:6, 1:4] = 0
    truth[:, 1:6, 5:8] = 0
    starts = np.array([[[1, 1], [1, 7]], [[1, 1], [5, 3]]], dtype=np.int32)
    captured = {}

    def keep(engine: Engine):
        captured["target"] = engine.target.copy()

    from mazex.core.experiment import ExperimentConfig as Config, run_batch as batch

    batch(Config(selector="nf", agents=2, size=9), [0, 1],
          maze_factory=lambda seed: (truth[seed], starts[seed]), engine_hook=keep)
    target = captured["target"]
    interior = np.zeros((7, 9), bool)
    interior[1:6, 1:8] = True
    left = np.zeros((7, 9), bool)
    left[1:6, 1:5] = True  # the left area and the wall column next to it
    right = np.zeros((7, 9), bool)
    right[1:6, 4:8] = True
    assert np.array_equal(target[0], (left | right) & interior)
    assert np.array_equal(target[1], left & interior)
    batch(Config(selector="nf", agents=2, size=9), [1],  # run 1 alone: one search
          maze_factory=lambda seed: (truth[seed], starts[seed]), engine_hook=keep)
    assert np.array_equal(captured["target"][0], left & interior)
