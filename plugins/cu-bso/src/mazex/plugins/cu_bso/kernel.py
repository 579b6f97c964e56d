"""``cu-bso``'s kernel form: the unknown cell of the agent's region where its rank ``P`` among the
group (members strictly nearer by walls-only path length) is lowest, then the nearest, then
tie order.

The members' walls-only BFS are *lazy*: each is grown only as deep as a choice needs, and kept
(its distances, its queue in BFS order, how far it has got) for the rest of the goal update while
the walls are the same. A choice walks its own BFS level by level; at the first level holding a
candidate that no other member reaches at a smaller depth (``P = 0``), the answer is that level's
candidate with ``P = 0`` first in tie order: no candidate nearer has ``P = 0``, and ``P`` is never
below 0. Only when the agent's whole BFS holds no such candidate are every member's BFS
completed and ``P`` counted on each candidate, as the rule states it."""

import numpy as np

from mazex.kernels.protocol import SelectorKernel


class CuBsoKernel(SelectorKernel):
    has_begin_update = True

    def scratch(self, agents, h, w):
        nw = (h * w + 63) // 64
        return {
            "cost": (np.int32, agents * h * w, None),     # each member's walls-only distances
            "order": (np.int32, agents * h * w, None),    # each member's BFS queue (BFS order)
            "head": (np.int32, agents, 0),                # cells of the queue expanded
            "tail": (np.int32, agents, 0),                # cells of the queue found
            # the walls the distances were computed on, and this pass's (a bitset each)
            "walls": (np.uint64, 2 * nw, None),
            "walls_ok": (np.int32, 1, 0),                 # the walls bitset holds
            "started": (np.int32, agents, 0),             # a member's BFS holds
        }

    def build(self, k):
        ti = k.ti
        bit = k.bit
        big = k.big

        @ti.func
        def begin_update(c: ti.template(), n):
            # agents have moved since the last update: no BFS of then holds
            c.p32[k.seg(c, "selector.walls_ok", n)] = 0
            vb = k.seg(c, "selector.started", n)
            for a in range(c.n_agents):
                c.p32[vb + a] = 0

        @ti.func
        def prepare_pass(c: ti.template(), n, slot):
            # cu-bso's distances ignore agent marks and whether a cell is free or unknown: they
            # depend on the map's walls only, and positions do not change during the update. So
            # a BFS of an earlier pass holds (and can grow further) while the walls are the same.
            hw = c.hw
            nw = (hw + 63) >> 6
            ks = (n * c.n_agents + slot) * hw
            wb = k.seg(c, "selector.walls", n)
            okb = k.seg(c, "selector.walls_ok", n)
            vb = k.seg(c, "selector.started", n)
            for q in range(nw):
                wq = ti.u64(0)
                for j in range(64):
                    x = q * 64 + j
                    if x < hw:
                        if c.known[ks + x] == 1:
                            wq |= bit(x)
                c.pu64[wb + nw + q] = wq
            same_walls = c.p32[okb] != 0
            for q in range(nw):
                if c.pu64[wb + q] != c.pu64[wb + nw + q]:
                    same_walls = False
            if not same_walls:
                for q in range(nw):
                    c.pu64[wb + q] = c.pu64[wb + nw + q]
                for a in range(c.n_agents):
                    c.p32[vb + a] = 0
                c.p32[okb] = 1

        @ti.func
        def grow(c: ti.template(), n, a, ks, depth):
            # member a's walls-only BFS (agents do not block) on the map at known[ks:], grown
            # until every cell within depth steps is found (started on a's cell if it was not)
            hw = c.hw
            w = c.w
            db = k.seg(c, "selector.cost", n) + a * hw
            qb = k.seg(c, "selector.order", n) + a * hw
            hb = k.seg(c, "selector.head", n) + a
            tb = k.seg(c, "selector.tail", n) + a
            vb = k.seg(c, "selector.started", n) + a
            if c.p32[vb] == 0:
                for x in range(hw):
                    c.p32[db + x] = -1
                p = (n * c.n_agents + a) * 2
                src = c.pos[p] * w + c.pos[p + 1]
                c.p32[db + src] = 0
                c.p32[qb] = src
                c.p32[hb] = 0
                c.p32[tb] = 1
                c.p32[vb] = 1
            head = c.p32[hb]
            tail = c.p32[tb]
            while head < tail and c.p32[db + c.p32[qb + head]] < depth:
                cell = c.p32[qb + head]
                head += 1
                d1 = c.p32[db + cell] + 1
                for j in range(4):
                    x = k.neighbour(cell, w, j)  # no bounds check: the outer ring is walls
                    if c.p32[db + x] < 0 and c.known[ks + x] != 1:
                        c.p32[db + x] = d1
                        c.p32[qb + tail] = x
                        tail += 1
            c.p32[hb] = head
            c.p32[tb] = tail

        @ti.func
        def candidate(c: ti.template(), ks, x):
            # a cell the slot may take: unknown on the pass's map and in the slot's region (the
            # selector ignores the target area and the distinct-goals rule)
            return c.known[ks + x] == -1 and c.region[ks + x] != 0

        @ti.func
        def closer_count(c: ti.template(), n, slot, x, own):
            # P of cell x: the other members whose BFS found x at fewer steps than own (each
            # grown to depth own - 1 at least by the caller)
            mb = n * c.n_agents
            cb = k.seg(c, "selector.cost", n)
            count = 0
            for a in range(c.n_agents):
                if a != slot and c.memb[mb + a] != 0:
                    d = c.p32[cb + a * c.hw + x]
                    if 0 <= d < own:
                        count += 1
            return count

        @ti.func
        def grow_others(c: ti.template(), n, slot, ks, depth):
            mb = n * c.n_agents
            for a in range(c.n_agents):
                if a != slot and c.memb[mb + a] != 0:
                    grow(c, n, a, ks, depth)

        @ti.func
        def choose(c: ti.template(), n, slot, use, stamp, first):
            if first != 0:
                prepare_pass(c, n, slot)
            hw = c.hw
            ks = (n * c.n_agents + slot) * hw
            db = k.seg(c, "selector.cost", n) + slot * hw
            qb = k.seg(c, "selector.order", n) + slot * hw
            tb = k.seg(c, "selector.tail", n) + slot
            best = -1
            # the levels of the slot's BFS in turn, until one holds a candidate with P = 0
            level = 0
            lo = 0
            exhausted = False
            while best < 0 and not exhausted:
                grow(c, n, slot, ks, level)  # every cell at level steps is found
                hi = lo
                has_cand = False
                tail = c.p32[tb]
                while hi < tail and c.p32[db + c.p32[qb + hi]] == level:
                    x = c.p32[qb + hi]
                    if candidate(c, ks, x):
                        has_cand = True
                    hi += 1
                if hi == lo:
                    exhausted = True  # no cell at this level: the BFS is complete
                elif has_cand:
                    grow_others(c, n, slot, ks, level - 1)
                    best_rank = big
                    for q in range(lo, hi):
                        x = c.p32[qb + q]
                        if candidate(c, ks, x):
                            if closer_count(c, n, slot, x, level) == 0:
                                rk = k.tie_rank(c, n, slot, x)
                                if rk < best_rank:
                                    best_rank = rk
                                    best = x
                lo = hi
                level += 1
            if best < 0:
                # no candidate with P = 0: every member's whole BFS, and P of each candidate
                grow_others(c, n, slot, ks, big)
                best_p = big
                best_c = big
                best_rank = big
                for q in range(c.p32[tb]):
                    x = c.p32[qb + q]
                    if candidate(c, ks, x):
                        own = c.p32[db + x]
                        p = closer_count(c, n, slot, x, own)
                        rk = k.tie_rank(c, n, slot, x)
                        if p < best_p or (p == best_p and (own < best_c or (own == best_c and rk < best_rank))):
                            best_p = p
                            best_c = own
                            best_rank = rk
                            best = x
            return best

        self.begin_update = begin_update
        self.choose = choose
