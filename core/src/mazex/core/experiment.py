"""Composing plugins into runs: the library call behind ``explore run``."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, Sequence

import numpy as np

from mazex.core.engine import Engine, ModelOptions
from mazex.core.errors import ExploreError
from mazex.core.limits import INT32_MAX, check_memory, check_seeds
from mazex.core.maze import RUNS, MazeOptions, grid_shape
from mazex.core.metrics import batch_metrics
from mazex.core.plugins import Registry, default_registry

MazeFactory = Callable[[int], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything that is shared by the runs of one batch (all but the seed).

    :param selector: goal selector name (or alias); default, as for ``explore run``: ``cu-lvp``
        when installed, else ``nf``.
    :param partitioner: partitioner name.
    :param comm: communication model name.
    :param agents: number of agents.
    :param size: maze size (the grid is ``2*(size//2)+1`` square).
    :param obstacle_prob: the generator's obstacle probability.
    :param selector_params: selector parameters (raw strings or values).
    :param partitioner_params: partitioner parameters.
    :param comm_params: communication model parameters.
    :param faults: fault model name (``none``: no robot fails).
    :param faults_params: fault model parameters.
    :param options: model quirks (view range, anti-revisit, round cap, stall rule).
    :param maze: the ``paper`` generator's quirks.
    :param maze_generator: the maze generator plugin (``--maze``): ``paper`` (the SPEC's),
        ``corridors``, ``rooms``, ``random`` or a third party's.
    :param maze_params: its parameters (raw strings or values).
    """

    selector: str = field(default_factory=lambda: default_selector())
    partitioner: str = "voronoi"
    comm: str = "broadcast"
    agents: int = 4
    size: int = 30
    obstacle_prob: float = 0.85
    selector_params: dict = field(default_factory=dict)
    partitioner_params: dict = field(default_factory=dict)
    comm_params: dict = field(default_factory=dict)
    faults: str = "none"
    faults_params: dict = field(default_factory=dict)
    options: ModelOptions = ModelOptions()
    maze: MazeOptions = MazeOptions()
    maze_generator: str = "paper"
    maze_params: dict = field(default_factory=dict)


def default_selector(registry: Registry | None = None) -> str:
    """``cu-lvp`` when installed, else ``nf``."""
    registry = registry or default_registry()
    return "cu-lvp" if "cu-lvp" in registry.entries["selector"] else "nf"


def validate(config: ExperimentConfig, registry: Registry | None = None, custom_maze: bool = False):
    """Check sizes, counts and plugin names; return the three plugin instances.

    :raises ExploreError: with a one-line message naming the problem.
    """
    registry = registry or default_registry()
    if not custom_maze and config.size < 5:
        raise ExploreError(f"size must be at least 5, got {config.size}")
    if not (0.0 <= config.obstacle_prob <= 1.0):
        raise ExploreError(f"obstacle probability must be in [0, 1], got {config.obstacle_prob}")
    if config.agents < 1:
        raise ExploreError(f"agents must be at least 1, got {config.agents}")
    if not 1 <= config.options.view_range <= INT32_MAX:
        raise ExploreError(f"view range must be in [1, {INT32_MAX}], got {config.options.view_range}")
    if config.options.revisit_limit is not None and not 0 <= config.options.revisit_limit <= INT32_MAX:
        raise ExploreError(f"revisit limit must be in [0, {INT32_MAX}], got {config.options.revisit_limit}")
    if config.options.round_cap is not None and not 1 <= config.options.round_cap <= INT32_MAX:
        raise ExploreError(f"round cap must be in [1, {INT32_MAX}], got {config.options.round_cap}")
    stall = config.options.stall_rounds
    if stall is not None and not 1 <= stall <= INT32_MAX:
        raise ExploreError(f"stall rounds must be in [1, {INT32_MAX}], got {stall}")
    if not custom_maze:
        rows, cols = grid_shape(config.size)
        interior = (rows - 2) * (cols - 2)
        if config.agents > interior:
            raise ExploreError(
                f"{config.agents} agents cannot fit in a {rows}x{cols} maze ({interior} interior cells)"
            )
        check_memory(rows, cols, config.agents)
        maze_generator(config, registry)
    selector = registry.create("selector", config.selector, config.selector_params)
    partitioner = registry.create("partitioner", config.partitioner, config.partitioner_params)
    comm = registry.create("comm", config.comm, config.comm_params)
    fault_model(config, registry)
    return selector, partitioner, comm


