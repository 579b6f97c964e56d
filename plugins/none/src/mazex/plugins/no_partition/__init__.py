"""The ``none`` partitioner: every agent's region is the whole grid (the non-distributed setting)."""

import numpy as np

from mazex.core import Partitioner, hookimpl
from mazex.kernels.protocol import form_if_unchanged


class NoPartition(Partitioner):
    name = "none"
    summary = "no partition: every agent's region is the whole grid"

    def kernel_form(self):
        # no merge: the whole-run kernel needs nothing of it (kernel.py)
        from mazex.plugins.no_partition.kernel import NoPartitionKernel

        return form_if_unchanged(self, NoPartition, ("merge",), NoPartitionKernel)

    def initial(self, interior: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return np.zeros((starts.shape[0],) + interior.shape, dtype=np.int16)

    def initial_regions(self, owner: np.ndarray, agents: int) -> np.ndarray:
        return np.ones((owner.shape[0], agents) + owner.shape[1:], dtype=bool)


@hookimpl
def register_partitioners(register):
    register(NoPartition)
