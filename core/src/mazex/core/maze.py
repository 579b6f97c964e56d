"""The maze generator of SPEC section 2 and random starts.

Every maze and start set is a pure function of a seed: ``numpy.random.default_rng(seed)`` drives
first the walk, then the loops, then the starts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mazex.core.errors import ExploreError

FREE, WALL = 0, 1
_DIRS = ((1, 0), (-1, 0), (0, 1), (0, -1))


@dataclass(frozen=True)
class MazeOptions:
    """Named quirks of the reference generator (defaults are the SPEC's).

    :param reenter_start: leave the walk's first lattice cell walled so that the walk re-enters it
        later, adding one extra passage (the reference's behaviour).
    :param untrap: run the un-trapping pass (step 5) that opens cells walled in on four sides.
    """

    reenter_start: bool = True
    untrap: bool = True


def grid_shape(size: int) -> tuple[int, int]:
    """Rows and columns of the grid for ``size`` (``2*(size//2)+1`` each)."""
    n = 2 * (size // 2) + 1
    return n, n


def _rewall_border(g: np.ndarray) -> None:
    g[0, :] = WALL
    g[-1, :] = WALL
    g[:, 0] = WALL
    g[:, -1] = WALL


def generate_maze(rows: int, cols: int, obstacle_prob: float, rng: np.random.Generator,
                  options: MazeOptions = MazeOptions()) -> np.ndarray:
    """Generate one maze; returns an ``(rows', cols')`` int8 grid with ``rows' = 2*(rows//2)+1``.

    :param rows: requested rows (the grid has ``2*(rows//2)+1``).
    :param cols: requested columns.
    :param obstacle_prob: probability that a free cell does *not* open its four neighbours.
    :param rng: the run's random generator (consumed in a fixed order).
    :param options: generator quirks.
    """
    h, w = rows // 2, cols // 2
    gh, gw = 2 * h + 1, 2 * w + 1
    g = [[WALL] * gw for _ in range(gh)]  # Python lists: element access is the walk's cost
    # 2. randomised depth-first walk over the lattice. Every lattice cell is entered once (the
    # first one too when it is left walled) and left once, so the walk makes a known number of
    # steps, each drawing one permutation of the four directions: they are drawn at once
    # (Generator.permuted consumes the generator exactly as that many permutation(4) calls).
    stack = [(0, 0)]
    if not options.reenter_start:
        g[1][1] = FREE
    entries = h * w - (0 if options.reenter_start else 1)
    steps = 2 * entries + 1
    perms = rng.permuted(np.tile(np.arange(4), (steps, 1)), axis=1).tolist()
    step = 0
    while stack:
        x, y = stack[-1]
        order = perms[step]
        step += 1
        for k in order:
            dx, dy = _DIRS[k]
            nx, ny = x + dx, y + dy
            if 0 <= nx < h and 0 <= ny < w and g[2 * nx + 1][2 * ny + 1] == WALL:
                g[2 * nx + 1][2 * ny + 1] = FREE
                g[2 * x + 1 + dx][2 * y + 1 + dy] = FREE
                stack.append((nx, ny))
                break
        else:
            stack.pop()
    if step != steps:  # the walk's step count is fixed by the lattice; never happens
        raise AssertionError(f"maze walk took {step} steps, expected {steps}")
    g = np.array(g, dtype=np.int8).reshape(gh, gw)
    # 3. loops: every free cell opens its four neighbours with probability 1 - obstacle_prob
    free = np.argwhere(g == FREE)
    opens = rng.random(len(free)) < (1.0 - obstacle_prob)
    for dr, dc in _DIRS:
        rr, cc = free[opens, 0] + dr, free[opens, 1] + dc
        ok = (rr >= 0) & (rr < gh) & (cc >= 0) & (cc < gw)
        g[rr[ok], cc[ok]] = FREE
    _rewall_border(g)
    # 5. un-trapping, in place, row-major over every cell (each cell sees the earlier openings)
    if options.untrap:
        rows_ = g.tolist()
        for r in range(1, gh - 1):
            above, row, below = rows_[r - 1], rows_[r], rows_[r + 1]
            for c in range(1, gw - 1):
                if below[c] and above[c] and row[c + 1] and row[c - 1]:
                    below[c] = above[c] = row[c + 1] = row[c - 1] = FREE
        g = np.array(rows_, dtype=np.int8).reshape(gh, gw)
    _rewall_border(g)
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
