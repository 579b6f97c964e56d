"""``voronoi``'s kernel form: its merge (:func:`mazex.core.regions.merge_groups`) on bitsets."""

import numpy as np

from mazex.kernels.protocol import PartitionKernel


class VoronoiKernel(PartitionKernel):
    merges = True

    def scratch(self, agents, h, w):
        # the group being formed: its members, in index order
        return {"members": (np.int32, agents, None)}

    def build(self, k):
        ti = k.ti
        low_bit = k.low_bit

        @ti.func
        def group_of(c: ti.template(), n, i):
            # i's group: i, then in index order every agent in range of i and of every member
            # so far; returns how many, listed at "partitioner.members"
            n_agents = c.n_agents
            mb = n * n_agents
            lb = k.seg(c, "partitioner.members", n)
            c.p32[lb] = i
            size = 1
            for a in range(n_agents):
                if a != i and c.inr[(mb + i) * n_agents + a] != 0:
                    ok = 1
                    for t in range(size):
                        if c.inr[(mb + c.p32[lb + t]) * n_agents + a] == 0:
                            ok = 0
                    if ok != 0:
                        c.p32[lb + size] = a
                        size += 1
            return size

        @ti.func
        def merge(c: ti.template(), n):
            # per agent i, every member of its group (group_of) then holds the union of the
            # group's regions (on the frame's region bitsets, written through k.set_region);
            # c.dirty marks the changed regions. A group whose members share a region class
            # already holds one region: nothing to do
            nw = (c.hw + 63) >> 6
            mb = n * c.n_agents
            lb = k.seg(c, "partitioner.members", n)
            rb = k.seg(c, "frame.region_bits", n)
            for i in range(c.n_agents):
                size = group_of(c, n, i)
                cls = k.region_class(c, n, i)
                same = cls >= 0
                for t in range(size):
                    if k.region_class(c, n, c.p32[lb + t]) != cls:
                        same = False
                if size > 1 and not same:
                    for q in range(nw):
                        u = ti.u64(0)
                        for t in range(size):
                            u |= c.pu64[rb + c.p32[lb + t] * nw + q]
                        for t in range(size):
                            a = c.p32[lb + t]
                            gain = u & ~c.pu64[rb + a * nw + q]
                            if gain != 0:
                                c.dirty[mb + a] = ti.cast(1, ti.i8)
                                while gain != 0:
                                    low, j = low_bit(gain)
                                    gain ^= low
                                    k.set_region(c, n, a, q * 64 + j, 1)
                    # the members now hold one region, the union. A member that gained a cell
                    # has lost its class (set_region); one that still has one held the union
                    # already, and so does every agent of its class: the members join the
                    # lowest such class (classes merge, and a later group of the same agents is
                    # skipped), or take a new one when none is left
                    cls = -1
                    for t in range(size):
                        m = k.region_class(c, n, c.p32[lb + t])
                        if m >= 0 and (cls < 0 or m < cls):
                            cls = m
                    if cls < 0:
                        cls = k.new_region_class(c, n)
                    for t in range(size):
                        k.set_region_class(c, n, c.p32[lb + t], cls)

        self.merge = merge
