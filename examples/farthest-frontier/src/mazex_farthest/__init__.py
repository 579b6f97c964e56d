"""An example third-party goal selector, written in plain numpy over the whole batch.

``farthest`` sends each agent to the reachable unknown cell of its region with the *largest* path
length (ties broken by fewest unknown neighbours, then row-major). It is a deliberately different
strategy so that its effect is visible; the point is the shape of a plugin.

It comes in two forms that choose the same goals:

- ``Farthest.select``: plain numpy over the whole batch. It is the easy form to write and the
  oracle the kernel form is tested against (``ModelOptions(fused=False)`` runs it);
- ``Farthest.kernel_form()``: the same rule as a Taichi function (``kernel.py``), composed into
  the whole-run kernel, so that the plugin runs at the built-ins' speed.
"""

import numpy as np

from mazex.core import GoalSelector, Param, hookimpl
from mazex.core.api import argbest_rowmajor, with_fallback
from mazex.kernels.protocol import form_if_unchanged


class Farthest(GoalSelector):
    name = "farthest"
    summary = "farthest reachable unknown cell of the region (example plugin)"
    params_spec = (
        Param("max_distance", 0, int, "ignore candidates farther than this (0: no limit)",
              check=lambda v: v >= 0, check_doc="at least 0"),
    )

    def select(self, ctx):
        # ctx.candidates: (B, H, W) bool; ctx.dist: (B, H, W) int32 path lengths from the agent.
        cand = ctx.candidates.copy()
        limit = self.params["max_distance"]
        if limit:
            cand &= ctx.dist <= limit
        unknown_around = ctx.kernels.unex(ctx.known, 1)        # (B, H, W) unknown 8-neighbours
        score = ctx.dist.astype(np.float64) * 16 - unknown_around  # distance first, then fewer
        goals = argbest_rowmajor(score, cand, maximise=True)   # (B, 2), -1 where no candidate
        return with_fallback(goals, ctx.pos, ctx.agent)        # no candidate: stay (own cell)

    def kernel_form(self):
        # imported here: the kernel form is only needed once Taichi runs
        from mazex_farthest.kernel import FarthestKernel

        return form_if_unchanged(self, Farthest, ("select",), FarthestKernel)


@hookimpl
def register_goal_selectors(register):
    register(Farthest)
