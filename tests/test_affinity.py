"""Which local worker runs which chunk (mazex.core.study.affinity), worked by hand."""

from __future__ import annotations

import random

import pytest

from mazex.core.experiment import ExperimentConfig
from mazex.core.study.affinity import AffinityQueue, kernel_group
from mazex.core.study.executors import ChunkTask


def chunk(selector: str, start: int, runs: int = 10, agents: int = 4, index: int = 0) -> ChunkTask:
    config = ExperimentConfig(selector=selector, agents=agents, size=15)
    reps = tuple(range(start, start + runs))
    return ChunkTask(index, config, reps, reps)


def study_order(selectors, blocks: int, runs: int = 10) -> list[ChunkTask]:
    """Chunks in a sweep's order: rep block first, then the cells (one a selector)."""
    return [chunk(s, b * runs, runs, index=i) for b in range(blocks) for i, s in enumerate(selectors)]


SIX = ("nf", "cu-lvp", "cu-jgr", "cu-mnm", "cu-bso", "hedac")


def test_chunks_of_one_selector_share_a_group_whatever_their_agents_size_or_prob():
    a = ExperimentConfig(selector="hedac", agents=2, size=15, obstacle_prob=0.15)
    b = ExperimentConfig(selector="hedac", agents=10, size=30, obstacle_prob=0.85)
    c = ExperimentConfig(selector="hedac", agents=2, size=15, selector_params={"iterations": 50})
    d = ExperimentConfig(selector="hedac", agents=2, size=15, partitioner="none")
    assert kernel_group(a) == kernel_group(b)
    assert len({kernel_group(a), kernel_group(c), kernel_group(d)}) == 3


def test_groups_of_equal_weight_go_to_the_lanes_in_turn():
    queue = AffinityQueue(study_order(SIX, blocks=3), lanes=2)
    selectors = [{g[0] for g in homes} for homes in queue.homes]
    assert selectors == [{"nf", "cu-jgr", "cu-bso"}, {"cu-lvp", "cu-mnm", "hedac"}]


def test_the_heaviest_group_goes_first_to_the_least_loaded_lane():
    # weights 5, 3, 2, 2 (chunks of 10 runs): 5 -> lane 0; 3 -> 1; 2 -> 1 (3 < 5); 2 -> 0 (5 = 5)
    tasks = [chunk("a", 10 * i) for i in range(5)] + [chunk("b", 10 * i) for i in range(3)] + \
            [chunk("c", 10 * i) for i in range(2)] + [chunk("d", 10 * i) for i in range(2)]
    queue = AffinityQueue(tasks, lanes=2)
    assert [sorted(g[0] for g in homes) for homes in queue.homes] == [["a", "d"], ["b", "c"]]


def test_a_lane_takes_its_homes_in_the_sweeps_order():
    tasks = study_order(SIX, blocks=2)
    queue = AffinityQueue(tasks, lanes=2)
    taken = [queue.take(0) for _ in range(6)]
    assert [(t.config.selector, t.start) for t in taken] == [
        ("nf", 0), ("cu-jgr", 0), ("cu-bso", 0), ("nf", 10), ("cu-jgr", 10), ("cu-bso", 10)]
    assert len(queue) == 6


def test_a_lane_with_nothing_of_its_own_joins_a_group_while_nothing_has_been_timed():
    queue = AffinityQueue([chunk("nf", 10 * i) for i in range(4)], lanes=2)
    assert queue.homes[1] == set()
    assert queue.take(0).start == 0
    assert queue.take(1).start == 10  # the same group: no time known, so joining pays
    assert queue.homes[0] == queue.homes[1]


