"""The ``balanced`` partitioner: regions of equal size grown from the starts.

The rule: with ``N`` interior cells and ``A`` agents, agent ``a``'s share is ``N // A`` cells, one
more for the first ``N % A`` agents. All regions grow from their starts at the same pace, by
Manhattan distance (walls are not known at the start, so they are handed out like any cell):
taking every (cell, agent) pair in order of distance, then agent index, then row-major cell
index, the cell goes to that agent when it is still unclaimed and the agent is short of its share.
So regions are ``voronoi``'s until an agent is full, the sizes are exactly the shares (they differ
by at most one), and a cell lost to a full neighbour goes to the next nearest agent with room (a
region can then have a detached piece at its edge). Regions merge exactly as ``voronoi``'s do
(SPEC 6), with its kernel form.
"""

import numpy as np

from mazex.core import hookimpl
from mazex.plugins.voronoi import Voronoi


def shares(cells: int, agents: int) -> np.ndarray:
    """``(A,)`` every agent's share of ``cells``: ``cells // A``, one more for the first
    ``cells % A`` agents."""
    out = np.full(agents, cells // agents, dtype=np.int64)
    out[: cells % agents] += 1
    return out


def balanced_owner(interior: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """``(B, H, W)`` int16 owners (see the module docstring); ``-1`` on the border ring."""
    h, w = interior.shape
    b_count, agents = starts.shape[:2]
    cells = np.flatnonzero(interior.reshape(-1))
    rr, cc = cells // w, cells % w
    out = np.full((b_count, h * w), -1, dtype=np.int16)
    for n in range(b_count):
        d = (np.abs(rr[None] - starts[n, :, 0, None]) + np.abs(cc[None] - starts[n, :, 1, None]))
        agent_of = np.repeat(np.arange(agents), len(cells))
        cell_of = np.tile(np.arange(len(cells)), agents)
        order = np.lexsort((cell_of, agent_of, d.reshape(-1)))  # distance, agent, row-major
        room = shares(len(cells), agents)
        owner = np.full(len(cells), -1, dtype=np.int16)
        left = len(cells)
        for k in order:
            x, a = cell_of[k], agent_of[k]
            if owner[x] < 0 and room[a] > 0:
                owner[x] = a
                room[a] -= 1
                left -= 1
                if not left:
                    break
        out[n, cells] = owner
    return out.reshape(b_count, h, w)


class Balanced(Voronoi):
    name = "balanced"
    summary = "equal-size regions grown from the starts at one pace (Manhattan), each agent stopping at its share; merged as voronoi's"

    def kernel_form(self):
        from mazex.kernels.protocol import form_if_unchanged
        from mazex.plugins.balanced.kernel import BalancedKernel

        return form_if_unchanged(self, Voronoi, ("merge",), BalancedKernel)

    def initial(self, interior: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return balanced_owner(interior, starts)


@hookimpl
def register_partitioners(register):
    register(Balanced)
