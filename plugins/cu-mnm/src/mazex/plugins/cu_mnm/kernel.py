"""``cu-mnm``'s kernel form: among the nearest candidates, the largest Manhattan sum to the
other group members (ties by tie order)."""

import math

from mazex.kernels.protocol import SelectorKernel


class CuMnmKernel(SelectorKernel):
    def build(self, k):
        ti = k.ti

        @ti.func
        def choose(c: ti.template(), n, slot, use, stamp, first):
            dmin, max_len, tail = k.slot_bfs(c, n, slot, use, True)
            best = -1
            best_s = -math.inf
            best_rank = k.big
            for q in range(tail):
                x = k.nearest_at(c, n, slot, use, q, dmin)
                if x >= 0:
                    r = ti.raw_div(x, c.w)
                    score = ti.cast(k.manhattan(c, n, slot, r, x - r * c.w), ti.f64)
                    better, rk = k.beats(c, n, slot, x, score, best_s, best_rank)
                    if better:
                        best_s = score
                        best_rank = rk
                        best = x
            return best

        self.choose = choose
