"""``cu-lvp``, the paper's method (SPEC section 5).

Candidates at the smallest path length (with distinct goals in a group). One: take it. Several:
maximise ``N(u_mnm) + lambda * N(u_jgr)``, where ``u_mnm(f)`` sums the Manhattan distances from
``f`` to the group list (the agent twice), ``u_jgr(f)`` sums ``Unex(c, R)`` over every cell ``c`` of
the traced-back BFS path from the agent to ``f`` (both ends), and ``N`` divides by the maximum over
the tied candidates. Ties by ``tie_order``.
"""

import numpy as np

from mazex.core import GoalSelector, Param, hookimpl
from mazex.kernels.protocol import form_if_unchanged
from mazex.core.api import (
    TIE_ORDER_PARAM,
    best_by_order,
    manhattan_sum,
    nearest_candidates,
    padded_cells,
    with_fallback,
)


def _normalise(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    top = np.where(mask, values, 0).reshape(len(values), -1).max(axis=1).astype(np.float64)
    top = np.where(top != 0, top, 1.0)
    return values / top[:, None, None]


class CuLvp(GoalSelector):
    name = "cu-lvp"
    summary = "nearest frontiers, scored by group spread (u_mnm) + lambda x unknown cells along the path (u_jgr)"
    params_spec = (
        Param("lambda", 0.2, float, "weight of the path utility u_jgr", check=lambda v: v >= 0,
              check_doc="at least 0"),
        Param("distinct_goals", True, bool, "no two agents of a group share a goal"),
        TIE_ORDER_PARAM,
    )

    def __init__(self, **params):
        super().__init__(**params)
        self.distinct_goals = self.params["distinct_goals"]

    def kernel_form(self):
        # the same rule as select, as a Taichi function for the whole-run kernel (kernel.py)
        from mazex.plugins.cu_lvp.kernel import CuLvpKernel

        return form_if_unchanged(self, CuLvp, ("select",), CuLvpKernel)

    def select(self, ctx):
        near = nearest_candidates(ctx)
        b = near.shape[0]
        u_mnm = manhattan_sum(ctx.pos, ctx.group, near.shape[1:]).astype(np.float64)
        several = near.reshape(b, -1).sum(axis=1) > 1
        u_jgr = np.zeros(near.shape, dtype=np.float64)
        if several.any():
            rows = np.nonzero(several)[0]  # Unex only where the path utility decides
            targets = padded_cells(near[rows])  # (R, K, 2)
            unex = ctx.kernels.unex(ctx.known[rows], ctx.view_range)
            sums, _ = ctx.kernels.trace_sums(ctx.dist[rows], targets, unex)
            ok = targets[:, :, 0] >= 0
            run = np.broadcast_to(rows[:, None], ok.shape)[ok]
            u_jgr[run, targets[ok][:, 0], targets[ok][:, 1]] = sums[ok]
        score = _normalise(u_mnm, near) + self.params["lambda"] * _normalise(u_jgr, near)
        goals = best_by_order(score, near, ctx.region, self.params["tie_order"])
        return with_fallback(goals, ctx.pos, ctx.agent)


@hookimpl
def register_goal_selectors(register):
    register(CuLvp)
