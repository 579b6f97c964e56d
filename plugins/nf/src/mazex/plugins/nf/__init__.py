"""The ``nf`` (nearest-frontier) goal selector: the nearest candidate by path length.

The reference's nearest-frontier differs from the SPEC's generic rules in two tie-breaks, which
its published figures depend on (the SPEC's rules explore about 5% faster with one agent): it plans
its moves with a Dijkstra path whose trace-back takes the smallest (row, col) predecessor
(``path_order="ulrd"``), and it takes the first nearest candidate in the order of its region list,
which the reference stored as ``list(set(...))`` (``tie_order="set"``). Both are parameters;
``path_order=durl tie_order=row-major`` gives the SPEC's rules.
"""

import numpy as np

from mazex.core import GoalSelector, Param, hookimpl
from mazex.kernels.protocol import form_if_unchanged
from mazex.core.api import TIE_ORDER_PARAM, first_by_order, nearest_candidates, with_fallback

PATH_ORDERS = ("ulrd", "durl")


class NearestFrontier(GoalSelector):
    name = "nf"
    aliases = ("nearest-frontier",)
    summary = "nearest unknown cell of the region by path length"
    params_spec = (
        TIE_ORDER_PARAM,
        Param("path_order", "ulrd", str, "trace-back order of its moves: ulrd (reference Dijkstra) or durl (SPEC)",
              check=lambda v: v in PATH_ORDERS, check_doc="one of " + ", ".join(PATH_ORDERS)),
    )

    def __init__(self, **params):
        super().__init__(**params)
        self.path_order = self.params["path_order"]

    def kernel_form(self):
        # the same rule as select, as a Taichi function for the whole-run kernel (kernel.py)
        from mazex.plugins.nf.kernel import NearestFrontierKernel

        return form_if_unchanged(self, NearestFrontier, ("select",), NearestFrontierKernel)

    def select(self, ctx) -> np.ndarray:
        near = nearest_candidates(ctx)
        return with_fallback(first_by_order(near, ctx.region, self.params["tie_order"]), ctx.pos, ctx.agent)


@hookimpl
def register_goal_selectors(register):
    register(NearestFrontier)