def maze_generator(config: ExperimentConfig, registry: Registry | None = None):
    """The configured maze generator, instantiated with its parameters and checked against the
    size (:meth:`mazex.core.api.MazeGenerator.check`).

    :raises ExploreError: an unknown generator, a bad parameter, a size it cannot fill.
    """
    from mazex.core.api import MazeContext

    registry = registry or default_registry()
    generator = registry.create("maze", config.maze_generator, config.maze_params)
    generator.check(MazeContext(config.size, config.obstacle_prob, config.maze))
    return generator


def fault_model(config: ExperimentConfig, registry: Registry | None = None):
    """The configuration's fault model, checked against its agent count.

    :raises ExploreError: an unknown model, a bad parameter, a schedule naming a missing agent.
    """
    registry = registry or default_registry()
    faults = registry.create("faults", config.faults, config.faults_params)
    faults.check(config.agents)
    return faults


#: the batches this process has already loaded the kernels of (see :func:`load_kernels`)
_loaded: set[tuple] = set()


def kernel_options(options: ModelOptions) -> ModelOptions:
    """The model options that decide which kernels a batch compiles or loads: all but the run's
    end rules (the round cap, the stall rule), which kernels take as arguments."""
    return replace(options, round_cap=None, stall_rounds=None)


def _load_key(config: ExperimentConfig, plugins: tuple, shape: tuple, hooks: tuple) -> tuple:
    """What decides which kernels a batch compiles or loads: the plugin classes and their
    parameters, the agent count, the grid shape, the model options but the run's end rules (the
    round cap, the stall rule), and whether per-step or per-round callbacks force the
    step-by-step loop. Not the seeds, the end rules or the grid's contents."""
    params = tuple(repr(sorted(p.params.items())) for p in plugins)
    return (tuple(type(p) for p in plugins), params, config.agents, shape,
            kernel_options(config.options), config.maze,
            hooks)


#: The largest grid (cells) on which a single run, with no path asked for, takes the step-by-step
#: path (:func:`single_run_is_fused`).
QUICK_RUN_CELLS = 32 * 32


def single_run_is_fused(rows: int, cols: int) -> bool:
    """Whether one run on a ``rows x cols`` grid should take the fused path (``True``) or the
    step-by-step path (``False``) when the caller has not chosen: ``explore run``'s default.

    Both give the same results; they differ in what a fresh process must load first. The fused
    path's whole-run kernel takes about 0.7 s to load in each process (Taichi traces its Python,
    then optimises and compiles the cached LLVM IR again), while a whole run on the step path of
    a 31 x 31 grid takes 0.1-0.6 s, its small kernels included. So a single run on at most
    :data:`QUICK_RUN_CELLS` cells gets its result sooner on the step path; any larger run, and
    every batch and sweep, on the fused path.
    """
    return rows * cols > QUICK_RUN_CELLS


def load_kernels(config: ExperimentConfig, seed: int, registry: Registry | None = None,
                 maze_factory: MazeFactory | None = None, on_step: bool = False,
                 on_round: bool = False) -> float:
    """Compile or load (from Taichi's cache) every kernel that a batch of ``config`` launches,
    by running its first ``seed`` for one round; once per process and batch kind (the same
    plugins, agents, grid shape and options). Returns the seconds it took, 0.0 when already
    done.

    :func:`run_batch` calls it before it starts its clock, so that ``compute_seconds`` and
    ``exploration_time`` are the runs' own time, never the kernels' loading (which would
    otherwise land in the first batch each process runs: a sweep's first chunk per worker).

    :param on_step: the batch will run with a per-step callback (the step-by-step loop).
    :param on_round: the batch will run with a per-round callback.
    """
    import time

    check_seeds([seed])
    registry = registry or default_registry()
    plugins = (*validate(config, registry, custom_maze=maze_factory is not None),
               fault_model(config, registry))
    shape = grid_shape(config.size) if maze_factory is None else \
        tuple(np.shape(maze_factory(seed)[0]))
    key = _load_key(config, plugins, shape, (on_step, on_round))
    if key in _loaded:
        return 0.0
    t0 = time.perf_counter()
    one_round = replace(config, options=replace(config.options, round_cap=1, stall_rounds=None))
    _run(one_round, [seed], registry, maze_factory,
         on_step=(lambda *a: None) if on_step else None,
         on_round=(lambda *a: None) if on_round else None)
    _loaded.add(key)
    return time.perf_counter() - t0


