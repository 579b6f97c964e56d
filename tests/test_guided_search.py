"""Guided path searches change no result.

On large grids a costly search towards a distant goal builds that goal's field, and the
agent's later searches towards it are guided by the field (an A* search, ``plan_guided`` in
``mazex.kernels.primitives``), which must trace exactly the path a plain search traces. These
tests switch guided searches on for small grids (a field for every search that reaches its goal,
or for none) and compare every metric, the coverage curve included, with the same runs without
them; they also check that the guided searches ran, and that agents walked kept paths (the next
cell of the path a guided search traced, taken without a search while a search would trace the
same: ``kept_step`` in ``mazex.kernels.frame``).
"""

import numpy as np
import pytest

from mazex.core import ExperimentConfig, ModelOptions, run_batch
from mazex.kernels import frame

CASES = [
    ("cu-lvp", "paper", {}, ModelOptions()),
    ("cu-lvp", "rooms", {}, ModelOptions()),
    ("cu-lvp", "corridors", {"width": 1}, ModelOptions()),
    ("cu-lvp", "corridors", {"width": 2}, ModelOptions(revisit_limit=None)),
    ("nf", "corridors", {"width": 2}, ModelOptions()),
    ("cu-mnm", "rooms", {}, ModelOptions()),
    ("cu-jgr", "paper", {}, ModelOptions(revisit_limit=1)),
    ("minpos", "corridors", {"width": 1}, ModelOptions()),
]


def _assert_guided_like_plain(monkeypatch, config, seeds=(0, 1, 2)):
    """The runs of ``config`` with a goal field for every search that reaches its goal, and
    with none, equal its runs without guided searches; returns the first one's counts."""
    seeds = list(seeds)
    monkeypatch.setattr(frame, "GUIDED_MIN_CELLS", 10**9)
    plain = _rows(config, seeds)
    guided_counts = None
    for payback in (0, 10**6):  # a goal field for every search, or for none
        monkeypatch.setattr(frame, "GUIDED_MIN_CELLS", 0)
        monkeypatch.setattr(frame, "FIELD_PAYBACK", payback)
        counts = []
        assert _rows(config, seeds, counts) == plain, (config, payback)
        assert counts[0]["plain"] > 0
        if payback == 0:
            assert counts[0]["fields"] > 0 and counts[0]["guided"] > 0
            guided_counts = counts[0]
        else:
            assert counts[0]["fields"] == counts[0]["guided"] == counts[0]["kept"] == 0
    return guided_counts


def _rows(config, seeds, counts=None):
    engines = []
    rows = run_batch(config, seeds, engine_hook=engines.append)
    if counts is not None:
        counts.append(engines[0]._loop.search_counts())
    return [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()
             if "seconds" not in k and k != "exploration_time"} for r in rows]


@pytest.mark.parametrize("selector,maze,params,options", CASES,
                         ids=[f"{s}-{m}-{i}" for i, (s, m, _, _) in enumerate(CASES)])
def test_guided_searches_give_the_runs_of_plain_searches(monkeypatch, selector, maze, params, options):
    for agents in (1, 4, 9):
        config = ExperimentConfig(selector=selector, agents=agents, size=30, obstacle_prob=0.85,
                                  maze_generator=maze, maze_params=params, options=options)
        counts = _assert_guided_like_plain(monkeypatch, config)
        assert counts["kept"] > 0, (selector, maze, agents)


def test_kept_paths_in_crowds_and_with_failures(monkeypatch):
    # many agents in a small open maze (marks that come and go on the paths' cells), and agents
    # that fail (their maps, fields and kept paths dropped)
    crowd = ExperimentConfig(selector="cu-lvp", agents=16, size=20, obstacle_prob=0.15)
    assert _assert_guided_like_plain(monkeypatch, crowd, seeds=range(4))["kept"] > 0
    failing = ExperimentConfig(selector="cu-lvp", agents=6, size=30, maze_generator="corridors",
                               maze_params={"width": 2}, faults="dropout",
                               faults_params={"rate": 0.01})
    assert _assert_guided_like_plain(monkeypatch, failing, seeds=range(3))["kept"] > 0


def test_searches_are_guided_from_the_papers_grids_up():
    small = ExperimentConfig(selector="cu-lvp", agents=2, size=15)
    engines = []
    run_batch(small, [0], engine_hook=engines.append)
    assert engines[0]._loop.guided is False
    assert engines[0]._loop.search_counts() == {"guided": 0, "plain": 0, "fields": 0, "kept": 0}
    for size in (30, 64):  # 31 x 31 = 961 cells, the paper's grids, and up: guided
        large = ExperimentConfig(selector="cu-lvp", agents=2, size=size,
                                 options=ModelOptions(round_cap=20))
        engines = []
        run_batch(large, [0], engine_hook=engines.append)
        assert engines[0]._loop.guided is True
        counts = engines[0]._loop.search_counts()
        # one search, or one step on a kept path, an agent step
        assert counts["guided"] + counts["plain"] + counts["kept"] == 2 * 20
