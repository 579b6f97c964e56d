"""The maze generator of SPEC section 2, random starts, and runs of any maze generator plugin.

Every maze and start set is a pure function of a seed: ``numpy.random.default_rng(seed)`` drives
first the walk, then the loops, then the starts. The ``paper`` generator plugin is
:func:`generate_maze`; :func:`generated_run` makes one run's maze and starts with any generator
(``--maze NAME``), and :func:`perfect_maze` is the depth-first walk without the reference's
quirks, for generators that carve a spanning tree over a lattice of their own.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from mazex.core.errors import ExploreError

FREE, WALL = 0, 1


@dataclass(frozen=True)
class MazeOptions:
    """Named quirks of the reference generator (defaults are the SPEC's).

    :param reenter_start: leave the walk's first lattice cell walled so that the walk re-enters it
        later, adding one extra passage (the reference's behaviour).
    :param untrap: run the un-trapping pass (step 5) that opens cells walled in on four sides.
    """

    reenter_start: bool = True
    untrap: bool = True


def outer_ring_is_wall(grid: np.ndarray) -> bool:
    """Whether every cell of the outer ring of ``grid`` (its last two axes; any leading axes are
    a batch) is non-zero (a wall). Every map keeps that ring as walls, and the kernels' searches
    rely on it: they step to neighbours without bounds checks."""
    return bool(grid[..., 0, :].all() and grid[..., -1, :].all()
                and grid[..., :, 0].all() and grid[..., :, -1].all())


def grid_shape(size: int) -> tuple[int, int]:
    """Rows and columns of the grid for ``size`` (``2*(size//2)+1`` each)."""
    n = 2 * (size // 2) + 1
    return n, n


def generate_maze(rows: int, cols: int, obstacle_prob: float, rng: np.random.Generator,
                  options: MazeOptions = MazeOptions()) -> np.ndarray:
    """Generate one maze; returns an ``(rows', cols')`` int8 grid with ``rows' = 2*(rows//2)+1``.

    :param rows: requested rows (the grid has ``2*(rows//2)+1``).
    :param cols: requested columns.
    :param obstacle_prob: probability that a free cell does *not* open its four neighbours.
    :param rng: the run's random generator (consumed in a fixed order).
    :param options: generator quirks.
    """
    from mazex.kernels.maze import untrap, walk

    h, w = rows // 2, cols // 2
    # 2. randomised depth-first walk over the lattice (a Taichi kernel: the walk is sequential).
    # Every lattice cell is entered once (the first one too when it is left walled) and left
    # once, so the walk makes a known number of steps, each drawing one permutation of the four
    # directions: they are drawn at once (Generator.permuted consumes the generator exactly as
    # that many permutation(4) calls).
    entries = h * w - (0 if options.reenter_start else 1)
    steps = 2 * entries + 1
    perms = rng.permuted(np.tile(np.arange(4, dtype=np.int32), (steps, 1)), axis=1)
    g = walk(perms, h, w, reenter_start=options.reenter_start)
    gh, gw = g.shape
    # 3. loops: every free cell opens its four neighbours with probability 1 - obstacle_prob
    # (the free cells in row-major order, one draw each; the opened cells' neighbours inside
    # the grid are freed, in any order: they all become free)
    free = np.flatnonzero(g == FREE)
    opens = rng.random(free.size) < (1.0 - obstacle_prob)
    opener = np.zeros(gh * gw, dtype=bool)
    opener[free[opens]] = True
    opener = opener.reshape(gh, gw)
    opened = np.zeros_like(opener)
    opened[1:, :] |= opener[:-1, :]   # down
    opened[:-1, :] |= opener[1:, :]   # up
    opened[:, 1:] |= opener[:, :-1]   # right
    opened[:, :-1] |= opener[:, 1:]   # left
    g[opened] = FREE
    # 4-5. rewall the border, un-trap (in place, row-major over every cell, each cell seeing the
    # earlier openings), rewall
    untrap(g, enabled=options.untrap)
    return g


def random_starts(grid: np.ndarray, agents: int, rng: np.random.Generator) -> np.ndarray:
    """``agents`` distinct free cells drawn uniformly; returns ``(agents, 2)`` int32."""
    free = np.argwhere(grid == FREE)
    if agents > len(free):
        raise ExploreError(f"{agents} agents do not fit in the {len(free)} free cells of the maze")
    pick = rng.choice(len(free), size=agents, replace=False)
    return free[pick].astype(np.int32)


def make_run(seed: int, size: int, obstacle_prob: float, agents: int,
             options: MazeOptions = MazeOptions()) -> tuple[np.ndarray, np.ndarray]:
    """The maze and starts of one run, fully determined by ``seed``."""
    rng = np.random.default_rng(seed)
    grid = generate_maze(size, size, obstacle_prob, rng, options)
    return grid, random_starts(grid, agents, rng)


def perfect_maze(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    """A spanning tree over ``h`` x ``w`` lattice cells, carved by the depth-first walk of
    :func:`generate_maze` (step 2) with its start cell opened first (no extra passage): the
    ``(2h + 1, 2w + 1)`` int8 grid whose cells ``(2x+1, 2y+1)`` are free, and the wall cell
    between two lattice neighbours is free exactly where the tree joins them. Draws one
    permutation of the four directions per step from ``rng`` (``2 h w - 1`` steps)."""
    from mazex.kernels.maze import walk

    steps = 2 * (h * w - 1) + 1
    perms = rng.permuted(np.tile(np.arange(4, dtype=np.int32), (steps, 1)), axis=1)
    return walk(perms, h, w, reenter_start=False)


def generated_run(generator, seed: int, size: int, obstacle_prob: float, agents: int,
                  options: MazeOptions = MazeOptions()) -> tuple[np.ndarray, np.ndarray]:
    """The maze and starts of one run with a :class:`mazex.core.api.MazeGenerator` instance:
    ``rng = numpy.random.default_rng(seed)`` makes the grid (:meth:`generate`), then the starts
    (:func:`random_starts`). With the ``paper`` generator this is :func:`make_run`, bit for bit.

    :raises PluginError: the generator returned something else than the grid it must.
    """
    rng = np.random.default_rng(seed)
    grid = _generate(generator, rng, size, obstacle_prob, options)
    return grid, random_starts(grid, agents, rng)


class RunCache:
    """The mazes and starts of the runs a process made last, so that another batch of the same
    runs (a sweep's selectors share their seeds: each maze is made once per worker instead of
    once per selector) takes them from here.

    A run is keyed by its generator's class and parameters, the seed, the size, the obstacle
    probability, the agent count and the maze options: everything :func:`generated_run` reads,
    as a generator makes its grid from its context, parameters and ``rng`` alone. The arrays are
    read-only (a batch stacks copies of them). The oldest runs go first once the arrays held
    pass ``max_bytes``.
    """

    def __init__(self, max_bytes: int = 64 << 20):
        self.max_bytes = max_bytes
        self._runs: OrderedDict = OrderedDict()
        self._bytes = 0

    def run(self, generator, seed: int, size: int, obstacle_prob: float, agents: int,
            options: MazeOptions = MazeOptions()) -> tuple[np.ndarray, np.ndarray]:
        """:func:`generated_run`'s maze and starts, made now or found."""
        key = (type(generator), repr(sorted(generator.params.items())), int(seed), int(size),
               float(obstacle_prob), int(agents), options)
        found = self._runs.get(key)
        if found is not None:
            self._runs.move_to_end(key)
            return found
        grid, starts = (a.copy() for a in generated_run(generator, seed, size, obstacle_prob,
                                                        agents, options))
        for a in (grid, starts):
            a.setflags(write=False)
        self._runs[key] = (grid, starts)
        self._bytes += grid.nbytes + starts.nbytes
        while self._bytes > self.max_bytes and len(self._runs) > 1:
            _, (g, st) = self._runs.popitem(last=False)
            self._bytes -= g.nbytes + st.nbytes
        return grid, starts


#: the process's :class:`RunCache` (batches of generated mazes take their runs from it)
RUNS = RunCache()


def generated_grid(generator, seed: int, size: int, obstacle_prob: float = 0.85,
                   options: MazeOptions = MazeOptions()) -> np.ndarray:
    """The maze of :func:`generated_run` alone (the grid is drawn before the starts, so it is the
    same grid): what ``explore map export`` writes."""
    return _generate(generator, np.random.default_rng(seed), size, obstacle_prob, options)


def _generate(generator, rng: np.random.Generator, size: int, obstacle_prob: float,
              options: MazeOptions) -> np.ndarray:
    from mazex.core.api import MazeContext

    ctx = MazeContext(size, obstacle_prob, options)
    return check_grid(generator.generate(ctx, rng), ctx, generator.name)


def check_grid(grid, ctx, name: str) -> np.ndarray:
    """A generator's answer as the C-contiguous int8 grid, or a one-line
    :class:`~mazex.core.errors.PluginError`: it must be ``(ctx.rows, ctx.cols)`` of 0 and 1
    with a walled outer ring and at least one free cell."""
    from mazex.core.errors import PluginError

    g = np.asarray(grid)
    what = f"maze generator '{name}'"
    if g.shape != (ctx.rows, ctx.cols):
        raise PluginError(f"{what} returned a grid of shape {g.shape}, expected {(ctx.rows, ctx.cols)}")
    if g.dtype.kind not in "biu":
        raise PluginError(f"{what} returned a grid of {g.dtype}, expected integers 0 (free) and 1 (wall)")
    if g.size and not (g.min() >= FREE and g.max() <= WALL):
        raise PluginError(f"{what} returned cells other than 0 (free) and 1 (wall)")
    if not outer_ring_is_wall(g):
        raise PluginError(f"{what} returned a grid whose outer ring is not all wall")
    if not (g == FREE).any():
        raise PluginError(f"{what} returned a grid without a free cell")
    return np.ascontiguousarray(g, dtype=np.int8)
