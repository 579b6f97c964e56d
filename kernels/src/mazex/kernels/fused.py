"""Fused Taichi kernels of the engine: whole rounds, and whole runs, in few launches.

The engine's step-by-step path (:mod:`mazex.core.engine` with ``ModelOptions(fused=False)``) is
the reference: numpy operations and small kernels per agent and per selector call. For the
built-in models this module does the same work inside Taichi, runs in parallel and each run's
agents in order:

- :class:`GoalUpdate`: the goal update of a round (SPEC 5) for the five built-in frontier
  selectors, one launch: per agent ``i`` a *pass* merges the maps of ``i``'s group and lets every
  member that needs a goal choose one. Within a pass every member holds the same merged map, so
  per-pass fields (``Unex``, cu-bso's per-member distances) are computed once a pass.
- :class:`AgentSteps`: the ``A`` agent steps of a round (SPEC 4: plan, move, sense, broadcast
  exchange, push), one launch. Every map's unknown cells and agent marks, and the central map's
  unknown cells, are mirrored in bitsets (64 cells a word, kept equal to the maps at every write),
  so an exchanging pair or a push costs a few word operations plus the cells it really copies.
- :class:`Reassign`: region reassignment (SPEC 6) and the central known count, one launch.
- :class:`RunLoop`: every round of every run to its end in one launch: the agent steps, voronoi's
  region merge, reassignment, the tie ranks of changed regions and the goal update.
- :class:`HedacLoop`: the same for the ``hedac`` selector, whose agent steps choose the next cell
  by the heat at the movable neighbours (:func:`mazex.kernels.heat_cone.heat_funcs`, bit for bit
  the full field's values there) or its nearest-frontier fallback, and which has no goal update.

The tie order ``set`` is CPython's iteration order of ``set(row-major list of (row, col)
tuples)``, the reference's region lists; :func:`_ranks_run` builds it the way CPython 3.11's
``set`` does (its tuple hash, open addressing with 9 linear probes then perturbation, resizing to
a power of two above four times the entries), checked against the interpreter's own sets in
``tests/test_fused.py``. All floating-point work is float64 in the numpy path's order of
operations (no fast math). Whole runs are identical to the reference path (``tests/test_fused.py``).
"""

import math
import os
import threading

import numpy as np

from mazex.kernels.runtime import configured_threads, ensure_init

#: selector kinds the fused goal update implements
KINDS = {"nf": 0, "cu-mnm": 1, "cu-jgr": 2, "cu-lvp": 3, "cu-bso": 4}

# CPython 3.11's tuple hash (xxHash-based) of a pair of small non-negative ints, as signed 64-bit
# constants (Taichi literals); see _hash_cell
_M64 = 1 << 64
_XXP1, _XXP2, _XXP5 = 11400714785074694791, 14029467366897019727, 2870177450012600261


def _signed(v: int) -> int:
    return v - _M64 if v >= 1 << 63 else v


_H_P1, _H_P2, _H_P5 = _signed(_XXP1), _signed(_XXP2), _signed(_XXP5)
_H_LEN2 = _signed(2 ^ (_XXP5 ^ 3527539))  # the length term of a 2-tuple

_K: dict = {}
# hedac's whole-run launches share the heat scratch fields (a part per thread of one launch): one
# launch at a time
_HEAT_LOCK = threading.Lock()

#: hedac's whole-run kernel holds each run's heat scratch in a part of this many grid entries:
#: grids up to (H + 2) * (W + 2) + 1 <= HEAT_SLOT cells (about 179 x 179); larger ones take the
#: step-by-step path
HEAT_SLOT = 1 << 15


def set_table_size(cells: int) -> int:
    """The largest table CPython's ``set`` reaches holding ``cells`` entries: the smallest power of
    two above ``4 * cells`` (at least 8); the size of :func:`_ranks_run`'s scratch tables."""
    size = 8
    while size <= 4 * cells:
        size <<= 1
    return size