def run_batch(config: ExperimentConfig, seeds: Sequence[int], registry: Registry | None = None,
              maze_factory: MazeFactory | None = None, profile: dict | None = None,
              engine_hook: Callable[[Engine], None] | None = None,
              on_step=None, on_round=None) -> list[dict[str, Any]]:
    """Run one batch: every seed with the same configuration; one result row per seed.

    :param config: the shared configuration.
    :param seeds: one seed per run; the seed fully determines maze and starts.
    :param registry: plugins to use (default: the installed ones).
    :param maze_factory: ``seed -> (grid, starts)`` to replace the generator (an injectable maze).
    :param profile: if given, filled with seconds per phase for the batch.
    :param engine_hook: called with the engine before it runs (for tests and animations).
    :param on_step: passed to :meth:`Engine.run` (called after every agent step).
    :param on_round: passed to :meth:`Engine.run` (called after the start and every round).
    :raises ExploreError: a seed outside ``[0, 2**63 - 1]``, a bad configuration, or a batch whose
        estimated memory exceeds the limit (:mod:`mazex.core.limits`), before anything is allocated.

    The kernels the batch needs are compiled or loaded first (:func:`load_kernels`), outside
    the runs' timing.
    """
    registry = registry or default_registry()
    seeds = check_seeds(seeds)
    validate(config, registry, custom_maze=maze_factory is not None)
    if not seeds:
        return []
    shape = grid_shape(config.size) if maze_factory is None else np.shape(maze_factory(seeds[0])[0])
    check_memory(shape[0], shape[1], config.agents, len(seeds))
    load_kernels(config, seeds[0], registry, maze_factory, on_step is not None, on_round is not None)
    return _run(config, seeds, registry, maze_factory, profile, engine_hook, on_step, on_round)


def _run(config: ExperimentConfig, seeds: list[int], registry: Registry,
         maze_factory: MazeFactory | None, profile: dict | None = None,
         engine_hook: Callable[[Engine], None] | None = None,
         on_step=None, on_round=None) -> list[dict[str, Any]]:
    """:func:`run_batch` without the kernel loading."""
    selector, partitioner, comm = validate(config, registry, custom_maze=maze_factory is not None)
    generator = maze_generator(config, registry) if maze_factory is None else None
    faults = fault_model(config, registry)
    grids, starts = [], []
    for seed in seeds:
        if maze_factory is None:
            g, st = RUNS.run(generator, seed, config.size, config.obstacle_prob, config.agents,
                             config.maze)
        else:
            g, st = maze_factory(seed)
        grids.append(g)
        starts.append(st)
    shapes = {g.shape for g in grids}
    if len(shapes) != 1:
        raise ExploreError("all runs of a batch must share one grid shape")
    engine = Engine(np.stack(grids), np.stack(starts), selector, partitioner, comm, config.options,
                    profile=profile is not None, seeds=seeds, faults=faults)
    if engine_hook is not None:
        engine_hook(engine)
    state = engine.run(on_step=on_step, on_round=on_round)
    if profile is not None:
        profile.update(engine.profile)
    rows, cols = engine.H, engine.W
    base = {
        "selector": selector.name,
        "partitioner": partitioner.name,
        "comm": comm.name,
        "faults": faults.name,
        "size": config.size,
        "rows": rows,
        "cols": cols,
        "obstacle_prob": config.obstacle_prob,
        "agents": config.agents,
        "view_range": config.options.view_range,
    }
    out = []
    metrics = batch_metrics(state, config.agents)
    for b, seed in enumerate(seeds):
        row = dict(base, seed=seed)
        row["params"] = dict(selector.params)
        row["partitioner_params"] = dict(partitioner.params)
        row["comm_params"] = dict(comm.params)
        row["maze"] = None if generator is None else generator.name  # None: a maze_factory's grid
        row["maze_params"] = None if generator is None else dict(generator.params)
        row["faults_params"] = dict(faults.params)
        row.update(metrics[b])
        out.append(row)
    return out


def explore(config: ExperimentConfig, seed: int = 0, **kwargs) -> dict[str, Any]:
    """One run (a batch of one)."""
    return run_batch(config, [seed], **kwargs)[0]
