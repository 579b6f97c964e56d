"""Where a sweep's chunks run: in this process, in local worker processes, or on a Dask cluster.

A chunk is one cell and a range of reps, run as ONE :func:`mazex.core.run_batch` call by
:func:`run_chunk`. Every executor yields ``(task, outcomes)`` as chunks finish; the sweep writes
them (only the sweep's own process writes files).

Taichi must not be running in a process that forks, so local workers are started with ``spawn``
and each sets ``MAZEX_THREADS=1`` before its first kernel call (one Taichi thread per worker, one
worker per core).
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import Iterable, Iterator

from mazex.core.errors import ExploreError, PluginError
from mazex.core.experiment import ExperimentConfig, load_kernels, run_batch
from mazex.core.limits import WORKERS_MAX, check_range
from mazex.core.plugins import Registry
from mazex.core.study.timeouts import RunTimeout, load_limit, time_limit, timeout_text
from mazex.kernels.runtime import quick_exit


class SweepError(PluginError):
    """A sweep that could not go on (a worker died, a chunk raised something that is not a plugin
    error, the cluster was lost); finished chunks are kept and the same command resumes."""


@dataclass(frozen=True)
class ChunkTask:
    """One chunk: the cell's configuration and its reps with their seeds.

    :param map_path: for a map sweep, the map file as an absolute path; the worker loads it (once
        per chunk) and checks its grid against ``map_digest`` (the file must not change under a
        sweep). ``config.size`` is already the map's ``max(rows, cols)``.
    """

    index: int  # position of the cell in the plan
    config: ExperimentConfig
    reps: tuple[int, ...]
    seeds: tuple[int, ...]
    map_path: str | None = None
    map_digest: str | None = None
    timeout: float | None = None  # seconds a run may take (see mazex.core.study.timeouts)

    @property
    def start(self) -> int:
        return self.reps[0]

    @property
    def stop(self) -> int:
        return self.reps[-1] + 1


#: ``(rep, seed, row or None, error text or None)`` per run of a chunk.
Outcome = tuple[int, int, "dict | None", "str | None"]


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _chunk_map(task: ChunkTask):
    """``(maze_factory, map name)`` of a map chunk (the map loaded here, in the worker), or
    ``(None, None)``."""
    if task.map_path is None:
        return None, None
    from mazex.core.maps import load_map, map_factory
    from mazex.core.study.plan import grid_digest

    spec = load_map(task.map_path)
    if task.map_digest is not None and grid_digest(spec.grid) != task.map_digest:
        raise ExploreError(f"map {task.map_path}: the file changed during the sweep")
    return map_factory(spec, task.config.agents), spec.name


def run_chunk(task: ChunkTask, registry: Registry | None = None) -> list[Outcome]:
    """Run a chunk as one batch. If the batch raises :class:`PluginError` or goes past
    ``task.timeout``, run its seeds one by one, each under the limit, so that only the failing
    runs are recorded as failed (with the error text, or ``timed out after N s``); the others
    are the same runs as in the batch (results never depend on the batch). The kernels are
    loaded first (one round of the first seed) under :func:`load_limit`, outside the runs' limit."""
    factory, map_name = _chunk_map(task)

    def batch(seeds: list[int]) -> list[dict]:
        with time_limit(task.timeout):
            rows = run_batch(task.config, seeds, registry=registry, maze_factory=factory)
        if map_name is not None:
            for row in rows:
                row["map"] = map_name
        return rows

    loading = load_limit(task.timeout)
    try:  # the kernels' loading is not a run's time: it has its own, longer limit
        with time_limit(loading):
            load_kernels(task.config, task.seeds[0], registry, factory)
    except PluginError:
        pass  # the runs below record it
    except RunTimeout:
        text = f"timed out after {loading:g} s in its first round (the kernels' loading)"
        return [(r, s, None, text) for r, s in zip(task.reps, task.seeds)]
    try:
        rows = batch(list(task.seeds))
        return [(r, s, row, None) for r, s, row in zip(task.reps, task.seeds, rows)]
    except (PluginError, RunTimeout):
        pass  # isolate the failing runs below
    out: list[Outcome] = []
    for r, s in zip(task.reps, task.seeds):
        try:
            out.append((r, s, batch([s])[0], None))
        except PluginError as exc:
            out.append((r, s, None, _one_line(exc)))
        except RunTimeout:
            out.append((r, s, None, timeout_text(task.timeout)))
    return out


