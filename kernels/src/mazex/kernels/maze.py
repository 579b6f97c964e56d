"""The maze generator's sequential steps (SPEC section 2) in Taichi kernels.

:func:`mazex.core.maze.generate_maze` draws every random number with numpy, in the reference's
order. :func:`walk` runs the randomised depth-first walk from the drawn permutations; numpy opens
the loops; :func:`untrap` rewalls the border, un-traps and rewalls again, each exactly as the
step-by-step Python version did (``tests/test_maze.py`` compares digests of its mazes, and the
kernels against the Python steps in :mod:`mazex.kernels.reference`). The walk and the
un-trapping pass are sequential by nature, most of a millisecond of Python per 30 x 30 maze; here
they take microseconds.
"""

import numpy as np

from mazex.kernels.runtime import ensure_init
from mazex.kernels.tiers import PythonFirst

_K: dict = {}
#: a process's first few small mazes take the Python steps (:mod:`mazex.kernels.tiers`)
_walk_in_python, _untrap_in_python = PythonFirst(), PythonFirst()

FREE, WALL = 0, 1


def _build():
    if _K:
        return _K
    ti = ensure_init()
    from mazex.kernels.ops import _Launcher

    i8 = ti.types.ndarray(dtype=ti.i8, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)

    @ti.func
    def _rewall(g: ti.template(), gh, gw):
        for c in range(gw):
            g[c] = ti.cast(WALL, ti.i8)
            g[(gh - 1) * gw + c] = ti.cast(WALL, ti.i8)
        for r in range(gh):
            g[r * gw] = ti.cast(WALL, ti.i8)
            g[r * gw + gw - 1] = ti.cast(WALL, ti.i8)

    @ti.kernel
    def walk_k(perms: i32, g: i8, stack: i32, out: i32, h: ti.i32, w: ti.i32, reenter: ti.i32):
        ti.loop_config(serialize=True)
        for _ in range(1):
            gh = 2 * h + 1
            gw = 2 * w + 1
            n_steps = perms.shape[0] // 4
            for x in range(gh * gw):
                g[x] = ti.cast(WALL, ti.i8)
            if reenter == 0:
                g[gw + 1] = ti.cast(FREE, ti.i8)
            # the walk over the lattice: at each step the first direction of the step's
            # permutation that leads to a walled lattice cell, else back
            stack[0] = 0
            sp = 1
            step = 0
            while sp > 0 and step < n_steps:
                cur = stack[sp - 1]
                x = ti.raw_div(cur, w)
                y = cur - x * w
                moved = 0
                for j in range(4):
                    if moved == 0:
                        k = perms[step * 4 + j]
                        dx = 0
                        dy = 0
                        if k == 0:
                            dx = 1
                        elif k == 1:
                            dx = -1
                        elif k == 2:
                            dy = 1
                        else:
                            dy = -1
                        nx = x + dx
                        ny = y + dy
                        if 0 <= nx < h and 0 <= ny < w:
                            if g[(2 * nx + 1) * gw + 2 * ny + 1] == WALL:
                                g[(2 * nx + 1) * gw + 2 * ny + 1] = ti.cast(FREE, ti.i8)
                                g[(2 * x + 1 + dx) * gw + 2 * y + 1 + dy] = ti.cast(FREE, ti.i8)
                                stack[sp] = nx * w + ny
                                sp += 1
                                moved = 1
                step += 1
                if moved == 0:
                    sp -= 1
            out[0] = step
            out[1] = sp  # 0: the walk ended

    @ti.kernel
    def untrap_k(g: i8, gh: ti.i32, gw: ti.i32, untrap: ti.i32):
        ti.loop_config(serialize=True)
        for _ in range(1):
            _rewall(g, gh, gw)
            # in place, row-major: a cell walled in on four sides opens them
            if untrap != 0:
                for r in range(1, gh - 1):
                    for c in range(1, gw - 1):
                        i = r * gw + c
                        if g[i + gw] != 0 and g[i - gw] != 0 and g[i + 1] != 0 and g[i - 1] != 0:
                            g[i + gw] = ti.cast(FREE, ti.i8)
                            g[i - gw] = ti.cast(FREE, ti.i8)
                            g[i + 1] = ti.cast(FREE, ti.i8)
                            g[i - 1] = ti.cast(FREE, ti.i8)
            _rewall(g, gh, gw)

    A8 = (np.dtype(np.int8), 1)
    A32 = (np.dtype(np.int32), 1)
    _K["walk"] = _Launcher(walk_k, (A32, A8, A32, A32, int, int, int))
    _K["untrap"] = _Launcher(untrap_k, (A8, int, int, int))
    return _K


def walk(perms: np.ndarray, h: int, w: int, *, reenter_start: bool) -> np.ndarray:
    """The randomised depth-first walk over ``h`` x ``w`` lattice cells: a ``(2h + 1, 2w + 1)``
    int8 grid, walls but for the lattice cells and passages it opened.

    :param perms: ``(steps, 4)`` the walk's direction permutations (0 down, 1 up, 2 right,
        3 left), one per step (a step enters the first walled neighbour in its order, else goes
        back); the walk must take exactly ``steps`` steps.
    :param reenter_start: the first lattice cell starts walled (the walk enters it again later).
    """
    if _walk_in_python((2 * h + 1) * (2 * w + 1)):
        from mazex.kernels.reference import walk_ref

        return walk_ref(perms, h, w, reenter_start)
    k = _build()
    g = np.empty((2 * h + 1) * (2 * w + 1), dtype=np.int8)
    out = np.zeros(2, dtype=np.int32)
    k["walk"](np.ascontiguousarray(perms, dtype=np.int32).reshape(-1), g,
              np.empty(h * w + 1, dtype=np.int32), out, int(h), int(w), int(reenter_start))
    if out[0] != len(perms) or out[1] != 0:  # fixed by the lattice; never happens
        raise AssertionError(f"maze walk took {out[0]} steps, expected {len(perms)}")
    return g.reshape(2 * h + 1, 2 * w + 1)


def untrap(g: np.ndarray, *, enabled: bool = True) -> None:
    """In place on the C-contiguous int8 grid ``g``: rewall the border, then (if ``enabled``)
    the un-trapping pass, row-major, each cell seeing the earlier openings: where a cell's four
    neighbours are all walls, they open; then rewall the border again."""
    if _untrap_in_python(g.size):
        from mazex.kernels.reference import untrap_ref

        g[...] = untrap_ref(g, enabled)
        return
    k = _build()
    gh, gw = g.shape
    k["untrap"](g.reshape(-1), int(gh), int(gw), int(enabled))
