"""Batched kernels. Shapes: ``N`` runs (or agent slots), ``H`` x ``W`` grids, ``A`` agents.

Neighbour order, wherever it matters, is down, up, right, left.
"""


import ctypes
import os

import numpy as np

from mazex.kernels import primitives
from mazex.kernels.runtime import configured_threads, ensure_init
from mazex.kernels.tiers import PythonFirst

_K: dict = {}
#: a process's first few small searches take the Python BFS (:mod:`mazex.kernels.tiers`)
_bfs_in_python = PythonFirst()

# Implementation notes (performance). Every kernel takes its grids as flat 1-D ndarrays (C-order
# views of the caller's arrays) plus the grid sizes as scalars, and computes offsets itself: the
# Taichi CPU backend reloads an ndarray's data pointer and shape from the argument buffer at every
# access after a store (it cannot prove they do not alias), so a 3-D or 4-D index costs several
# loads and multiplies per access, and a nested ``ti.ndrange`` costs an integer division per cell.
# Kernels are launched through :class:`_Launcher`, which skips the generic Python argument handling
# of ``Kernel.__call__`` (tens of microseconds per launch) once a kernel is compiled.


_from_buffer = ctypes.c_byte.from_buffer
_addressof = ctypes.addressof


class _Launcher:
    """Launch a compiled Taichi kernel with few Python steps.

    The first call (and any call whose arrays do not match the annotations) goes through the
    normal ``ti.kernel`` call, which compiles the kernel and validates the arguments; later calls
    fill a launch context directly: numpy arrays as external arrays, ``int``/``float`` scalars.
    ``spec`` holds, per argument, ``(numpy dtype, ndim)`` for an ndarray, ``int`` or ``float``.
    """

    __slots__ = ("kernel", "spec", "fast")

    def __init__(self, kernel, spec):
        self.kernel = kernel
        self.spec = tuple(spec)
        self.fast = None

    def _prepare(self, args):
        from taichi.lang import impl

        primal = self.kernel._primal
        key = primal.ensure_compiled(*args)
        t_kernel = primal.compiled_kernels[key]
        prog = impl.get_runtime().prog
        data = prog.compile_kernel(prog.config(), prog.get_device_caps(), t_kernel)
        self.fast = (t_kernel, data, prog)

    def __call__(self, *args):
        fast = self.fast
        if fast is None:
            self.kernel(*args)
            self._prepare(args)
            return
        t_kernel, data, prog = fast
        ctx = t_kernel.make_launch_context()
        i = 0
        for a, sp in zip(args, self.spec):
            if sp is int:
                ctx.set_arg_int((i,), a)
            elif sp is float:
                ctx.set_arg_float((i,), a)
            else:
                if a.dtype != sp[0] or a.ndim != sp[1] or not a.flags.c_contiguous:
                    self.kernel(*args)
                    return
                try:
                    ptr = _addressof(_from_buffer(a))  # a.ctypes.data, without its ~2 us
                except (TypeError, ValueError):  # read-only or empty
                    ptr = a.ctypes.data
                ctx.set_arg_external_array_with_shape((i,), ptr, a.nbytes, a.shape, 0)
            i += 1
        prog.launch_kernel(data, ctx)


