"""``cu-lvp``'s kernel form: the nearest candidate; several: the largest
``N(u_mnm) + lambda * N(u_jgr)`` (ties by tie order)."""

import math

import numpy as np

from mazex.kernels.protocol import SelectorKernel


class CuLvpKernel(SelectorKernel):
    def scalars(self):
        return {"lambda": float(self.plugin.params["lambda"])}

    def scratch(self, agents, h, w):
        # u_jgr of the nearest candidates, per cell
        return {"u_jgr": (np.int64, h * w, None)}

    def build(self, k):
        ti = k.ti

        @ti.func
        def choose(c: ti.template(), n, slot, use, stamp, first):
            dmin, max_len, tail = k.slot_bfs(c, n, slot, use, True)
            n_near, best = k.nearest_first(c, n, slot, use, tail, dmin)
            if n_near > 1:
                lam = k.scalar(c, "selector.lambda")
                ub = k.seg(c, "selector.u_jgr", n)
                # u_mnm over the whole group list (the agent twice), u_jgr along the path
                top_mnm = ti.cast(0, ti.i64)
                top_jgr = ti.cast(0, ti.i64)
                for q in range(tail):
                    x = k.nearest_at(c, n, slot, use, q, dmin)
                    if x >= 0:
                        r = ti.raw_div(x, c.w)
                        cc = x - r * c.w
                        top_mnm = ti.max(top_mnm, k.manhattan(c, n, -1, r, cc))
                        u = k.trace_unex(c, n, slot, r, cc, stamp)
                        c.p64[ub + x] = u
                        top_jgr = ti.max(top_jgr, u)
                t_mnm = ti.cast(top_mnm, ti.f64)
                if top_mnm == 0:
                    t_mnm = 1.0
                t_jgr = ti.cast(top_jgr, ti.f64)
                if top_jgr == 0:
                    t_jgr = 1.0
                best_s = -math.inf
                best_rank = k.big
                for q in range(tail):
                    x = k.nearest_at(c, n, slot, use, q, dmin)
                    if x >= 0:
                        r = ti.raw_div(x, c.w)
                        m = k.manhattan(c, n, -1, r, x - r * c.w)
                        score = ti.cast(m, ti.f64) / t_mnm + lam * (ti.cast(c.p64[ub + x], ti.f64) / t_jgr)
                        better, rk = k.beats(c, n, slot, x, score, best_s, best_rank)
                        if better:
                            best_s = score
                            best_rank = rk
                            best = x
            return best

        self.choose = choose
