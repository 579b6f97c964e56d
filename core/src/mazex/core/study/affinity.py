"""Which local worker runs which chunk: each worker keeps to a few kernel groups.

A worker process loads a whole-run kernel the first time it runs a chunk that needs it: Taichi
traces the kernel's Python and compiles its cached IR again, 0.7-5 s a kernel depending on the
machine's load. With one shared queue every worker soon runs every selector of a sweep and loads
every kernel (the paper's study: six per worker). Here the chunks are grouped by what decides
their kernels (:func:`kernel_group`), each group is given to one worker up front (its *home*),
largest groups first to the least loaded worker, and a worker takes the earliest chunk of its
homes. A worker whose homes are done takes on another worker's group (it becomes a home of both)
only where that pays: when the group's remaining time, spread over the workers that already
have it, exceeds what loading it costs (both estimated from the chunks run so far).

Which worker runs a chunk changes no result (the runs depend on their seeds alone); it changes
how often kernels are loaded, and the order in which the chunks finish.
"""

from __future__ import annotations

import bisect
import statistics
from dataclasses import dataclass, field
from typing import Hashable, Sequence

from mazex.core.experiment import kernel_options
from mazex.core.maze import grid_shape


def kernel_group(config) -> Hashable:
    """What chunks that share their compiled kernels have in common: the plugins, their
    parameters, the model options that decide kernels (:func:`kernel_options`), and the maze
    generator with its options. Not the agent count, size or obstacle probability (kernels take
    those as arguments)."""
    def params(d: dict) -> str:
        return repr(sorted(d.items()))

    return (config.selector, params(config.selector_params), config.partitioner,
            params(config.partitioner_params), config.comm, params(config.comm_params),
            config.faults, params(config.faults_params), config.maze_generator,
            params(config.maze_params), repr(kernel_options(config.options)), repr(config.maze))


def chunk_weight(task) -> float:
    """A chunk's expected cost before any has run: runs x agents x cells."""
    rows, cols = grid_shape(task.config.size)
    return len(task.reps) * task.config.agents * rows * cols


@dataclass
class _Group:
    pending: list = field(default_factory=list)  # (order, task), sorted by order
    steady_seconds: float = 0.0  # lane time of chunks that were not a lane's first of the group
    steady_runs: int = 0
    all_seconds: float = 0.0
    all_runs: int = 0

    def pending_runs(self) -> int:
        return sum(len(task.reps) for _, task in self.pending)

    def seconds_a_run(self) -> float | None:
        if self.steady_runs:
            return self.steady_seconds / self.steady_runs
        if self.all_runs:
            return self.all_seconds / self.all_runs
        return None


class AffinityQueue:
    """The chunks still to run, and each lane's (worker's) kernel groups.

    :param tasks: the chunks in the order they should start (the sweep's: rep block first).
    :param lanes: the number of workers.
    """

    def __init__(self, tasks: Sequence, lanes: int):
        self._groups: dict[Hashable, _Group] = {}
        self._order: dict[int, int] = {}
        weights: dict[Hashable, float] = {}
        for order, task in enumerate(tasks):
            key = kernel_group(task.config)
            self._groups.setdefault(key, _Group()).pending.append((order, task))
            weights[key] = weights.get(key, 0.0) + chunk_weight(task)
            self._order[id(task)] = order
        self.homes: list[set] = [set() for _ in range(lanes)]
        planned = [0.0] * lanes
        for key in sorted(weights, key=lambda k: -weights[k]):  # stable: ties in first-seen order
            lane = min(range(lanes), key=planned.__getitem__)
            self.homes[lane].add(key)
            planned[lane] += weights[key]
        self._first_chunks: list[tuple[Hashable, float, int]] = []  # (group, seconds, runs)

    def __len__(self) -> int:
        return sum(len(g.pending) for g in self._groups.values())

    def take(self, lane: int, force: bool = False):
        """The next chunk for ``lane``: the earliest of its homes; else one of the group it pays
        most to join (``force``: whether or not it pays); ``None`` when there is none."""
        key = self._earliest(self.homes[lane]) or self._worth_joining(lane, force)
        if key is None:
            return None
        self.homes[lane].add(key)
        return self._groups[key].pending.pop(0)[1]

    def put_back(self, task) -> None:
        """A chunk to run again (its worker died): back in its place in the order."""
        group = self._groups[kernel_group(task.config)]
        bisect.insort(group.pending, (self._order[id(task)], task), key=lambda item: item[0])

    def record(self, task, seconds: float, first: bool) -> None:
        """``task`` took ``seconds`` of its lane; ``first``: the lane's first chunk of its group
        since the lane (its process) started, so the seconds include loading its kernels."""
        key = kernel_group(task.config)
        group = self._groups[key]
        runs = len(task.reps)
        group.all_seconds += seconds
        group.all_runs += runs
        if first:
            self._first_chunks.append((key, seconds, runs))
        else:
            group.steady_seconds += seconds
            group.steady_runs += runs

    def load_seconds(self) -> float:
        """What taking on a group costs a lane: the median, over the lanes' first chunks of a
        group, of their time beyond the group's steady time for as many runs (0 before any)."""
        extra = []
        for key, seconds, runs in self._first_chunks:
            group = self._groups[key]
            if group.steady_runs:
                extra.append(max(0.0, seconds - runs * group.steady_seconds / group.steady_runs))
        return statistics.median(extra) if extra else 0.0

    def _earliest(self, keys) -> Hashable | None:
        heads = [(self._groups[k].pending[0][0], k) for k in keys if self._groups[k].pending]
        return min(heads, key=lambda head: head[0])[1] if heads else None

    def _worth_joining(self, lane: int, force: bool) -> Hashable | None:
        """The group whose remaining time per lane that has it is largest, if joining it pays:
        ``n`` lanes finish its remaining time ``R`` in ``R / n``, and ``n + 1`` lanes, one of which
        loads it first (``L``), in ``(R + L) / (n + 1)``: sooner when ``R > n * L``."""
        rates = {key: g.seconds_a_run() for key, g in self._groups.items()}
        known = [r for r in rates.values() if r is not None]
        default_rate = statistics.fmean(known) if known else None
        load = self.load_seconds()
        best, best_share = None, -1.0
        for key, group in self._groups.items():
            if not group.pending or key in self.homes[lane]:
                continue
            sharers = sum(key in homes for homes in self.homes)
            rate = rates[key] or default_rate
            remaining = float("inf") if rate is None else group.pending_runs() * rate
            if not force and remaining <= sharers * load:
                continue
            share = remaining / max(1, sharers)
            if share > best_share:
                best, best_share = key, share
        return best