# --------------------------------------------------------------------------- in this process
class InProcessExecutor:
    """Runs the chunks one after the other in this process (``--workers 1``); it sees plugin
    classes registered at runtime through ``registry``."""

    slots = 1

    def __init__(self, registry: Registry | None = None):
        self.registry = registry

    def __enter__(self):
        os.environ.setdefault("MAZEX_THREADS", "1")
        return self

    def __exit__(self, *exc):
        return None

    def run(self, tasks: Iterable[ChunkTask]) -> Iterator[tuple[ChunkTask, list[Outcome]]]:
        for task in tasks:
            yield task, run_chunk(task, self.registry)


# --------------------------------------------------------------------------- local processes
def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:  # the sweep died (kill -9): stop computing for nobody
            os._exit(1)


def _worker_init(parent: int) -> None:
    os.environ["MAZEX_THREADS"] = "1"
    # Taichi writes the kernels it compiled to its disk cache only when it is stopped; a
    # worker's interpreter exits without stopping it, so every later sweep compiled them again
    atexit.register(quick_exit)
    # Ctrl-C reaches the whole process group: the sweep's process decides what happens (it stops
    # the workers), so a worker never dies half-way through a chunk on its own
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


@contextlib.contextmanager
def _main_script_hidden():
    """While active, processes spawned by this one do not re-run its main script or module.

    ``spawn`` starts a worker by importing the parent's ``__main__`` again (from its ``__file__``,
    or by name for ``python -m``), which reruns a script's unguarded top-level code: a plain
    script that calls :func:`run_sweep` would start the sweep again in every worker. The workers
    only run :func:`run_chunk` on picklable mazex objects, so they need nothing from it.
    """
    main = sys.modules.get("__main__")
    saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if main is not None and k in main.__dict__}
    for k in saved:
        if k == "__file__":
            del main.__file__
        else:
            main.__spec__ = None
    try:
        yield
    finally:
        for k, v in saved.items():
            setattr(main, k, v)


class _Lane:
    """One worker process of a :class:`LocalExecutor` (a pool of one), the chunks it has queued
    and the kernel groups it has run since it started."""

    def __init__(self, index: int):
        self.index = index
        self.pool = None
        self.queued: list[tuple] = []  # (future, task), in the order they run
        self.loaded: set = set()
        self.free_since = 0.0  # when its last chunk came back (its next one started)

    def start(self) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.pool = ProcessPoolExecutor(max_workers=1,
                                        mp_context=multiprocessing.get_context("spawn"),
                                        initializer=_worker_init, initargs=(os.getpid(),))
        self.queued, self.loaded = [], set()

    def submit(self, task: ChunkTask) -> None:
        with _main_script_hidden():  # the worker starts at its first submission
            fut = self.pool.submit(run_chunk, task)
        if not self.queued:
            self.free_since = time.monotonic()
        self.queued.append((fut, task))

    def stop(self, terminate: bool) -> None:
        if self.pool is None:
            return
        if terminate:  # interrupted or failed: abandon the chunks in flight
            for proc in list(getattr(self.pool, "_processes", {}).values()):
                proc.terminate()
        self.pool.shutdown(wait=not terminate, cancel_futures=True)
        self.pool = None


