"""``cu-bso`` (SPEC section 5): frontiers are the unknown cells of the group's merged map;
``C[k][j]`` is the path length from agent ``k`` on that map with agents not blocking (one BFS per
agent gives the whole matrix); ``P[i][j]`` counts the other group agents strictly closer. Agent
``i`` takes, among the frontiers of its region, the smallest ``P``, then the smallest ``C``, then
``tie_order``. It re-selects every round."""

import numpy as np

from mazex.core import WALL, GoalSelector, hookimpl
from mazex.core.api import TIE_ORDER_PARAM, first_by_order, with_fallback

_INF = np.iinfo(np.int32).max


class CuBso(GoalSelector):
    name = "cu-bso"
    summary = "region frontier with the fewest closer group agents, then the nearest"
    reselect_every_round = True
    params_spec = (TIE_ORDER_PARAM,)

    def select(self, ctx):
        b, a = ctx.group.shape
        passable = ctx.known != WALL  # agents do not block
        frontier = ctx.known == -1
        rows = ctx.need
        def cost_from(k, run_mask):
            src = np.where(run_mask[:, None], ctx.pos[:, k], -1)
            d = ctx.kernels.bfs(passable, src)
            return np.where(d >= 0, d, _INF).astype(np.int64)

        own = cost_from(ctx.agent, rows)
        closer = np.zeros(own.shape, dtype=np.int64)
        for k in range(a):
            if k == ctx.agent:
                continue
            in_group = rows & (ctx.group[:, k] > 0)
            if not in_group.any():
                continue
            ck = cost_from(k, in_group)
            closer += (ck < own) & in_group[:, None, None]
        cand = frontier & ctx.region & (own < _INF) & rows[:, None, None]
        p = np.where(cand, closer, _INF)
        pmin = p.reshape(b, -1).min(axis=1)
        best = cand & (p == pmin[:, None, None])
        c = np.where(best, own, _INF)
        cmin = c.reshape(b, -1).min(axis=1)
        best &= c == cmin[:, None, None]
        return with_fallback(first_by_order(best, ctx.region, self.params["tie_order"]), ctx.pos, ctx.agent)


@hookimpl
def register_goal_selectors(register):
    register(CuBso)
