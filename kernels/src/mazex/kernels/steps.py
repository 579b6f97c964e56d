"""The fused agent steps: all ``A`` agent steps of a round in one kernel launch.

One agent step (SPEC section 4) is: plan (BFS on the agent's known map to its goal, trace-back),
move (unless the next cell holds another agent), sense, the broadcast exchange among all agents,
and the push of the agent's map into the central map. The engine runs them as a few launches and
numpy operations per agent; this kernel runs a whole round of them, runs in parallel and each run's
agents in order, for goal-mode selectors with the built-in ``broadcast`` model.

Within the launch every map's unknown cells, its agent marks and the central map's unknown cells
are mirrored in bitsets (64 cells a word, built once a round and kept equal to the maps at every
write), so the exchange of a pair and a push cost a few word operations plus the cells they really
copy. The results are those of the step-by-step engine exactly (``tests/test_fused.py``).
"""

import os

import numpy as np

from mazex.kernels.runtime import configured_threads, ensure_init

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
    u64 = ti.types.ndarray(dtype=ti.u64, ndim=1)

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

    @ti.kernel
    def steps_k(known: i8, central: i8, truth: i8, pos: i32, goal: i32, steps_off: i32,
                moves: i64, comm_bits: i64, moved: i8, active: i8, limit: ti.i32, reset_stuck: ti.i32,
                order: i32, rank: i32, use_rank: ti.i32, view_range: ti.i32, rng: ti.i32,
                bits_per_pair: ti.i64, dist: i32, queue: i32, unk: u64, twos: u64, cunk: u64,
                n_agents: ti.i32, h: ti.i32, w: ti.i32):
        n_runs = active.shape[0]
        hw = h * w
        nw = (hw + 63) >> 6
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            moved[n] = ti.cast(0, ti.i8)
            if active[n] != 0:
                nb = n * n_agents * hw
                pb = n * n_agents * 2
                ub = n * n_agents * nw
                db = n * hw
                qb = n * (hw + 1)
                cb = n * nw
                # the bitsets of this run's maps, as they are now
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
                    if central[db + x] == -1:
                        cunk[cb + (x >> 6)] |= _bit(x)
                any_moved = 0
                for i in range(n_agents):
                    ka = nb + i * hw
                    ua = ub + i * nw
                    sr = pos[pb + 2 * i]
                    sc = pos[pb + 2 * i + 1]
                    # -- plan and move
                    nr, nc = _plan(known, ka, steps_off, limit, dist, db, queue, qb, sr, sc,
                                   goal[pb + 2 * i], goal[pb + 2 * i + 1], order, rank, db,
                                   use_rank, h, w)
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
                            any_moved = 1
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
                moved[n] = ti.cast(any_moved, ti.i8)

    A8 = (np.dtype(np.int8), 1)
    A32 = (np.dtype(np.int32), 1)
    A64 = (np.dtype(np.int64), 1)
    AU = (np.dtype(np.uint64), 1)
    _K["steps"] = _Launcher(steps_k, (
        A8, A8, A8, A32, A32, A32, A64, A64, A8, A8, int, int, A32, A32, int, int, int, int,
        A32, A32, AU, AU, AU, int, int, int))
    return _K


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
        for name, arr, dt in (("known", known, np.int8), ("central", central, np.int8),
                              ("pos", pos, np.int32), ("steps_off", steps_off, np.int32),
                              ("moves", moves, np.int64), ("comm_bits", comm_bits, np.int64)):
            if arr.dtype != dt or not arr.flags.c_contiguous:
                raise TypeError(f"{name} must be a C-contiguous {np.dtype(dt).name} array (updated in place)")
        flat = lambda x, dt: np.ascontiguousarray(x, dtype=dt).reshape(-1)  # noqa: E731
        k["steps"](known.reshape(-1), central.reshape(-1), flat(truth, np.int8), pos.reshape(-1),
                   flat(goal, np.int32), steps_off.reshape(-1), moves.reshape(-1), comm_bits,
                   self.moved, flat(active, np.int8), -1 if limit is None else int(limit),
                   int(reset_stuck), order, self._none if rank is None else flat(rank, np.int32),
                   int(rank is not None), self.view_range, self.comm_range, self.bits_per_pair,
                   self.dist, self.queue, self.unk, self.twos, self.cunk, a, h, w)
        return self.moved.astype(bool)
