"""Guided path searches change no result.

On large grids a costly search towards a distant goal builds that goal's field, and the
agent's later searches towards it are guided by the field (an A* search, ``plan_guided`` in
``mazex.kernels.primitives``), which must trace exactly the path a plain search traces. These
tests switch guided searches on for small grids (a field for every search that reaches its goal,
or for none) and compare every metric, the coverage curve included, with the same runs without
them; they also check that the guided searches ran, that agents walked kept paths (the next
cell of the path a guided search traced, taken without a search while a search would trace the
same: ``kept_step`` in ``mazex.kernels.frame``), that agents whose kept path blocked ahead
stepped on without a search (``detour_step``), and that a field repaired after cells came to
block holds the distances a field built afresh would (``field_repair``).
"""

import dataclasses
from collections import deque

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
    """The runs of ``config`` with a goal field for every search that reaches its goal (each
    whole and repaired before every guided search, with blocked kept paths followed from depth
    2; or each cut at its goal's distance and built again before every guided search; or as
    shipped; or as shipped but blocked kept paths left for a search), and with none, equal its
    runs without guided searches; returns the search counts of the first run as shipped (with
    ``detoured_from_2``, the steps on blocked kept paths from depth 2) and the cells repaired in
    the first run with repairs before every guided search."""
    seeds = list(seeds)
    monkeypatch.setattr(frame, "GUIDED_MIN_CELLS", 10**9)
    plain = _rows(config, seeds)
    guided_counts = repaired = None
    # (FIELD_PAYBACK, REPAIR_RATIO, DETOUR_LEVEL, FIELD_MARGIN): a goal field for every search,
    # whole and repaired before every guided search, blocked kept paths followed from depth 2;
    # cut at the goal's distance and built again before every guided search; as shipped;
    # without following blocked kept paths; or no field
    shipped = (frame.REPAIR_RATIO, frame.DETOUR_LEVEL, frame.FIELD_MARGIN)
    modes = ((0, 0, 2, -1), (0, 0, 2, 0), (0, *shipped), (0, frame.REPAIR_RATIO, 0,
             frame.FIELD_MARGIN), (10**6, *shipped))
    for payback, ratio, level, margin in modes:
        monkeypatch.setattr(frame, "GUIDED_MIN_CELLS", 0)
        monkeypatch.setattr(frame, "FIELD_PAYBACK", payback)
        monkeypatch.setattr(frame, "REPAIR_RATIO", ratio)
        monkeypatch.setattr(frame, "DETOUR_LEVEL", level)
        monkeypatch.setattr(frame, "FIELD_MARGIN", margin)
        counts = []
        assert _rows(config, seeds, counts) == plain, (config, payback, ratio, level, margin)
        assert counts[0]["plain"] > 0
        if payback == 0:
            assert counts[0]["fields"] > 0 and counts[0]["guided"] > 0
            if ratio == 0 and margin < 0:
                repaired = counts[0]["repaired"]
                detoured = counts[0]["detoured"]
            elif ratio == 0:
                pass  # cut fields, built again whole before a guided search (then repaired)
            elif level > 0:
                guided_counts = dict(counts[0], detoured_from_2=detoured)
            else:
                assert counts[0]["detoured"] == 0
        else:
            assert counts[0]["fields"] == counts[0]["guided"] == counts[0]["kept"] == 0
            assert counts[0]["repairs"] == counts[0]["repaired"] == counts[0]["detoured"] == 0
    return guided_counts, repaired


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
    repaired = detoured = 0
    for agents in (1, 4, 9):
        config = ExperimentConfig(selector=selector, agents=agents, size=30, obstacle_prob=0.85,
                                  maze_generator=maze, maze_params=params, options=options)
        counts, cells = _assert_guided_like_plain(monkeypatch, config)
        assert counts["kept"] > 0, (selector, maze, agents)
        repaired += cells
        detoured += counts["detoured_from_2"]
    assert repaired > 0 and detoured > 0


