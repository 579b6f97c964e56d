"""``nf``'s kernel form: the nearest candidate, the first by tie order."""

from mazex.kernels.protocol import SelectorKernel


class NearestFrontierKernel(SelectorKernel):
    def build(self, k):
        ti = k.ti

        @ti.func
        def choose(c: ti.template(), n, slot, use, stamp, first):
            # the BFS stops once the nearest candidates' level is complete
            dmin, max_len, tail = k.slot_bfs(c, n, slot, use, True)
            n_near, best = k.nearest_first(c, n, slot, use, tail, dmin)
            return best

        self.choose = choose
