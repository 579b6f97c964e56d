"""``balanced``'s kernel form: ``voronoi``'s merge (the regions differ only at the start, which
the numpy ``initial`` draws)."""

from mazex.plugins.voronoi.kernel import VoronoiKernel


class BalancedKernel(VoronoiKernel):
    pass