def _build():
    if _K:
        return _K
    ti = ensure_init()
    prim = primitives.get()  # the shared ti.func pieces (mazex.kernels.primitives)
    # one thread: run the outer loops in the calling thread (no thread-pool hand-off per launch)
    serial = (configured_threads() or os.cpu_count() or 1) == 1
    i8 = ti.types.ndarray(dtype=ti.i8, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    i64 = ti.types.ndarray(dtype=ti.i64, ndim=1)
    f64 = ti.types.ndarray(dtype=ti.f64, ndim=1)
    A8 = (np.dtype(np.int8), 1)
    A32 = (np.dtype(np.int32), 1)
    A64 = (np.dtype(np.int64), 1)
    AF = (np.dtype(np.float64), 1)

    @ti.func
    def _visit(dist: ti.template(), passable: ti.template(), queue: ti.template(), inb, i, j, jc,
               d1, qb, tail):
        # branch-free: enter cell j (grid index jc) when in bounds, unseen and passable; an
        # out-of-bounds neighbour reads and rewrites cell i instead. The queue has one spare slot.
        jj = ti.select(inb, j, i)
        ok = inb & ti.cast(dist[jj] < 0, ti.i32) & ti.cast(passable[jj] != 0, ti.i32)
        dist[jj] = ti.select(ok, d1, dist[jj])
        queue[qb + tail] = jc
        return tail + ok

    @ti.kernel
    def bfs_k(passable: i8, src: i32, dist: i32, queue: i32, h: ti.i32, w: ti.i32):
        n_runs = src.shape[0] // 2
        hw = h * w
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            base = n * hw
            qb = n * (hw + 1)
            for i in range(base, base + hw):
                dist[i] = -1
            sr = src[2 * n]
            sc = src[2 * n + 1]
            if sr >= 0:
                dist[base + sr * w + sc] = 0
                queue[qb] = sr * w + sc
                head = 0
                tail = 1
                while head < tail:
                    cell = queue[qb + head]
                    head += 1
                    r = ti.raw_div(cell, w)
                    c = cell - r * w
                    i = base + cell
                    d1 = dist[i] + 1
                    tail = _visit(dist, passable, queue, ti.cast(r + 1 < h, ti.i32), i, i + w,
                                  cell + w, d1, qb, tail)
                    tail = _visit(dist, passable, queue, ti.cast(r > 0, ti.i32), i, i - w,
                                  cell - w, d1, qb, tail)
                    tail = _visit(dist, passable, queue, ti.cast(c + 1 < w, ti.i32), i, i + 1,
                                  cell + 1, d1, qb, tail)
                    tail = _visit(dist, passable, queue, ti.cast(c > 0, ti.i32), i, i - 1,
                                  cell - 1, d1, qb, tail)

    @ti.kernel
    def trace_sums_k(dist: i32, targets: i32, values: i32, sums: i64, first: i32, order: i32,
                     n_targets: ti.i32, h: ti.i32, w: ti.i32):
        n_all = targets.shape[0] // 2
        hw = h * w
        ti.loop_config(serialize=serial)
        for t in range(n_all):
            n = t // n_targets
            base = n * hw
            r = targets[2 * t]
            c = targets[2 * t + 1]
            sums[t] = 0
            first[2 * t] = -1
            first[2 * t + 1] = -1
            if r >= 0:
                if dist[base + r * w + c] >= 0:
                    total = ti.cast(values[base + r * w + c], ti.i64)
                    fr = r
                    fc = c
                    while dist[base + r * w + c] > 0:
                        fr = r
                        fc = c
                        r, c = prim.step_back(dist, base, order, r, c, h, w)
                        total += ti.cast(values[base + r * w + c], ti.i64)
                    sums[t] = total
                    first[2 * t] = fr
                    first[2 * t + 1] = fc

    @ti.kernel
    def trace_path_k(dist: i32, targets: i32, path: i8, first: i32, order: i32, h: ti.i32,
                     w: ti.i32):
        n_runs = targets.shape[0] // 2
        hw = h * w
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            base = n * hw
            for i in range(base, base + hw):
                path[i] = ti.cast(0, ti.i8)
            r = targets[2 * n]
            c = targets[2 * n + 1]
            first[2 * n] = -1
            first[2 * n + 1] = -1
            if r >= 0:
                if dist[base + r * w + c] >= 0:
                    path[base + r * w + c] = ti.cast(1, ti.i8)
                    fr = r
                    fc = c
                    while dist[base + r * w + c] > 0:
                        fr = r
                        fc = c
                        r, c = prim.step_back(dist, base, order, r, c, h, w)
                        path[base + r * w + c] = ti.cast(1, ti.i8)
                    first[2 * n] = fr
                    first[2 * n + 1] = fc

    @ti.func
    def _sweep(masked: ti.template(), src: ti.template(), dst: ti.template(), base, r0, r1, c0, c1,
               h, w, s_val, alpha):
        # one Jacobi sweep over rows r0..r1, columns c0..c1; neighbours summed in the order
        # down, up, right, left, exactly as the reference does
        for r in range(r0, r1 + 1):
            row = base + r * w
            for c in range(c0, c1 + 1):
                i = row + c
                acc = 0.0
                cnt = 0
                if r + 1 < h:
                    if masked[i + w] <= 0:
                        acc += src[i + w]
                        cnt += 1
                if r > 0:
                    if masked[i - w] <= 0:
                        acc += src[i - w]
                        cnt += 1
                if c + 1 < w:
                    if masked[i + 1] <= 0:
                        acc += src[i + 1]
                        cnt += 1
                if c > 0:
                    if masked[i - 1] <= 0:
                        acc += src[i - 1]
                        cnt += 1
                s = 0.0
                if masked[i] == -1:
                    s = s_val
                dst[i] = (acc + s) / (ti.cast(cnt, ti.f64) + alpha)

    @ti.kernel
    def heat_k(masked: i8, source: f64, alpha: ti.f64, iterations: ti.i32, active: i8, u: f64,
               tmp: f64, h: ti.i32, w: ti.i32, cells: i32, nbr: i32):
        # Only conducting cells (masked <= 0) are ever read by a neighbour, so sweeps 1..T-1
        # run over a list of them, each with its conducting neighbours listed in the order down,
        # up, right, left (the reference's summation order; closed neighbours add nothing). The
        # last sweep runs over every cell of the conducting cells' bounding box grown by one (the
        # only cells that can be non-zero), so the whole field equals a full-grid sweep exactly.
        n_runs = source.shape[0]
        hw = h * w
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            base = n * hw
            for i in range(base, base + hw):
                u[i] = 0.0
                tmp[i] = 0.0
            if active[n] != 0 and iterations > 0:
                s_val = source[n]
                r0 = h
                r1 = -1
                c0 = w
                c1 = -1
                count = 0
                for r in range(h):
                    for c in range(w):
                        i = base + r * w + c
                        if masked[i] <= 0:
                            r0 = ti.min(r0, r)
                            r1 = ti.max(r1, r)
                            c0 = ti.min(c0, c)
                            c1 = ti.max(c1, c)
                            slot = base + count
                            cells[slot] = i
                            k = 0
                            if r + 1 < h:
                                if masked[i + w] <= 0:
                                    nbr[4 * slot + k] = i + w
                                    k += 1
                            if r > 0:
                                if masked[i - w] <= 0:
                                    nbr[4 * slot + k] = i - w
                                    k += 1
                            if c + 1 < w:
                                if masked[i + 1] <= 0:
                                    nbr[4 * slot + k] = i + 1
                                    k += 1
                            if c > 0:
                                if masked[i - 1] <= 0:
                                    nbr[4 * slot + k] = i - 1
                                    k += 1
                            for j in range(k, 4):
                                nbr[4 * slot + j] = -1
                            count += 1
                r0 = ti.max(r0 - 1, 0)
                r1 = ti.min(r1 + 1, h - 1)
                c0 = ti.max(c0 - 1, 0)
                c1 = ti.min(c1 + 1, w - 1)
                # ping-pong: sweep t reads u (t even) or tmp (t odd)
                for t in range(iterations - 1):
                    if t % 2 == 0:
                        _sweep_list(masked, u, tmp, cells, nbr, base, count, s_val, alpha)
                    else:
                        _sweep_list(masked, tmp, u, cells, nbr, base, count, s_val, alpha)
                if (iterations - 1) % 2 == 0:
                    _sweep(masked, u, tmp, base, r0, r1, c0, c1, h, w, s_val, alpha)
                    for r in range(r0, r1 + 1):
                        for c in range(base + r * w + c0, base + r * w + c1 + 1):
                            u[c] = tmp[c]
                else:
                    _sweep(masked, tmp, u, base, r0, r1, c0, c1, h, w, s_val, alpha)

    @ti.func
    def _sweep_list(masked: ti.template(), src: ti.template(), dst: ti.template(), cells: ti.template(),
                    nbr: ti.template(), base, count, s_val, alpha):
        for j in range(count):
            slot = base + j
            i = cells[slot]
            acc = 0.0
            cnt = 0
            for k in ti.static(range(4)):
                l = nbr[4 * slot + k]
                if l >= 0:
                    acc += src[l]
                    cnt += 1
            s = 0.0
            if masked[i] == -1:
                s = s_val
            dst[i] = (acc + s) / (ti.cast(cnt, ti.f64) + alpha)

    @ti.func
    def _fill_unknown(known: ti.template(), ka, kb, hw):
        # known[ka + i] takes known[kb + i] wherever it is unknown (-1)
        for i in range(hw):
            v = known[ka + i]
            if v == -1:
                known[ka + i] = known[kb + i]

    # Cell bitsets (exchange_k, region_merge_k): u64 words, bit j of word k of an agent's set
    # standing for cell 64 k + j of its map; ``nw`` = ceil(H W / 64) words per agent.
    u64 = ti.types.ndarray(dtype=ti.u64, ndim=1)
    AU64 = (np.dtype(np.uint64), 1)

    @ti.func
    def _low_bit(x):
        # the lowest set bit of a non-zero u64 word, and its index
        low = x & (~x + ti.u64(1))
        return low, ti.cast(ti.math.popcnt(low - ti.u64(1)), ti.i32)

    @ti.func
    def _mark_agent(known: ti.template(), unk: ti.template(), ka, ua, cell):
        # cell becomes an agent mark (2) in the map at ka, and leaves its unknown set at ua
        known[ka + cell] = ti.cast(2, ti.i8)
        unk[ua + (cell >> 6)] &= ~(ti.u64(1) << ti.cast(cell & 63, ti.u64))

    @ti.func
    def _window(bits: ti.template(), fb, g):
        # bits g .. g + 63 of the flat bitset at word fb (which has a spare word at its end)
        q = fb + (g >> 6)
        r = g & 63
        x = bits[q] >> ti.cast(r, ti.u64)
        if r != 0:
            x |= bits[q + 1] << ti.cast(64 - r, ti.u64)
        return x

    @ti.kernel
    def exchange_k(known: i8, pos: i32, active: i8, inr: i8, pairs: i32, n_agents: ti.i32,
                   h: ti.i32, w: ti.i32, bits: u64, n_flat: ti.i32):
        # Exactly the reference's pair loop, with every map's unknown cells mirrored in a bitset
        # (``nw`` words per agent, kept equal to the map at every step): the cells a pair (a, b)
        # copies are the words ``unk_a & ~unk_b`` (a does not know, b does), so a pair costs nw
        # word operations plus the cells it really copies; the others would copy -1 onto -1.
        # ``bits``: words 0 .. n_flat - 1 flag the -1 cells of the whole flat ``known`` on entry
        # (bit g: byte g), the next n_flat its 2 cells (both made by numpy, which scans the maps
        # many times faster than a scalar loop), then the agents' unknown sets.
        n_runs = active.shape[0]
        hw = h * w
        nw = (hw + 63) >> 6
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            pairs[n] = 0
            if active[n] != 0:
                nb = n * n_agents * hw
                pb = n * n_agents * 2
                ub = 2 * n_flat + n * n_agents * nw
                # per agent (maps are independent): forget agent marks (2 -> 0, which leaves the
                # unknown cells as they are), take its unknown set, then mark its own cell
                for a in range(n_agents):
                    ka = nb + a * hw
                    ua = ub + a * nw
                    for k in range(nw):
                        c0 = k * 64
                        keep = ~ti.u64(0)
                        if hw - c0 < 64:
                            keep = (ti.u64(1) << ti.cast(hw - c0, ti.u64)) - ti.u64(1)
                        bits[ua + k] = _window(bits, 0, ka + c0) & keep
                        twos = _window(bits, n_flat, ka + c0) & keep
                        while twos != 0:
                            low, j = _low_bit(twos)
                            twos ^= low
                            known[ka + c0 + j] = ti.cast(0, ti.i8)
                    _mark_agent(known, bits, ka, ua, pos[pb + 2 * a] * w + pos[pb + 2 * a + 1])
                count = 0
                for a in range(n_agents):
                    ar = pos[pb + 2 * a]
                    ac = pos[pb + 2 * a + 1]
                    ka = nb + a * hw
                    ua = ub + a * nw
                    for b in range(n_agents):
                        if a != b:
                            br = pos[pb + 2 * b]
                            bc = pos[pb + 2 * b + 1]
                            if inr[(n * n_agents + a) * n_agents + b] != 0:
                                kb = nb + b * hw
                                u_b = ub + b * nw
                                for k in range(nw):
                                    gain = bits[ua + k] & ~bits[u_b + k]
                                    if gain != 0:
                                        bits[ua + k] ^= gain
                                        while gain != 0:
                                            low, j = _low_bit(gain)
                                            gain ^= low
                                            known[ka + k * 64 + j] = known[kb + k * 64 + j]
                                # mark both cells (a's own is 2 already: fills only change
                                # unknown cells), keeping the unknown set in step
                                _mark_agent(known, bits, ka, ua, ar * w + ac)
                                _mark_agent(known, bits, ka, ua, br * w + bc)
                                count += 1
                pairs[n] = count

    @ti.kernel
    def unex_k(known: i8, view_range: ti.i32, out: i32, h: ti.i32, w: ti.i32):
        n_rows = known.shape[0] // w
        ti.loop_config(serialize=serial)
        for t in range(n_rows):
            # one grid row per task: t = n * h + r
            r = t % h
            row = t * w
            # how far each ray may go before it leaves the grid
            lim_d = ti.min(view_range, h - 1 - r)
            lim_u = ti.min(view_range, r)
            for c in range(w):
                lim_r = ti.min(view_range, w - 1 - c)
                lim_l = ti.min(view_range, c)
                i = row + c
                count = 0
                for d in ti.static(range(8)):
                    dr = ti.static((1, -1, 0, 0, 1, 1, -1, -1)[d])
                    dc = ti.static((0, 0, 1, -1, 1, -1, 1, -1)[d])
                    lim = 0
                    if ti.static(dr == 1 and dc == 0):
                        lim = lim_d
                    elif ti.static(dr == -1 and dc == 0):
                        lim = lim_u
                    elif ti.static(dr == 0 and dc == 1):
                        lim = lim_r
                    elif ti.static(dr == 0 and dc == -1):
                        lim = lim_l
                    elif ti.static(dr == 1 and dc == 1):
                        lim = ti.min(lim_d, lim_r)
                    elif ti.static(dr == 1 and dc == -1):
                        lim = ti.min(lim_d, lim_l)
                    elif ti.static(dr == -1 and dc == 1):
                        lim = ti.min(lim_u, lim_r)
                    else:
                        lim = ti.min(lim_u, lim_l)
                    # branch-free walk: a ray that met a wall or an agent stops counting
                    j = i
                    alive = 1
                    for _ in range(lim):
                        j += dr * w + dc
                        v = known[j]
                        count += alive & ti.cast(v == -1, ti.i32)
                        alive = alive & ti.cast(v != 1, ti.i32) & ti.cast(v != 2, ti.i32)
                out[i] = count

    @ti.kernel
    def sense_k(known: i8, truth: i8, pos: i32, agent: ti.i32, view_range: ti.i32, active: i8,
                n_agents: ti.i32, h: ti.i32, w: ti.i32):
        n_runs = active.shape[0]
        hw = h * w
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            if active[n] != 0:
                r0 = pos[(n * n_agents + agent) * 2]
                c0 = pos[(n * n_agents + agent) * 2 + 1]
                ka = (n * n_agents + agent) * hw
                tb = n * hw
                known[ka + r0 * w + c0] = ti.cast(0, ti.i8)
                for d in ti.static(range(8)):
                    dr = ti.static((1, -1, 0, 0, 1, 1, -1, -1)[d])
                    dc = ti.static((0, 0, 1, -1, 1, -1, 1, -1)[d])
                    for k in range(1, view_range + 1):
                        rr = r0 + k * dr
                        cc = c0 + k * dc
                        if not (0 <= rr < h and 0 <= cc < w):
                            break
                        v = truth[tb + rr * w + cc]
                        known[ka + rr * w + cc] = v
                        if v == 1:
                            break

    @ti.kernel
    def group_merge_k(known: i8, members: i8, pos: i32, agent: ti.i32, n_agents: ti.i32, h: ti.i32,
                      w: ti.i32):
        n_runs = members.shape[0] // n_agents
        hw = h * w
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            mb = n * n_agents
            if members[mb + agent] != 0:
                nb = mb * hw
                ka = nb + agent * hw
                for k in range(n_agents):
                    if k != agent and members[mb + k] != 0:
                        _fill_unknown(known, ka, nb + k * hw, hw)
                for i in range(ka, ka + hw):
                    if known[i] == 2:
                        known[i] = ti.cast(0, ti.i8)
                for k in range(n_agents):
                    if members[mb + k] != 0:
                        known[ka + pos[(mb + k) * 2] * w + pos[(mb + k) * 2 + 1]] = ti.cast(2, ti.i8)
                for k in range(n_agents):
                    if k != agent and members[mb + k] != 0:
                        kb = nb + k * hw
                        for i in range(hw):
                            known[kb + i] = known[ka + i]

    @ti.kernel
    def plan_k(known: i8, steps_off: i32, pos: i32, goal: i32, agent: ti.i32, limit: ti.i32,
               active: i8, order: i32, dist: i32, queue: i32, nxt: i32, n_agents: ti.i32,
               h: ti.i32, w: ti.i32, rank: i32, use_rank: ti.i32):
        n_runs = active.shape[0]
        hw = h * w
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            p = (n * n_agents + agent) * 2
            ka = (n * n_agents + agent) * hw
            base = n * hw
            qb = n * (hw + 1)
            sr = pos[p]
            sc = pos[p + 1]
            gr = goal[p]
            gc = goal[p + 1]
            nxt[2 * n] = sr
            nxt[2 * n + 1] = sc
            if active[n] != 0 and (gr != sr or gc != sc):
                for i in range(base, base + hw):
                    dist[i] = -1
                g = gr * w + gc
                dist[base + sr * w + sc] = 0
                queue[qb] = sr * w + sc
                head = 0
                tail = 1
                while head < tail:
                    cell = queue[qb + head]
                    head += 1
                    r = ti.raw_div(cell, w)
                    c = cell - r * w
                    d1 = dist[base + cell] + 1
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
                        # branch-free, as in bfs_k: an out-of-bounds neighbour reads cell itself
                        jc = ti.select(inb, cell + ti.static((1, -1, 0, 0)[k]) * w
                                       + ti.static((0, 0, 1, -1)[k]), cell)
                        v = known[ka + jc]
                        ok = (inb & ti.cast(dist[base + jc] < 0, ti.i32) & ti.cast(v != 1, ti.i32)
                              & ti.cast(v != 2, ti.i32)
                              & ti.cast(limit < 0 or steps_off[ka + jc] <= limit, ti.i32))
                        dist[base + jc] = ti.select(ok, d1, dist[base + jc])
                        queue[qb + tail] = jc
                        tail += ok
                    if dist[base + g] >= 0:
                        break
                # stopping once the goal is reached is safe: every cell one level nearer was
                # reached before it, so the trace-back sees the depths of a full BFS
                fr, fc = prim.trace_back(dist, base, sr, sc, gr, gc, order, rank, base, use_rank,
                                         h, w)
                nxt[2 * n] = fr
                nxt[2 * n + 1] = fc

    @ti.kernel
    def region_merge_k(region: i8, in_range: i8, active: i8, n_agents: ti.i32, hw: ti.i32,
                       bits: u64, n_flat: ti.i32, group: i32):
        # ``bits``: words 0 .. n_flat - 1 hold the whole flat ``region`` as a bitset (made by
        # numpy), then every agent's region as ``nw`` words, kept equal to its region; a union
        # only adds cells, so a member's region is written only where the union gains a cell.
        # ``group`` lists the members of the current group, per run.
        n_runs = active.shape[0]
        nw = (hw + 63) >> 6
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            if active[n] != 0:
                rb = n * n_agents * hw
                ib = n * n_agents * n_agents
                ub = n_flat + n * n_agents * nw
                gb = n * n_agents
                for a in range(n_agents):
                    for k in range(nw):
                        c0 = k * 64
                        keep = ~ti.u64(0)
                        if hw - c0 < 64:
                            keep = (ti.u64(1) << ti.cast(hw - c0, ti.u64)) - ti.u64(1)
                        bits[ub + a * nw + k] = _window(bits, 0, rb + a * hw + c0) & keep
                for i in range(n_agents):
                    # the group of i: i, then in index order every agent in range of every
                    # member so far (i included)
                    group[gb] = i
                    m = 1
                    for k in range(n_agents):
                        if k != i:
                            ok = 1
                            for t in range(m):
                                if in_range[ib + group[gb + t] * n_agents + k] == 0:
                                    ok = 0
                                    break
                            if ok != 0:
                                group[gb + m] = k
                                m += 1
                    if m > 1:
                        for k in range(nw):
                            u = ti.u64(0)
                            for t in range(m):
                                u |= bits[ub + group[gb + t] * nw + k]
                            for t in range(m):
                                j = group[gb + t]
                                new = u & ~bits[ub + j * nw + k]
                                if new != 0:
                                    bits[ub + j * nw + k] = u
                                    while new != 0:
                                        low, c = _low_bit(new)
                                        new ^= low
                                        region[rb + j * hw + k * 64 + c] = ti.cast(1, ti.i8)

    _K.update(
        bfs=_Launcher(bfs_k, (A8, A32, A32, A32, int, int)),
        trace_sums=_Launcher(trace_sums_k, (A32, A32, A32, A64, A32, A32, int, int, int)),
        trace_path=_Launcher(trace_path_k, (A32, A32, A8, A32, A32, int, int)),
        heat=_Launcher(heat_k, (A8, AF, float, int, A8, AF, AF, int, int, A32, A32)),
        exchange=_Launcher(exchange_k, (A8, A32, A8, A8, A32, int, int, int, AU64, int)),
        region_merge=_Launcher(region_merge_k, (A8, A8, A8, int, int, AU64, int, A32)),
        unex=_Launcher(unex_k, (A8, int, A32, int, int)),
        sense=_Launcher(sense_k, (A8, A8, A32, int, int, A8, int, int, int)),
        group_merge=_Launcher(group_merge_k, (A8, A8, A32, int, int, int, int)),
        plan=_Launcher(plan_k, (A8, A32, A32, A32, int, int, A8, A32, A32, A32, A32, int, int, int,
                                A32, int)),
    )
    return _K


def _c(a, dtype):
    return np.ascontiguousarray(a, dtype=dtype)


#: Trace-back orders: the SPEC's (down, up, right, left) and the reference's Dijkstra planner's
#: Dijkstra parent rule, which amounts to the smallest (row, col) predecessor (up, left, right, down).
TRACE_ORDERS = {
    "durl": ((1, 0), (-1, 0), (0, 1), (0, -1)),
    "ulrd": ((-1, 0), (0, -1), (0, 1), (1, 0)),
}


_ORDER_ARRAYS: dict = {}


def _order(order) -> np.ndarray:
    """The trace order as a flat read-only int32 array ``(dr0, dc0, ..., dr3, dc3)``."""
    if isinstance(order, str):
        arr = _ORDER_ARRAYS.get(order)
        if arr is not None:
            return arr
        try:
            steps = TRACE_ORDERS[order]
        except KeyError:
            raise ValueError(f"unknown trace order {order!r} (valid: {', '.join(TRACE_ORDERS)})") from None
        arr = np.ascontiguousarray(steps, dtype=np.int32).reshape(8)
        _ORDER_ARRAYS[order] = arr
        return arr
    return np.array(np.ascontiguousarray(order, dtype=np.int32).reshape(4, 2).reshape(8))


def bfs(passable: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """Breadth-first (wavefront) distances for a batch of grids.

    :param passable: ``(N, H, W)`` non-zero where a cell may be entered.
    :param sources: ``(N, 2)`` start cell per grid; a row below 0 leaves that grid all ``-1``.
    :returns: ``(N, H, W)`` int32 path lengths from the source, ``-1`` where unreachable. The source
        itself is at distance 0 even when it is not passable.
    """
    if _bfs_in_python(np.size(passable)):
        from mazex.kernels.reference import bfs_ref

        return bfs_ref(passable, sources)
    k = _build()
    passable = _c(passable, np.int8)
    n, h, w = passable.shape
    dist = np.empty((n, h, w), dtype=np.int32)
    queue = np.empty(n * (h * w + 1), dtype=np.int32)
    if n:
        k["bfs"](passable.reshape(-1), _c(sources, np.int32).reshape(n * 2), dist.reshape(-1),
                 queue, h, w)
    return dist


def trace_sums(dist: np.ndarray, targets: np.ndarray, values: np.ndarray, order="durl"):
    """Trace shortest paths back from several targets per grid and sum a field along each.

    The trace starts at the target and repeatedly steps to the first neighbour (down, up, right,
    left) whose distance is one less, until the source.

    :param dist: ``(N, H, W)`` distances from :func:`bfs`.
    :param targets: ``(N, K, 2)`` target cells; a row below 0 is skipped.
    :param values: ``(N, H, W)`` integer field summed over every path cell, both ends included.
    :param order: the neighbour order of the trace-back: a key of :data:`TRACE_ORDERS` or four
        ``(dr, dc)`` steps (default the SPEC's down, up, right, left).
    :returns: ``(sums (N, K) int64, first (N, K, 2) int32)``: the sums (0 when unreachable) and the
        first step from the source towards each target (the target itself when adjacent, the source
        when the target is the source, ``-1`` when unreachable).
    """
    k = _build()
    dist = _c(dist, np.int32)
    targets = _c(targets, np.int32)
    n, kk = targets.shape[:2]
    sums = np.zeros((n, kk), dtype=np.int64)
    first = np.full((n, kk, 2), -1, dtype=np.int32)
    if n and kk:
        h, w = dist.shape[1:]
        k["trace_sums"](dist.reshape(-1), targets.reshape(n * kk * 2),
                        _c(values, np.int32).reshape(n * h * w), sums.reshape(-1), first.reshape(-1),
                        _order(order), kk, h, w)
    return sums, first


def trace_path(dist: np.ndarray, targets: np.ndarray, order="durl"):
    """Mark the traced-back shortest path to one target per grid.

    :param dist: ``(N, H, W)`` distances from :func:`bfs`.
    :param targets: ``(N, 2)`` target per grid; a row below 0 gives an empty path.
    :param order: the neighbour order of the trace-back (see :func:`trace_sums`).
    :returns: ``(path (N, H, W) bool, first (N, 2) int32)``: path cells (both ends) and first step.
    """
    k = _build()
    dist = _c(dist, np.int32)
    n, h, w = dist.shape
    path = np.zeros((n, h, w), dtype=np.int8)
    first = np.full((n, 2), -1, dtype=np.int32)
    if n:
        k["trace_path"](dist.reshape(-1), _c(targets, np.int32).reshape(n * 2), path.reshape(-1),
                        first.reshape(-1), _order(order), h, w)
    return path.astype(bool), first


def heat_field(masked: np.ndarray, source: np.ndarray, alpha: float, iterations: int, active=None):
    """The heat-equation potential field by Jacobi sweeps from ``u = 0`` (SPEC section 5).

    ``u'(c) = (sum of u(l) over in-bounds 4-neighbours l with masked(l) <= 0, plus s(c)) /
    (that neighbour count + alpha)`` with ``s(c) = source`` where ``masked(c) == -1``, else 0.

    :param masked: ``(N, H, W)`` masked known map (-1 unknown, 0 free, 1 wall, 2 agent).
    :param source: ``(N,)`` the source strength ``S`` per grid.
    :param alpha: the damping constant ``alpha``.
    :param iterations: number of Jacobi sweeps.
    :param active: optional ``(N,)`` mask; inactive grids are returned as zeros.
    :returns: ``(N, H, W)`` float64 field.
    """
    k = _build()
    masked = _c(masked, np.int8)
    n, h, w = masked.shape
    u = np.empty(n * h * w, dtype=np.float64)
    tmp = np.empty_like(u)
    cells = np.empty(n * h * w, dtype=np.int32)
    nbr = np.empty(4 * n * h * w, dtype=np.int32)
    act = np.ones(n, dtype=np.int8) if active is None else _c(active, np.int8)
    if n:
        k["heat"](masked.reshape(-1), _c(source, np.float64).reshape(n), float(alpha), int(iterations),
                  act.reshape(n), u, tmp, h, w, cells, nbr)
    return u.reshape(n, h, w)


def exchange_maps(known: np.ndarray, pos: np.ndarray, in_range: np.ndarray, active=None) -> np.ndarray:
    """The map exchange of SPEC section 4.5 among the pairs ``in_range`` marks, in place on
    ``known`` (a comm model decides who is in range; this is how knowledge then flows).

    Every agent forgets old agent marks (2 -> 0) and marks its own cell 2; then for every ordered
    pair ``(a, b)``, ``a != b`` (outer loop over ``a``) with ``in_range[n, a, b]``, ``a`` copies
    ``b``'s values into its unknown cells and marks both cells 2.

    :param known: ``(N, A, H, W)`` int8 known maps, modified in place.
    :param pos: ``(N, A, 2)`` agent cells.
    :param in_range: ``(N, A, A)`` bool, which ordered pairs exchange.
    :param active: optional ``(N,)`` mask of grids to process.
    :returns: ``(N,)`` int32 number of ordered pairs that exchanged.
    """
    k = _build()
    if known.dtype != np.int8 or not known.flags.c_contiguous:
        raise TypeError("known must be a C-contiguous int8 array (it is updated in place)")
    n = known.shape[0]
    pairs = np.zeros(n, dtype=np.int32)
    act = np.ones(n, dtype=np.int8) if active is None else _c(active, np.int8)
    if known.size:  # no agents (or no cells): nothing to exchange
        a, h, w = known.shape[1:]
        flat = known.reshape(-1)
        n_flat = flat.size // 64 + 2  # words of a flat bitset, the spare word included
        bits = _flat_bits((flat == -1, flat == 2), n_flat, n * a * ((h * w + 63) // 64))
        k["exchange"](flat, _c(pos, np.int32).reshape(n * a * 2), act.reshape(n),
                      _c(in_range, np.int8).reshape(n * a * a), pairs, a, h, w, bits, n_flat)
    return pairs


def _flat_bits(masks, n_flat: int, extra: int) -> np.ndarray:
    """One uint64 array holding each flat bool mask in turn as a bitset of ``n_flat`` words (bit
    ``g & 63`` of word ``g >> 6``: element ``g``; the last word, at least, spare and zero, for
    ``_window`` in the kernels), then ``extra`` words of scratch."""
    out = np.zeros((len(masks) * n_flat + extra) * 8, dtype=np.uint8)
    for i, m in enumerate(masks):
        packed = np.packbits(m, bitorder="little")
        out[i * n_flat * 8:i * n_flat * 8 + packed.size] = packed
    return out.view("<u8").astype(np.uint64, copy=False)  # no copy on a little-endian machine


def region_merge(region: np.ndarray, in_range: np.ndarray, active: np.ndarray) -> None:
    """Region merging (SPEC section 6), in place on ``region`` ``(N, A, H, W)`` bool.

    In every active run, per agent ``i`` in order: its group starts with ``i`` and adds, in index
    order, every agent in range of ``i`` that is also in range of every member added so far
    (``in_range[n, j, k]``: ``j`` reaches ``k``); every member then holds the union of the group's
    regions (as they are at that point).
    """
    k = _build()
    if region.dtype != np.bool_ or not region.flags.c_contiguous:
        raise TypeError("region must be a C-contiguous bool array (it is updated in place)")
    n, a = region.shape[:2]
    if region.size and a > 1:
        hw = region[0, 0].size
        flat = region.reshape(-1)
        n_flat = flat.size // 64 + 2
        bits = _flat_bits((flat,), n_flat, n * a * ((hw + 63) // 64))
        inr = _c(np.asarray(in_range, dtype=bool), np.int8).reshape(n * a * a)
        k["region_merge"](flat.view(np.int8), inr, _c(active, np.int8).reshape(n), a, hw, bits,
                          n_flat, np.empty(n * a, dtype=np.int32))


def unex(known: np.ndarray, view_range: int) -> np.ndarray:
    """``(N, H, W)`` int32: unknown cells on the 8 rays of length ``view_range`` from each cell
    (the cell itself not counted); a ray stops at a known wall (1), an agent cell (2) or the edge."""
    k = _build()
    known = _c(known, np.int8)
    out = np.zeros(known.shape, dtype=np.int32)
    if known.size:
        h, w = known.shape[1:]
        k["unex"](known.reshape(-1), int(view_range), out.reshape(-1), h, w)
    return out


def sense(known: np.ndarray, truth: np.ndarray, pos: np.ndarray, agent: int, view_range: int,
          active: np.ndarray) -> None:
    """Sensing of SPEC section 3 for agent ``agent`` of every active run, in place on ``known``
    ``(N, A, H, W)``: its own cell becomes free, then along 8 rays up to ``view_range`` cells take
    their true value, a wall ending its ray."""
    k = _build()
    if known.dtype != np.int8 or not known.flags.c_contiguous:
        raise TypeError("known must be a C-contiguous int8 array (it is updated in place)")
    n, a, h, w = known.shape
    if n:
        k["sense"](known.reshape(-1), _c(truth, np.int8).reshape(n * h * w),
                   _c(pos, np.int32).reshape(n * a * 2), int(agent), int(view_range),
                   _c(active, np.int8).reshape(n), a, h, w)


def group_merge(known: np.ndarray, members: np.ndarray, pos: np.ndarray, agent: int) -> None:
    """The goal update's map merge (SPEC section 5) for the group of ``agent``, in place.

    In every run where ``members[n, agent]`` is set: the agent's map takes, cell by cell, the first
    known value among the members' maps in index order (its own first); agent marks are then
    forgotten, every member's cell is marked 2, and every member's map becomes that merged map.
    """
    k = _build()
    if known.dtype != np.int8 or not known.flags.c_contiguous:
        raise TypeError("known must be a C-contiguous int8 array (it is updated in place)")
    n, a, h, w = known.shape
    if n:
        k["group_merge"](known.reshape(-1), _c(members, np.int8).reshape(n * a),
                         _c(pos, np.int32).reshape(n * a * 2), int(agent), a, h, w)


def plan(known: np.ndarray, steps_off: np.ndarray, pos: np.ndarray, goal: np.ndarray, agent: int,
         limit: int | None, active: np.ndarray, order="durl", rank: np.ndarray | None = None) -> np.ndarray:
    """The planning step of SPEC section 4.2 for agent ``agent`` of every active run.

    BFS on the agent's known map from its cell (unknown and free passable; walls, agent marks and
    cells stepped off more than ``limit`` times blocked) up to its goal, then the trace-back in
    ``order``, or, with ``rank`` ``(N, H, W)``, to the nearer neighbour of lowest rank. Returns
    ``(N, 2)`` the next cell: the first step of the path, or the agent's own cell when the goal is
    its own cell, unreachable, or the run inactive.
    """
    k = _build()
    n, a, h, w = known.shape
    nxt = np.empty((n, 2), dtype=np.int32)
    if n:
        dist = np.empty(n * h * w, dtype=np.int32)
        queue = np.empty(n * (h * w + 1), dtype=np.int32)
        k["plan"](_c(known, np.int8).reshape(-1), _c(steps_off, np.int32).reshape(n * a * h * w),
                  _c(pos, np.int32).reshape(n * a * 2), _c(goal, np.int32).reshape(n * a * 2),
                  int(agent), -1 if limit is None else int(limit), _c(active, np.int8).reshape(n),
                  _order(order), dist, queue, nxt.reshape(-1), a, h, w,
                  _NO_RANK if rank is None else _c(rank, np.int32).reshape(n * h * w),
                  0 if rank is None else 1)
    return nxt


_NO_RANK = np.zeros(1, dtype=np.int32)
