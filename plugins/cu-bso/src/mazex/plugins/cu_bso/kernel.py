"""``cu-bso``'s kernel form: the unknown cell of the agent's region where its rank ``P`` among the
group (members strictly nearer by walls-only path length) is lowest, then the nearest, then
tie order."""

import numpy as np

from mazex.kernels.protocol import SelectorKernel


class CuBsoKernel(SelectorKernel):
    has_begin_update = True

    def scratch(self, agents, h, w):
        nw = (h * w + 63) // 64
        return {
            "cost": (np.int32, agents * h * w, None),     # each member's walls-only distances
            "p_count": (np.int32, agents * h * w, None),  # each member's P per cell
            # the map the distances were computed on: walls, unknown cells of P, this pass's
            # walls and unknown cells (a bitset each)
            "cost_map": (np.uint64, 4 * nw, None),
            "cost_map_ok": (np.int32, 1, 0),              # the walls bitset holds
            "cost_valid": (np.int32, agents, 0),          # a member's distances hold
            "p_members": (np.int32, agents, 0),           # the member set of P
            "sort": (np.int32, agents, None),
        }

    def build(self, k):
        ti = k.ti
        bit = k.bit

        @ti.func
        def begin_update(c: ti.template(), n):
            # agents have moved since the last update: nothing computed then holds
            c.p32[k.seg(c, "selector.cost_map_ok", n)] = 0
            vb = k.seg(c, "selector.cost_valid", n)
            pb = k.seg(c, "selector.p_members", n)
            for a in range(c.n_agents):
                c.p32[vb + a] = 0
                c.p32[pb + a] = -1

        @ti.func
        def prepare_pass(c: ti.template(), n, slot):
            # cu-bso's distances ignore agent marks and whether a cell is free or unknown: they
            # depend on the map's walls only, and positions do not change during the update. So
            # an earlier pass's distances hold while the walls are the same, and its P while the
            # group is too and every unknown cell now was unknown then (P was computed on those).
            hw = c.hw
            nw = (hw + 63) >> 6
            mb = n * c.n_agents
            nb = mb * hw
            ks = nb + slot * hw
            cb = k.seg(c, "selector.cost_map", n)
            okb = k.seg(c, "selector.cost_map_ok", n)
            vb = k.seg(c, "selector.cost_valid", n)
            pmb = k.seg(c, "selector.p_members", n)
            costb = k.seg(c, "selector.cost", n)
            pcb = k.seg(c, "selector.p_count", n)
            sb = k.seg(c, "selector.sort", n)
            for q in range(nw):
                wq = ti.u64(0)
                uq = ti.u64(0)
                for j in range(64):
                    x = q * 64 + j
                    if x < hw:
                        v = c.known[ks + x]
                        if v == 1:
                            wq |= bit(x)
                        elif v == -1:
                            uq |= bit(x)
                c.pu64[cb + 2 * nw + q] = wq
                c.pu64[cb + 3 * nw + q] = uq
            same_walls = c.p32[okb] != 0
            for q in range(nw):
                if c.pu64[cb + q] != c.pu64[cb + 2 * nw + q]:
                    same_walls = False
            if not same_walls:
                for q in range(nw):
                    c.pu64[cb + q] = c.pu64[cb + 2 * nw + q]
                for a in range(c.n_agents):
                    c.p32[vb + a] = 0
                c.p32[okb] = 1
            same_group = same_walls
            for q in range(nw):
                if (c.pu64[cb + 3 * nw + q] & ~c.pu64[cb + nw + q]) != 0:
                    same_group = False
            for a in range(c.n_agents):
                is_m = ti.cast(c.memb[mb + a] != 0, ti.i32)
                if is_m != c.p32[pmb + a]:
                    same_group = False
                c.p32[pmb + a] = is_m
                if is_m != 0 and c.p32[vb + a] == 0:
                    # walls-only BFS of the member (agents do not block)
                    k.bfs_cand(c.known, ks, c.p32, costb + a * hw, c.queue, n * (hw + 1),
                               c.pos[(mb + a) * 2], c.pos[(mb + a) * 2 + 1], c.h, c.w,
                               c.known, ks, c.region, ks, c.target, c.taken, n * hw, 0, 0,
                               False, False)
                    c.p32[vb + a] = 1
            if not same_group:
                for q in range(nw):
                    c.pu64[cb + nw + q] = c.pu64[cb + 3 * nw + q]
            # P for every member at once: on each unknown cell, sort the members' finite
            # distances; a member's P is the count of strictly smaller ones (the same as
            # counting the others)
            for x in range(hw * ti.cast(not same_group, ti.i32)):
                # only cells a member may take: unknown, in some member's region (the regions
                # are fixed during the update)
                mine = 0
                if c.known[ks + x] == -1:
                    for a in range(c.n_agents):
                        if c.memb[mb + a] != 0 and c.region[nb + a * hw + x] != 0:
                            mine = 1
                if mine != 0:
                    m = 0
                    for a in range(c.n_agents):
                        if c.memb[mb + a] != 0:
                            ck = c.p32[costb + a * hw + x]
                            if ck >= 0:
                                j = m
                                while j > 0 and c.p32[sb + j - 1] > ck:
                                    c.p32[sb + j] = c.p32[sb + j - 1]
                                    j -= 1
                                c.p32[sb + j] = ck
                                m += 1
                    for a in range(c.n_agents):
                        if c.memb[mb + a] != 0:
                            ck = c.p32[costb + a * hw + x]
                            if ck >= 0:
                                lo = 0
                                hi = m
                                while lo < hi:
                                    mid = (lo + hi) // 2
                                    if c.p32[sb + mid] < ck:
                                        lo = mid + 1
                                    else:
                                        hi = mid
                                c.p32[pcb + a * hw + x] = lo

        @ti.func
        def choose(c: ti.template(), n, slot, use, stamp, first):
            if first != 0:
                prepare_pass(c, n, slot)
            hw = c.hw
            ks = (n * c.n_agents + slot) * hw
            ob = k.seg(c, "selector.cost", n) + slot * hw
            pb = k.seg(c, "selector.p_count", n) + slot * hw
            best = -1
            best_p = k.big
            best_c = k.big
            best_rank = k.big
            for x in range(hw):
                own = c.p32[ob + x]
                if own >= 0 and c.known[ks + x] == -1 and c.region[ks + x] != 0:
                    p = c.p32[pb + x]
                    rk = k.tie_rank(c, n, slot, x)
                    if p < best_p or (p == best_p and (own < best_c or (own == best_c and rk < best_rank))):
                        best_p = p
                        best_c = own
                        best_rank = rk
                        best = x
            return best

        self.begin_update = begin_update
        self.choose = choose