def timed_queue(pending_runs_of_b: int) -> AffinityQueue:
    """Lane 0 has done group a; lane 1 is on group b. Lane 0's first chunk of a took 7 s for 10
    runs where a's steady chunks take 2 s (loading: 5 s); b's first took 6 s and its steady ones 1 s
    (loading: 5 s)."""
    tasks = [chunk("a", 0), chunk("b", 0), chunk("a", 10), chunk("b", 10)] + \
            [chunk("b", 20 + 10 * i) for i in range(pending_runs_of_b // 10)]
    queue = AffinityQueue(tasks, lanes=2)
    queue.homes = [{kernel_group(tasks[0].config)}, {kernel_group(tasks[1].config)}]
    for task, seconds, first in ((queue.take(0), 7.0, True), (queue.take(1), 6.0, True),
                                 (queue.take(0), 2.0, False), (queue.take(1), 1.0, False)):
        queue.record(task, seconds, first)
    return queue


def test_joining_pays_only_when_the_remaining_time_exceeds_the_loading():
    # loading L = 7 - 10 * 0.2 = 5 s (a's steady rate 0.2 s a run); b: 0.1 s a run, one lane
    assert timed_queue(40).load_seconds() == pytest.approx(5.0)
    assert timed_queue(40).take(0) is None  # R = 40 * 0.1 = 4 s <= 1 * 5 s: lane 1 alone is sooner
    joined = timed_queue(60).take(0)  # R = 6 s > 5 s
    assert (joined.config.selector, joined.start) == ("b", 20)
    assert timed_queue(40).take(0, force=True) is not None


def test_a_chunk_put_back_runs_in_its_place():
    tasks = study_order(("nf",), blocks=4)
    queue = AffinityQueue(tasks, lanes=1)
    first, second = queue.take(0), queue.take(0)
    queue.put_back(second)
    queue.put_back(first)
    assert [queue.take(0).start for _ in range(4)] == [0, 10, 20, 30]
    assert queue.take(0) is None and len(queue) == 0


@pytest.mark.parametrize("lanes", [1, 2, 3, 5])
def test_lanes_taking_at_random_times_run_every_chunk_once(lanes):
    """Lanes finish chunks at random times (the slowest group ten times the fastest) and take
    the next: every chunk is taken once, a lane never goes without work while its homes have
    some, and with six groups on two lanes each lane runs at most four of them."""
    rng = random.Random(lanes)
    tasks = study_order(SIX, blocks=12)
    cost = {s: 1 + 9 * i / 5 for i, s in enumerate(SIX)}
    queue = AffinityQueue(tasks, lanes)
    clock = [0.0] * lanes
    ran: list[list[str]] = [[] for _ in range(lanes)]
    seen = set()
    active = set(range(lanes))
    while active:
        lane = min(active, key=clock.__getitem__)
        task = queue.take(lane)
        if task is None:
            assert not any(queue._groups[k].pending for k in queue.homes[lane])
            active.discard(lane)
            if not active and len(queue):
                active.add(lane)  # the executor forces a chunk rather than stall
                task = queue.take(lane, force=True)
            else:
                continue
        assert id(task) not in seen
        seen.add(id(task))
        seconds = cost[task.config.selector] * rng.uniform(0.8, 1.2)
        first = task.config.selector not in ran[lane]
        clock[lane] += seconds + (5.0 if first else 0.0)
        queue.record(task, seconds + (5.0 if first else 0.0), first)
        if first:
            ran[lane].append(task.config.selector)
    assert len(seen) == len(tasks) and len(queue) == 0
    if lanes == 2:
        assert max(len(r) for r in ran) <= 4


def test_two_workers_each_run_one_selector_of_two(tmp_path):
    """Four chunks of two selectors, in the sweep's order (nf, cu-mnm, nf, cu-mnm): each worker
    runs the two of one selector, so each loads one selector's kernels; the rows are those of
    the same chunks run in this process."""
    from mazex.core.study.executors import LocalExecutor, run_chunk

    tasks = [chunk(s, start, runs=2, agents=2, index=i)
             for start in (0, 2) for i, s in enumerate(("nf", "cu-mnm"))]
    with LocalExecutor(2) as pool:
        got = {id(t): rows for t, rows in pool.run(tasks)}
    assert sorted(len(g) for g in pool.groups_run) == [1, 1]
    assert {g[0][0] for g in pool.groups_run} == {"nf", "cu-mnm"}
    for task in tasks:
        assert [o[2]["rounds"] for o in got[id(task)]] == [o[2]["rounds"] for o in run_chunk(task)]


def test_two_chunks_of_one_selector_run_on_two_workers_side_by_side():
    from mazex.core.study.executors import LocalExecutor

    tasks = [chunk("nf", start, runs=2, agents=2) for start in (0, 2)]
    with LocalExecutor(2) as pool:
        got = list(pool.run(tasks))
    assert len(got) == 2 and [len(g) for g in pool.groups_run] == [1, 1]
