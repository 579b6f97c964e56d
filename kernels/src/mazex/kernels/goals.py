"""The fused goal update: one kernel launch per round for the built-in frontier selectors.

The engine's goal update (SPEC section 5) runs, per agent ``i`` in order, a *pass*: merge the maps
of ``i``'s group into every member, then let every member that is not yet served and needs a goal
choose one, ``i`` first. With ``A`` agents that is up to ``A * (A + 1)`` selector calls a round,
each a BFS plus a dozen numpy operations, and it was most of a run's time. This module does the
whole update for a batch in one launch: runs in parallel, each run's passes serially, inside one
Taichi kernel, for the five built-in goal selectors (``nf``, ``cu-mnm``, ``cu-jgr``, ``cu-lvp``,
``cu-bso``). Within a pass every member holds the same merged map, so the per-pass fields (the
sensor-gain field ``Unex`` and cu-bso's per-member distances) are computed once per pass.

It reproduces the numpy path (``GoalSelector.select`` through the engine) exactly: the same
candidates, the same float64 operations in the same order (no fast math), the same tie orders.
``tests/test_fused.py`` checks whole runs of every selector and parameter setting against it.
"""


import math
import os

import numpy as np

from mazex.kernels.runtime import configured_threads, ensure_init

#: selector kinds the fused kernel implements
KINDS = {"nf": 0, "cu-mnm": 1, "cu-jgr": 2, "cu-lvp": 3, "cu-bso": 4}

_K: dict = {}


