"""``line-of-sight``'s kernel form: broadcast's range and cost, and the segment's supercover
free of walls of ``c.truth`` (the numpy form's walk, cell for cell)."""

from mazex.plugins.broadcast.kernel import BroadcastKernel


class LineOfSightKernel(BroadcastKernel):
    def build(self, k):
        super().build(k)
        ti = k.ti
        within = self.in_range

        @ti.func
        def clear(c: ti.template(), n, a, b):
            pa = (n * c.n_agents + a) * 2
            pb = (n * c.n_agents + b) * 2
            db = n * c.hw
            w = c.w
            r0 = c.pos[pa]
            c0 = c.pos[pa + 1]
            r1 = c.pos[pb]
            c1 = c.pos[pb + 1]
            ny = ti.abs(r1 - r0)
            nx = ti.abs(c1 - c0)
            sy = 1
            if r1 < r0:
                sy = -1
            sx = 1
            if c1 < c0:
                sx = -1
            r = r0
            col = c0
            ix = 0
            iy = 0
            ok = 1
            while ok == 1 and (ix < nx or iy < ny):
                d = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx
                if d == 0:
                    if c.truth[db + r * w + col + sx] == 1 or c.truth[db + (r + sy) * w + col] == 1:
                        ok = 0
                if d <= 0:
                    col += sx
                    ix += 1
                if d >= 0:
                    r += sy
                    iy += 1
                if c.truth[db + r * w + col] == 1:
                    ok = 0
            return ok

        @ti.func
        def in_range(c: ti.template(), n, a, b):
            ok = within(c, n, a, b)
            if ok == 1:
                ok = clear(c, n, a, b)
            return ok

        self.in_range = in_range
