"""The ``line-of-sight`` communication model: ``broadcast`` through free space only.

Two agents talk when they are within broadcast's Manhattan range *and* the straight segment
between their cells' centres crosses no wall of the true maze. The line rule is the *supercover*
of the segment: every cell whose interior the segment passes through, and where it passes exactly
through a cell corner, both cells beside that corner too (so a diagonal gap between two walls
that touch at a corner blocks the radio). The set depends only on the two cells, not on their
order, so the rule is symmetric. Walking it in integers: with ``nx = |dc|``, ``ny = |dr|`` and the
steps taken ``ix``, ``iy``, the next crossing is a corner when ``(1 + 2 ix) ny == (1 + 2 iy) nx``,
a column line when it is smaller, a row line when larger. Costs are broadcast's
(``2 * rows * cols`` bits per ordered pair that exchanges). On a map without interior walls it is
``broadcast`` exactly.
"""

import numpy as np

from mazex.core import hookimpl
from mazex.kernels.protocol import form_if_unchanged
from mazex.plugins.broadcast import Broadcast


def clear_lines(truth: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """``(B, A, A)`` bool: the supercover of the segment between agents ``a`` and ``b``'s cells
    holds no wall of ``truth`` ``(B, H, W)`` (the diagonal: True)."""
    b_count, agents = pos.shape[:2]
    shape = (b_count, agents, agents)
    r0 = np.broadcast_to(pos[:, :, None, 0], shape).astype(np.int64)
    c0 = np.broadcast_to(pos[:, :, None, 1], shape).astype(np.int64)
    r1 = np.broadcast_to(pos[:, None, :, 0], shape).astype(np.int64)
    c1 = np.broadcast_to(pos[:, None, :, 1], shape).astype(np.int64)
    ny, nx = np.abs(r1 - r0), np.abs(c1 - c0)
    sy, sx = np.where(r1 >= r0, 1, -1), np.where(c1 >= c0, 1, -1)
    run = np.broadcast_to(np.arange(b_count)[:, None, None], shape)
    r, c = r0.copy(), c0.copy()
    ix = np.zeros(shape, dtype=np.int64)
    iy = np.zeros(shape, dtype=np.int64)
    clear = np.ones(shape, dtype=bool)
    wall = truth == 1
    for _ in range(int((nx + ny).max()) if nx.size else 0):
        going = (ix < nx) | (iy < ny)
        if not going.any():
            break
        d = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx
        corner = going & (d == 0)
        if corner.any():  # both cells beside the corner
            rr, cc = r[corner], c[corner]
            g = run[corner]
            hit = wall[g, rr, cc + sx[corner]] | wall[g, rr + sy[corner], cc]
            clear[corner] &= ~hit
        step_x = going & (d <= 0)
        step_y = going & (d >= 0)
        c = c + np.where(step_x, sx, 0)
        ix = ix + step_x
        r = r + np.where(step_y, sy, 0)
        iy = iy + step_y
        clear &= ~(going & wall[run, r, c])
    return clear


class LineOfSight(Broadcast):
    name = "line-of-sight"
    summary = "broadcast within range whose segment (supercover) crosses no wall of the true maze"

    def kernel_form(self):
        from mazex.plugins.line_of_sight.kernel import LineOfSightKernel

        return form_if_unchanged(self, LineOfSight, ("exchange", "in_range"), LineOfSightKernel)

    def in_range(self, pos: np.ndarray) -> np.ndarray:
        return super().in_range(pos) & clear_lines(self.world.truth, pos)


@hookimpl
def register_comm_models(register):
    register(LineOfSight)
