"""Method-agnostic ``ti.func`` pieces shared by the whole-run frame and the plugins' kernel forms.

:func:`get` builds them once Taichi is running and returns a namespace ``k``: BFS wavefronts
(``bfs_cand``, ``plan``), the trace-back step (``nearer``), the ``Unex`` count with its per-pass
cache (``unex_at``, ``trace_unex``), Manhattan sums (``manhattan``), bitsets (``bit``, ``low_bit``,
``set_cell``), CPython set-order tie ranks (``ranks_run``, ``tie_rank``), goal candidates
(``is_cand``, ``slot_bfs``, ``member_bfs``, ``nearest_first``, ``nearest_at``), per-run random draws
(``uniform``, the twin of :func:`mazex.core.streams.uniform`), and the named scalars and scratch
of a composition (``scalar``, ``seg``). ``k.ti`` is the Taichi module, ``k.big`` the int32 maximum.

Pieces take the kernel context ``c`` (:class:`mazex.kernels.frame.Context`) as a template
argument and compute flat offsets themselves (see :mod:`mazex.kernels.protocol` for the layout).
Neighbour order, wherever it matters, is down, up, right, left.
"""


from types import SimpleNamespace

from mazex.kernels.runtime import ensure_init

_M64 = 1 << 64
# CPython 3.11's tuple hash (xxHash-based) of a pair of small non-negative ints, as signed 64-bit
# constants (Taichi literals); see hash_cell
_XXP1, _XXP2, _XXP5 = 11400714785074694791, 14029467366897019727, 2870177450012600261


def _signed(v: int) -> int:
    return v - _M64 if v >= 1 << 63 else v


_H_P1, _H_P2, _H_P5 = _signed(_XXP1), _signed(_XXP2), _signed(_XXP5)
# splitmix64's constants (mazex.core.streams.uniform), as signed 64-bit literals
_SM_GOLDEN = _signed(0x9E3779B97F4A7C15)
_SM_MIX1 = _signed(0xBF58476D1CE4E5B9)
_SM_MIX2 = _signed(0x94D049BB133111EB)
_H_LEN2 = _signed(2 ^ (_XXP5 ^ 3527539))  # the length term of a 2-tuple

_NS: dict = {}


def get() -> SimpleNamespace:
    """The primitives (built on first use, after Taichi has started)."""
    if "k" not in _NS:
        _NS["k"] = _build()
    return _NS["k"]


