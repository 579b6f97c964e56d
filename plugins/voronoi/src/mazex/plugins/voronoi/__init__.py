"""The ``voronoi`` partitioner (SPEC section 6)."""

import numpy as np

from mazex.core import Partitioner, hookimpl
from mazex.core.regions import merge_groups, voronoi_owner


class Voronoi(Partitioner):
    name = "voronoi"
    summary = "Manhattan Voronoi regions around the starts (lowest index on ties); merged when agents meet"

    def fused_spec(self):
        if type(self).merge is not Voronoi.merge:
            return None
        return {"merge": True}

    def initial(self, interior: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return voronoi_owner(interior, starts)

    def merge(self, region, in_range, active) -> None:
        merge_groups(region, in_range, active)


@hookimpl
def register_partitioners(register):
    register(Voronoi)
