"""``cu-mnm`` (SPEC section 5): among the nearest candidates, the one with the largest sum of
Manhattan distances to the *other* agents of the group; ties by ``tie_order``.

"The group" is the group list of the agent whose pass this is (``[i] + agents in range of i``,
so ``i`` twice); the choosing agent's own entries are skipped. For ``i`` itself that counts every
other agent once; for another member ``k`` it counts ``i`` twice, as the reference did."""

import numpy as np

from mazex.core import GoalSelector, hookimpl
from mazex.core.api import TIE_ORDER_PARAM, best_by_order, manhattan_sum, nearest_candidates, with_fallback


class CuMnm(GoalSelector):
    name = "cu-mnm"
    summary = "nearest frontiers; the one farthest (Manhattan) from the other group agents"
    params_spec = (TIE_ORDER_PARAM,)

    def select(self, ctx):
        near = nearest_candidates(ctx)
        others = ctx.group.astype(np.int64).copy()
        others[:, ctx.agent] = 0
        score = manhattan_sum(ctx.pos, others, ctx.known.shape[1:])
        goals = best_by_order(score, near, ctx.region, self.params["tie_order"])
        return with_fallback(goals, ctx.pos, ctx.agent)


@hookimpl
def register_goal_selectors(register):
    register(CuMnm)