def _build() -> SimpleNamespace:  # noqa: C901 (one namespace of small functions)
    ti = ensure_init()
    big = 2147483647
    #: the four neighbours' (row, column) offsets in the order down, up, right, left: the
    #: trace-backs' order when none is given, and the rank rule's order of ties
    DOWN_UP_RIGHT_LEFT = (1, 0, -1, 0, 0, 1, 0, -1)

    # ---------------------------------------------------------------- named scalars, scratch
    @ti.func
    def scalar(c: ti.template(), name: ti.template()):
        # the composition's scalar "role.name" (int32 or float64)
        if ti.static(name in c.int_at):
            return c.ints[ti.static(c.int_at[name])]
        else:
            return c.floats[ti.static(c.float_at[name])]

    @ti.func
    def seg(c: ti.template(), name: ti.template(), n):
        # the start of run n's part of scratch segment "role.name" in its pool
        i = ti.static(c.seg_at[name])
        return c.seg_layout[2 * i] + n * c.seg_layout[2 * i + 1]

    @ti.func
    def seg_len(c: ti.template(), name: ti.template()):
        # the length of one run's part of scratch segment "role.name"
        return ti.cast(c.seg_layout[2 * ti.static(c.seg_at[name]) + 1], ti.i32)

    # ---------------------------------------------------------------- per-run random streams
    @ti.func
    def mix64(x):
        # one splitmix64 step (wrapping uint64 arithmetic)
        z = x + ti.cast(ti.i64(_SM_GOLDEN), ti.u64)
        z = (z ^ (z >> ti.u64(30))) * ti.cast(ti.i64(_SM_MIX1), ti.u64)
        z = (z ^ (z >> ti.u64(27))) * ti.cast(ti.i64(_SM_MIX2), ti.u64)
        return z ^ (z >> ti.u64(31))

    @ti.func
    def uniform(c: ti.template(), n, agent, salt):
        # run n's draw for agent and salt at its current round, in [0, 1): the same value as
        # mazex.core.streams.uniform(seed, round, agent, salt), whatever the batch
        h = mix64(ti.cast(c.seeds[n], ti.u64))
        h = mix64(h ^ ti.cast(ti.cast(c.rounds[n], ti.i64), ti.u64))
        h = mix64(h ^ ti.cast(ti.cast(agent, ti.i64), ti.u64))
        h = mix64(h ^ ti.cast(ti.cast(salt, ti.i64), ti.u64))
        return ti.cast(h >> ti.u64(11), ti.f64) * (1.0 / 9007199254740992.0)

    # ---------------------------------------------------------------- bitsets
    @ti.func
    def bit(x):
        return ti.u64(1) << ti.cast(x & 63, ti.u64)

    @ti.func
    def low_bit(x):
        # the lowest set bit of a non-zero word, and its index
        low = x & (~x + ti.u64(1))
        return low, ti.cast(ti.math.popcnt(low - ti.u64(1)), ti.i32)

    @ti.func
    def set_cell(known: ti.template(), unk: ti.template(), twos: ti.template(), ka, ua, x, v):
        # known[ka + x] = v, keeping the map's unknown and agent-mark bitsets in step
        known[ka + x] = ti.cast(v, ti.i8)
        b = bit(x)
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
    def region_key(x):
        # cell x's term of a region's fingerprint (the XOR of its cells' keys)
        return ti.cast(mix64(ti.cast(x, ti.u64)), ti.i64)

    @ti.func
    def set_region(c: ti.template(), n, a, x, v):
        # region cell x of agent a in run n becomes v (0 or 1), keeping the region's bitset
        # and fingerprint (the frame's "frame.region_bits" and "frame.region_fp" segments) in
        # step, and its class ("frame.region_class": -1, it may differ from every other
        # region): every write of a region in a whole-run kernel goes through here (a
        # frame-only kernel's context, without scratch, keeps none of them)
        at = (n * c.n_agents + a) * c.hw + x
        if c.region[at] != v:
            c.region[at] = ti.cast(v, ti.i8)
            if ti.static(hasattr(c, "seg_at")):
                c.p64[seg(c, "frame.region_fp", n) + a] ^= region_key(x)
                q = seg(c, "frame.region_bits", n) + a * ((c.hw + 63) >> 6) + (x >> 6)
                c.pu64[q] ^= bit(x)
                c.p32[seg(c, "frame.region_class", n) + a] = -1

    @ti.func
    def new_region_class(c: ti.template(), n):
        # a region class number (the frame's "region_class") that no region of run n holds yet
        got = seg(c, "frame.region_classes", n)
        c.p32[got] += 1
        return c.p32[got]

    @ti.func
    def region_class(c: ti.template(), n, a):
        # agent a's region class: agents with the same one (not -1) hold the same region
        return c.p32[seg(c, "frame.region_class", n) + a]

    @ti.func
    def set_region_class(c: ti.template(), n, a, cls):
        # agent a's region is now that of every agent of class cls (set_region resets it)
        c.p32[seg(c, "frame.region_class", n) + a] = cls

    # ---------------------------------------------------------------- candidates, BFS
    @ti.func
    def step(r, c, k):
        # neighbour k (0-3: down, up, right, left) of cell (r, c)
        return r + ti.select(k == 0, 1, ti.select(k == 1, -1, 0)), \
            c + ti.select(k == 2, 1, ti.select(k == 3, -1, 0))

    @ti.func
    def neighbour(cell, w, k):
        # neighbour k (0-3: down, up, right, left) of cell cell = row * w + col, for a cell
        # inside the grid's outer ring: every map holds that ring as walls (the maze's own ring,
        # a map file's or the padding added to it), so a search that never enters a wall never
        # leaves the grid and needs no bounds check
        return cell + ti.select(k == 0, w, ti.select(k == 1, -w, ti.select(k == 2, 1, -1)))

    @ti.func
    def is_cand(known: ti.template(), ks, region: ti.template(), rs, target: ti.template(),
                taken: ti.template(), db, x, use):
        # a goal candidate: unknown on the slot's map, in its region and the target area, and
        # not taken under the distinct-goals rule (reachability is the caller's)
        return known[ks + x] == -1 and region[rs + x] != 0 and target[db + x] != 0 and \
            not (use != 0 and taken[db + x] != 0)

    @ti.func
    def bfs_cand(known: ti.template(), ka, dist: ti.template(), db, queue: ti.template(), qb, sr,
                 sc, h, w, cand_map: ti.template(), cb, region: ti.template(), rs,
                 target: ti.template(), taken: ti.template(), tb, use, stop_at_nearest,
                 find: ti.template(), agents_block: ti.template()):
        # BFS from (sr, sc) on the map at known[ka:] (walls block, and agent marks with
        # agents_block: the planning map), distances at dist[db:]. With find, it notes the nearest
        # candidate's distance and the largest candidate path length + 1 (candidates: is_cand on
        # cand_map at cb, the target area and taken cells at tb); with stop_at_nearest it stops
        # before expanding the nearest candidates' level: every cell of that level has been found
        # by then, and every cell nearer is final, so the nearest candidates and the traced-back
        # paths to them are those of the full BFS (no cell beyond that level has been found).
        # Returns (dmin, max_len, tail); the found cells are queue[qb : qb + tail].
        for x in range(h * w):
            dist[db + x] = -1
        return bfs_from(known, ka, dist, db, queue, qb, sr, sc, w, cand_map, cb, region, rs,
                        target, taken, tb, use, stop_at_nearest, find, agents_block)

    @ti.func
    def bfs_from(known: ti.template(), ka, dist: ti.template(), db, queue: ti.template(), qb, sr,
                 sc, w, cand_map: ti.template(), cb, region: ti.template(), rs,
                 target: ti.template(), taken: ti.template(), tb, use, stop_at_nearest,
                 find: ti.template(), agents_block: ti.template()):
        # bfs_cand on distances that already hold -1 at every cell
        dist[db + sr * w + sc] = 0
        queue[qb] = sr * w + sc
        dmin = big
        max_len = 0
        if ti.static(find):
            if is_cand(cand_map, cb, region, rs, target, taken, tb, sr * w + sc, use):
                dmin = 0
                max_len = 1
        head = 0
        tail = 1
        while head < tail:
            cell = queue[qb + head]
            if stop_at_nearest and dist[db + cell] >= dmin:
                break
            head += 1
            d1 = dist[db + cell] + 1
            for k in range(4):
                jc = neighbour(cell, w, k)
                v = known[ka + jc]
                ok = dist[db + jc] < 0 and v != 1
                if ti.static(agents_block):
                    ok = ok and v != 2
                if ok:
                    dist[db + jc] = d1
                    queue[qb + tail] = jc
                    tail += 1
                    if ti.static(find):
                        if is_cand(cand_map, cb, region, rs, target, taken, tb, jc, use):
                            dmin = ti.min(dmin, d1)
                            max_len = ti.max(max_len, d1 + 1)
        return dmin, max_len, tail

    @ti.func
    def fresh_dist(c: ti.template(), n):
        # run n's c.dist back to -1 at every cell before a search writes it: at the cells the
        # last search reached (the frame's "dist_cells"), or the whole grid when they are not
        # known (a launch's start)
        db = n * c.hw
        count = seg(c, "frame.dist_count", n)
        m = c.p32[count]
        if m < 0:
            for x in range(c.hw):
                c.dist[db + x] = -1
        else:
            cells = seg(c, "frame.dist_cells", n)
            for t in range(m):
                c.dist[db + c.p32[cells + t]] = -1

    @ti.func
    def note_dist(c: ti.template(), n, tail):
        # the search just written into run n's c.dist reached queue[n * (hw + 1):][:tail]: the
        # next fresh_dist resets those cells only
        qb = n * (c.hw + 1)
        cells = seg(c, "frame.dist_cells", n)
        for t in range(tail):
            c.p32[cells + t] = c.queue[qb + t]
        c.p32[seg(c, "frame.dist_count", n)] = tail

    @ti.func
    def dist_search(c: ti.template(), n, sr, sc, ka, use, stop_at_nearest, cand_map: ti.template(),
                    cb, region: ti.template(), rs, target: ti.template(), taken: ti.template(), tb,
                    find: ti.template()):
        # bfs_cand into run n's c.dist and c.queue (agent marks block), resetting only what
        # the last such search reached
        dmin, max_len, tail = big, 0, 0
        if ti.static(hasattr(c, "seg_at")):
            fresh_dist(c, n)
            dmin, max_len, tail = bfs_from(c.known, ka, c.dist, n * c.hw, c.queue, n * (c.hw + 1),
                                           sr, sc, c.w, cand_map, cb, region, rs, target, taken,
                                           tb, use, stop_at_nearest, find, True)
            note_dist(c, n, tail)
        else:
            dmin, max_len, tail = bfs_cand(c.known, ka, c.dist, n * c.hw, c.queue, n * (c.hw + 1),
                                           sr, sc, c.h, c.w, cand_map, cb, region, rs, target,
                                           taken, tb, use, stop_at_nearest, find, True)
        return dmin, max_len, tail

    @ti.func
    def slot_bfs(c: ti.template(), n, slot, use, stop_at_nearest):
        # the BFS of a goal choice: from member slot's cell on its (merged) planning map, noting
        # its candidates; returns (dmin, max_len, tail) as bfs_cand. It writes c.dist and
        # c.queue; a form that writes c.dist itself goes through fresh_dist and note_dist too
        hw = c.hw
        ks = (n * c.n_agents + slot) * hw
        p = (n * c.n_agents + slot) * 2
        return dist_search(c, n, c.pos[p], c.pos[p + 1], ks, use, stop_at_nearest, c.known, ks,
                           c.region, ks, c.target, c.taken, n * hw, True)

    @ti.func
    def member_bfs(c: ti.template(), n, slot, a, dist: ti.template(), db, queue: ti.template(), qb):
        # the BFS of agent a's cell on member slot's planning map (walls and agent marks block, a's
        # own cell is the source): distances at dist[db:], the cells found in BFS order at
        # queue[qb:]; returns how many were found. A goal pass's members share one merged map,
        # so a form can compute every member's distances once per pass (in its scratch)
        ks = (n * c.n_agents + slot) * c.hw
        p = (n * c.n_agents + a) * 2
        _, _, tail = bfs_cand(c.known, ks, dist, db, queue, qb, c.pos[p], c.pos[p + 1], c.h, c.w,
                              c.known, ks, c.region, ks, c.target, c.taken, n * c.hw, 0, 0,
                              False, True)
        return tail

    @ti.func
    def slot_cand(c: ti.template(), n, slot, use, x):
        # whether cell x is a goal candidate of member slot (reachability is the caller's)
        ks = (n * c.n_agents + slot) * c.hw
        return is_cand(c.known, ks, c.region, ks, c.target, c.taken, n * c.hw, x, use)

    @ti.func
    def nearest_at(c: ti.template(), n, slot, use, q, dmin):
        # queue entry q of the slot's BFS when it is one of the nearest candidates, else -1
        x = c.queue[n * (c.hw + 1) + q]
        out = -1
        if c.dist[n * c.hw + x] == dmin and slot_cand(c, n, slot, use, x):
            out = x
        return out

    @ti.func
    def nearest_first(c: ti.template(), n, slot, use, tail, dmin):
        # the nearest candidates of the slot's BFS (queue[: tail], nearest level dmin): how many
        # there are, and the first by tie order (-1: none)
        n_near = 0
        first_rank = big
        best = -1
        for q in range(tail):
            x = nearest_at(c, n, slot, use, q, dmin)
            if x >= 0:
                n_near += 1
                rk = tie_rank(c, n, slot, x)
                if rk < first_rank:
                    first_rank = rk
                    best = x
        return n_near, best

    @ti.func
    def beats(c: ti.template(), n, slot, x, score, best_s, best_rank):
        # whether cell x, scoring score, beats the best so far (a higher score, or an equal one
        # and a lower tie rank), and its tie rank
        rk = tie_rank(c, n, slot, x)
        return score > best_s or (score == best_s and rk < best_rank), rk

    @ti.func
    def tie_rank(c: ti.template(), n, slot, x):
        # the tie rank of cell x for member slot: its region's set-order rank, or row-major
        rk = x
        if c.use_rank != 0:
            rk = c.rank[(n * c.n_agents + slot) * c.hw + x]
        return rk

    @ti.func
    def nearer(dist: ti.template(), db, r, c, h, w):
        # step_back in the fixed order down, up, right, left
        nr, nc = step_back(dist, db, DOWN_UP_RIGHT_LEFT, r, c, h, w)
        return nr, nc

    @ti.func
    def within_limit(off, limit):
        # a cell stepped off off times is still open under the revisit limit (limit < 0: none)
        return limit < 0 or off <= limit

    @ti.func
    def opens(v, off, limit):
        # a path search may enter a cell known as v and stepped off off times: not a wall (1),
        # not an agent mark (2), and within the revisit limit
        return v != 1 and v != 2 and within_limit(off, limit)

    @ti.func
    def plan(known: ti.template(), ka, steps_off: ti.template(), limit, dist: ti.template(), db,
             queue: ti.template(), qb, sr, sc, gr, gc, order: ti.template(), rank: ti.template(),
             rb, use_rank, h, w):
        # mazex.kernels.plan for one agent: BFS from (sr, sc) up to the goal (walls, agent marks
        # and cells stepped off more than limit times block), then the trace-back; the next cell.
        # dist[db:] must hold -1 at every cell on entry, and does again on return (only the
        # cells the BFS reached are reset: a search costs what it explores, not the grid).
        # Returns (next row, next col, the goal's distance (-1: unreachable), cells reached)
        return search_to_goal(known, ka, steps_off, limit, dist, db, queue, qb, sr, sc, gr, gc,
                              order, rank, rb, use_rank, h, w, False, dist, 0, dist, 0)

    @ti.func
    def plan_by_bits(blocked: ti.template(), bb, twos: ti.template(), ua, dist: ti.template(),
                     db, queue: ti.template(), qb, sr, sc, gr, gc, order: ti.template(),
                     rank: ti.template(), rb, use_rank, h, w):
        # plan() reading what blocks from a map's bitsets instead of its cells and counts:
        # blocked[bb:] (walls and cells stepped off more than the limit) and twos[ua:] (agent
        # marks); the same search, the same answer
        return search_to_goal(dist, 0, dist, -1, dist, db, queue, qb, sr, sc, gr, gc, order,
                              rank, rb, use_rank, h, w, True, blocked, bb, twos, ua)

    @ti.func
    def search_to_goal(known: ti.template(), ka, steps_off: ti.template(), limit,
                       dist: ti.template(), db, queue: ti.template(), qb, sr, sc, gr, gc,
                       order: ti.template(), rank: ti.template(), rb, use_rank, h, w,
                       by_bits: ti.template(), blocked: ti.template(), bb, twos: ti.template(),
                       ua):
        # plan() and plan_by_bits(): what blocks from known[ka:] and steps_off[ka:], or with
        # by_bits from blocked[bb:] and twos[ua:]
        nr = sr
        nc = sc
        tail = 0
        goal_dist = 0
        if gr != sr or gc != sc:
            g = gr * w + gc
            dist[db + sr * w + sc] = 0
            queue[qb] = sr * w + sc
            head = 0
            tail = 1
            while head < tail and dist[db + g] < 0:
                cell = queue[qb + head]
                head += 1
                d1 = dist[db + cell] + 1
                for k in ti.static(range(4)):
                    j = neighbour(cell, w, k)
                    enters = False
                    if ti.static(by_bits):
                        closed = blocked[bb + (j >> 6)] | twos[ua + (j >> 6)]
                        enters = dist[db + j] < 0 and closed & bit(j) == 0
                    else:
                        enters = dist[db + j] < 0 and opens(known[ka + j], steps_off[ka + j], limit)
                    if enters:
                        dist[db + j] = d1
                        queue[qb + tail] = j
                        tail += 1
            goal_dist = dist[db + g]
            nr, nc = trace_back(dist, db, sr, sc, gr, gc, order, rank, rb, use_rank, h, w)
        for q in range(tail):
            dist[db + queue[qb + q]] = -1
        return nr, nc, goal_dist, tail

    @ti.func
    def step_back(dist: ti.template(), db, order: ti.template(), r, c, h, w):
        # the first neighbour of (r, c), in order (row and column offsets: a field read at run
        # time, or a tuple fixed when the kernel compiles), one step nearer the search's source;
        # (-1, -1) when none
        d = dist[db + r * w + c]
        nr = -1
        nc = -1
        for k in ti.static(range(4)):
            rr = r + order[2 * k]
            cc = c + order[2 * k + 1]
            if nr < 0 and 0 <= rr < h and 0 <= cc < w:
                if dist[db + rr * w + cc] == d - 1:
                    nr = rr
                    nc = cc
        return nr, nc

    @ti.func
    def step_back_rank(dist: ti.template(), db, rank: ti.template(), rb, r, c, h, w):
        # the neighbour of (r, c) one step nearer the search's source with the lowest rank
        # (rank[rb:], a per-run priority); (-1, -1) when none
        d = dist[db + r * w + c]
        nr = -1
        nc = -1
        best = big
        for k in ti.static(range(4)):
            rr = r + DOWN_UP_RIGHT_LEFT[2 * k]
            cc = c + DOWN_UP_RIGHT_LEFT[2 * k + 1]
            if 0 <= rr < h and 0 <= cc < w:
                j = rr * w + cc
                if dist[db + j] == d - 1 and rank[rb + j] < best:
                    best = rank[rb + j]
                    nr = rr
                    nc = cc
        return nr, nc

    @ti.func
    def trace_step(dist: ti.template(), db, order: ti.template(), rank: ti.template(), rb,
                   use_rank, r, c, h, w):
        # the trace-back's step from (r, c): step_back, or step_back_rank with use_rank
        nr = -1
        nc = -1
        if use_rank != 0:
            nr, nc = step_back_rank(dist, db, rank, rb, r, c, h, w)
        else:
            nr, nc = step_back(dist, db, order, r, c, h, w)
        return nr, nc

    @ti.func
    def trace_back(dist: ti.template(), db, sr, sc, gr, gc, order: ti.template(),
                   rank: ti.template(), rb, use_rank, h, w):
        # the first cell of the path a search from (sr, sc) traces back from the goal (gr, gc):
        # from each cell a neighbour one nearer (trace_step) down to distance 1; (sr, sc) when
        # the goal is unreachable (-1) or the source
        nr = sr
        nc = sc
        r = gr
        c = gc
        while dist[db + r * w + c] > 0:
            nr = r
            nc = c
            r, c = trace_step(dist, db, order, rank, rb, use_rank, r, c, h, w)
        return nr, nc

    @ti.func
    def trace_path(dist: ti.template(), db, sr, sc, gr, gc, order: ti.template(),
                   rank: ti.template(), rb, use_rank, h, w, path: ti.template(), pb):
        # trace_back, writing the path it traces: path[pb + d - 1] is its cell at distance d
        # from the source (1 to the goal's distance)
        nr = sr
        nc = sc
        r = gr
        c = gc
        d = dist[db + r * w + c]
        while d > 0:
            path[pb + d - 1] = r * w + c
            nr = r
            nc = c
            r, c = trace_step(dist, db, order, rank, rb, use_rank, r, c, h, w)
            d -= 1
        return nr, nc

    @ti.func
    def plan_guided(twos: ti.template(), ua, dist: ti.template(), db, queue: ti.template(), qb,
                    field: ti.template(), fb, bucket: ti.template(), bb, sr, sc, gr, gc,
                    order: ti.template(), rank: ti.template(), rb, use_rank, h, w,
                    path: ti.template(), pb):
        # plan() guided by the goal's field (field[fb:]: distances to the goal on a map where
        # at most the cells that block now block, and -1 at every cell that is a wall or over
        # the revisit limit now, or out of the goal's reach; the agent marks, the one other
        # block, are the map's mark bitset at twos[ua:]): an A*
        # search by levels of f = distance + field, a consistent lower bound of the path's
        # length, so a cell's distance is final once its f is the level's. It settles every cell
        # of f up to the goal's distance D. A cell one nearer than a cell of a shortest path is on
        # a shortest path too (f <= D), so the trace-back reads the distances plan()'s BFS would
        # have there, and takes the same path. On adjacent open cells the field differs by
        # exactly 1, so a neighbour's f is the level's or the level's + 2 (bucket[bb:] the one,
        # bucket[bb + h * w:] the other). Same entry and exit state of dist[db:] as plan(). The
        # path traced is written to path[pb:] (trace_path) when the goal is reached.
        nr = sr
        nc = sc
        tail = 0
        goal_dist = -1
        hw = h * w
        s0 = sr * w + sc
        g = gr * w + gc
        if g == s0:
            goal_dist = 0
        elif field[fb + s0] >= 0:
            dist[db + s0] = 0
            queue[qb] = s0
            tail = 1
            level = field[fb + s0]
            bucket[bb] = s0
            now = 1
            found = big
            while now > 0 and level <= found:
                later = 0
                while now > 0:
                    now -= 1
                    cell = bucket[bb + now]
                    d1 = dist[db + cell] + 1
                    for k in ti.static(range(4)):
                        j = neighbour(cell, w, k)
                        fj = field[fb + j]
                        if fj >= 0 and twos[ua + (j >> 6)] & bit(j) == 0:
                            dj = dist[db + j]
                            if dj < 0 or d1 < dj:
                                if dj < 0:
                                    queue[qb + tail] = j
                                    tail += 1
                                dist[db + j] = d1
                                if j == g:
                                    found = ti.min(found, d1)
                                if d1 + fj == level:
                                    bucket[bb + now] = j
                                    now += 1
                                else:
                                    bucket[bb + hw + later] = j
                                    later += 1
                level += 2
                for t in range(later):  # the next level: the cells not since made nearer
                    j = bucket[bb + hw + t]
                    if dist[db + j] + field[fb + j] == level:
                        bucket[bb + now] = j
                        now += 1
            goal_dist = dist[db + g]
            nr, nc = trace_path(dist, db, sr, sc, gr, gc, order, rank, rb, use_rank, h, w,
                                path, pb)
        for q in range(tail):
            dist[db + queue[qb + q]] = -1
        return nr, nc, goal_dist, tail

    # ---------------------------------------------------------------- Unex, paths, distances
    @ti.func
    def ray(d):
        # sensor ray d (0-7): down, up, right, left, then (1, 1), (1, -1), (-1, 1), (-1, -1)
        dr = ti.select(d < 2, 1 - 2 * d, ti.select(d < 4, 0, ti.select(d < 6, 1, -1)))
        dc = ti.select(d < 2, 0, ti.select(d < 4, 5 - 2 * d, ti.select(d < 6, 9 - 2 * d, 13 - 2 * d)))
        return dr, dc

    @ti.func
    def unex_at(c: ti.template(), n, slot, x, stamp):
        # Unex at cell x of member slot's map (unknown cells on its 8 sensor rays, a ray ending
        # at a wall, an agent mark or the edge; mazex.kernels.unex), cached for this pass: the
        # map does not change within a pass, and ustamp marks the entries computed in it
        h = c.h
        w = c.w
        ka = (n * c.n_agents + slot) * c.hw
        db = n * c.hw
        if c.ustamp[db + x] != stamp:
            r = ti.raw_div(x, w)
            cc0 = x - r * w
            count = 0
            for d in range(8):
                # the rays down, up, right, left, then the diagonals (1, 1), (1, -1), (-1, 1),
                # (-1, -1); a runtime loop (one copy of its body in the kernel)
                dr, dc = ray(d)
                alive = 1
                for k in range(1, c.view_range + 1):
                    rr = r + k * dr
                    cc = cc0 + k * dc
                    if alive == 1 and 0 <= rr < h and 0 <= cc < w:
                        v = c.known[ka + rr * w + cc]
                        if v == -1:
                            count += 1
                        if v == 1 or v == 2:
                            alive = 0
                    else:
                        alive = 0
            c.unex[db + x] = count
            c.ustamp[db + x] = stamp
        return c.unex[db + x]

    @ti.func
    def trace_unex(c: ti.template(), n, slot, r0, c0, stamp):
        # sum of Unex over the shortest path traced back from (r0, c0) on the run's BFS
        # distances, both ends, stepping to the first nearer neighbour in the order down, up,
        # right, left (mazex.kernels.trace_sums)
        w = c.w
        db = n * c.hw
        r = r0
        cc = c0
        total = ti.cast(unex_at(c, n, slot, r * w + cc, stamp), ti.i64)
        while c.dist[db + r * w + cc] > 0:
            r, cc = nearer(c.dist, db, r, cc, c.h, w)
            total += ti.cast(unex_at(c, n, slot, r * w + cc, stamp), ti.i64)
        return total

    @ti.func
    def manhattan(c: ti.template(), n, skip, r, cc):
        # sum over the agents k != skip of run n of memb[k] * |cell - pos_k|_1 (memb: each
        # agent's multiplicity in the current group, the pass's agent twice)
        mb = n * c.n_agents
        total = ti.cast(0, ti.i64)
        for k in range(c.n_agents):
            if k != skip:
                wk = c.memb[mb + k]
                if wk != 0:
                    d = ti.abs(r - c.pos[(mb + k) * 2]) + ti.abs(cc - c.pos[(mb + k) * 2 + 1])
                    total += ti.cast(wk * d, ti.i64)
        return total

    # ---------------------------------------------------------------- CPython set order
    @ti.func
    def hash_cell(r, c):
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
    def set_insert(tab: ti.template(), tb, mask, x, hsh):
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
    def ranks_run(n, a, region: ti.template(), rank: ti.template(), tabs: ti.template(), ts,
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
                set_insert(tabs, cur, mask, x, hash_cell(r, x - r * w))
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
                            set_insert(tabs, other, size - 1, e, hash_cell(re, e - re * w))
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

    return SimpleNamespace(
        ti=ti, big=big, step=step, neighbour=neighbour, scalar=scalar, seg=seg, seg_len=seg_len, mix64=mix64, uniform=uniform, bit=bit, low_bit=low_bit, set_cell=set_cell,
        region_key=region_key, set_region=set_region, new_region_class=new_region_class,
        region_class=region_class, set_region_class=set_region_class,
        is_cand=is_cand, bfs_cand=bfs_cand, bfs_from=bfs_from, fresh_dist=fresh_dist,
        note_dist=note_dist, dist_search=dist_search, slot_bfs=slot_bfs, member_bfs=member_bfs, slot_cand=slot_cand,
        nearest_at=nearest_at, nearest_first=nearest_first, beats=beats, tie_rank=tie_rank, nearer=nearer, step_back=step_back, step_back_rank=step_back_rank,
        trace_step=trace_step, trace_back=trace_back, trace_path=trace_path, opens=opens, within_limit=within_limit, plan=plan, plan_by_bits=plan_by_bits, plan_guided=plan_guided, unex_at=unex_at,
        trace_unex=trace_unex, manhattan=manhattan, ray=ray, hash_cell=hash_cell, set_insert=set_insert,
        ranks_run=ranks_run,
    )