def _build():
    if _K:
        return _K
    ti = ensure_init()
    from mazex.kernels.ops import _Launcher

    from mazex.kernels.heat_cone import heat_funcs

    serial = (configured_threads() or os.cpu_count() or 1) == 1
    # hedac's heat scratch (Taichi fields, see mazex.kernels.heat_cone): one part per run being
    # worked on at once, so one per thread, each taken from a pool for a whole run
    n_slots = 1 if serial else (configured_threads() or os.cpu_count() or 1)
    heat_one, _ = heat_funcs(n_slots * HEAT_SLOT, n_slots * HEAT_SLOT)
    slot_busy = ti.field(ti.i32, shape=n_slots)
    i8 = ti.types.ndarray(dtype=ti.i8, ndim=1)
    i16 = ti.types.ndarray(dtype=ti.i16, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    i64 = ti.types.ndarray(dtype=ti.i64, ndim=1)
    u64 = ti.types.ndarray(dtype=ti.u64, ndim=1)
    f64 = ti.types.ndarray(dtype=ti.f64, ndim=1)
    big = 2147483647

    # ---------------------------------------------------------------- shared functions
    @ti.func
    def _is_cand(known: ti.template(), ks, region: ti.template(), rs, target: ti.template(),
                 taken: ti.template(), db, x, use):
        # a goal candidate: unknown on the slot's map, in its region and the target area, and
        # not taken under the distinct-goals rule (reachability is the caller's)
        return known[ks + x] == -1 and region[rs + x] != 0 and target[db + x] != 0 and \
            not (use != 0 and taken[db + x] != 0)

    @ti.func
    def _bfs_cand(known: ti.template(), ka, dist: ti.template(), db, queue: ti.template(), qb, sr,
                  sc, h, w, cand_map: ti.template(), cb, region: ti.template(), rs,
                  target: ti.template(), taken: ti.template(), tb, use, stop_at_nearest,
                  find: ti.template(), agents_block: ti.template()):
        # BFS from (sr, sc) on the map at known[ka:] (walls block, and agent marks with
        # agents_block: the planning map), distances at dist[db:]. With find, it notes the nearest
        # candidate's distance and the largest candidate path length + 1 (candidates: _is_cand on
        # cand_map at cb, the target area and taken cells at tb); with stop_at_nearest it stops before expanding
        # the nearest candidates' level: every cell of that level has been found by then, and
        # every cell nearer is final, so the nearest candidates and the traced-back paths to them
        # are those of the full BFS (no cell beyond that level has been found). Returns (dmin,
        # max_len, tail); the found cells are queue[qb : qb + tail].
        hw = h * w
        for x in range(hw):
            dist[db + x] = -1
        dist[db + sr * w + sc] = 0
        queue[qb] = sr * w + sc
        dmin = big
        max_len = 0
        if ti.static(find):
            if _is_cand(cand_map, cb, region, rs, target, taken, tb, sr * w + sc, use):
                dmin = 0
                max_len = 1
        head = 0
        tail = 1
        while head < tail:
            cell = queue[qb + head]
            if stop_at_nearest and dist[db + cell] >= dmin:
                break
            head += 1
            r = ti.raw_div(cell, w)
            c = cell - r * w
            d1 = dist[db + cell] + 1
            for k in ti.static(range(4)):
                rr = r + ti.static((1, -1, 0, 0)[k])
                cc = c + ti.static((0, 0, 1, -1)[k])
                if 0 <= rr < h and 0 <= cc < w:
                    jc = rr * w + cc
                    v = known[ka + jc]
                    ok = dist[db + jc] < 0 and v != 1
                    if ti.static(agents_block):
                        ok = ok and v != 2
                    if ok:
                        dist[db + jc] = d1
                        queue[qb + tail] = jc
                        tail += 1
                        if ti.static(find):
                            if _is_cand(cand_map, cb, region, rs, target, taken, tb, jc, use):
                                dmin = ti.min(dmin, d1)
                                max_len = ti.max(max_len, d1 + 1)
        return dmin, max_len, tail

    @ti.func
    def _unex_get(known: ti.template(), ka, unex: ti.template(), ustamp: ti.template(), db, x,
                  stamp, view_range, h, w):
        # Unex at cell x of the map known[ka:] (unknown cells on its 8 sensor rays, a ray ending
        # at a wall, an agent mark or the edge; mazex.kernels.unex), cached for this pass: the
        # map does not change within a pass, and ustamp marks the entries computed in it
        if ustamp[db + x] != stamp:
            r = ti.raw_div(x, w)
            c = x - r * w
            count = 0
            for d in ti.static(range(8)):
                dr = ti.static((1, -1, 0, 0, 1, 1, -1, -1)[d])
                dc = ti.static((0, 0, 1, -1, 1, -1, 1, -1)[d])
                alive = 1
                for k in range(1, view_range + 1):
                    rr = r + k * dr
                    cc = c + k * dc
                    if alive == 1 and 0 <= rr < h and 0 <= cc < w:
                        v = known[ka + rr * w + cc]
                        if v == -1:
                            count += 1
                        if v == 1 or v == 2:
                            alive = 0
                    else:
                        alive = 0
            unex[db + x] = count
            ustamp[db + x] = stamp
        return unex[db + x]

    @ti.func
    def _nearer(dist: ti.template(), db, r, c, h, w):
        # the first neighbour (down, up, right, left) one step nearer the BFS source
        d = dist[db + r * w + c]
        nr = -1
        nc = -1
        for k in ti.static(range(4)):
            rr = r + ti.static((1, -1, 0, 0)[k])
            cc = c + ti.static((0, 0, 1, -1)[k])
            if nr < 0 and 0 <= rr < h and 0 <= cc < w:
                if dist[db + rr * w + cc] == d - 1:
                    nr = rr
                    nc = cc
        return nr, nc

    @ti.func
    def _trace_unex(known: ti.template(), ka, dist: ti.template(), db, unex: ti.template(),
                    ustamp: ti.template(), stamp, r0, c0, view_range, h, w):
        # sum of Unex over the shortest path traced back from (r0, c0), both ends, stepping to
        # the first nearer neighbour in the order down, up, right, left (mazex.kernels.trace_sums)
        r = r0
        c = c0
        total = ti.cast(_unex_get(known, ka, unex, ustamp, db, r * w + c, stamp, view_range, h, w), ti.i64)
        while dist[db + r * w + c] > 0:
            r, c = _nearer(dist, db, r, c, h, w)
            total += ti.cast(_unex_get(known, ka, unex, ustamp, db, r * w + c, stamp, view_range, h, w), ti.i64)
        return total

    @ti.func
    def _manhattan(pos: ti.template(), mb, weights: ti.template(), skip, r, c, n_agents):
        # sum over agents k != skip of weights[k] * |cell - pos_k|_1
        total = ti.cast(0, ti.i64)
        for k in range(n_agents):
            if k != skip:
                wk = weights[mb + k]
                if wk != 0:
                    d = ti.abs(r - pos[(mb + k) * 2]) + ti.abs(c - pos[(mb + k) * 2 + 1])
                    total += ti.cast(wk * d, ti.i64)
        return total

    @ti.func
    def _bit(x):
        return ti.u64(1) << ti.cast(x & 63, ti.u64)

    @ti.func
    def _low_bit(x):
        # the lowest set bit of a non-zero word, and its index
        low = x & (~x + ti.u64(1))
        return low, ti.cast(ti.math.popcnt(low - ti.u64(1)), ti.i32)

    @ti.func
    def _set(known: ti.template(), unk: ti.template(), twos: ti.template(), ka, ua, x, v):
        # known[ka + x] = v, keeping the map's unknown and agent-mark bitsets in step
        known[ka + x] = ti.cast(v, ti.i8)
        b = _bit(x)
        q = ua + (x >> 6)
        if v == -1:
            unk[q] |= b
        else:
            unk[q] &= ~b
        if v == 2:
            twos[q] |= b
        else:
            twos[q] &= ~b

    @ti.func
    def _plan(known: ti.template(), ka, steps_off: ti.template(), limit, dist: ti.template(), db,
              queue: ti.template(), qb, sr, sc, gr, gc, order: ti.template(), rank: ti.template(),
              rb, use_rank, h, w):
        # mazex.kernels.plan for one agent: BFS from (sr, sc) up to the goal (walls, agent marks
        # and cells stepped off more than limit times block), then the trace-back; the next cell
        nr = sr
        nc = sc
        if gr != sr or gc != sc:
            hw = h * w
            for x in range(hw):
                dist[db + x] = -1
            g = gr * w + gc
            dist[db + sr * w + sc] = 0
            queue[qb] = sr * w + sc
            head = 0
            tail = 1
            while head < tail and dist[db + g] < 0:
                cell = queue[qb + head]
                head += 1
                r = ti.raw_div(cell, w)
                c = cell - r * w
                d1 = dist[db + cell] + 1
                for k in ti.static(range(4)):
                    rr = r + ti.static((1, -1, 0, 0)[k])
                    cc = c + ti.static((0, 0, 1, -1)[k])
                    if 0 <= rr < h and 0 <= cc < w:
                        j = rr * w + cc
                        v = known[ka + j]
                        if dist[db + j] < 0 and v != 1 and v != 2 and (limit < 0 or steps_off[ka + j] <= limit):
                            dist[db + j] = d1
                            queue[qb + tail] = j
                            tail += 1
            if dist[db + g] > 0:
                r = gr
                c = gc
                while dist[db + r * w + c] > 0:
                    nr = r
                    nc = c
                    d = dist[db + r * w + c]
                    br = -1
                    bc = -1
                    best = 2147483647
                    for k in ti.static(range(4)):
                        rr = r + order[2 * k]
                        cc = c + order[2 * k + 1]
                        if use_rank != 0:
                            rr = r + ti.static((1, -1, 0, 0)[k])
                            cc = c + ti.static((0, 0, 1, -1)[k])
                        if 0 <= rr < h and 0 <= cc < w:
                            j = rr * w + cc
                            if dist[db + j] == d - 1:
                                if use_rank != 0:
                                    if rank[rb + j] < best:
                                        best = rank[rb + j]
                                        br = rr
                                        bc = cc
                                elif br < 0:
                                    br = rr
                                    bc = cc
                    r = br
                    c = bc
        return nr, nc

    # ---------------------------------------------------------------- per-run bodies
    @ti.func
    def _goal_run(n, known: ti.template(), central: ti.template(), region: ti.template(),
        target: ti.template(), pos: ti.template(), goal: ti.template(), inr: ti.template(),
        active: ti.template(), rank: ti.template(), use_rank, kind, lam, pi_r2, view_range,
        distinct, always, start_quirk, keep_central, dist: ti.template(), queue: ti.template(),
        taken: ti.template(), unex: ti.template(), ustamp: ti.template(), passno: ti.template(),
        cost: ti.template(), pcount: ti.template(), cmap: ti.template(), cmap_ok: ti.template(),
        cvalid: ti.template(), pmemb: ti.template(), sortbuf: ti.template(), ujgr: ti.template(),
        memb: ti.template(), served: ti.template(), goal_known: ti.template(), unk: ti.template(),
        twos: ti.template(), tbits: ti.template(), n_agents, h, w):
        # the maps' bitsets (unk, twos: _bits_run) are kept equal to the maps; tbits holds the
        # target area's
        hw = h * w
        nw = (hw + 63) >> 6
        if active[n] != 0:
            mb = n * n_agents
            nb = mb * hw
            db = n * hw
            qb = n * (hw + 1)
            for k in range(n_agents):
                served[mb + k] = 0
                cvalid[mb + k] = 0
                pmemb[mb + k] = -1
            cmap_ok[n] = 0  # agents have moved since the last call
            for i in range(n_agents):
                # -- the group of i: i and every agent in range of i (mult: i twice)
                group_size = 1
                for k in range(n_agents):
                    m = 0
                    if k == i:
                        m = 2
                    elif inr[(mb + i) * n_agents + k] != 0:
                        m = 1
                    memb[mb + k] = m
                    if k != i:
                        group_size += m
                group_size += 1  # the multiplicities sum: the agent counts twice
                # -- merge the group's maps into i's (members in index order fill i's unknown
                # cells), agent marks of members only, then copy i's map to the members. On the
                # bitsets: a known cell holds the truth or an agent mark (2 on a free cell), so
                # two maps differ only where one is unknown or where their marks differ.
                ka = nb + i * hw
                ua = (mb + i) * nw
                for k in range(n_agents):
                    if k != i and memb[mb + k] != 0:
                        kb = nb + k * hw
                        ub2 = (mb + k) * nw
                        for q in range(nw):
                            gain = unk[ua + q] & ~unk[ub2 + q]
                            if gain != 0:
                                unk[ua + q] ^= gain
                                twos[ua + q] |= gain & twos[ub2 + q]
                                while gain != 0:
                                    low, j = _low_bit(gain)
                                    gain ^= low
                                    known[ka + q * 64 + j] = known[kb + q * 64 + j]
                for q in range(nw):
                    t = twos[ua + q]
                    twos[ua + q] = ti.u64(0)
                    while t != 0:
                        low, j = _low_bit(t)
                        t ^= low
                        known[ka + q * 64 + j] = ti.cast(0, ti.i8)
                for k in range(n_agents):
                    if memb[mb + k] != 0:
                        _set(known, unk, twos, ka, ua, pos[(mb + k) * 2] * w + pos[(mb + k) * 2 + 1], 2)
                for k in range(n_agents):
                    if k != i and memb[mb + k] != 0:
                        kb = nb + k * hw
                        ub2 = (mb + k) * nw
                        for q in range(nw):
                            diff = (unk[ub2 + q] & ~unk[ua + q]) | (twos[ub2 + q] ^ twos[ua + q])
                            unk[ub2 + q] = unk[ua + q]
                            twos[ub2 + q] = twos[ua + q]
                            while diff != 0:
                                low, j = _low_bit(diff)
                                diff ^= low
                                known[kb + q * 64 + j] = known[ka + q * 64 + j]
                # -- the distinct-goals rule: goals held in the group are taken
                use = 0
                if distinct != 0:
                    unknown_count = 0
                    for q in range(nw):
                        unknown_count += ti.cast(ti.math.popcnt(unk[ua + q] & tbits[n * nw + q]), ti.i32)
                    if unknown_count >= group_size:
                        use = 1
                    for x in range(hw):
                        taken[db + x] = ti.cast(0, ti.i8)
                    if use != 0:
                        for k in range(n_agents):
                            if memb[mb + k] != 0 and (start_quirk == 0 or served[mb + k] != 0):
                                taken[db + goal[(mb + k) * 2] * w + goal[(mb + k) * 2 + 1]] = ti.cast(1, ti.i8)
                if always == 0:
                    for k in range(n_agents):
                        goal_known[mb + k] = 0
                        g = goal[(mb + k) * 2] * w + goal[(mb + k) * 2 + 1]
                        if keep_central != 0:
                            goal_known[mb + k] = ti.cast(central[db + g] != -1, ti.i32)
                        else:
                            goal_known[mb + k] = ti.cast(known[nb + k * hw + g] != -1, ti.i32)
                passno[n] += 1  # a new map: Unex entries of earlier passes are stale
                stamp = passno[n]
                cost_ready = 0
                for s in range(n_agents + 1):
                    slot = i
                    if s > 0:
                        slot = s - 1
                    need = memb[mb + slot] != 0 and served[mb + slot] == 0
                    if always == 0:
                        need = need and goal_known[mb + slot] != 0
                    if s > 0 and slot == i and distinct == 0:
                        # i's second turn in its own pass: the same map, region and group
                        # as its first, so the same answer
                        need = False
                    if need:
                        ks = nb + slot * hw  # the slot's map (the merged one)
                        rs = nb + slot * hw  # the slot's region and ranks
                        sr = pos[(mb + slot) * 2]
                        sc = pos[(mb + slot) * 2 + 1]
                        best_cell = -1
                        if kind == 4:
                            # cu-bso: one BFS per member, agents not blocking (once a pass)
                            if cost_ready == 0:
                                # cu-bso's distances ignore agent marks and whether a cell is
                                # free or unknown: they depend on the map's walls only, and
                                # positions do not change during the update. So an earlier
                                # pass's distances hold while the walls are the same, and its P
                                # while the group is too and every unknown cell now was unknown
                                # then (P was computed on those). cmap per run: the walls and
                                # the unknown cells of P, then this map's walls and unknown cells.
                                nw = (hw + 63) >> 6
                                cb = n * 4 * nw
                                for q in range(nw):
                                    wq = ti.u64(0)
                                    uq = ti.u64(0)
                                    for j in range(64):
                                        x = q * 64 + j
                                        if x < hw:
                                            v = known[ks + x]
                                            if v == 1:
                                                wq |= _bit(x)
                                            elif v == -1:
                                                uq |= _bit(x)
                                    cmap[cb + 2 * nw + q] = wq
                                    cmap[cb + 3 * nw + q] = uq
                                same_walls = cmap_ok[n] != 0
                                for q in range(nw):
                                    if cmap[cb + q] != cmap[cb + 2 * nw + q]:
                                        same_walls = False
                                if not same_walls:
                                    for q in range(nw):
                                        cmap[cb + q] = cmap[cb + 2 * nw + q]
                                    for k in range(n_agents):
                                        cvalid[mb + k] = 0
                                    cmap_ok[n] = 1
                                same_group = same_walls
                                for q in range(nw):
                                    if (cmap[cb + 3 * nw + q] & ~cmap[cb + nw + q]) != 0:
                                        same_group = False
                                for k in range(n_agents):
                                    is_m = ti.cast(memb[mb + k] != 0, ti.i32)
                                    if is_m != pmemb[mb + k]:
                                        same_group = False
                                    pmemb[mb + k] = is_m
                                    if is_m != 0 and cvalid[mb + k] == 0:
                                        _bfs_cand(known, ks, cost, nb + k * hw, queue, qb,
                                                  pos[(mb + k) * 2], pos[(mb + k) * 2 + 1], h, w,
                                                  known, ks, region, rs, target, taken, db, 0, 0,
                                                  False, False)
                                        cvalid[mb + k] = 1
                                if not same_group:
                                    for q in range(nw):
                                        cmap[cb + nw + q] = cmap[cb + 3 * nw + q]
                                # P for every member at once: on each unknown cell, sort the
                                # members' finite distances; a member's P is the count of
                                # strictly smaller ones (the same as counting the others)
                                sb = mb
                                for x in range(hw * ti.cast(not same_group, ti.i32)):
                                    # only cells a member may take: unknown, in some member's
                                    # region (the regions are fixed during the update)
                                    mine = 0
                                    if known[ks + x] == -1:
                                        for k in range(n_agents):
                                            if memb[mb + k] != 0 and region[nb + k * hw + x] != 0:
                                                mine = 1
                                    if mine != 0:
                                        m = 0
                                        for k in range(n_agents):
                                            if memb[mb + k] != 0:
                                                ck = cost[nb + k * hw + x]
                                                if ck >= 0:
                                                    j = m
                                                    while j > 0 and sortbuf[sb + j - 1] > ck:
                                                        sortbuf[sb + j] = sortbuf[sb + j - 1]
                                                        j -= 1
                                                    sortbuf[sb + j] = ck
                                                    m += 1
                                        for k in range(n_agents):
                                            if memb[mb + k] != 0:
                                                ck = cost[nb + k * hw + x]
                                                if ck >= 0:
                                                    lo = 0
                                                    hi = m
                                                    while lo < hi:
                                                        mid = (lo + hi) // 2
                                                        if sortbuf[sb + mid] < ck:
                                                            lo = mid + 1
                                                        else:
                                                            hi = mid
                                                    pcount[nb + k * hw + x] = lo
                                cost_ready = 1
                            ob = nb + slot * hw
                            best_p = big
                            best_c = big
                            best_rank = big
                            for x in range(hw):
                                own = cost[ob + x]
                                if own >= 0 and known[ks + x] == -1 and region[rs + x] != 0:
                                    p = pcount[ob + x]
                                    rk = x
                                    if use_rank != 0:
                                        rk = rank[rs + x]
                                    if p < best_p or (p == best_p and (own < best_c or (own == best_c and rk < best_rank))):
                                        best_p = p
                                        best_c = own
                                        best_rank = rk
                                        best_cell = x
                        else:
                            # the BFS on the planning map; for the nearest-candidate kinds it
                            # stops once the nearest candidates' level is complete
                            dmin, max_len, tail = _bfs_cand(
                                known, ks, dist, db, queue, qb, sr, sc, h, w, known, ks, region, rs,
                                target, taken, db, use, kind != 2, True, True)
                            if kind == 2:
                                # cu-jgr: Unex/(pi R^2) - lambda * L / max L over all
                                # candidates; only a score above -1 wins
                                top_len = ti.cast(max_len, ti.f64)
                                if max_len == 0:
                                    top_len = 1.0
                                best_s = -math.inf
                                best_rank = big
                                # the queue is in BFS order (path lengths never decrease), and no
                                # cell can score above top_gain - lambda * L / max L with
                                # top_gain = 8 R / (pi R^2) (every ray cell unknown): once that
                                # bound is below the best score, no later candidate can win or
                                # tie (rounding keeps both sides monotonic)
                                top_gain = ti.cast(8 * view_range, ti.f64) / pi_r2
                                for q in range(tail):
                                    x = queue[qb + q]
                                    if top_gain - lam * ti.cast(dist[db + x] + 1, ti.f64) / top_len < best_s:
                                        break
                                    if _is_cand(known, ks, region, rs, target, taken, db, x, use):
                                        u = _unex_get(known, ks, unex, ustamp, db, x, stamp, view_range, h, w)
                                        gain = ti.cast(u, ti.f64) / pi_r2
                                        score = gain - lam * ti.cast(dist[db + x] + 1, ti.f64) / top_len
                                        if score > -1.0:
                                            rk = x
                                            if use_rank != 0:
                                                rk = rank[rs + x]
                                            if score > best_s or (score == best_s and rk < best_rank):
                                                best_s = score
                                                best_rank = rk
                                                best_cell = x
                            else:
                                # the nearest candidates (the queue's last level): count them,
                                # then the tops of the utilities cu-mnm and cu-lvp need
                                n_near = 0
                                first_rank = big
                                for q in range(tail):
                                    x = queue[qb + q]
                                    if dist[db + x] == dmin and _is_cand(known, ks, region, rs, target, taken, db, x, use):
                                        n_near += 1
                                        rk = x
                                        if use_rank != 0:
                                            rk = rank[rs + x]
                                        if rk < first_rank:
                                            first_rank = rk
                                            best_cell = x
                                if kind == 1 or (kind == 3 and n_near > 1):
                                    # cu-mnm: weights of the other group agents; cu-lvp: the
                                    # whole group list (the agent twice)
                                    skip = -1
                                    if kind == 1:
                                        skip = slot
                                    top_mnm = ti.cast(0, ti.i64)
                                    top_jgr = ti.cast(0, ti.i64)
                                    for q in range(tail):
                                        x = queue[qb + q]
                                        if dist[db + x] == dmin and _is_cand(known, ks, region, rs, target, taken, db, x, use):
                                            r = ti.raw_div(x, w)
                                            c = x - r * w
                                            top_mnm = ti.max(top_mnm, _manhattan(pos, mb, memb, skip, r, c, n_agents))
                                            if kind == 3:
                                                u = _trace_unex(known, ks, dist, db, unex, ustamp, stamp, r, c,
                                                                view_range, h, w)
                                                ujgr[db + x] = u
                                                top_jgr = ti.max(top_jgr, u)
                                    t_mnm = ti.cast(top_mnm, ti.f64)
                                    if top_mnm == 0:
                                        t_mnm = 1.0
                                    t_jgr = ti.cast(top_jgr, ti.f64)
                                    if top_jgr == 0:
                                        t_jgr = 1.0
                                    best_s = -math.inf
                                    best_rank = big
                                    for q in range(tail):
                                        x = queue[qb + q]
                                        if dist[db + x] == dmin and _is_cand(known, ks, region, rs, target, taken, db, x, use):
                                            r = ti.raw_div(x, w)
                                            c = x - r * w
                                            m = _manhattan(pos, mb, memb, skip, r, c, n_agents)
                                            score = ti.cast(m, ti.f64)
                                            if kind == 3:
                                                score = ti.cast(m, ti.f64) / t_mnm + lam * (ti.cast(ujgr[db + x], ti.f64) / t_jgr)
                                            rk = x
                                            if use_rank != 0:
                                                rk = rank[rs + x]
                                            if score > best_s or (score == best_s and rk < best_rank):
                                                best_s = score
                                                best_rank = rk
                                                best_cell = x
                        # no candidate: the agent's own cell (it waits)
                        gr = sr
                        gc = sc
                        if best_cell >= 0:
                            gr = ti.raw_div(best_cell, w)
                            gc = best_cell - gr * w
                        goal[(mb + slot) * 2] = gr
                        goal[(mb + slot) * 2 + 1] = gc
                        g = gr * w + gc
                        if always == 0:
                            if keep_central != 0:
                                goal_known[mb + slot] = ti.cast(central[db + g] != -1, ti.i32)
                            else:
                                goal_known[mb + slot] = ti.cast(known[ks + g] != -1, ti.i32)
                        if distinct != 0 and use != 0:
                            taken[db + g] = ti.cast(1, ti.i8)
                served[mb + i] = 1

    @ti.func
    def _bits_run(n, known: ti.template(), central: ti.template(), unk: ti.template(),
                  twos: ti.template(), cunk: ti.template(), n_agents, h, w):
        # the bitsets of run n's maps, as they are now
        hw = h * w
        nw = (hw + 63) >> 6
        nb = n * n_agents * hw
        ub = n * n_agents * nw
        cb = n * nw
        for a in range(n_agents):
            for k in range(nw):
                unk[ub + a * nw + k] = ti.u64(0)
                twos[ub + a * nw + k] = ti.u64(0)
            for x in range(hw):
                v = known[nb + a * hw + x]
                if v == -1:
                    unk[ub + a * nw + (x >> 6)] |= _bit(x)
                elif v == 2:
                    twos[ub + a * nw + (x >> 6)] |= _bit(x)
        for k in range(nw):
            cunk[cb + k] = ti.u64(0)
        for x in range(hw):
            if central[n * hw + x] == -1:
                cunk[cb + (x >> 6)] |= _bit(x)

    @ti.func
    def _tbits_run(n, target: ti.template(), tbits: ti.template(), h, w):
        # the bitset of run n's target area
        hw = h * w
        nw = (hw + 63) >> 6
        for q in range(nw):
            tbits[n * nw + q] = ti.u64(0)
        for x in range(hw):
            if target[n * hw + x] != 0:
                tbits[n * nw + (x >> 6)] |= _bit(x)

    @ti.func
    def _act_run(n, i, nr, nc, known: ti.template(), central: ti.template(), truth: ti.template(),
                 pos: ti.template(), steps_off: ti.template(), moves: ti.template(),
                 comm_bits: ti.template(), reset_stuck, view_range, rng, bits_per_pair,
                 unk: ti.template(), twos: ti.template(), cunk: ti.template(), n_agents, h, w):
        # the rest of agent i's step once its next cell (nr, nc) is chosen (SPEC 4): move, sense,
        # broadcast exchange, push; returns 1 when it moved. The bitsets (_bits_run) are kept
        # equal to the maps.
        hw = h * w
        nw = (hw + 63) >> 6
        nb = n * n_agents * hw
        pb = n * n_agents * 2
        ub = n * n_agents * nw
        db = n * hw
        cb = n * nw
        ka = nb + i * hw
        ua = ub + i * nw
        sr = pos[pb + 2 * i]
        sc = pos[pb + 2 * i + 1]
        moved = 0
        if nr != sr or nc != sc:
            occupied = 0
            for j in range(n_agents):
                if j != i and pos[pb + 2 * j] == nr and pos[pb + 2 * j + 1] == nc:
                    occupied = 1
            if occupied == 0 and truth[db + nr * w + nc] != 1:
                steps_off[ka + sr * w + sc] += 1
                pos[pb + 2 * i] = nr
                pos[pb + 2 * i + 1] = nc
                moves[n * n_agents + i] += 1
                moved = 1
        elif reset_stuck != 0:
            # "cannot move" (no step): the anti-revisit counts start again
            for x in range(hw):
                steps_off[ka + x] = 0
        # -- sense: own cell free, 8 rays of view_range cells, a wall ends a ray
        r0 = pos[pb + 2 * i]
        c0 = pos[pb + 2 * i + 1]
        _set(known, unk, twos, ka, ua, r0 * w + c0, 0)
        for d in ti.static(range(8)):
            dr = ti.static((1, -1, 0, 0, 1, 1, -1, -1)[d])
            dc = ti.static((0, 0, 1, -1, 1, -1, 1, -1)[d])
            for k in range(1, view_range + 1):
                rr = r0 + k * dr
                cc = c0 + k * dc
                if not (0 <= rr < h and 0 <= cc < w):
                    break
                v = ti.cast(truth[db + rr * w + cc], ti.i32)
                _set(known, unk, twos, ka, ua, rr * w + cc, v)
                if v == 1:
                    break
        # -- the broadcast exchange: marks forgotten, own cells marked, then every
        # ordered pair in range, a copying b's values into its unknown cells
        for a in range(n_agents):
            kb = nb + a * hw
            ua2 = ub + a * nw
            for k in range(nw):
                t = twos[ua2 + k]
                twos[ua2 + k] = ti.u64(0)
                while t != 0:
                    low, j = _low_bit(t)
                    t ^= low
                    known[kb + k * 64 + j] = ti.cast(0, ti.i8)
            _set(known, unk, twos, kb, ua2, pos[pb + 2 * a] * w + pos[pb + 2 * a + 1], 2)
        count = 0
        for a in range(n_agents):
            ar = pos[pb + 2 * a]
            ac = pos[pb + 2 * a + 1]
            kx = nb + a * hw
            ux = ub + a * nw
            for b in range(n_agents):
                if a != b:
                    br = pos[pb + 2 * b]
                    bc = pos[pb + 2 * b + 1]
                    if ti.abs(ar - br) + ti.abs(ac - bc) <= rng:
                        ky = nb + b * hw
                        uy = ub + b * nw
                        for k in range(nw):
                            gain = unk[ux + k] & ~unk[uy + k]
                            if gain != 0:
                                unk[ux + k] ^= gain
                                twos[ux + k] |= gain & twos[uy + k]
                                while gain != 0:
                                    low, j = _low_bit(gain)
                                    gain ^= low
                                    known[kx + k * 64 + j] = known[ky + k * 64 + j]
                        _set(known, unk, twos, kx, ux, ar * w + ac, 2)
                        _set(known, unk, twos, kx, ux, br * w + bc, 2)
                        count += 1
        comm_bits[n] += ti.cast(count, ti.i64) * bits_per_pair
        # -- push: the central map takes the agent's known values where it has none
        # (agent marks as free)
        for k in range(nw):
            take = cunk[cb + k] & ~unk[ua + k]
            if take != 0:
                cunk[cb + k] ^= take
                while take != 0:
                    low, j = _low_bit(take)
                    take ^= low
                    v = known[ka + k * 64 + j]
                    if v == 2:
                        v = ti.cast(0, ti.i8)
                    central[db + k * 64 + j] = v
        return moved

    @ti.func
    def _steps_run(n, known: ti.template(), central: ti.template(), truth: ti.template(),
        pos: ti.template(), goal: ti.template(), steps_off: ti.template(), moves: ti.template(),
        comm_bits: ti.template(), moved: ti.template(), active: ti.template(), limit, reset_stuck,
        order: ti.template(), rank: ti.template(), use_rank, view_range, rng, bits_per_pair,
        dist: ti.template(), queue: ti.template(), unk: ti.template(), twos: ti.template(),
        cunk: ti.template(), n_agents, h, w, rebuild: ti.template()):
        # the A agent steps of a goal-mode round: plan towards the goal, then _act_run; the
        # bitsets are built first with rebuild, else they must be up to date
        hw = h * w
        moved[n] = ti.cast(0, ti.i8)
        if active[n] != 0:
            nb = n * n_agents * hw
            pb = n * n_agents * 2
            db = n * hw
            qb = n * (hw + 1)
            if ti.static(rebuild):
                _bits_run(n, known, central, unk, twos, cunk, n_agents, h, w)
            any_moved = 0
            for i in range(n_agents):
                nr, nc = _plan(known, nb + i * hw, steps_off, limit, dist, db, queue, qb,
                               pos[pb + 2 * i], pos[pb + 2 * i + 1], goal[pb + 2 * i],
                               goal[pb + 2 * i + 1], order, rank, db, use_rank, h, w)
                any_moved |= _act_run(n, i, nr, nc, known, central, truth, pos, steps_off, moves,
                                      comm_bits, reset_stuck, view_range, rng, bits_per_pair, unk,
                                      twos, cunk, n_agents, h, w)
            moved[n] = ti.cast(any_moved, ti.i8)

    @ti.func
    def _reassign_run(n, known: ti.template(), central: ti.template(), region: ti.template(),
        owner: ti.template(), target: ti.template(), pos: ti.template(), active: ti.template(),
        union, changed: ti.template(), counts: ti.template(), labels: ti.template(),
        dist: ti.template(), queue: ti.template(), n_agents, h, w):
        hw = h * w
        nb = n * n_agents * hw
        db = n * hw
        qb = n * (hw + 1)
        for a in range(n_agents):
            changed[n * n_agents + a] = ti.cast(0, ti.i8)
        if active[n] != 0:
            have_labels = 0
            for i in range(n_agents):
                ka = nb + i * hw
                empty = 1
                for x in range(hw):
                    if known[ka + x] == -1 and region[ka + x] != 0 and target[db + x] != 0:
                        empty = 0
                        break
                if empty != 0:
                    if have_labels == 0:
                        for x in range(hw):
                            lab = ti.cast(owner[db + x], ti.i32)
                            for a in range(n_agents):
                                if region[nb + (n_agents - 1 - a) * hw + x] != 0:
                                    lab = n_agents - 1 - a  # the lowest index wins
                            labels[db + x] = lab
                        have_labels = 1
                    # BFS on the planning map up to the first level holding a cell unknown
                    # centrally and in the target area (the candidates: -1 on the central map,
                    # "region" and target the target area, nothing taken)
                    src = pos[(n * n_agents + i) * 2] * w + pos[(n * n_agents + i) * 2 + 1]
                    dmin, max_len, tail = _bfs_cand(known, ka, dist, db, queue, qb, ti.raw_div(src, w),
                                                    src - ti.raw_div(src, w) * w, h, w, central, db,
                                                    target, db, target, target, db, 0, 1, True, True)
                    best = hw
                    for q in range(tail):
                        x = queue[qb + q]
                        if dist[db + x] == dmin and central[db + x] == -1 and target[db + x] != 0:
                            best = ti.min(best, x)
                    if best < hw:
                        lab = labels[db + best]
                        for x in range(hw):
                            v = ti.cast(labels[db + x] == lab, ti.i8)
                            if union != 0:
                                v = v | region[ka + x]
                            if v != region[ka + x]:
                                region[ka + x] = v
                                changed[n * n_agents + i] = ti.cast(1, ti.i8)
                    elif union == 0:
                        for x in range(hw):
                            if region[ka + x] != 0:
                                region[ka + x] = ti.cast(0, ti.i8)
                                changed[n * n_agents + i] = ti.cast(1, ti.i8)
        # the central map's known cells of the target area (coverage, completion)
        count = ti.cast(0, ti.i64)
        for x in range(hw):
            if central[db + x] != -1 and target[db + x] != 0:
                count += 1
        counts[n] = count

    # ---------------------------------------------------------------- region merge, ranks
    @ti.func
    def _inrange_run(n, pos: ti.template(), inr: ti.template(), rng, n_agents):
        # broadcast's in_range: Manhattan distance at most rng (the diagonal true)
        pb = n * n_agents * 2
        for a in range(n_agents):
            for b in range(n_agents):
                d = ti.abs(pos[pb + 2 * a] - pos[pb + 2 * b]) + ti.abs(pos[pb + 2 * a + 1] - pos[pb + 2 * b + 1])
                inr[(n * n_agents + a) * n_agents + b] = ti.cast(d <= rng, ti.i8)

    @ti.func
    def _merge_run(n, region: ti.template(), inr: ti.template(), active: ti.template(),
                   dirty: ti.template(), grp: ti.template(), rbits: ti.template(), n_agents, h, w):
        # voronoi's merge (mazex.core.regions.merge_groups): per agent i, its group starts with
        # i and adds, in index order, every agent in range of i and of every member so far; all
        # members then hold the union of the group's regions (on bitsets of the regions, built
        # when a first group has two members); dirty marks changed regions
        hw = h * w
        nw = (hw + 63) >> 6
        mb = n * n_agents
        rb = mb * nw
        have_bits = 0
        if active[n] != 0 and n_agents > 1:
            for i in range(n_agents):
                for k in range(n_agents):
                    grp[mb + k] = 0
                grp[mb + i] = 1
                size = 1
                for k in range(n_agents):
                    if k != i and inr[(mb + i) * n_agents + k] != 0:
                        ok = 1
                        for j in range(n_agents):
                            if grp[mb + j] != 0 and inr[(mb + j) * n_agents + k] == 0:
                                ok = 0
                        if ok != 0:
                            grp[mb + k] = 1
                            size += 1
                if size > 1:
                    if have_bits == 0:
                        for k in range(n_agents):
                            for q in range(nw):
                                rbits[rb + k * nw + q] = ti.u64(0)
                            for x in range(hw):
                                if region[(mb + k) * hw + x] != 0:
                                    rbits[rb + k * nw + (x >> 6)] |= _bit(x)
                        have_bits = 1
                    for q in range(nw):
                        u = ti.u64(0)
                        for k in range(n_agents):
                            if grp[mb + k] != 0:
                                u |= rbits[rb + k * nw + q]
                        for k in range(n_agents):
                            if grp[mb + k] != 0:
                                gain = u & ~rbits[rb + k * nw + q]
                                if gain != 0:
                                    rbits[rb + k * nw + q] = u
                                    dirty[mb + k] = ti.cast(1, ti.i8)
                                    while gain != 0:
                                        low, j = _low_bit(gain)
                                        gain ^= low
                                        region[(mb + k) * hw + q * 64 + j] = ti.cast(1, ti.i8)

    @ti.func
    def _hash_cell(r, c):
        # hash((r, c)) of CPython 3.11 (64-bit): xxHash lanes over the items' hashes (an int's
        # hash is itself), then the length term
        acc = ti.cast(ti.i64(_H_P5), ti.u64)
        for lane_i in ti.static(range(2)):
            lane = ti.cast(r, ti.u64)
            if ti.static(lane_i == 1):
                lane = ti.cast(c, ti.u64)
            acc = acc + lane * ti.cast(ti.i64(_H_P2), ti.u64)
            acc = (acc << ti.u64(31)) | (acc >> ti.u64(33))
            acc = acc * ti.cast(ti.i64(_H_P1), ti.u64)
        acc = acc + ti.cast(ti.i64(_H_LEN2), ti.u64)
        if acc == ~ti.u64(0):
            acc = ti.u64(1546275796)
        return acc

    @ti.func
    def _set_insert(tab: ti.template(), tb, mask, x, hsh):
        # CPython's probe for a free slot: slot i, then (room allowing) the 9 slots after it,
        # then i = 5 i + 1 + perturb with perturb >>= 5 (set_add_entry / set_insert_clean)
        perturb = hsh
        i = hsh & ti.cast(mask, ti.u64)
        placed = 0
        while placed == 0:
            ii = ti.cast(i, ti.i32)
            probes = 0
            if ii + 9 <= mask:
                probes = 9
            for j in range(probes + 1):
                if placed == 0 and tab[tb + ii + j] < 0:
                    tab[tb + ii + j] = x
                    placed = 1
            if placed == 0:
                perturb = perturb >> ti.u64(5)
                i = (i * ti.u64(5) + ti.u64(1) + perturb) & ti.cast(mask, ti.u64)

    @ti.func
    def _ranks_run(n, a, region: ti.template(), rank: ti.template(), tabs: ti.template(), ts,
                   n_agents, h, w):
        # rank[cell] = position of (row, col) in list(set(row-major cells of the region)); cells
        # outside the region rank h * w. Two tables of ts slots per run (the old and the new
        # one of a resize).
        hw = h * w
        rb = (n * n_agents + a) * hw
        cur = n * 2 * ts
        other = cur + ts
        mask = 7
        for j in range(8):
            tabs[cur + j] = -1
        fill = 0
        for x in range(hw):
            if region[rb + x] != 0:
                r = ti.raw_div(x, w)
                _set_insert(tabs, cur, mask, x, _hash_cell(r, x - r * w))
                fill += 1
                if fill * 5 >= mask * 3:
                    size = 8
                    while size <= fill * 4:
                        size <<= 1
                    for j in range(size):
                        tabs[other + j] = -1
                    for j in range(mask + 1):
                        e = tabs[cur + j]
                        if e >= 0:
                            re = ti.raw_div(e, w)
                            _set_insert(tabs, other, size - 1, e, _hash_cell(re, e - re * w))
                    t = cur
                    cur = other
                    other = t
                    mask = size - 1
        for x in range(hw):
            rank[rb + x] = hw
        idx = 0
        for j in range(mask + 1):
            e = tabs[cur + j]
            if e >= 0:
                rank[rb + e] = idx
                idx += 1

    @ti.func
    def _hedac_fallback(n, i, known: ti.template(), ka, steps_off: ti.template(), thr,
                        region: ti.template(), pos: ti.template(), hgoal: ti.template(),
                        rank: ti.template(), use_rank, dist: ti.template(), db,
                        queue: ti.template(), qb, n_agents, h, w):
        # hedac's fallback (its _fallback) on the agent's own map (blocked cells as walls): keep
        # the goal while it is unknown there, else the nearest unknown cell of the region
        # (ties: rank or row-major; none: the agent's cell); returns the first step of the path
        # traced back from the goal (order down, up, right, left), (-1, -1) when there is none
        hw = h * w
        gs = (n * n_agents + i) * 2
        pb = n * n_agents * 2
        sr = pos[pb + 2 * i]
        sc = pos[pb + 2 * i + 1]
        gr = hgoal[gs]
        gc = hgoal[gs + 1]
        keep = 0
        if gr >= 0:
            x = gr * w + gc
            if known[ka + x] == -1 and steps_off[ka + x] <= thr:
                keep = 1
        # BFS on the own map (unknown and free cells pass), stopped once the kept goal is
        # found, or before the nearest candidates' level is expanded: the distances of every
        # cell up to that level are then final, which is all the trace-back reads
        for x in range(hw):
            dist[db + x] = -1
        s0 = sr * w + sc
        dist[db + s0] = 0
        queue[qb] = s0
        dmin = big
        if keep == 0 and known[ka + s0] == -1 and steps_off[ka + s0] <= thr and region[ka + s0] != 0:
            dmin = 0
        head = 0
        tail = 1
        while head < tail:
            cell = queue[qb + head]
            if keep != 0:
                if dist[db + gr * w + gc] >= 0:
                    break
            elif dist[db + cell] >= dmin:
                break
            head += 1
            r = ti.raw_div(cell, w)
            c = cell - r * w
            d1 = dist[db + cell] + 1
            for k in ti.static(range(4)):
                rr = r + ti.static((1, -1, 0, 0)[k])
                cc = c + ti.static((0, 0, 1, -1)[k])
                if 0 <= rr < h and 0 <= cc < w:
                    j = rr * w + cc
                    v = known[ka + j]
                    if dist[db + j] < 0 and v != 1 and v != 2 and steps_off[ka + j] <= thr:
                        dist[db + j] = d1
                        queue[qb + tail] = j
                        tail += 1
                        if keep == 0 and v == -1 and region[ka + j] != 0:
                            dmin = ti.min(dmin, d1)
        if keep == 0:
            gr = sr
            gc = sc
            if dmin < big:
                best_rank = big
                for x in range(hw):
                    if dist[db + x] == dmin and known[ka + x] == -1 and steps_off[ka + x] <= thr \
                            and region[ka + x] != 0:
                        rk = x  # row-major: the first
                        if use_rank != 0:
                            rk = rank[ka + x]
                        if rk < best_rank:
                            best_rank = rk
                            gr = ti.raw_div(x, w)
                            gc = x - gr * w
            hgoal[gs] = gr
            hgoal[gs + 1] = gc
        fr = -1
        fc = -1
        if dist[db + gr * w + gc] > 0:
            r = gr
            c = gc
            while dist[db + r * w + c] > 1:
                r, c = _nearer(dist, db, r, c, h, w)
            fr = r
            fc = c
        return fr, fc

    @ti.func
    def _hedac_next(n, i, known: ti.template(), steps_off: ti.template(), thr,
                    region: ti.template(), pos: ti.template(), hgoal: ti.template(),
                    rank: ti.template(), use_rank, dist: ti.template(), queue: ti.template(),
                    htg: ti.template(), hval: ti.template(), hmb, hsb, alpha, big_t, anti,
                    n_agents, h, w):
        # hedac's next cell for agent i (its next_cells): the movable neighbour (down, up,
        # right, left; known value <= 0 on the own map, an agent cell too without
        # anti-collision) with the largest heat, the first on ties; where no unknown cell can
        # be reached, the first step towards the fallback goal, else the first movable
        # neighbour; none: stay
        hw = h * w
        ka = (n * n_agents + i) * hw
        pb = n * n_agents * 2
        sr = pos[pb + 2 * i]
        sc = pos[pb + 2 * i + 1]
        tb = n * 8
        want = ti.Vector([0, 0, 0, 0])
        for k in ti.static(range(4)):
            rr = sr + ti.static((1, -1, 0, 0)[k])
            cc = sc + ti.static((0, 0, 1, -1)[k])
            ok = 0
            if 0 <= rr < h and 0 <= cc < w:
                j = rr * w + cc
                v = ti.cast(known[ka + j], ti.i32)
                if steps_off[ka + j] > thr:
                    v = 1
                if v <= 0 or (anti == 0 and v == 2):
                    ok = 1
            want[k] = ok
            htg[tb + 2 * k] = ti.select(ok, rr, -1)
            htg[tb + 2 * k + 1] = ti.select(ok, cc, -1)
        found = heat_one(hmb, hsb, known, ka, steps_off, ka, thr, region, ka, sr, sc, htg, tb, 4,
                         hval, n * 4, alpha, big_t, h, w, True)
        nr = sr
        nc = sc
        fr = -1
        fc = -1
        if found == 0:
            fr, fc = _hedac_fallback(n, i, known, ka, steps_off, thr, region, pos, hgoal, rank,
                                     use_rank, dist, n * hw, queue, n * (hw + 1), n_agents, h, w)
        if fr >= 0:
            nr = fr
            nc = fc
        else:
            best = -1.0  # every heat value is >= +0 (and 0 in the fallback)
            for k in ti.static(range(4)):
                if want[k] != 0 and hval[n * 4 + k] > best:
                    best = hval[n * 4 + k]
                    nr = sr + ti.static((1, -1, 0, 0)[k])
                    nc = sc + ti.static((0, 0, 1, -1)[k])
        return nr, nc

    @ti.func
    def _ranks_update(n, region: ti.template(), rank: ti.template(), dirty: ti.template(),
                      changed: ti.template(), tabs: ti.template(), ts, n_agents, h, w):
        # the ranks of every region the merge (dirty) or the reassignment (changed) touched;
        # a region equal to one whose ranks are up to date (an earlier agent's, or an unchanged
        # one: a group's members hold the same union) takes a copy of them
        hw = h * w
        mb = n * n_agents
        for a in range(n_agents):
            if dirty[mb + a] != 0 or changed[mb + a] != 0:
                src = -1
                for b in range(n_agents):
                    if src < 0 and b != a and (b < a or (dirty[mb + b] == 0 and changed[mb + b] == 0)):
                        same = 1
                        for x in range(hw):
                            if region[(mb + a) * hw + x] != region[(mb + b) * hw + x]:
                                same = 0
                                break
                        if same != 0:
                            src = b
                if src >= 0:
                    for x in range(hw):
                        rank[(mb + a) * hw + x] = rank[(mb + src) * hw + x]
                else:
                    _ranks_run(n, a, region, rank, tabs, ts, n_agents, h, w)

    @ti.func
    def _regions_round(n, known: ti.template(), central: ti.template(), region: ti.template(),
                       owner: ti.template(), target: ti.template(), pos: ti.template(),
                       active: ti.template(), rank: ti.template(), use_rank, merge_on, union, rng,
                       inr: ti.template(), dirty: ti.template(), grp: ti.template(),
                       rbits: ti.template(), changed: ti.template(), counts: ti.template(),
                       labels: ti.template(), tabs: ti.template(), ts, dist: ti.template(),
                       queue: ti.template(), n_agents, h, w):
        # the end of a round before any goal update (Engine.end_of_round): who is in range,
        # voronoi's merge, reassignment (and the central known count), the changed regions' ranks
        _inrange_run(n, pos, inr, rng, n_agents)
        for a in range(n_agents):
            dirty[n * n_agents + a] = ti.cast(0, ti.i8)
        if merge_on != 0:
            _merge_run(n, region, inr, active, dirty, grp, rbits, n_agents, h, w)
        _reassign_run(n, known, central, region, owner, target, pos, active, union, changed,
                      counts, labels, dist, queue, n_agents, h, w)
        if use_rank != 0:
            _ranks_update(n, region, rank, dirty, changed, tabs, ts, n_agents, h, w)

    @ti.func
    def _close_round(n, rounds: ti.template(), idle: ti.template(), moved: ti.template(),
                     curve: ti.template(), cap, counts: ti.template(),
                     target_cells: ti.template(), completed: ti.template(),
                     active: ti.template(), idle_limit, stop_when_idle, round_cap):
        # the round's count, the coverage curve, and whether the run ends: complete, idle (at
        # idle_limit rounds without movement, or with stop_when_idle after one when the limit
        # is -1) or at the round cap
        rounds[n] += 1
        if moved[n] == 0:
            idle[n] += 1
        curve[n * cap + rounds[n] - 1] = ti.cast(counts[n], ti.i32)
        stop = 0
        if counts[n] == target_cells[n]:
            completed[n] = ti.cast(1, ti.i8)
            stop = 1
        if idle_limit >= 0:
            if idle[n] >= idle_limit:
                stop = 1
        elif stop_when_idle != 0 and moved[n] == 0:
            stop = 1
        if rounds[n] >= round_cap:
            stop = 1
        if stop != 0:
            active[n] = ti.cast(0, ti.i8)

    # ---------------------------------------------------------------- kernels
    @ti.kernel
    def goal_update_k(known: i8, central: i8, region: i8, target: i8, pos: i32, goal: i32,
                      inr: i8, active: i8, rank: i32, use_rank: ti.i32, kind: ti.i32,
                      lam: ti.f64, pi_r2: ti.f64, view_range: ti.i32, distinct: ti.i32,
                      always: ti.i32, start_quirk: ti.i32, keep_central: ti.i32,
                      dist: i32, queue: i32, taken: i8, unex: i32, ustamp: i32, passno: i32,
                      cost: i32, pcount: i32, cmap: u64, cmap_ok: i32, cvalid: i32, pmemb: i32,
                      sortbuf: i32, ujgr: i64, memb: i32, served: i32, goal_known: i32,
                      unk: u64, twos: u64, cunk: u64, tbits: u64,
                      n_agents: ti.i32, h: ti.i32, w: ti.i32):
        n_runs = active.shape[0]
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            if active[n] != 0:
                _bits_run(n, known, central, unk, twos, cunk, n_agents, h, w)
                _tbits_run(n, target, tbits, h, w)
            _goal_run(n, known, central, region, target, pos, goal, inr, active, rank, use_rank,
                kind, lam, pi_r2, view_range, distinct, always, start_quirk, keep_central, dist,
                queue, taken, unex, ustamp, passno, cost, pcount, cmap, cmap_ok, cvalid, pmemb,
                sortbuf, ujgr, memb, served, goal_known, unk, twos, tbits, n_agents, h, w)

    @ti.kernel
    def steps_k(known: i8, central: i8, truth: i8, pos: i32, goal: i32, steps_off: i32,
                moves: i64, comm_bits: i64, moved: i8, active: i8, limit: ti.i32, reset_stuck: ti.i32,
                order: i32, rank: i32, use_rank: ti.i32, view_range: ti.i32, rng: ti.i32,
                bits_per_pair: ti.i64, dist: i32, queue: i32, unk: u64, twos: u64, cunk: u64,
                n_agents: ti.i32, h: ti.i32, w: ti.i32):
        n_runs = active.shape[0]
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            _steps_run(n, known, central, truth, pos, goal, steps_off, moves, comm_bits, moved,
                active, limit, reset_stuck, order, rank, use_rank, view_range, rng, bits_per_pair,
                dist, queue, unk, twos, cunk, n_agents, h, w, True)

    @ti.kernel
    def reassign_k(known: i8, central: i8, region: i8, owner: i16, target: i8, pos: i32,
                   active: i8, union: ti.i32, changed: i8, counts: i64, labels: i32, dist: i32,
                   queue: i32, n_agents: ti.i32, h: ti.i32, w: ti.i32):
        n_runs = counts.shape[0]
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            _reassign_run(n, known, central, region, owner, target, pos, active, union, changed,
                counts, labels, dist, queue, n_agents, h, w)

    @ti.kernel
    def ranks_k(region: i8, rank: i32, todo: i8, tabs: i32, ts: ti.i32, n_agents: ti.i32,
                h: ti.i32, w: ti.i32):
        n_runs = todo.shape[0] // n_agents
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            for a in range(n_agents):
                if todo[n * n_agents + a] != 0:
                    _ranks_run(n, a, region, rank, tabs, ts, n_agents, h, w)

    @ti.kernel
    def run_k(known: i8, central: i8, truth: i8, region: i8, owner: i16, target: i8, pos: i32,
              goal: i32, steps_off: i32, moves: i64, comm_bits: i64, rounds: i32, idle: i32,
              active: i8, completed: i8, curve: i32, target_cells: i64, rank: i32, order: i32,
              prank: i32, ip: i32, fp: f64, moved: i8, inr: i8, grp: i32, rbits: u64, dirty: i8,
              changed: i8, counts: i64, labels: i32, tabs: i32, dist: i32, queue: i32,
              unk: u64, twos: u64, cunk: u64, taken: i8, unex: i32, ustamp: i32, passno: i32,
              cost: i32, pcount: i32, cmap: u64, cmap_ok: i32, cvalid: i32, pmemb: i32, sortbuf: i32,
              ujgr: i64, memb: i32, served: i32, goal_known: i32, tbits: u64):
        # the scalars come in ip (int32) and fp (float64): Taichi takes at most 64 arguments
        use_rank = ip[0]
        kind = ip[1]
        view_range = ip[2]
        distinct = ip[3]
        always = ip[4]
        keep_central = ip[5]
        limit = ip[6]
        reset_stuck = ip[7]
        use_prank = ip[8]
        rng = ip[9]
        bits_per_pair = ti.cast(ip[10], ti.i64)
        merge_on = ip[11]
        union = ip[12]
        stop_when_idle = ip[13]
        round_cap = ip[14]
        cap = ip[15]
        ts = ip[16]
        n_agents = ip[17]
        h = ip[18]
        w = ip[19]
        lam = fp[0]
        pi_r2 = fp[1]
        # every round of every run: steps, then the end of the round (Engine.end_of_round)
        n_runs = active.shape[0]
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            if active[n] != 0:
                # the bitsets of the maps, kept up to date by every later write
                _bits_run(n, known, central, unk, twos, cunk, n_agents, h, w)
                _tbits_run(n, target, tbits, h, w)
            while active[n] != 0:
                _steps_run(n, known, central, truth, pos, goal, steps_off, moves, comm_bits, moved,
                           active, limit, reset_stuck, order, prank, use_prank, view_range, rng,
                           bits_per_pair, dist, queue, unk, twos, cunk, n_agents, h, w, False)
                _regions_round(n, known, central, region, owner, target, pos, active, rank, use_rank,
                               merge_on, union, rng, inr, dirty, grp, rbits, changed, counts,
                               labels, tabs, ts, dist, queue, n_agents, h, w)
                _goal_run(n, known, central, region, target, pos, goal, inr, active, rank, use_rank,
                          kind, lam, pi_r2, view_range, distinct, always, 0, keep_central, dist,
                          queue, taken, unex, ustamp, passno, cost, pcount, cmap, cmap_ok, cvalid,
                          pmemb, sortbuf, ujgr, memb, served, goal_known, unk, twos, tbits, n_agents,
                          h, w)
                _close_round(n, rounds, idle, moved, curve, cap, counts, target_cells, completed,
                             active, -1, stop_when_idle, round_cap)

    @ti.kernel
    def hedac_run_k(known: i8, central: i8, truth: i8, region: i8, owner: i16, target: i8,
                    pos: i32, steps_off: i32, moves: i64, comm_bits: i64, rounds: i32, idle: i32,
                    active: i8, completed: i8, curve: i32, target_cells: i64, rank: i32, ip: i32,
                    fp: f64, moved: i8, inr: i8, grp: i32, rbits: u64, dirty: i8, changed: i8,
                    counts: i64, labels: i32, tabs: i32, dist: i32, queue: i32, unk: u64,
                    twos: u64, cunk: u64, hgoal: i32, htg: i32, hval: f64):
        # hedac's whole runs (HedacLoop): its agent steps, then the end of the round
        use_rank = ip[0]
        view_range = ip[1]
        limit = ip[2]
        reset_stuck = ip[3]
        rng = ip[4]
        bits_per_pair = ti.cast(ip[5], ti.i64)
        merge_on = ip[6]
        union = ip[7]
        stop_when_idle = ip[8]
        round_cap = ip[9]
        cap = ip[10]
        ts = ip[11]
        n_agents = ip[12]
        h = ip[13]
        w = ip[14]
        idle_limit = ip[15]
        big_t = ip[16]
        anti = ip[17]
        alpha = fp[0]
        thr = big
        if limit >= 0:
            thr = limit
        n_runs = active.shape[0]
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            if active[n] != 0:
                # a part of the heat scratch for this run
                slot = 0
                if ti.static(not serial):
                    slot = -1
                    while slot < 0:
                        for k in range(n_slots):
                            if slot < 0:
                                if ti.atomic_or(slot_busy[k], 1) == 0:
                                    slot = k
                hmb = slot * HEAT_SLOT
                # the bitsets of the maps, kept up to date by every later write
                _bits_run(n, known, central, unk, twos, cunk, n_agents, h, w)
                while active[n] != 0:
                    moved[n] = ti.cast(0, ti.i8)
                    any_moved = 0
                    for i in range(n_agents):
                        nr, nc = _hedac_next(n, i, known, steps_off, thr, region, pos, hgoal, rank,
                                             use_rank, dist, queue, htg, hval, hmb, hmb, alpha,
                                             big_t, anti, n_agents, h, w)
                        any_moved |= _act_run(n, i, nr, nc, known, central, truth, pos, steps_off,
                                              moves, comm_bits, reset_stuck, view_range, rng,
                                              bits_per_pair, unk, twos, cunk, n_agents, h, w)
                    moved[n] = ti.cast(any_moved, ti.i8)
                    _regions_round(n, known, central, region, owner, target, pos, active, rank,
                                   use_rank, merge_on, union, rng, inr, dirty, grp, rbits, changed,
                                   counts, labels, tabs, ts, dist, queue, n_agents, h, w)
                    _close_round(n, rounds, idle, moved, curve, cap, counts, target_cells,
                                 completed, active, idle_limit, stop_when_idle, round_cap)
                if ti.static(not serial):
                    ti.atomic_and(slot_busy[slot], 0)

    A8 = (np.dtype(np.int8), 1)
    A16 = (np.dtype(np.int16), 1)
    A32 = (np.dtype(np.int32), 1)
    A64 = (np.dtype(np.int64), 1)
    AU = (np.dtype(np.uint64), 1)
    _K["goal_update"] = _Launcher(goal_update_k, (
        A8, A8, A8, A8, A32, A32, A8, A8, A32, int, int, float, float, int, int, int, int, int,
        A32, A32, A8, A32, A32, A32, A32, A32, AU, A32, A32, A32, A32, A64, A32, A32, A32,
        AU, AU, AU, AU, int, int, int))
    _K["steps"] = _Launcher(steps_k, (
        A8, A8, A8, A32, A32, A32, A64, A64, A8, A8, int, int, A32, A32, int, int, int, int,
        A32, A32, AU, AU, AU, int, int, int))
    _K["reassign"] = _Launcher(reassign_k, (A8, A8, A8, A16, A8, A32, A8, int, A8, A64, A32, A32,
                                            A32, int, int, int))
    _K["ranks"] = _Launcher(ranks_k, (A8, A32, A8, A32, int, int, int, int))
    AF = (np.dtype(np.float64), 1)
    _K["run"] = _Launcher(run_k, (
        A8, A8, A8, A8, A16, A8, A32, A32, A32, A64, A64, A32, A32, A8, A8, A32, A64, A32, A32,
        A32, A32, AF, A8, A8, A32, AU, A8, A8, A64, A32, A32, A32, A32, AU, AU, AU, A8, A32, A32, A32,
        A32, A32, AU, A32, A32, A32, A32, A64, A32, A32, A32, AU))
    _K["hedac_run"] = _Launcher(hedac_run_k, (
        A8, A8, A8, A8, A16, A8, A32, A32, A64, A64, A32, A32, A8, A8, A32, A64, A32, A32, AF, A8,
        A8, A32, AU, A8, A8, A64, A32, A32, A32, A32, AU, AU, AU, A32, A32, AF))
    return _K


def _flat(x, dtype) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=dtype).reshape(-1)


