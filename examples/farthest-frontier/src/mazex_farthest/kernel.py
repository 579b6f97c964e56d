"""``farthest``'s kernel form: the same rule as ``Farthest.select``, as a Taichi function.

The whole-run kernel (``mazex.kernels.frame``) calls ``choose`` whenever an agent needs a goal,
with ``c`` the kernel context and ``k`` the shared primitives (see ``mazex.kernels.protocol``).
Nothing here runs at import: ``build`` is called once Taichi has started.
"""

import math

from mazex.kernels.protocol import SelectorKernel


class FarthestKernel(SelectorKernel):
    def scalars(self):
        # the parameters the kernel reads, by name: k.scalar(c, "selector.max_distance")
        return {"max_distance": int(self.plugin.params["max_distance"])}

    def build(self, k):
        ti = k.ti

        @ti.func
        def unknown_around(c: ti.template(), n, slot, x):
            # unknown 8-neighbours of cell x on the slot's map (kernels.unex with range 1)
            ka = (n * c.n_agents + slot) * c.hw
            r = ti.raw_div(x, c.w)
            col = x - r * c.w
            count = 0
            for d in ti.static(range(8)):
                rr = r + ti.static((1, -1, 0, 0, 1, 1, -1, -1)[d])
                cc = col + ti.static((0, 0, 1, -1, 1, -1, 1, -1)[d])
                if 0 <= rr < c.h and 0 <= cc < c.w:
                    if c.known[ka + rr * c.w + cc] == -1:
                        count += 1
            return count

        @ti.func
        def choose(c: ti.template(), n, slot, use, stamp, first):
            # every reachable cell is in the BFS queue: score the candidates among them
            dmin, max_len, tail = k.slot_bfs(c, n, slot, use, False)
            limit = k.scalar(c, "selector.max_distance")
            best = -1
            best_s = -math.inf
            for q in range(tail):
                x = c.queue[n * (c.hw + 1) + q]
                d = c.dist[n * c.hw + x]
                if k.slot_cand(c, n, slot, use, x) and (limit == 0 or d <= limit):
                    score = ti.cast(d, ti.f64) * 16.0 - ti.cast(unknown_around(c, n, slot, x), ti.f64)
                    # the largest score; ties: the first cell in row-major order
                    if score > best_s or (score == best_s and x < best):
                        best_s = score
                        best = x
            return best

        self.choose = choose
