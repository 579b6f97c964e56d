"""``hedac`` (SPEC section 5): a heat-equation potential field that picks the next cell directly.

Per agent step: copy the agent's known map (anti-revisit cells as walls), make every cell outside
its region a wall, and solve ``iterations`` Jacobi sweeps of the heat field from ``u = 0`` with
source ``S`` (known cells of the masked map) on its unknown cells. When the masked map has no
unknown cell the agent can reach, it falls back to a nearest-frontier goal of its region on the
unmasked map (kept while it stays unknown) and sets ``u = +inf`` along the path to it. It then
moves to the 4-neighbour with the largest ``u`` whose known value is free or unknown (with
anti-collision, known agent cells are excluded); ties in neighbour order; none: stay.
Regions are kept when new ones are taken (union); a run ends at its 10th round without movement.

Only ``u`` at the movable neighbours decides, so the field is evaluated there only, by
:func:`mazex.kernels.heat_cone.heat_at` (batched Taichi kernels that also build the masked map,
``S`` and the reachability test; their time is the profile's "heat field"): its values are those
of the full field (:func:`mazex.kernels.heat_field`) bit for bit, computed over the cells and
sweeps they depend on.

With comm models and partitioners that have kernel forms the engine runs this step inside one
whole-run kernel instead (:mod:`mazex.plugins.hedac.kernel`, from :meth:`Hedac.kernel_form`),
with identical results (``tests/test_fused.py``); this module's numpy code is the reference it is
checked against, and runs with ``--no-fused``, with hooks, with plugins without kernel forms, or
for a subclass that changes the step.
"""

import time

import numpy as np

from mazex.core import AGENT, UNKNOWN, WALL, GoalSelector, Param, hookimpl
from mazex.core.api import TIE_ORDER_PARAM, first_by_order
from mazex.kernels.heat_cone import heat_at
from mazex.kernels.protocol import form_if_unchanged

_NEIGH = np.array(((1, 0), (-1, 0), (0, 1), (0, -1)), dtype=np.int32)
_BIG = np.iinfo(np.int32).max


class Hedac(GoalSelector):
    name = "hedac"
    summary = "heat-equation potential field over the agent's region (HEDAC), nearest-frontier fallback"
    mode = "move"
    region_union = True
    idle_round_limit = 10
    params_spec = (
        Param("alpha", 10.0, float, "damping of the heat equation", check=lambda v: v > 0,
              check_doc="greater than 0"),
        Param("iterations", 100, int, "Jacobi sweeps per step", check=lambda v: v >= 1,
              check_doc="at least 1"),
        Param("anti_collision", True, bool, "never step onto a cell known to hold an agent"),
        TIE_ORDER_PARAM,
    )

    def __init__(self, **params):
        super().__init__(**params)
        self._goal = None  # (B, A, 2) fallback goals, -1 for none

    def kernel_form(self):
        # the same step as next_cells (and _fallback), as Taichi functions for the whole-run
        # kernel (kernel.py)
        from mazex.plugins.hedac.kernel import HedacKernel

        return form_if_unchanged(self, Hedac, ("next_cells", "_fallback"), HedacKernel)

    def next_cells(self, ctx):
        b, h, w = ctx.known.shape
        a = ctx.pos.shape[1]
        if self._goal is None or self._goal.shape[:2] != (b, a):
            self._goal = np.full((b, a, 2), -1, dtype=np.int32)
        rows = np.arange(b)[:, None]
        here = ctx.pos[:, ctx.agent]
        nbr = here[:, None, :] + _NEIGH[None]  # (B, 4, 2): down, up, right, left
        r, c = nbr[..., 0], nbr[..., 1]
        inb = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        rc, cc = np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)
        # the agent's map with anti-revisit cells as walls, at the neighbours only
        own_n = np.where(ctx.blocked[rows, rc, cc], WALL, ctx.known[rows, rc, cc])
        movable = own_n <= 0
        if not self.params["anti_collision"]:
            movable |= own_n == AGENT
        wanted = ctx.need[:, None] & inb & movable  # the only neighbours whose u decides
        t0 = time.perf_counter()
        u, reach = heat_at(ctx.known, ctx.blocked, ctx.region, here,
                           np.where(wanted[..., None], nbr, -1), self.params["alpha"],
                           self.params["iterations"], active=ctx.need)
        profile = getattr(ctx.kernels, "profile", None)
        if profile is not None:
            profile["heat field"] = profile.get("heat field", 0.0) + time.perf_counter() - t0
        fallback = ctx.need & ~reach
        if fallback.any():
            u = self._fallback(ctx, u, rc, cc, fallback)
        best = np.full(b, -np.inf)
        nxt = here.copy()
        for k in range(4):
            ok = wanted[:, k] & (u[:, k] > best)
            best = np.where(ok, u[:, k], best)
            nxt[ok] = nbr[ok, k]
        return nxt

    def _fallback(self, ctx, u, rc, cc, rows_mask):
        """Nearest-frontier goal in the region on the unmasked map; ``u = +inf`` on its path.

        ``u`` holds the ``(B, 4)`` values at the neighbours ``(rc, cc)`` (0 in these rows, where
        the heat field is not solved); the neighbours on the path get ``+inf``."""
        own = ctx.known.copy()
        own[ctx.blocked] = WALL
        b = own.shape[0]
        rows = np.arange(b)
        here = ctx.pos[:, ctx.agent]
        passable = ctx.kernels.planning_passable(own)
        dist = ctx.kernels.bfs(passable, np.where(rows_mask[:, None], here, -1))
        goal = self._goal[:, ctx.agent]
        g = np.maximum(goal, 0)
        keep = rows_mask & (goal[:, 0] >= 0) & (own[rows, g[:, 0], g[:, 1]] == UNKNOWN)
        cand = (own == UNKNOWN) & ctx.region & (dist >= 0)
        d = np.where(cand, dist, _BIG)
        dmin = d.reshape(b, -1).min(axis=1)
        new = first_by_order(cand & (d == dmin[:, None, None]), ctx.region, self.params["tie_order"])
        new = np.where((new[:, 0] >= 0)[:, None], new, here)
        chosen = np.where(keep[:, None], goal, new)
        self._goal[rows_mask, ctx.agent] = chosen[rows_mask]
        path, _ = ctx.kernels.trace_path(dist, np.where(rows_mask[:, None], chosen, -1))
        on_path = path[rows[:, None], rc, cc] & rows_mask[:, None]
        return np.where(on_path, np.inf, u)


@hookimpl
def register_goal_selectors(register):
    register(Hedac)
