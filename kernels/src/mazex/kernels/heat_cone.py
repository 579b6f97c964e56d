"""hedac's heat field at a few cells, computed only where those cells' values can come from.

The hedac selector (SPEC section 5) solves ``T`` Jacobi sweeps of the heat field from ``u = 0``
(:func:`mazex.kernels.heat_field`) and then reads ``u_T`` at no more than the four neighbours of
the agent's cell. :func:`heat_at` returns exactly those values, bit for bit, and skips only work
whose result is known exactly beforehand. With ``open(x)`` for ``masked(x) <= 0``, distances as
path lengths through open cells and ``u_t`` the field after sweep ``t``:

* Backward cone. ``u_T(g)`` reads ``u_{T-1}`` at the open neighbours of ``g``, which read
  ``u_{T-2}`` at theirs, and so on: sweep ``t`` needs ``u_t(x)`` only where ``dist(x) <= T - t``,
  ``dist`` the BFS distance from the targets (an open target at 0, the open neighbours of a closed
  one at 1). A needed cell's open neighbours are needed one sweep earlier, and no cell farther
  than ``T - 1`` (or in another component) is needed at all.
* Forward cone. ``u_t(x) = 0`` exactly while ``x`` is more than ``t - 1`` steps from every source
  (``masked == -1``): ``u_1`` is non-zero only on sources, and an open cell's value becomes
  non-zero only once an open neighbour's has. With ``dsrc`` that distance, a cell is non-zero
  while needed only if ``dsrc + 1 <= T - dist``: the *list*. A needed cell outside it is +0.0 at
  every sweep it is read. ``dsrc + dist`` never decreases along a shortest path from a source, so
  such a path to a listed cell is listed too and a BFS through listed cells gives the true
  ``dsrc``.
* Fixed point. A cell's value changes from one sweep to the next only if an input did, and open
  neighbours differ by at most one in ``dsrc``. So with ``k`` the least ``dsrc`` of a cell the
  previous sweep changed, a cell with ``dsrc < k - 1`` keeps its value, and a sweep that changes
  nothing repeats forever (in float64 the field reaches its fixed point after some 20 to 70
  sweeps, hedac's default is 100).

The list is kept sorted by ``dsrc``; sweep ``t`` updates its window ``k - 1 <= dsrc <= t - 1``
and the sweeps stop at the first that changes nothing; the targets then take one more update. A
listed cell outside the window already holds its value in the ping-pong buffer it is read from
(``u_t = u_{t-1} = u_{t-2}``, or the +0.0 it started with). A window may include a cell no longer
needed (``dist > T - t``); its value is then read by no needed cell. Every value is formed as the
reference forms it: the neighbours' values summed in the order down, up, right, left (+0.0 for a
closed or unlisted neighbour, read from a slot that always holds +0.0), plus the source term,
divided by ``(open neighbour count + alpha)``, in float64 without fast math.

One kernel launch does it all, per run: the masked map (the known map with anti-revisit and
out-of-region cells as walls, padded with a ring of walls), hedac's source strength ``S`` (the
masked map's known cells), whether an unknown cell is reachable from the agent's cell (which
decides hedac's fallback), the cone, the list, the sweeps and the targets' values.
"""

import os
import threading

import numpy as np

from mazex.kernels.runtime import configured_threads, ensure_init

_K: dict = {}

# Workspace, per run. The grid is padded with a ring of walls (G = (H + 2) * (W + 2) cells) so that
# a cell's four neighbours are always at +-(W + 2) and +-1. There are m1 = H * W + K + 1 slots: the
# list (at most H * W), the K targets (slots H * W ...) and the zero slot (m1 - 1). ints: dist and
# slot (G each, grid-indexed), the BFS queue (G + 1), then per slot its cell, its dsrc and the
# first slot of each dsrc level (m1 each) and its neighbours' slots (4 * m1); floats: source term,
# divisor and the two ping-pong buffers (m1 each).
_FLOATS_PER_SLOT = 4