class LocalExecutor:
    """``workers`` spawned processes (default: one per core), each a pool of one.

    Chunks go to the workers by kernel group (:mod:`mazex.core.study.affinity`), so that each
    worker loads the whole-run kernels of a few selectors instead of all of them; which worker
    runs a chunk changes no result.

    A worker that dies (killed, out of memory, a crash in a plugin) is started again and every
    chunk it had not sent back is run again, so nothing is lost or duplicated. A chunk that was
    unfinished at ``SUSPECT_AFTER`` such deaths has its runs run one at a time, each alone (no
    other worker busy): a run whose worker dies then is the cause, and is recorded as failed
    (``worker process died running it (alone)``); the chunk's other runs are kept and the sweep
    goes on.
    """

    SUSPECT_AFTER = 2
    #: chunks queued on a worker at once: the next one starts while the sweep writes the last
    DEPTH = 2

    def __init__(self, workers: int | None = None):
        self.slots = workers or available_cores()
        self._lanes: list[_Lane] = []
        self.restarts = 0
        #: per worker, the kernel groups in the order it first ran a chunk of each (a worker
        #: started again counts its groups again: it loads their kernels again)
        self.groups_run: list[list] = [[] for _ in range(self.slots)]

    def __enter__(self):
        self._lanes = [_Lane(i) for i in range(self.slots)]
        for lane in self._lanes:
            lane.start()
        return self

    def __exit__(self, exc_type, *exc):
        for lane in self._lanes:
            lane.stop(terminate=exc_type is not None)
        self._lanes = []
        return None

    def run(self, tasks: Iterable[ChunkTask]) -> Iterator[tuple[ChunkTask, list[Outcome]]]:
        from collections import Counter
        from concurrent.futures import FIRST_COMPLETED, wait

        from mazex.core.study.affinity import AffinityQueue, kernel_group

        queue = AffinityQueue(list(tasks), self.slots)
        deaths, suspects = Counter(), []
        while True:
            if not suspects:
                self._fill(queue)
            busy = {fut: lane for lane in self._lanes for fut, _ in lane.queued}
            if not busy:
                for task in suspects:
                    yield task, self._alone(task)
                if not suspects and not len(queue):
                    return
                suspects = []
                continue
            wait(busy, return_when=FIRST_COMPLETED)
            for lane in self._lanes:
                while lane.queued and lane.queued[0][0].done():
                    fut, task = lane.queued[0]
                    outcomes = self._result(fut, task)
                    if outcomes is None:  # the worker died: hand back what it had not finished
                        for lost in self._restart(lane):
                            deaths[id(lost)] += 1
                            if deaths[id(lost)] >= self.SUSPECT_AFTER:
                                suspects.append(lost)
                            else:
                                queue.put_back(lost)
                        break
                    lane.queued.pop(0)
                    now = time.monotonic()
                    group = kernel_group(task.config)
                    first = group not in lane.loaded
                    queue.record(task, now - lane.free_since, first)
                    if first:
                        lane.loaded.add(group)
                        self.groups_run[lane.index].append(group)
                    lane.free_since = now
                    yield task, outcomes

    def _fill(self, queue) -> None:
        # one chunk on every worker before a second on any: a sweep of two chunks of one
        # selector runs them side by side
        for depth in range(1, self.DEPTH + 1):
            for lane in self._lanes:
                if len(lane.queued) < depth:
                    task = queue.take(lane.index)
                    if task is not None:
                        lane.submit(task)
        if len(queue) and not any(lane.queued for lane in self._lanes):
            self._lanes[0].submit(queue.take(0, force=True))  # never stall with chunks left

    @staticmethod
    def _result(fut, task: ChunkTask) -> list[Outcome] | None:
        """The chunk's outcomes; ``None`` when its worker died."""
        from concurrent.futures.process import BrokenProcessPool

        try:
            return fut.result()
        except BrokenProcessPool:
            return None
        except ExploreError:
            raise
        except Exception as exc:
            raise SweepError(f"chunk of {task.config.selector}, {task.config.agents} agents, "
                             f"reps {task.start}-{task.stop - 1} raised "
                             f"{type(exc).__name__}: {_one_line(exc)}") from exc

    def _restart(self, lane: _Lane) -> list[ChunkTask]:
        """Start ``lane``'s worker again; the chunks it had queued."""
        self.restarts += 1
        unfinished = [task for _, task in lane.queued]
        lane.pool.shutdown(wait=False, cancel_futures=True)
        lane.start()
        return unfinished

    def _alone(self, task: ChunkTask) -> list[Outcome]:
        """The runs of ``task`` one at a time on the first worker, no other busy: a worker that
        dies now died of that run, which is recorded as failed."""
        from dataclasses import replace

        lane = self._lanes[0]
        outcomes: list[Outcome] = []
        for r, s in zip(task.reps, task.seeds):
            one = replace(task, reps=(r,), seeds=(s,))
            lane.submit(one)
            got = self._result(lane.queued[0][0], one)
            if got is None:
                self._restart(lane)
                got = [(r, s, None, "worker process died running it (alone)")]
            else:
                lane.queued.pop(0)
            outcomes.extend(got)
        return outcomes


