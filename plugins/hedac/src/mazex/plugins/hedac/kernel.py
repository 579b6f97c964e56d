"""``hedac``'s kernel form: the movable neighbour the heat field favours, or the nearest-frontier
fallback's first step (the same rule as :meth:`Hedac.next_cells`, checked run for run against
it in ``tests/test_fused.py``).

The heat comes from :func:`mazex.kernels.heat_cone.heat_funcs`' ``heat_one`` with ``decide``:
it settles which neighbour holds the largest value exactly as the full field would, usually
after far fewer sweeps. Each run being worked on at once takes a part of the shared heat
scratch for its whole run (so launches are exclusive). The part's size is a compile-time choice
made from the grid (:meth:`HedacKernel.for_grid`, the smallest of ``HEAT_SLOTS`` that holds it),
so a 512 x 512 maze runs in its own whole-run kernel too, and small grids keep their small
scratch."""

import numpy as np

from mazex.kernels.heat_cone import HEAT_SLOTS, heat_pool, heat_slot_for
from mazex.kernels.protocol import MoveKernel


class HedacKernel(MoveKernel):
    exclusive = True
    #: the heat scratch part this form is built for (grid entries)
    heat_slot = HEAT_SLOTS[0]

    def for_grid(self, h, w):
        # the form for an h x w grid: the smallest heat part that holds it (this form when it
        # is this one's, or when none does: fits then says no)
        slot = heat_slot_for(h, w, HEAT_SLOTS)
        if slot is None or slot == self.heat_slot:
            return self
        form = type(self)(self.plugin)
        form.heat_slot = slot
        return form

    def static_options(self):
        return (self.heat_slot,)

    def scalars(self):
        p = self.plugin.params
        return {"alpha": float(p["alpha"]), "iterations": int(p["iterations"]),
                "anti_collision": bool(p["anti_collision"])}

    def scratch(self, agents, h, w):
        return {
            "fallback_goal": (np.int32, 2 * agents, None),  # (row, col) per agent, -1: none
            "targets": (np.int32, 8, None),                 # the four neighbours asked
            "values": (np.float64, 4, None),                # heat_one's answer
            "part": (np.int32, 1, None),                    # the run's part of the heat scratch
        }

    def fits(self, h, w):
        return (h + 2) * (w + 2) + 1 <= min(self.heat_slot, max(HEAT_SLOTS))

    def build(self, k):
        ti = k.ti
        serial = k.serial
        n_parts = 1 if serial else k.threads
        slot_entries = self.heat_slot
        heat_one, busy = heat_pool(n_parts, slot_entries)

        @ti.func
        def begin_run(c: ti.template(), n):
            # a part of the heat scratch for this run, and no fallback goals yet
            part = 0
            if ti.static(not serial):
                part = -1
                while part < 0:
                    for j in range(n_parts):
                        if part < 0:
                            if ti.atomic_or(busy[j], 1) == 0:
                                part = j
            c.p32[k.seg(c, "selector.part", n)] = part
            gb = k.seg(c, "selector.fallback_goal", n)
            for j in range(2 * c.n_agents):
                c.p32[gb + j] = -1

        @ti.func
        def end_run(c: ti.template(), n):
            if ti.static(not serial):
                ti.atomic_and(busy[c.p32[k.seg(c, "selector.part", n)]], 0)

        @ti.func
        def fallback(c: ti.template(), n, i, thr):
            # hedac's fallback (its _fallback) on the agent's own map (blocked cells as walls):
            # keep the goal while it is unknown there, else the nearest unknown cell of the
            # region (ties: tie order; none: the agent's cell); returns the first step of the
            # path traced back from the goal (order down, up, right, left), (-1, -1) for none
            hw = c.hw
            h = c.h
            w = c.w
            ka = (n * c.n_agents + i) * hw
            db = n * hw
            qb = n * (hw + 1)
            gs = k.seg(c, "selector.fallback_goal", n) + 2 * i
            pb = n * c.n_agents * 2
            sr = c.pos[pb + 2 * i]
            sc = c.pos[pb + 2 * i + 1]
            gr = c.p32[gs]
            gc = c.p32[gs + 1]
            keep = 0
            if gr >= 0:
                x = gr * w + gc
                if c.known[ka + x] == -1 and c.steps_off[ka + x] <= thr:
                    keep = 1
            # BFS on the own map (unknown and free cells pass), stopped once the kept goal is
            # found, or before the nearest candidates' level is expanded: the distances of every
            # cell up to that level are then final, which is all the trace-back reads
            k.fresh_dist(c, n)
            s0 = sr * w + sc
            c.dist[db + s0] = 0
            c.queue[qb] = s0
            dmin = k.big
            if keep == 0 and c.known[ka + s0] == -1 and c.steps_off[ka + s0] <= thr and c.region[ka + s0] != 0:
                dmin = 0
            head = 0
            tail = 1
            while head < tail:
                cell = c.queue[qb + head]
                if keep != 0:
                    if c.dist[db + gr * w + gc] >= 0:
                        break
                elif c.dist[db + cell] >= dmin:
                    break
                head += 1
                r = ti.raw_div(cell, w)
                cc = cell - r * w
                d1 = c.dist[db + cell] + 1
                for s in ti.static(range(4)):
                    rr = r + ti.static((1, -1, 0, 0)[s])
                    c2 = cc + ti.static((0, 0, 1, -1)[s])
                    if 0 <= rr < h and 0 <= c2 < w:
                        j = rr * w + c2
                        v = c.known[ka + j]
                        if c.dist[db + j] < 0 and v != 1 and v != 2 and c.steps_off[ka + j] <= thr:
                            c.dist[db + j] = d1
                            c.queue[qb + tail] = j
                            tail += 1
                            if keep == 0 and v == -1 and c.region[ka + j] != 0:
                                dmin = ti.min(dmin, d1)
            k.note_dist(c, n, tail)
            if keep == 0:
                gr = sr
                gc = sc
                if dmin < k.big:
                    # the nearest candidates are among the cells the search reached (every cell
                    # of level dmin was found before it stopped), the first by tie rank
                    best_rank = k.big
                    for q in range(tail):
                        x = c.queue[qb + q]
                        if c.dist[db + x] == dmin and c.known[ka + x] == -1 and c.steps_off[ka + x] <= thr \
                                and c.region[ka + x] != 0:
                            rk = k.tie_rank(c, n, i, x)
                            if rk < best_rank:
                                best_rank = rk
                                gr = ti.raw_div(x, w)
                                gc = x - gr * w
                c.p32[gs] = gr
                c.p32[gs + 1] = gc
            fr = -1
            fc = -1
            if c.dist[db + gr * w + gc] > 0:
                r = gr
                cc = gc
                while c.dist[db + r * w + cc] > 1:
                    r, cc = k.nearer(c.dist, db, r, cc, h, w)
                fr = r
                fc = cc
            return fr, fc

        @ti.func
        def next_cell(c: ti.template(), n, i, thr):
            # the movable neighbour (down, up, right, left; known value <= 0 on the own map, an
            # agent cell too without anti-collision) with the largest heat, the first on ties;
            # where no unknown cell can be reached, the first step towards the fallback goal,
            # else the first movable neighbour; none: stay
            hw = c.hw
            h = c.h
            w = c.w
            ka = (n * c.n_agents + i) * hw
            pb = n * c.n_agents * 2
            sr = c.pos[pb + 2 * i]
            sc = c.pos[pb + 2 * i + 1]
            anti = k.scalar(c, "selector.anti_collision")
            tb = k.seg(c, "selector.targets", n)
            vb = k.seg(c, "selector.values", n)
            want = ti.Vector([0, 0, 0, 0])
            for s in ti.static(range(4)):
                rr = sr + ti.static((1, -1, 0, 0)[s])
                cc = sc + ti.static((0, 0, 1, -1)[s])
                ok = 0
                if 0 <= rr < h and 0 <= cc < w:
                    j = rr * w + cc
                    v = ti.cast(c.known[ka + j], ti.i32)
                    if c.steps_off[ka + j] > thr:
                        v = 1
                    if v <= 0 or (anti == 0 and v == 2):
                        ok = 1
                want[s] = ok
                c.p32[tb + 2 * s] = ti.select(ok, rr, -1)
                c.p32[tb + 2 * s + 1] = ti.select(ok, cc, -1)
            hmb = c.p32[k.seg(c, "selector.part", n)] * ti.static(slot_entries)
            found = heat_one(hmb, hmb, c.known, ka, c.steps_off, ka, thr, c.region, ka, sr, sc,
                             c.p32, tb, 4, c.pf64, vb, k.scalar(c, "selector.alpha"),
                             k.scalar(c, "selector.iterations"), h, w, True)
            nr = sr
            nc = sc
            fr = -1
            fc = -1
            if found == 0:
                fr, fc = fallback(c, n, i, thr)
            if fr >= 0:
                nr = fr
                nc = fc
            else:
                best = -1.0  # every heat value is >= +0 (and 0 in the fallback)
                for s in ti.static(range(4)):
                    if want[s] != 0 and c.pf64[vb + s] > best:
                        best = c.pf64[vb + s]
                        nr = sr + ti.static((1, -1, 0, 0)[s])
                        nc = sc + ti.static((0, 0, 1, -1)[s])
            return nr, nc

        self.begin_run = begin_run
        self.end_run = end_run
        self.next_cell = next_cell