def test_kept_paths_in_crowds_and_with_failures(monkeypatch):
    # many agents in a small open maze (marks that come and go on the paths' cells), and agents
    # that fail (their maps, fields and kept paths dropped)
    crowd = ExperimentConfig(selector="cu-lvp", agents=16, size=20, obstacle_prob=0.15)
    counts, repaired = _assert_guided_like_plain(monkeypatch, crowd, seeds=range(4))
    assert counts["kept"] > 0 and repaired > 0
    assert counts["detoured"] > 0
    failing = ExperimentConfig(selector="cu-lvp", agents=6, size=30, maze_generator="corridors",
                               maze_params={"width": 2}, faults="dropout",
                               faults_params={"rate": 0.01})
    counts, repaired = _assert_guided_like_plain(monkeypatch, failing, seeds=range(3))
    assert counts["kept"] > 0 and repaired > 0
    assert counts["detoured"] > 0


def _blocking(known, steps_off, limit):
    # the cells that block a search on an agent's map, flat: its walls, and the cells it stepped
    # off more than limit times (no limit: walls only)
    blocks = (known == 1).ravel()
    if limit is not None:
        blocks |= (steps_off > limit).ravel()
    return blocks


def _fresh_field(known, steps_off, limit, goal):
    # the goal field built afresh on an agent's map: BFS distances from the goal through the
    # cells that do not block (-1 elsewhere)
    w = known.shape[1]
    blocks = _blocking(known, steps_off, limit)
    field = np.full(blocks.size, -1)
    field[goal] = 0
    todo = deque([goal])
    while todo:
        x = todo.popleft()
        for y in (x + w, x - w, x + 1, x - 1):
            if field[y] < 0 and not blocks[y]:
                field[y] = field[x] + 1
                todo.append(y)
    return field


@pytest.mark.parametrize("maze,params,agents", [("corridors", {"width": 2}, 4), ("paper", {}, 6),
                                                ("rooms", {}, 3)])
@pytest.mark.parametrize("ratio", [0, frame.REPAIR_RATIO])
@pytest.mark.parametrize("margin", [-1, 0, frame.FIELD_MARGIN])
def test_goal_fields_are_bounds_and_repaired_fields_fresh_distances(monkeypatch, maze, params,
                                                                    agents, ratio, margin):
    # runs stopped at many rounds, with a field for every search that reaches its goal, and
    # each field repaired (or, cut, built again) before every guided search (ratio 0) or after
    # a costly one. A whole field with no cell come to block since it was built or repaired
    # holds the distances of a field built afresh on the agent's map as it is; every whole
    # field is a lower bound of them and -1 wherever they are (a cell that blocks, or out of the
    # goal's reach). A cut field (margin >= 0: cut at the distance of the goal from where the
    # plain search that built it started, plus margin) is -1 where a cell blocks and a lower
    # bound elsewhere, of the parity of each cell's grid distance to the goal (so open
    # neighbours' values are one apart); with no cell come to block, it holds the fresh
    # distances up to its cut and more than the cut elsewhere
    monkeypatch.setattr(frame, "GUIDED_MIN_CELLS", 0)
    monkeypatch.setattr(frame, "FIELD_PAYBACK", 0)
    monkeypatch.setattr(frame, "REPAIR_RATIO", ratio)
    monkeypatch.setattr(frame, "FIELD_MARGIN", margin)
    exact = slack = repairs = cut_fields = 0
    for cap in range(3, 80, 7):
        config = ExperimentConfig(selector="cu-lvp", agents=agents, size=30, obstacle_prob=0.85,
                                  maze_generator=maze, maze_params=params,
                                  options=ModelOptions(round_cap=cap))
        engines = []
        run_batch(config, [cap], engine_hook=engines.append)
        loop, state = engines[0]._loop, engines[0].s
        repairs += loop.search_counts()["repairs"]
        goals = loop.segment("frame.field_goal")[0]
        fields = loop.segment("frame.goal_field")[0].reshape(agents, -1)
        pending = loop.segment("frame.field_pending_count")[0]
        cuts = loop.segment("frame.field_cut")[0]
        limit = config.options.revisit_limit
        for a in range(agents):
            if goals[a] < 0:
                continue
            fresh = _fresh_field(state.known[0, a], state.steps_off[0, a], limit, goals[a])
            field = fields[a]
            if cuts[a] >= 0:
                cut = cuts[a]
                cut_fields += 1
                blocks = _blocking(state.known[0, a], state.steps_off[0, a], limit)
                assert np.all(field[blocks] == -1) and np.all(field[~blocks] >= 0), (maze, cap, a)
                reached = fresh >= 0
                assert np.all(field[reached] <= fresh[reached]), (maze, cap, a)
                rows, cols = np.divmod(np.arange(field.size), state.known.shape[-1])
                g_row, g_col = divmod(int(goals[a]), state.known.shape[-1])
                grid = np.abs(rows - g_row) + np.abs(cols - g_col)
                assert np.all((field[~blocks] - grid[~blocks]) % 2 == 0), (maze, cap, a)
                if pending[a] == 0:
                    inside = reached & (fresh <= cut)
                    assert np.array_equal(field[inside], fresh[inside]), (maze, cap, a)
                    assert np.all(field[~blocks & ~inside] > cut), (maze, cap, a)
                    exact += 1
            elif pending[a] == 0:
                assert np.array_equal(field, fresh), (maze, cap, a)
                exact += 1
            else:
                assert np.all(field[fresh < 0] < 0), (maze, cap, a)
                assert np.all(field <= fresh), (maze, cap, a)
                slack += int(np.any(field != fresh))
    assert exact > 0
    assert (cut_fields > 0) == (margin >= 0)
    if ratio == 0 and margin < 0:
        assert repairs > 0 and slack > 0


