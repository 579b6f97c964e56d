"""``lossy``'s kernel form: broadcast's range and cost, and a ``link`` that loses each ordered
pair's exchange with probability ``loss`` (the numpy form's draw, by ``k.uniform``)."""

from mazex.plugins.broadcast.kernel import BroadcastKernel

_SALT = 0x4C4F5353  # mazex.plugins.lossy.SALT >> 32


class LossyKernel(BroadcastKernel):
    def scalars(self):
        return {**super().scalars(), "loss": float(self.plugin.loss)}

    def build(self, k):
        super().build(k)
        ti = k.ti
        in_range = self.in_range

        @ti.func
        def link(c: ti.template(), n, a, b, step):
            ok = in_range(c, n, a, b)
            if ok == 1:
                salt = (ti.cast(_SALT, ti.i64) << 32) + (ti.cast(step, ti.i64) + 1) * c.n_agents + b
                if k.uniform(c, n, a, salt) < k.scalar(c, "comm.loss"):
                    ok = 0
            return ok

        self.link = link
