"""The ``broadcast`` communication model (SPEC section 4.5)."""

import numpy as np

from mazex.core import CommModel, Param, hookimpl
from mazex.kernels import broadcast_exchange


class Broadcast(CommModel):
    name = "broadcast"
    summary = "whole-map exchange between agents within a Manhattan range; 2 bits a cell per ordered pair"
    params_spec = (
        Param("range", 0, int, "Manhattan range B; 0 means max(rows, cols) // 4",
              check=lambda v: v >= 0, check_doc="at least 0"),
    )

    def setup(self, rows: int, cols: int) -> None:
        super().setup(rows, cols)
        self.range = self.params["range"] or max(rows, cols) // 4
        self.bits_per_pair = 2 * rows * cols

    def fused_spec(self):
        # only while exchange and in_range are these (a subclass may change the model)
        if type(self).exchange is not Broadcast.exchange or type(self).in_range is not Broadcast.in_range:
            return None
        return {"range": self.range, "bits_per_pair": self.bits_per_pair}

    def in_range(self, pos: np.ndarray) -> np.ndarray:
        d = np.abs(pos[:, :, None, :] - pos[:, None, :, :]).sum(axis=-1)
        return d <= self.range

    def exchange(self, known: np.ndarray, pos: np.ndarray, active: np.ndarray) -> np.ndarray:
        pairs = broadcast_exchange(known, pos, self.range, active)
        return pairs.astype(np.int64) * self.bits_per_pair


@hookimpl
def register_comm_models(register):
    register(Broadcast)
