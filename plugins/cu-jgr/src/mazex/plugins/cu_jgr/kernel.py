"""``cu-jgr``'s kernel form: every reachable candidate scored ``Unex/(pi R^2) - lambda * L / max L``;
only a score above -1 wins (ties by tie order)."""

import math

from mazex.kernels.protocol import SelectorKernel


class CuJgrKernel(SelectorKernel):
    def scalars(self):
        return {"lambda": float(self.plugin.params["lambda"])}

    def build(self, k):
        ti = k.ti

        @ti.func
        def choose(c: ti.template(), n, slot, use, stamp, first):
            # the full BFS: max L is over every reachable candidate
            dmin, max_len, tail = k.slot_bfs(c, n, slot, use, False)
            lam = k.scalar(c, "selector.lambda")
            db = n * c.hw
            qb = n * (c.hw + 1)
            pi_r2 = math.pi * ti.cast(c.view_range, ti.f64) * ti.cast(c.view_range, ti.f64)
            top_len = ti.cast(max_len, ti.f64)
            if max_len == 0:
                top_len = 1.0
            best = -1
            best_s = -math.inf
            best_rank = k.big
            # the queue is in BFS order (path lengths never decrease), and no cell can score
            # above top_gain - lambda * L / max L with top_gain = 8 R / (pi R^2) (every ray cell
            # unknown): once that bound is below the best score, no later candidate can win or
            # tie (rounding keeps both sides monotonic)
            top_gain = ti.cast(8 * c.view_range, ti.f64) / pi_r2
            for q in range(tail):
                x = c.queue[qb + q]
                if top_gain - lam * ti.cast(c.dist[db + x] + 1, ti.f64) / top_len < best_s:
                    break
                if k.slot_cand(c, n, slot, use, x):
                    u = k.unex_at(c, n, slot, x, stamp)
                    gain = ti.cast(u, ti.f64) / pi_r2
                    score = gain - lam * ti.cast(c.dist[db + x] + 1, ti.f64) / top_len
                    if score > -1.0:
                        better, rk = k.beats(c, n, slot, x, score, best_s, best_rank)
                        if better:
                            best_s = score
                            best_rank = rk
                            best = x
            return best

        self.choose = choose
