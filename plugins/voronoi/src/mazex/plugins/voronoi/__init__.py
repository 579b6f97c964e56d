"""The ``voronoi`` partitioner (SPEC section 6)."""

import numpy as np

from mazex.core import Partitioner, hookimpl
from mazex.core.regions import merge_groups, voronoi_owner
from mazex.kernels.protocol import form_if_unchanged


class Voronoi(Partitioner):
    name = "voronoi"
    summary = "Manhattan Voronoi regions around the starts (lowest index on ties); merged when agents meet"

    def kernel_form(self):
        # the merge as a Taichi function for the whole-run kernel (kernel.py)
        from mazex.plugins.voronoi.kernel import VoronoiKernel

        return form_if_unchanged(self, Voronoi, ("merge",), VoronoiKernel)

    def initial(self, interior: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return voronoi_owner(interior, starts)

    def merge(self, region, in_range, active) -> None:
        merge_groups(region, in_range, active)


@hookimpl
def register_partitioners(register):
    register(Voronoi)
