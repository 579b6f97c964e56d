"""The ``nf`` (nearest-frontier) goal selector: the nearest candidate, first row-major on ties."""

import numpy as np

from mazex.core import GoalSelector, hookimpl
from mazex.core.api import nearest_candidates, first_rowmajor, with_fallback


class NearestFrontier(GoalSelector):
    name = "nf"
    aliases = ("nearest-frontier",)
    summary = "nearest unknown cell of the region by path length; ties first in row-major order"

    def select(self, ctx) -> np.ndarray:
        return with_fallback(first_rowmajor(nearest_candidates(ctx)), ctx.pos, ctx.agent)


@hookimpl
def register_goal_selectors(register):
    register(NearestFrontier)