def _int_stride(g: int, m1: int) -> int:
    return 3 * g + 1 + 7 * m1


def _build():
    if _K:
        return _K
    ti = ensure_init()
    from mazex.kernels.ops import _Launcher

    serial = (configured_threads() or os.cpu_count() or 1) == 1
    i8 = ti.types.ndarray(dtype=ti.i8, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    f64 = ti.types.ndarray(dtype=ti.f64, ndim=1)
    A8 = (np.dtype(np.int8), 1)
    A32 = (np.dtype(np.int32), 1)
    AF = (np.dtype(np.float64), 1)

    @ti.func
    def _layout(n, g, m1):
        # offsets of run n's int arrays: dist, slot, queue, cell, ds, lvl, nb (see _int_stride)
        ib = n * (3 * g + 1 + 7 * m1)
        q_o = ib + 2 * g
        cell_o = q_o + g + 1
        ds_o = cell_o + m1
        lvl_o = ds_o + m1
        return ib, ib + g, q_o, cell_o, ds_o, lvl_o, lvl_o + m1

    @ti.func
    def _nb(x, k: ti.template(), wp):
        # neighbour k (down, up, right, left) of padded cell x
        return x + ti.static((1, -1, 0, 0)[k]) * wp + ti.static((0, 0, 1, -1)[k])

    @ti.func
    def _visit(mk: ti.template(), iw: ti.template(), mb, mark_o, q_o, j, d1, tail, unseen):
        # branch-free BFS step into padded cell j: entered when open and iw[mark_o + j] passes
        # ``unseen``; the queue slot is written either way (the queue has one spare slot)
        ok = ti.cast(mk[mb + j] <= 0, ti.i32) & unseen
        iw[mark_o + j] = ti.select(ok, d1, iw[mark_o + j])
        iw[q_o + tail] = j
        return tail + ok

    @ti.func
    def _slot_row(mk: ti.template(), iw: ti.template(), fw: ti.template(), mb, x, s, zero,
                  dist_o, slot_o, nb_o, sv_o, dv_o, s_val, alpha, wp):
        # slot s computes padded cell x: its neighbours' slots (the zero slot where closed or not
        # listed), source term and divisor, as the reference counts them
        cnt = 0
        for k in ti.static(range(4)):
            j = _nb(x, k, wp)
            is_open = ti.cast(mk[mb + j] <= 0, ti.i32)
            listed = (is_open & ti.cast(iw[dist_o + j] >= 0, ti.i32)
                      & ti.cast(iw[slot_o + j] >= 0, ti.i32))
            iw[nb_o + 4 * s + k] = ti.select(listed, iw[slot_o + j], zero)
            cnt += is_open
        fw[sv_o + s] = ti.select(mk[mb + x] == -1, s_val, 0.0)
        fw[dv_o + s] = ti.cast(cnt, ti.f64) + alpha

    @ti.func
    def _update(iw: ti.template(), fw: ti.template(), src, q, s_term, div):
        # the reference's (((((0 + a) + b) + c) + d) + s) / div; 0 + a == a as every value is >= +0
        return (fw[src + iw[q]] + fw[src + iw[q + 1]] + fw[src + iw[q + 2]] + fw[src + iw[q + 3]]
                + s_term) / div

    @ti.kernel
    def heat_at_k(known: i8, blocked: i8, region: i8, here: i32, targets: i32, n_targets: ti.i32,
                  alpha: ti.f64, iterations: ti.i32, active: i8, reach: i8,
                  vals: f64, h: ti.i32, w: ti.i32, mk: i8, iw: i32, fw: f64):
        n_runs = active.shape[0]
        hw = h * w
        wp = w + 2
        g = (h + 2) * wp
        m1 = hw + n_targets + 1
        big_t = iterations
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            reach[n] = ti.cast(0, ti.i8)
            for k in range(n_targets):
                vals[n * n_targets + k] = 0.0
            if active[n] != 0:
                base = n * hw
                mb = n * g
                dist_o, slot_o, q_o, cell_o, ds_o, lvl_o, nb_o = _layout(n, g, m1)
                fb = n * ti.static(_FLOATS_PER_SLOT) * m1
                sv_o = fb
                dv_o = fb + m1
                u_o = fb + 2 * m1

                # the padded masked map, S (its known cells), distances reset
                for i in range(g):
                    mk[mb + i] = ti.cast(1, ti.i8)
                    iw[dist_o + i] = -1
                known_cells = 0
                for r in range(h):
                    for c in range(w):
                        i = base + r * w + c
                        v = ti.cast(1, ti.i8)
                        if region[i] != 0 and blocked[i] == 0:
                            v = known[i]
                        mk[mb + (r + 1) * wp + c + 1] = v
                        known_cells += ti.cast(v >= 0, ti.i32)
                s_val = ti.cast(known_cells, ti.f64)

                # reach: an unknown cell on the masked map connected to the agent's cell through
                # open cells (the agent's cell is the start whatever it holds); visited cells are
                # marked -2, which the cone BFS below treats as unvisited
                h0 = (here[2 * n] + 1) * wp + here[2 * n + 1] + 1
                found = ti.cast(mk[mb + h0] == -1, ti.i32)
                iw[dist_o + h0] = -2
                iw[q_o] = h0
                head = 0
                tail = 1
                while head < tail and found == 0:
                    cell = iw[q_o + head]
                    head += 1
                    for k in ti.static(range(4)):
                        j = _nb(cell, k, wp)
                        t0 = tail
                        tail = _visit(mk, iw, mb, dist_o, q_o, j, -2, tail,
                                      ti.cast(iw[dist_o + j] == -1, ti.i32))
                        found = found | (ti.cast(mk[mb + j] == -1, ti.i32) & (tail - t0))
                reach[n] = ti.cast(found, ti.i8)

                if found != 0:
                    # backward cone: BFS from the targets through open cells, depth <= T - 1;
                    # open targets at 0, then the open neighbours of closed targets at 1
                    tail = 0
                    for k in range(n_targets):
                        tb = 2 * (n * n_targets + k)
                        if targets[tb] >= 0:
                            x = (targets[tb] + 1) * wp + targets[tb + 1] + 1
                            tail = _visit(mk, iw, mb, dist_o, q_o, x, 0, tail,
                                          ti.cast(iw[dist_o + x] < 0, ti.i32))
                    if big_t >= 2:
                        for k in range(n_targets):
                            tb = 2 * (n * n_targets + k)
                            if targets[tb] >= 0:
                                x = (targets[tb] + 1) * wp + targets[tb + 1] + 1
                                if mk[mb + x] > 0:
                                    for kk in ti.static(range(4)):
                                        j = _nb(x, kk, wp)
                                        tail = _visit(mk, iw, mb, dist_o, q_o, j, 1, tail,
                                                      ti.cast(iw[dist_o + j] < 0, ti.i32))
                    head = 0
                    while head < tail:
                        cell = iw[q_o + head]
                        head += 1
                        d1 = iw[dist_o + cell] + 1
                        if d1 <= big_t - 1:
                            for k in ti.static(range(4)):
                                j = _nb(cell, k, wp)
                                tail = _visit(mk, iw, mb, dist_o, q_o, j, d1, tail,
                                              ti.cast(iw[dist_o + j] < 0, ti.i32))
                    cone = tail  # queue[0:cone]: the cone cells

                    # the list, by one BFS from the sources in the cone through listed cells:
                    # a cell joins (its slot: its queue position) when dsrc + 1 <= T - dist and
                    # dsrc <= T - 2. When a slot leaves the queue, every neighbour that will ever
                    # join has joined (its dsrc is at most one more), so its row is final:
                    # neighbour slots (the zero slot where closed or not listed), source term,
                    # divisor and two +0.0 values; lvl[k] is the first slot with dsrc >= k.
                    zero = m1 - 1
                    m = 0
                    for q in range(cone):
                        x = iw[q_o + q]
                        iw[slot_o + x] = -1
                        if mk[mb + x] == -1:
                            iw[slot_o + x] = m
                            iw[cell_o + m] = x
                            iw[ds_o + m] = 0
                            m += 1
                    n_lvl = 0
                    s = 0
                    while s < m:
                        x = iw[cell_o + s]
                        ds = iw[ds_o + s]
                        while n_lvl <= ds:
                            iw[lvl_o + n_lvl] = s
                            n_lvl += 1
                        cnt = 0
                        for k in ti.static(range(4)):
                            j = _nb(x, k, wp)
                            # branch-free: a cell outside the cone (dist < 0) has no slot entry
                            # to trust, so it is read and written back unchanged
                            d_j = iw[dist_o + j]
                            in_cone = ti.cast(d_j >= 0, ti.i32)
                            sl = iw[slot_o + j]
                            join = (in_cone & ti.cast(sl < 0, ti.i32)
                                    & ti.cast(ds + 1 + d_j <= big_t - 1, ti.i32)
                                    & ti.cast(ds + 1 <= big_t - 2, ti.i32))
                            sl = ti.select(join, m, sl)
                            iw[slot_o + j] = sl
                            iw[cell_o + m] = j
                            iw[ds_o + m] = ds + 1
                            m += join
                            listed = in_cone & ti.cast(sl >= 0, ti.i32)
                            iw[nb_o + 4 * s + k] = ti.select(listed, sl, zero)
                            cnt += ti.cast(mk[mb + j] <= 0, ti.i32)
                        fw[sv_o + s] = ti.select(mk[mb + x] == -1, s_val, 0.0)
                        fw[dv_o + s] = ti.cast(cnt, ti.f64) + alpha
                        fw[u_o + s] = 0.0
                        fw[u_o + m1 + s] = 0.0
                        s += 1
                    iw[lvl_o + n_lvl] = m
                    # slots H*W..H*W+K-1: the targets' last update; the zero slot, m1 - 1
                    for k in range(n_targets):
                        tb = 2 * (n * n_targets + k)
                        x = (ti.max(targets[tb], 0) + 1) * wp + ti.max(targets[tb + 1], 0) + 1
                        _slot_row(mk, iw, fw, mb, x, hw + k, zero, dist_o, slot_o, nb_o, sv_o,
                                  dv_o, s_val, alpha, wp)
                    fw[u_o + zero] = 0.0
                    fw[u_o + m1 + zero] = 0.0

                    # sweeps 1..T-1 over the window k_chg - 1 <= dsrc <= t - 1 (see the module doc);
                    # all values are >= +0.0, so _update's a + b + ... is the reference's 0 + a + b + ...
                    last = 0
                    k_chg = 0
                    for t in range(1, big_t):
                        lo = iw[lvl_o + ti.max(k_chg - 1, 0)]
                        hi = iw[lvl_o + ti.min(t, n_lvl)]
                        src = u_o + ((t - 1) % 2) * m1
                        dst = u_o + (t % 2) * m1
                        for j in range(lo, hi):
                            fw[dst + j] = _update(iw, fw, src, nb_o + 4 * j, fw[sv_o + j], fw[dv_o + j])
                        last = t
                        first = hi
                        for j in range(lo, hi):
                            if fw[dst + j] != fw[src + j]:
                                first = j
                                break
                        if first == hi:
                            break  # a fixed point: u_T = ... = u_t
                        k_chg = iw[ds_o + first]
                    # sweep T at the targets, from u_{T-1} = u_last
                    src = u_o + (last % 2) * m1
                    for k in range(n_targets):
                        if targets[2 * (n * n_targets + k)] >= 0:
                            t_s = hw + k
                            vals[n * n_targets + k] = _update(iw, fw, src, nb_o + 4 * t_s,
                                                              fw[sv_o + t_s], fw[dv_o + t_s])

    _K["heat_at"] = _Launcher(heat_at_k, (A8, A8, A8, A32, A32, int, float, int, A8, A8, AF, int,
                                          int, A8, A32, AF))
    return _K


_WORK = threading.local()


def _workspace(n: int, h: int, w: int, k: int):
    """Scratch arrays for ``n`` runs of ``h`` x ``w`` cells and ``k`` targets, kept between calls
    of a thread (the kernels write every entry they read; runs use disjoint parts)."""
    g = (h + 2) * (w + 2)
    m1 = h * w + k + 1
    got = getattr(_WORK, "arrays", None)
    if got is None or got[0] < n or got[1] != (g, m1):
        got = (n, (g, m1), np.empty(n * g, dtype=np.int8),
               np.empty(n * _int_stride(g, m1), dtype=np.int32),
               np.empty(n * _FLOATS_PER_SLOT * m1, dtype=np.float64))
        _WORK.arrays = got
    mk, iw, fw = got[2:]
    return mk[:n * g], iw, fw


def _i8(a) -> np.ndarray:
    """``a`` as a C-contiguous int8 array (a bool array is viewed, not converted)."""
    a = np.ascontiguousarray(a)
    if a.dtype == np.bool_:
        return a.view(np.int8)
    return a if a.dtype == np.int8 else a.astype(np.int8)


def heat_at(known, blocked, region, here, targets, alpha: float, iterations: int, active=None):
    """hedac's heat field at a few cells per grid, bit-identical to the full field.

    The masked map is ``known`` with the ``blocked`` cells and the cells outside ``region`` as
    walls; the source strength ``S`` is its number of known cells (``masked >= 0``). Where an
    unknown cell of the masked map is reachable from ``here`` through open cells (``reach``), the
    values are those of ``heat_field(masked, S, alpha, iterations)`` at ``targets``, bit for bit
    (see the module doc); elsewhere they are 0, as hedac leaves them.

    :param known: ``(N, H, W)`` known maps (-1 unknown, 0 free, 1 wall, 2 agent).
    :param blocked: ``(N, H, W)`` bool, cells turned into walls (hedac's anti-revisit cells).
    :param region: ``(N, H, W)`` bool, the agent's region (cells outside it are walls).
    :param here: ``(N, 2)`` the agent's cell, the start of the reachability test.
    :param targets: ``(N, K, 2)`` cells to evaluate; a cell outside the grid (a row below 0, say)
        is skipped and gets 0.
    :param alpha: the damping constant.
    :param iterations: ``T``, the number of Jacobi sweeps (at least 1).
    :param active: optional ``(N,)`` mask; inactive grids get 0 and ``reach`` False.
    :returns: ``(values (N, K) float64, reach (N,) bool)``.
    """
    if int(iterations) < 1:
        raise ValueError("iterations must be at least 1")
    k = _build()
    known = _i8(known)
    n, h, w = known.shape
    targets = np.array(targets, dtype=np.int32)  # a copy: rows outside the grid are set to -1
    kk = targets.shape[1]
    tr, tc = targets[..., 0], targets[..., 1]
    targets[(tr < 0) | (tr >= h) | (tc < 0) | (tc >= w)] = -1
    here = np.ascontiguousarray(here, dtype=np.int32)
    act = np.ones(n, dtype=np.int8) if active is None else _i8(active).reshape(n)
    hr, hc = here[:, 0], here[:, 1]
    if np.any((act != 0) & ((hr < 0) | (hr >= h) | (hc < 0) | (hc >= w))):
        raise ValueError("an active grid's 'here' lies outside the grid")
    vals = np.empty((n, kk), dtype=np.float64)
    reach = np.empty(n, dtype=np.int8)
    if n:
        hw = h * w
        mk, iw, fw = _workspace(n, h, w, kk)
        k["heat_at"](known.reshape(-1), _i8(blocked).reshape(n * hw), _i8(region).reshape(n * hw),
                     here.reshape(n * 2), targets.reshape(n * kk * 2), kk, float(alpha),
                     int(iterations), act, reach, vals.reshape(-1), h, w, mk, iw, fw)
    return vals, reach.astype(bool)
