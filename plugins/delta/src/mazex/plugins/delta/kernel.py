"""``delta``'s kernel form: broadcast's range; a pair's exchange costs ``header_bits`` plus 2 bits
per cell the receiver copied (the frame's count)."""

from mazex.plugins.broadcast.kernel import BroadcastKernel


class DeltaKernel(BroadcastKernel):
    def scalars(self):
        return {**super().scalars(), "header_bits": int(self.plugin.header_bits)}

    def build(self, k):
        super().build(k)
        ti = k.ti

        @ti.func
        def pair_bits(c: ti.template(), n, a, b, cells):
            return ti.cast(k.scalar(c, "comm.header_bits"), ti.i64) + 2 * ti.cast(cells, ti.i64)

        self.pair_bits = pair_bits
