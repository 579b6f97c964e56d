"""``broadcast``'s kernel form: a pair talks within Manhattan range ``B``; each ordered pair's
exchange costs ``2 * rows * cols`` bits."""

from mazex.kernels.protocol import CommKernel


class BroadcastKernel(CommKernel):
    def scalars(self):
        return {"range": int(self.plugin.range), "bits_per_pair": int(self.plugin.bits_per_pair)}

    def build(self, k):
        ti = k.ti

        @ti.func
        def in_range(c: ti.template(), n, a, b):
            pa = (n * c.n_agents + a) * 2
            pb = (n * c.n_agents + b) * 2
            d = ti.abs(c.pos[pa] - c.pos[pb]) + ti.abs(c.pos[pa + 1] - c.pos[pb + 1])
            return ti.cast(d <= k.scalar(c, "comm.range"), ti.i32)

        @ti.func
        def pair_bits(c: ti.template(), n, a, b, cells):
            return ti.cast(k.scalar(c, "comm.bits_per_pair"), ti.i64)

        self.in_range = in_range
        self.pair_bits = pair_bits