def test_searches_are_guided_from_the_papers_grids_up():
    small = ExperimentConfig(selector="cu-lvp", agents=2, size=15)
    engines = []
    run_batch(small, [0], engine_hook=engines.append)
    assert engines[0]._loop.guided is False
    assert engines[0]._loop.search_counts() == dict.fromkeys(frame.SEARCH_COUNTS, 0)
    for size in (30, 64):  # 31 x 31 = 961 cells, the paper's grids, and up: guided
        large = ExperimentConfig(selector="cu-lvp", agents=2, size=size,
                                 options=ModelOptions(round_cap=20))
        engines = []
        run_batch(large, [0], engine_hook=engines.append)
        assert engines[0]._loop.guided is True
        counts = engines[0]._loop.search_counts()
        # one search, or one step on a kept path, an agent step
        assert counts["guided"] + counts["plain"] + counts["kept"] == 2 * 20


@pytest.mark.parametrize("config", [
    ExperimentConfig(selector="cu-lvp", agents=4, size=30, maze_generator="corridors",
                     maze_params={"width": 2}),
    ExperimentConfig(selector="cu-jgr", agents=6, size=24, obstacle_prob=0.15,
                     options=ModelOptions(revisit_limit=1)),
    ExperimentConfig(selector="cu-lvp", agents=6, size=30, maze_generator="corridors",
                     maze_params={"width": 2}, faults="dropout", faults_params={"rate": 0.02}),
], ids=["corridors", "limit-1", "failures"])
def test_blocked_bitsets_hold_the_maps_walls_and_cells_over_the_limit(config):
    # a whole run's plain searches and goal fields read each agent's blocked bitset instead of
    # its map and counts: in runs stopped at many rounds (walls learned by sensing and in
    # exchanges and merges, counts over the limit, counts reset when an agent is stuck, maps
    # lost when an agent fails), the bitset holds exactly the cells that are walls on the
    # agent's map or stepped off more than the revisit limit
    over_limit = 0
    for cap in range(2, 120, 9):
        capped = dataclasses.replace(config, options=dataclasses.replace(config.options,
                                                                         round_cap=cap))
        engines = []
        run_batch(capped, [cap], engine_hook=engines.append)
        loop, state = engines[0]._loop, engines[0].s
        agents, h, w = state.known.shape[1:]
        words = loop.segment("frame.blocked", "uint64")[0].reshape(agents, -1)
        limit = config.options.revisit_limit
        for a in range(agents):
            bits = np.unpackbits(words[a].view(np.uint8), bitorder="little")[:h * w] != 0
            blocks = _blocking(state.known[0, a], state.steps_off[0, a], limit)
            over_limit += int(np.count_nonzero(blocks & (state.known[0, a] != 1).ravel()))
            assert np.array_equal(bits, blocks), (cap, a)
    if config.options.revisit_limit == 1:
        assert over_limit > 0
