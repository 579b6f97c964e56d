"""The ``none`` partitioner: every agent's region is the whole grid (the non-distributed setting)."""

import numpy as np

from mazex.core import Partitioner, hookimpl


class NoPartition(Partitioner):
    name = "none"
    summary = "no partition: every agent's region is the whole grid"

    def fused_spec(self):
        if type(self).merge is not NoPartition.merge:
            return None
        return {"merge": False}

    def initial(self, interior: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return np.zeros((starts.shape[0],) + interior.shape, dtype=np.int16)

    def initial_regions(self, owner: np.ndarray, agents: int) -> np.ndarray:
        return np.ones((owner.shape[0], agents) + owner.shape[1:], dtype=bool)


@hookimpl
def register_partitioners(register):
    register(NoPartition)
