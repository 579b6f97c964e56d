"""``cu-mnm`` (SPEC section 5): among the nearest candidates, the one with the largest sum of
Manhattan distances to the *other* agents of the group; ties by ``tie_order``.

"The group" is the group list of the agent whose pass this is (``[i] + agents in range of i``,
so ``i`` twice); the choosing agent's own entries are skipped. For ``i`` itself that counts every
other agent once; for another member ``k`` it counts ``i`` twice, as the reference did.

The reference's cu-mnm kept a goal only while it was unknown in the *central* map (anyone's
discovery makes the agent choose again), where the other methods look at the agent's own map;
``keep_goal=central`` (the default) does the same, ``keep_goal=own`` follows the SPEC.

It also moved along an A* path whose ties between equal shortest paths fell in an arbitrary but
fixed order (Python's per-process string hashing), not down/up/right/left: ``path_order=random``
(the default) traces back through a fixed pseudo-random priority per run, drawn from its seed;
``path_order=durl`` is the SPEC's order."""

import numpy as np

from mazex.core import GoalSelector, Param, hookimpl
from mazex.kernels.protocol import form_if_unchanged
from mazex.core.api import TIE_ORDER_PARAM, best_by_order, manhattan_sum, nearest_candidates, with_fallback


class CuMnm(GoalSelector):
    name = "cu-mnm"
    summary = "nearest frontiers; the one farthest (Manhattan) from the other group agents"
    params_spec = (
        TIE_ORDER_PARAM,
        Param("keep_goal", "central", str,
              "a goal is kept while unknown in the central map (reference) or in the agent's own map (SPEC)",
              check=lambda v: v in ("central", "own"), check_doc="central or own"),
        Param("path_order", "random", str,
              "trace-back of its moves: random (per-run fixed priorities, like the reference's A*) or durl (SPEC)",
              check=lambda v: v in ("random", "durl", "ulrd"), check_doc="random, durl or ulrd"),
    )

    def __init__(self, **params):
        super().__init__(**params)
        self.keep_goal_map = self.params["keep_goal"]
        self.path_order = self.params["path_order"]

    def kernel_form(self):
        # the same rule as select, as a Taichi function for the whole-run kernel (kernel.py)
        from mazex.plugins.cu_mnm.kernel import CuMnmKernel

        return form_if_unchanged(self, CuMnm, ("select",), CuMnmKernel)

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