def _build():
    if _K:
        return _K
    ti = ensure_init()
    from mazex.kernels.ops import _Launcher

    serial = (configured_threads() or os.cpu_count() or 1) == 1
    i8 = ti.types.ndarray(dtype=ti.i8, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    i64 = ti.types.ndarray(dtype=ti.i64, ndim=1)
    big = 2147483647

    @ti.func
    def _bfs(known: ti.template(), ka, dist: ti.template(), db, queue: ti.template(), qb, sr, sc,
             h, w, agents_block: ti.template()):
        # distances from (sr, sc) on the map at known[ka:], walls blocking (and agent marks when
        # agents_block); the queue has one spare slot for the branch-free write
        hw = h * w
        for x in range(hw):
            dist[db + x] = -1
        dist[db + sr * w + sc] = 0
        queue[qb] = sr * w + sc
        head = 0
        tail = 1
        while head < tail:
            cell = queue[qb + head]
            head += 1
            r = ti.raw_div(cell, w)
            c = cell - r * w
            d1 = dist[db + cell] + 1
            for k in ti.static(range(4)):
                inb = 0
                if ti.static(k == 0):
                    inb = ti.cast(r + 1 < h, ti.i32)
                elif ti.static(k == 1):
                    inb = ti.cast(r > 0, ti.i32)
                elif ti.static(k == 2):
                    inb = ti.cast(c + 1 < w, ti.i32)
                else:
                    inb = ti.cast(c > 0, ti.i32)
                jc = ti.select(inb, cell + ti.static((1, -1, 0, 0)[k]) * w + ti.static((0, 0, 1, -1)[k]), cell)
                v = known[ka + jc]
                ok = inb & ti.cast(dist[db + jc] < 0, ti.i32) & ti.cast(v != 1, ti.i32)
                if ti.static(agents_block):
                    ok = ok & ti.cast(v != 2, ti.i32)
                dist[db + jc] = ti.select(ok, d1, dist[db + jc])
                queue[qb + tail] = jc
                tail += ok

    @ti.func
    def _is_cand(known: ti.template(), ks, region: ti.template(), rs, target: ti.template(),
                 taken: ti.template(), db, x, use):
        # a goal candidate: unknown on the slot's map, in its region and the target area, and
        # not taken under the distinct-goals rule (reachability is the caller's)
        return known[ks + x] == -1 and region[rs + x] != 0 and target[db + x] != 0 and \
            not (use != 0 and taken[db + x] != 0)

    @ti.func
    def _bfs_cand(known: ti.template(), ka, dist: ti.template(), db, queue: ti.template(), qb, sr,
                  sc, h, w, region: ti.template(), rs, target: ti.template(), taken: ti.template(),
                  use, stop_at_nearest):
        # BFS on the planning map (walls and agent marks block) from (sr, sc), noting the nearest
        # candidate's distance and the largest candidate path length + 1. With stop_at_nearest
        # it stops before expanding the nearest candidates' level: every cell of that level has
        # been found by then, and every cell nearer is final, so the nearest candidates and the
        # traced-back paths to them are those of the full BFS (no cell beyond that level has been
        # found). Returns (dmin, max_len, tail); the found cells are queue[qb : qb + tail].
        hw = h * w
        for x in range(hw):
            dist[db + x] = -1
        dist[db + sr * w + sc] = 0
        queue[qb] = sr * w + sc
        dmin = big
        max_len = 0
        if _is_cand(known, ka, region, rs, target, taken, db, sr * w + sc, use):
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
                inb = 0
                if ti.static(k == 0):
                    inb = ti.cast(r + 1 < h, ti.i32)
                elif ti.static(k == 1):
                    inb = ti.cast(r > 0, ti.i32)
                elif ti.static(k == 2):
                    inb = ti.cast(c + 1 < w, ti.i32)
                else:
                    inb = ti.cast(c > 0, ti.i32)
                jc = ti.select(inb, cell + ti.static((1, -1, 0, 0)[k]) * w + ti.static((0, 0, 1, -1)[k]), cell)
                v = known[ka + jc]
                if inb != 0 and dist[db + jc] < 0 and v != 1 and v != 2:
                    dist[db + jc] = d1
                    queue[qb + tail] = jc
                    tail += 1
                    if _is_cand(known, ka, region, rs, target, taken, db, jc, use):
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
    def _trace_unex(known: ti.template(), ka, dist: ti.template(), db, unex: ti.template(),
                    ustamp: ti.template(), stamp, r0, c0, view_range, h, w):
        # sum of Unex over the shortest path traced back from (r0, c0), both ends, stepping to
        # the first nearer neighbour in the order down, up, right, left (mazex.kernels.trace_sums)
        r = r0
        c = c0
        total = ti.cast(_unex_get(known, ka, unex, ustamp, db, r * w + c, stamp, view_range, h, w), ti.i64)
        while dist[db + r * w + c] > 0:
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
            r = nr
            c = nc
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

    @ti.kernel
    def goal_update_k(known: i8, central: i8, region: i8, target: i8, pos: i32, goal: i32,
                      inr: i8, active: i8, rank: i32, use_rank: ti.i32, kind: ti.i32,
                      lam: ti.f64, pi_r2: ti.f64, view_range: ti.i32, distinct: ti.i32,
                      always: ti.i32, start_quirk: ti.i32, keep_central: ti.i32,
                      dist: i32, queue: i32, taken: i8, unex: i32, ustamp: i32, passno: i32,
                      cost: i32, pcount: i32, cmap: i8, cmap_ok: i32, cvalid: i32, pmemb: i32,
                      sortbuf: i32, ujgr: i64, memb: i32, served: i32, goal_known: i32,
                      n_agents: ti.i32, h: ti.i32, w: ti.i32):
        n_runs = active.shape[0]
        hw = h * w
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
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
                    # -- merge the group's maps into i's, agent marks of members only, then copy
                    ka = nb + i * hw
                    for k in range(n_agents):
                        if k != i and memb[mb + k] != 0:
                            kb = nb + k * hw
                            for x in range(hw):
                                if known[ka + x] == -1:
                                    known[ka + x] = known[kb + x]
                    for x in range(ka, ka + hw):
                        if known[x] == 2:
                            known[x] = ti.cast(0, ti.i8)
                    for k in range(n_agents):
                        if memb[mb + k] != 0:
                            known[ka + pos[(mb + k) * 2] * w + pos[(mb + k) * 2 + 1]] = ti.cast(2, ti.i8)
                    for k in range(n_agents):
                        if k != i and memb[mb + k] != 0:
                            kb = nb + k * hw
                            for x in range(hw):
                                known[kb + x] = known[ka + x]
                    # -- the distinct-goals rule: goals held in the group are taken
                    use = 0
                    if distinct != 0:
                        unknown_count = 0
                        for x in range(hw):
                            if known[ka + x] == -1 and target[db + x] != 0:
                                unknown_count += 1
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
                                    # distances and P of an earlier pass still hold when this
                                    # pass's merged map is the same (positions do not change
                                    # during the update): with one group, passes 2..A reuse them
                                    same_map = cmap_ok[n] != 0
                                    if same_map:
                                        for x in range(hw):
                                            if cmap[db + x] != known[ks + x]:
                                                same_map = False
                                    if not same_map:
                                        for x in range(hw):
                                            cmap[db + x] = known[ks + x]
                                        for k in range(n_agents):
                                            cvalid[mb + k] = 0
                                        cmap_ok[n] = 1
                                    same_group = same_map
                                    for k in range(n_agents):
                                        is_m = ti.cast(memb[mb + k] != 0, ti.i32)
                                        if is_m != pmemb[mb + k]:
                                            same_group = False
                                        pmemb[mb + k] = is_m
                                        if is_m != 0 and cvalid[mb + k] == 0:
                                            _bfs(known, ks, cost, nb + k * hw, queue, qb,
                                                 pos[(mb + k) * 2], pos[(mb + k) * 2 + 1], h, w, False)
                                            cvalid[mb + k] = 1
                                    # P for every member at once: on each unknown cell, sort the
                                    # members' finite distances; a member's P is the count of
                                    # strictly smaller ones (the same as counting the others)
                                    sb = mb
                                    for x in range(hw * ti.cast(not same_group, ti.i32)):
                                        if known[ks + x] == -1:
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
                                    known, ks, dist, db, queue, qb, sr, sc, h, w, region, rs, target,
                                    taken, use, kind != 2)
                                if kind == 2:
                                    # cu-jgr: Unex/(pi R^2) - lambda * L / max L over all
                                    # candidates; only a score above -1 wins
                                    top_len = ti.cast(max_len, ti.f64)
                                    if max_len == 0:
                                        top_len = 1.0
                                    best_s = -math.inf
                                    best_rank = big
                                    for q in range(tail):
                                        x = queue[qb + q]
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

    A8 = (np.dtype(np.int8), 1)
    A32 = (np.dtype(np.int32), 1)
    A64 = (np.dtype(np.int64), 1)
    _K["goal_update"] = _Launcher(goal_update_k, (
        A8, A8, A8, A8, A32, A32, A8, A8, A32, int, int, float, float, int, int, int, int, int,
        A32, A32, A8, A32, A32, A32, A32, A32, A8, A32, A32, A32, A32, A64, A32, A32, A32, int, int, int))
    return _K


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
        self.cmap = np.empty(b * hw if kind == "cu-bso" else 1, dtype=np.int8)
        self.cmap_ok = np.zeros(b, dtype=np.int32)
        self.cvalid = np.zeros(b * a, dtype=np.int32)
        self.pmemb = np.zeros(b * a, dtype=np.int32)
        self.ujgr = np.empty(b * hw, dtype=np.int64)
        self.memb = np.empty(b * a, dtype=np.int32)
        self.served = np.empty(b * a, dtype=np.int32)
        self.goal_known = np.empty(b * a, dtype=np.int32)
        self._none = np.zeros(1, dtype=np.int32)

    def __call__(self, known, central, region, target, pos, goal, in_range, active, rank=None, *,
                 distinct: bool, always: bool, start_quirk: bool, keep_central: bool) -> None:
        """Run the update. ``known`` ``(B, A, H, W)`` int8 and ``goal`` ``(B, A, 2)`` int32 must be
        C-contiguous (updated in place); ``region`` ``(B, A, H, W)`` bool, ``target`` and
        ``central`` ``(B, H, W)``, ``in_range`` ``(B, A, A)``, ``active`` ``(B,)``; ``rank``
        ``(B, A, H, W)`` int32 tie ranks (lowest wins), or ``None`` for row-major ties."""
        k = _build()
        b, a, h, w = self.shape
        for name, arr, dt in (("known", known, np.int8), ("goal", goal, np.int32)):
            if arr.dtype != dt or not arr.flags.c_contiguous:
                raise TypeError(f"{name} must be a C-contiguous {np.dtype(dt).name} array (updated in place)")
        flat = lambda x, dt: np.ascontiguousarray(x, dtype=dt).reshape(-1)  # noqa: E731
        rk = self._none if rank is None else flat(rank, np.int32)
        k["goal_update"](
            known.reshape(-1), flat(central, np.int8), flat(region, np.int8), flat(target, np.int8),
            flat(pos, np.int32), goal.reshape(-1), flat(in_range, np.int8), flat(active, np.int8),
            rk, int(rank is not None), self.kind, self.lam, self.pi_r2, self.view_range,
            int(distinct), int(always), int(start_quirk), int(keep_central),
            self.dist, self.queue, self.taken, self.unex, self.ustamp, self.passno, self.cost,
            self.pcount, self.cmap, self.cmap_ok, self.cvalid, self.pmemb, self.sortbuf,
            self.ujgr, self.memb,
            self.served, self.goal_known, a, h, w)