# --------------------------------------------------------------------------- dask
_dask_lock = threading.Lock()


def run_chunk_on_worker(task: ChunkTask) -> list[Outcome]:
    """:func:`run_chunk` on a Dask worker: one Taichi thread, one chunk at a time per process
    (Taichi kernels are not launched from several threads at once)."""
    from mazex.kernels import runtime

    if not runtime.is_initialised():
        os.environ["MAZEX_THREADS"] = "1"
    with _dask_lock:
        return run_chunk(task)


class DaskExecutor:
    """Sends the chunks to the Dask distributed scheduler at ``address``."""

    def __init__(self, address: str, timeout: float = 20.0):
        self.address = address
        self.timeout = timeout
        self.client = None
        self.slots = 1

    def __enter__(self):
        from mazex.core.extras import require

        require("dask", "--executor dask")
        from distributed import Client

        try:
            self.client = Client(self.address, timeout=self.timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ExploreError(f"cannot reach the Dask scheduler at {self.address}: "
                               f"{_one_line(exc)}") from None
        self.slots = max(1, sum(self.client.nthreads().values()))
        return self

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
            self.client = None

    def run(self, tasks: Iterable[ChunkTask]) -> Iterator[tuple[ChunkTask, list[Outcome]]]:
        from distributed import as_completed

        tasks = list(tasks)
        futures = self.client.map(run_chunk_on_worker, tasks, pure=False)
        by_key = {f.key: t for f, t in zip(futures, tasks)}
        try:
            for fut in as_completed(futures, loop=self.client.loop):
                task = by_key[fut.key]
                try:
                    yield task, fut.result()
                except ExploreError:
                    raise
                except Exception as exc:
                    raise SweepError(f"chunk of {task.config.selector}, {task.config.agents} agents, "
                                     f"reps {task.start}-{task.stop - 1} failed on the cluster: "
                                     f"{type(exc).__name__}: {_one_line(exc)}") from exc
        finally:
            self.client.cancel([f for f in futures if not f.done()])


def make_executor(kind: str = "local", workers: int | None = None, scheduler: str | None = None,
                  registry: Registry | None = None):
    """``local`` (``workers == 1``: in this process), or ``dask`` at ``scheduler``."""
    if kind == "local":
        if scheduler:
            raise ExploreError("--scheduler is only for --executor dask")
        if workers is not None:
            check_range("workers", workers, 0, WORKERS_MAX)
        if workers == 1:
            return InProcessExecutor(registry)
        return LocalExecutor(workers or None)
    if kind == "dask":
        from mazex.core.extras import require

        require("dask", "--executor dask")
        if not scheduler:
            raise ExploreError("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
        return DaskExecutor(scheduler)
    raise ExploreError(f"unknown executor '{kind}' (valid: local, dask)")
