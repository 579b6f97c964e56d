"""``cu-bso`` (SPEC section 5): frontiers are the unknown cells of the group's merged map;
``C[k][j]`` is the path length from agent ``k`` on that map with agents not blocking (one BFS per
agent gives the whole matrix); ``P[i][j]`` counts the other group agents strictly closer. Agent
``i`` takes, among the frontiers of its region, the smallest ``P``, then the smallest ``C``, then
``tie_order``. It re-selects every round."""

import numpy as np

from mazex.core import WALL, GoalSelector, hookimpl
from mazex.kernels.protocol import form_if_unchanged
from mazex.core.api import TIE_ORDER_PARAM, first_by_order, with_fallback

_INF = np.iinfo(np.int32).max


class CuBso(GoalSelector):
    name = "cu-bso"
    summary = "region frontier with the fewest closer group agents, then the nearest"
    reselect_every_round = True
    params_spec = (TIE_ORDER_PARAM,)

    def kernel_form(self):
        # the same rule as select, as a Taichi function for the whole-run kernel (kernel.py)
        from mazex.plugins.cu_bso.kernel import CuBsoKernel

        return form_if_unchanged(self, CuBso, ("select",), CuBsoKernel)

    def select(self, ctx):
        b, a = ctx.group.shape
        h, w = ctx.known.shape[1:]
        passable = ctx.known != WALL  # agents do not block
        frontier = ctx.known == -1
        rows = ctx.need
        # one BFS per (run, group member), all in one kernel launch over B x A grids
        member = rows[:, None] & (ctx.group > 0)
        member[:, ctx.agent] = rows
        src = np.where(member[:, :, None], ctx.pos, -1).reshape(b * a, 2)
        dist = ctx.kernels.bfs(np.repeat(passable, a, axis=0), src).reshape(b, a, h, w)
        cost = np.where(dist >= 0, dist, _INF)
        own = cost[:, ctx.agent]
        others = member.copy()
        others[:, ctx.agent] = False
        closer = ((cost < own[:, None]) & others[:, :, None, None]).sum(axis=1)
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
