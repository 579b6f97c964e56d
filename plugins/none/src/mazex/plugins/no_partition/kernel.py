"""The ``none`` partitioner's kernel form: no merge (every agent's region is the whole interior)."""

from mazex.kernels.protocol import PartitionKernel


class NoPartitionKernel(PartitionKernel):
    merges = False

    def build(self, k):
        pass
