"""``cu-mnm`` (SPEC section 5): among the nearest candidates, the one with the largest sum of
Manhattan distances to the *other* agents of the group; ties first row-major."""

import numpy as np

from mazex.core import GoalSelector, hookimpl
from mazex.core.api import argbest_rowmajor, manhattan_sum, nearest_candidates, with_fallback


class CuMnm(GoalSelector):
    name = "cu-mnm"
    summary = "nearest frontiers; the one farthest (Manhattan) from the other group agents"

    def select(self, ctx):
        near = nearest_candidates(ctx)
        others = (ctx.group > 0).astype(np.int64)
        others[:, ctx.agent] = 0
        score = manhattan_sum(ctx.pos, others, ctx.known.shape[1:]).astype(np.float64)
        return with_fallback(argbest_rowmajor(score, near), ctx.pos, ctx.agent)


@hookimpl
def register_goal_selectors(register):
    register(CuMnm)