def _inplace(**arrays) -> None:
    for name, (arr, dtype) in arrays.items():
        if arr.dtype != dtype or not arr.flags.c_contiguous:
            raise TypeError(f"{name} must be a C-contiguous {np.dtype(dtype).name} array (updated in place)")


class GoalUpdate:
    """Reusable scratch space and one call per round: :meth:`__call__` runs the goal update of every
    active run of the batch in place on ``known`` (group merges) and ``goal``.

    :param kind: a key of :data:`KINDS`.
    :param batch: ``B``; ``agents``: ``A``; ``shape``: ``(H, W)``.
    :param lam: the selector's lambda (cu-jgr, cu-lvp).
    :param view_range: the sensor range ``R`` (the ``Unex`` rays).
    """

    def __init__(self, kind: str, batch: int, agents: int, shape: tuple[int, int], lam: float = 0.0,
                 view_range: int = 2):
        if kind not in KINDS:
            raise ValueError(f"no fused goal update for {kind!r} (valid: {', '.join(KINDS)})")
        self.kind = KINDS[kind]
        self.lam = float(lam)
        self.view_range = int(view_range)
        self.pi_r2 = math.pi * view_range * view_range  # as the numpy selectors compute it
        b, a = batch, agents
        h, w = shape
        hw = h * w
        self.shape = (b, a, h, w)
        self.dist = np.empty(b * hw, dtype=np.int32)
        self.queue = np.empty(b * (hw + 1), dtype=np.int32)
        self.taken = np.zeros(b * hw, dtype=np.int8)
        self.unex = np.empty(b * hw, dtype=np.int32)
        # Unex cache stamps: an entry is valid in the pass whose number it holds (kept across calls)
        self.ustamp = np.full(b * hw, -1, dtype=np.int32)
        self.passno = np.zeros(b, dtype=np.int32)
        self.cost = np.empty(b * a * hw if kind == "cu-bso" else 1, dtype=np.int32)
        self.pcount = np.empty(b * a * hw if kind == "cu-bso" else 1, dtype=np.int32)
        self.sortbuf = np.empty(b * a, dtype=np.int32)
        # cu-bso's reuse of distances between passes: the map they were computed on, per agent
        # whether its distances are valid, and the member set of P
        self.cmap = np.empty(b * 4 * ((hw + 63) // 64) if kind == "cu-bso" else 1, dtype=np.uint64)
        self.cmap_ok = np.zeros(b, dtype=np.int32)
        self.cvalid = np.zeros(b * a, dtype=np.int32)
        self.pmemb = np.zeros(b * a, dtype=np.int32)
        self.ujgr = np.empty(b * hw, dtype=np.int64)
        self.memb = np.empty(b * a, dtype=np.int32)
        self.served = np.empty(b * a, dtype=np.int32)
        self.goal_known = np.empty(b * a, dtype=np.int32)
        nw = (hw + 63) // 64
        # the maps' bitsets (unknown cells, agent marks), the central map's unknown cells and
        # the target area's, built at each call (RunLoop keeps its own up to date)
        self.unk = np.empty(b * a * nw, dtype=np.uint64)
        self.twos = np.empty(b * a * nw, dtype=np.uint64)
        self.cunk = np.empty(b * nw, dtype=np.uint64)
        self.tbits = np.empty(b * nw, dtype=np.uint64)
        self._none = np.zeros(1, dtype=np.int32)

    def __call__(self, known, central, region, target, pos, goal, in_range, active, rank=None, *,
                 distinct: bool, always: bool, start_quirk: bool, keep_central: bool) -> None:
        """Run the update. ``known`` ``(B, A, H, W)`` int8 and ``goal`` ``(B, A, 2)`` int32 must be
        C-contiguous (updated in place); ``region`` ``(B, A, H, W)`` bool, ``target`` and
        ``central`` ``(B, H, W)``, ``in_range`` ``(B, A, A)``, ``active`` ``(B,)``; ``rank``
        ``(B, A, H, W)`` int32 tie ranks (lowest wins), or ``None`` for row-major ties."""
        k = _build()
        b, a, h, w = self.shape
        _inplace(known=(known, np.int8), goal=(goal, np.int32))
        rk = self._none if rank is None else _flat(rank, np.int32)
        k["goal_update"](
            known.reshape(-1), _flat(central, np.int8), _flat(region, np.int8), _flat(target, np.int8),
            _flat(pos, np.int32), goal.reshape(-1), _flat(in_range, np.int8), _flat(active, np.int8),
            rk, int(rank is not None), self.kind, self.lam, self.pi_r2, self.view_range,
            int(distinct), int(always), int(start_quirk), int(keep_central),
            self.dist, self.queue, self.taken, self.unex, self.ustamp, self.passno, self.cost,
            self.pcount, self.cmap, self.cmap_ok, self.cvalid, self.pmemb, self.sortbuf,
            self.ujgr, self.memb, self.served, self.goal_known, self.unk, self.twos, self.cunk,
            self.tbits, a, h, w)


class AgentSteps:
    """Scratch space and one call per round: :meth:`__call__` runs agent steps ``0 .. A-1`` of every
    active run in place on the state arrays and returns ``(B,)`` bool, whether any agent moved.

    :param batch: ``B``; ``agents``: ``A``; ``shape``: ``(H, W)``.
    :param view_range: the sensor range ``R``.
    :param comm_range: the broadcast range; ``bits_per_pair``: its cost per exchanging pair.
    """

    def __init__(self, batch: int, agents: int, shape: tuple[int, int], view_range: int,
                 comm_range: int, bits_per_pair: int):
        h, w = shape
        hw = h * w
        nw = (hw + 63) // 64
        self.shape = (batch, agents, h, w)
        self.view_range = int(view_range)
        self.comm_range = int(comm_range)
        self.bits_per_pair = int(bits_per_pair)
        self.dist = np.empty(batch * hw, dtype=np.int32)
        self.queue = np.empty(batch * (hw + 1), dtype=np.int32)
        self.unk = np.empty(batch * agents * nw, dtype=np.uint64)
        self.twos = np.empty(batch * agents * nw, dtype=np.uint64)
        self.cunk = np.empty(batch * nw, dtype=np.uint64)
        self.moved = np.empty(batch, dtype=np.int8)
        self._none = np.zeros(1, dtype=np.int32)

    def __call__(self, known, central, truth, pos, goal, steps_off, moves, comm_bits, active, *,
                 limit: int | None, reset_stuck: bool, order: np.ndarray, rank=None) -> np.ndarray:
        """``known`` ``(B, A, H, W)`` int8, ``central`` ``(B, H, W)`` int8, ``pos`` ``(B, A, 2)``
        int32, ``steps_off`` ``(B, A, H, W)`` int32, ``moves`` ``(B, A)`` int64 and ``comm_bits``
        ``(B,)`` int64 are updated in place (C-contiguous); ``order`` is the flat trace order of
        :func:`mazex.kernels.ops._order`, ``rank`` ``(B, H, W)`` per-run path priorities or
        ``None``."""
        k = _build()
        b, a, h, w = self.shape
        _inplace(known=(known, np.int8), central=(central, np.int8), pos=(pos, np.int32),
                 steps_off=(steps_off, np.int32), moves=(moves, np.int64),
                 comm_bits=(comm_bits, np.int64))
        k["steps"](known.reshape(-1), central.reshape(-1), _flat(truth, np.int8), pos.reshape(-1),
                   _flat(goal, np.int32), steps_off.reshape(-1), moves.reshape(-1), comm_bits,
                   self.moved, _flat(active, np.int8), -1 if limit is None else int(limit),
                   int(reset_stuck), order, self._none if rank is None else _flat(rank, np.int32),
                   int(rank is not None), self.view_range, self.comm_range, self.bits_per_pair,
                   self.dist, self.queue, self.unk, self.twos, self.cunk, a, h, w)
        return self.moved.astype(bool)


class Reassign:
    """Scratch space and the call: :meth:`__call__` reassigns regions in place (``region`` a
    C-contiguous ``(B, A, H, W)`` bool array) and returns ``(B,)`` int64, each run's central known
    cells in the target area. (Which regions changed, ``changed``, is for :class:`RunLoop`.)"""

    def __init__(self, batch: int, agents: int, shape: tuple[int, int]):
        h, w = shape
        self.shape = (batch, agents, h, w)
        self.labels = np.empty(batch * h * w, dtype=np.int32)
        self.dist = np.empty(batch * h * w, dtype=np.int32)
        self.queue = np.empty(batch * (h * w + 1), dtype=np.int32)
        self.changed = np.empty(batch * agents, dtype=np.int8)
        self.counts = np.empty(batch, dtype=np.int64)

    def __call__(self, known, central, region, owner, target, pos, active, *, union: bool):
        k = _build()
        b, a, h, w = self.shape
        _inplace(region=(region, np.bool_))
        k["reassign"](_flat(known, np.int8), _flat(central, np.int8), region.reshape(-1).view(np.int8),
                      _flat(owner, np.int16), _flat(target, np.int8), _flat(pos, np.int32),
                      _flat(active, np.int8), int(union), self.changed, self.counts, self.labels,
                      self.dist, self.queue, a, h, w)
        return self.counts.copy()


class SetRanks:
    """CPython set-order tie ranks of regions in one launch (:func:`_ranks_run`)."""

    def __init__(self, batch: int, agents: int, shape: tuple[int, int]):
        h, w = shape
        self.shape = (batch, agents, h, w)
        self.table = set_table_size(h * w)
        self.tabs = np.empty(batch * 2 * self.table, dtype=np.int32)

    def __call__(self, region: np.ndarray, rank: np.ndarray, todo: np.ndarray) -> None:
        """Set ``rank`` ``(B, A, H, W)`` int32 (in place) for the ``(B, A)`` agents in ``todo``."""
        k = _build()
        b, a, h, w = self.shape
        _inplace(rank=(rank, np.int32))
        k["ranks"](_flat(region, np.int8), rank.reshape(-1), _flat(todo, np.int8), self.tabs,
                   self.table, a, h, w)


def set_ranks(region: np.ndarray) -> np.ndarray:
    """``(N, H, W)`` int32 set-order ranks of each ``(N, H, W)`` region (see :class:`SetRanks`);
    equal to :func:`mazex.core.api.set_order_rank` of each."""
    n, h, w = region.shape
    rank = np.empty((n, 1, h, w), dtype=np.int32)
    SetRanks(n, 1, (h, w))(region.reshape(n, 1, h, w), rank, np.ones((n, 1), dtype=bool))
    return rank.reshape(n, h, w)


class _WholeRuns:
    """What the two whole-run launchers share: the end-of-round scratch (who is in range, merge
    groups and region bitsets, changed regions), the coverage curve, and the state check."""

    def __init__(self, shape: tuple[int, int, int, int], cap: int):
        batch, agents, h, w = shape
        self.shape = shape
        self.cap = int(cap)
        self.curve = np.zeros(batch * self.cap, dtype=np.int32)
        self.inr = np.empty(batch * agents * agents, dtype=np.int8)
        self.grp = np.empty(batch * agents, dtype=np.int32)
        self.rbits = np.empty(batch * agents * ((h * w + 63) // 64), dtype=np.uint64)
        self.dirty = np.zeros(batch * agents, dtype=np.int8)

    @staticmethod
    def _check_state(s) -> None:
        """The engine state's arrays the launch updates in place must be C-contiguous, of the
        kernels' dtypes."""
        _inplace(known=(s.known, np.int8), central=(s.central, np.int8), pos=(s.pos, np.int32),
                 goal=(s.goal, np.int32), steps_off=(s.steps_off, np.int32), moves=(s.moves, np.int64),
                 comm_bits=(s.comm_bits, np.int64), rounds=(s.rounds, np.int32),
                 idle_rounds=(s.idle_rounds, np.int32), region=(s.region, np.bool_),
                 active=(s.active, np.bool_), completed=(s.completed, np.bool_))


class RunLoop(_WholeRuns):
    """Every remaining round of every active run in one launch, for a built-in goal selector
    (:data:`KINDS`), the built-in broadcast model and the voronoi (``merge=True``) or ``none``
    partitioner: :meth:`__call__` advances the state arrays in place to the end of every run and
    returns ``(B, cap)`` int32, the central map's known target cells after each round.

    It runs the kernels of the per-round parts it is given (and uses their scratch space).

    :param cap: the round cap (the longest run).
    """

    def __init__(self, goal: GoalUpdate, steps: AgentSteps, reassign: Reassign, ranks: SetRanks,
                 cap: int):
        super().__init__(goal.shape, cap)
        self.goal, self.steps, self.reassign, self.ranks = goal, steps, reassign, ranks

    def __call__(self, s, target: np.ndarray, target_cells: np.ndarray, rank, *, limit, reset_stuck,
                 order, prank, merge: bool, union: bool, stop_when_idle: bool, round_cap: int,
                 distinct: bool, always: bool, keep_central: bool) -> np.ndarray:
        """``s`` is the engine's :class:`~mazex.core.engine.State` (updated in place); ``rank``
        ``(B, A, H, W)`` int32 set-order ranks of the current regions (kept up to date) or
        ``None`` for row-major ties; ``prank`` ``(B, H, W)`` per-run path priorities or ``None``."""
        k = _build()
        b, a, h, w = self.shape
        self._check_state(s)
        g, st, ra = self.goal, self.steps, self.reassign
        none = g._none
        self.curve[:] = 0
        ip = np.array([int(rank is not None), g.kind, g.view_range, int(distinct), int(always),
                       int(keep_central), -1 if limit is None else int(limit), int(reset_stuck),
                       int(prank is not None), st.comm_range, st.bits_per_pair, int(merge), int(union),
                       int(stop_when_idle), int(round_cap), self.cap, self.ranks.table, a, h, w],
                      dtype=np.int32)
        k["run"](
            s.known.reshape(-1), s.central.reshape(-1), _flat(s.truth, np.int8),
            s.region.reshape(-1).view(np.int8), _flat(s.owner, np.int16), _flat(target, np.int8),
            s.pos.reshape(-1), s.goal.reshape(-1), s.steps_off.reshape(-1), s.moves.reshape(-1),
            s.comm_bits, s.rounds, s.idle_rounds, s.active.view(np.int8), s.completed.view(np.int8),
            self.curve, _flat(target_cells, np.int64), none if rank is None else rank.reshape(-1),
            order, none if prank is None else _flat(prank, np.int32), ip,
            np.array([g.lam, g.pi_r2], dtype=np.float64), st.moved, self.inr, self.grp, self.rbits,
            self.dirty,
            ra.changed, ra.counts, ra.labels, self.ranks.tabs, st.dist, st.queue, st.unk, st.twos,
            st.cunk, g.taken, g.unex, g.ustamp, g.passno, g.cost, g.pcount, g.cmap, g.cmap_ok,
            g.cvalid, g.pmemb, g.sortbuf, g.ujgr, g.memb, g.served, g.goal_known, g.tbits)
        return self.curve.reshape(b, self.cap)


class HedacLoop(_WholeRuns):
    """Every remaining round of every active run of the built-in ``hedac`` selector in one
    launch, with the built-in broadcast model and the voronoi (``merge=True``) or ``none``
    partitioner: :meth:`__call__` advances the state arrays in place to the end of every run and
    returns ``(B, cap)`` int32, the central map's known target cells after each round. Each agent
    step is hedac's (:mod:`mazex.plugins.hedac`: the movable neighbour the heat field favours,
    settled by :func:`mazex.kernels.heat_cone.heat_funcs`' ``decide`` exactly as the full field
    settles it, or its nearest-frontier fallback),
    then the move, sensing, exchange and push of :class:`AgentSteps`; the end of a round is
    :class:`RunLoop`'s without the goal update.

    :param steps: the per-round parts whose scratch it uses; ``cap``: the round cap.
    :param alpha: ``iterations``, ``anti_collision``: hedac's parameters.
    """

    def __init__(self, steps: AgentSteps, reassign: Reassign, ranks: SetRanks, cap: int, *,
                 alpha: float, iterations: int, anti_collision: bool):
        super().__init__(steps.shape, cap)
        batch, agents = steps.shape[:2]
        self.steps, self.reassign, self.ranks = steps, reassign, ranks
        self.alpha, self.iterations, self.anti = float(alpha), int(iterations), bool(anti_collision)
        self.goal = np.empty(batch * agents * 2, dtype=np.int32)
        self.tg = np.empty(batch * 8, dtype=np.int32)
        self.vals = np.empty(batch * 4, dtype=np.float64)

    @staticmethod
    def fits(shape: tuple[int, int]) -> bool:
        """Whether a grid of ``shape`` fits one part of the heat scratch (:data:`HEAT_SLOT`)."""
        h, w = shape
        return (h + 2) * (w + 2) + 1 <= HEAT_SLOT

    def __call__(self, s, target: np.ndarray, target_cells: np.ndarray, rank, *, limit,
                 reset_stuck, merge: bool, union: bool, stop_when_idle: bool, idle_limit,
                 round_cap: int) -> np.ndarray:
        """``s`` is the engine's :class:`~mazex.core.engine.State` (updated in place), from the
        start of the runs (hedac's fallback goals start unset); ``rank`` ``(B, A, H, W)`` int32
        set-order ranks of the current regions (kept up to date) or ``None`` for row-major ties;
        ``idle_limit``: end a run at that many rounds without movement (``None``: the
        ``stop_when_idle`` rule)."""
        k = _build()
        b, a, h, w = self.shape
        self._check_state(s)
        st = self.steps
        self.curve[:] = 0
        self.goal[:] = -1
        ip = np.array([int(rank is not None), st.view_range, -1 if limit is None else int(limit),
                       int(reset_stuck), st.comm_range, st.bits_per_pair, int(merge), int(union),
                       int(stop_when_idle), int(round_cap), self.cap, self.ranks.table, a, h, w,
                       -1 if idle_limit is None else int(idle_limit), self.iterations,
                       int(self.anti)], dtype=np.int32)
        with _HEAT_LOCK:
            self._launch(k, s, target, target_cells, rank, ip)
        return self.curve.reshape(b, self.cap)

    def _launch(self, k, s, target, target_cells, rank, ip) -> None:
        st, ra = self.steps, self.reassign
        k["hedac_run"](
            s.known.reshape(-1), s.central.reshape(-1), _flat(s.truth, np.int8),
            s.region.reshape(-1).view(np.int8), _flat(s.owner, np.int16), _flat(target, np.int8),
            s.pos.reshape(-1), s.steps_off.reshape(-1), s.moves.reshape(-1), s.comm_bits, s.rounds,
            s.idle_rounds, s.active.view(np.int8), s.completed.view(np.int8), self.curve,
            _flat(target_cells, np.int64), st._none if rank is None else rank.reshape(-1), ip,
            np.array([self.alpha], dtype=np.float64), st.moved, self.inr, self.grp, self.rbits,
            self.dirty, ra.changed, ra.counts, ra.labels, self.ranks.tabs, st.dist, st.queue,
            st.unk, st.twos, st.cunk, self.goal, self.tg, self.vals)
