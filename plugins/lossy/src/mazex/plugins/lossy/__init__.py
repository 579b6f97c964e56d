"""The ``lossy`` communication model: ``broadcast`` whose exchanges are lost at random.

Who is in range (groups, region merges) is broadcast's Manhattan rule. In every exchange (one
after each agent step, one at the start) each ordered pair ``(a, b)`` in range is lost with
probability ``loss``: ``a`` then copies nothing from ``b`` in that exchange. The draw is
``mazex.core.streams.uniform(seed, round, a, SALT + (step + 1) * A + b)`` (``step``: the agent
whose step the exchange follows, -1 at the start; ``A`` agents), so every exchange of every
ordered pair has its own independent draw, reproducible by the run's seed whatever the batch; the
kernel form draws the same with ``k.uniform``. The pair is lost when the draw is below ``loss``.

A lost exchange costs no bits: ``comm_cost_bits`` counts delivered exchanges
(``2 * rows * cols`` each, broadcast's cost). With ``loss = 0`` it is ``broadcast`` run for run.
"""

import numpy as np

from mazex.core import Param, hookimpl
from mazex.core.streams import uniform
from mazex.kernels import exchange_maps
from mazex.kernels.protocol import form_if_unchanged
from mazex.plugins.broadcast import Broadcast

#: separates this model's draws from other plugins' ("LOSS")
SALT = 0x4C4F5353 << 32


class Lossy(Broadcast):
    name = "lossy"
    summary = "broadcast whose ordered-pair exchanges are each lost with probability loss (lost ones cost no bits)"
    params_spec = Broadcast.params_spec + (
        Param("loss", 0.0, float, "probability that an in-range pair's exchange is lost",
              check=lambda v: 0.0 <= v <= 1.0, check_doc="in [0, 1]"),
    )

    def setup(self, rows: int, cols: int) -> None:
        super().setup(rows, cols)
        self.loss = float(self.params["loss"])

    def kernel_form(self):
        from mazex.plugins.lossy.kernel import LossyKernel

        return form_if_unchanged(self, Lossy, ("exchange", "in_range", "link"), LossyKernel)

    def link(self, pos: np.ndarray) -> np.ndarray:
        """``(B, A, A)`` bool: the ordered pairs that exchange in this exchange (in range and
        not lost), at the world's current rounds and step."""
        inr = self.in_range(pos)
        b_count, agents = pos.shape[:2]
        a = np.arange(agents, dtype=np.int64)
        salt = SALT + (int(self.world.step) + 1) * agents + a
        draw = uniform(self.world.seeds[:, None, None], self.world.rounds[:, None, None],
                       a[None, :, None], salt[None, None, :])
        return inr & ~(draw < self.loss)

    def exchange(self, known: np.ndarray, pos: np.ndarray, active: np.ndarray) -> np.ndarray:
        pairs = exchange_maps(known, pos, self.link(pos), active)
        return pairs.astype(np.int64) * self.bits_per_pair


@hookimpl
def register_comm_models(register):
    register(Lossy)
