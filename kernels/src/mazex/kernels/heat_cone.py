"""The heat-equation potential field at a few cells, computed only where those cells' values can come from.

The heat-equation selector of SPEC section 5 solves ``T`` Jacobi sweeps of the field from ``u = 0``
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
  sweeps; SPEC section 5's default is 100).

The list is kept sorted by ``dsrc``; sweep ``t`` updates its window ``k - 1 <= dsrc <= t - 1``
and the sweeps stop at the first that changes nothing; the targets then take one more update. A
listed cell outside the window already holds its value in the ping-pong buffer it is read from
(``u_t = u_{t-1} = u_{t-2}``, or the +0.0 it started with). A window may include a cell no longer
needed (``dist > T - t``); its value is then read by no needed cell. Every value is formed as the
reference forms it: the neighbours' values summed in the order down, up, right, left (+0.0 for a
closed or unlisted neighbour, read from a slot that always holds +0.0), plus the source term,
divided by ``(open neighbour count + alpha)``, in float64 without fast math.

One kernel launch does it all, per run: the masked map (the known map with anti-revisit and
out-of-region cells as walls, padded with a ring of walls), the source strength ``S`` (the
masked map's known cells), whether an unknown cell is reachable from the agent's cell (which
decides the selector's fallback), the cone, the list, the sweeps and the targets' values.

The selector's whole-run kernel form (in its plugin package) asks the same function only which
neighbour holds the largest value (``decide``, see :func:`heat_funcs`). It first tries a ball of
radius ``LOCAL_RADIUS`` around the targets, with lower and upper bounds of the field (the update
is monotone) and no S: on 30x30 mazes that settles about 75-90% of the calls, most after two or
three sweeps, without the whole grid's masked map, cone and list. A ball that cannot hold an
unknown cell (the nearest lies farther from the agent than the radius plus one) cannot settle
anything, as its lower bounds stay 0, and is skipped. Where the nearest unknown cell lies beyond
the second ball, a third, far ball reaches ``FAR_EXTRA`` levels past it (radius at most
``FAR_MAX``); its values are far below the near balls' absolute rounding margin, so its test
counts rounding relatively, and it settles about 97% of those calls on 30x30 mazes, which
otherwise take the whole computation below. A ball's sweep updates only the cells
whose values can still reach a check before the ball's last sweep (within ``1 + last - t`` of
the targets at sweep ``t``), so each check reads what whole sweeps would give it, bit for
bit. Where the balls leave it open, it stops as soon as a
bound on the remaining change of the values settles the answer: the sup-norm contraction bound,
or, once the leader is ahead at all, the Green bound. That one weighs each cell's change by a
bound of how much of it can still reach the targets, a weight per distance level that falls by
about the field's own decay (1/12 a step in a corridor), and it is relative throughout: each
float value lies within a relative ``(1 +- 6 2**-53)^t`` of the exact iterate. Targets far from
every unknown cell hold values of some ``10^-30 S``, which no bound with an absolute rounding
term, nor one that decays by the contraction factor 4/14 a step, can separate: before it, about
a fifth of these calls ran to the fixed point, some 80 sweeps. Before any of it, a target that is
an earlier one's twin (the same open neighbours and source term: equal bit for bit at every
sweep, so never the answer) is dropped; twins used to run to the fixed point as well. It falls
back on the exact values where no bound settles it. That whole computation builds no masked
map either: the ball's reach search
has already found an unknown cell, so it runs on the unpadded grid (every map holds the grid's
outer ring as walls), reads each cell's masked value from the maps where it needs one, marks the
cone by a visit stamp, and counts ``S`` over the grid only when a source lies in the cone (with
none, every value is 0 whatever ``S`` is). A call then costs the cells within ``T - 1`` of the
targets, not the grid: late in a large run, when the unknown cells are far from most agents, that
was nearly all of the selector's time. ``tests/test_fused.py`` checks that whole runs come out
identical to the exact path's.
"""

import os
import threading

import numpy as np

from mazex.kernels.runtime import configured_threads, ensure_init

# The compiled kernel and its scratch fields: (grid entries, slots, launcher, SNode tree). Built
# on the first call and rebuilt, larger, only when a call needs more scratch than it has.
_K: dict = {}
_LOCK = threading.Lock()  # one call at a time uses the scratch fields
_MIN_ENTRIES = 1 << 16

# Scratch, in Taichi fields rather than ndarray arguments: fields lie at fixed offsets from one
# root pointer, the one load the CPU backend repeats after a store (it cannot prove that a store
# leaves it unchanged), where every ndarray access after a store reloads that argument's data
# pointer; the sweeps run about twice as fast. Run n's part starts at n * (G + 1) of the grid
# fields and at n * m1 of the slot fields. The grid is padded with a ring of walls
# (G = (H + 2) * (W + 2) cells) so that a cell's four neighbours are always at +-(W + 2) and +-1.
# Grid fields: the masked map, dist, slot (G each) and the BFS queue (G + 1). There are
# m1 = H * W + K + 1 slots: the list (at most H * W), the K targets (slots H * W ...) and the zero
# slot (m1 - 1). Slot fields: its cell, the first slot of each dsrc level, its four neighbours'
# slots (one field each, as absolute indices), the source term, the divisor and the two ping-pong
# buffers (u_t in ``ua`` for even t, in ``ub`` for odd t).


#: the local decision's ball radius (path length from the targets) and its most sweeps
LOCAL_RADIUS = 10
LOCAL_SWEEPS = 12
#: the far stage's ball reaches this many levels past the agent's nearest unknown cell, and is
#: tried only up to this radius (see _local)
FAR_EXTRA = 3
FAR_MAX = 40
#: the first stage's ball radius and sweeps (see _local)
FIRST_RADIUS = 3


def heat_funcs(cap_g: int, cap_s: int, part_entries: int = 0):
    """Scratch fields for ``cap_g`` grid entries and ``cap_s`` slots, and ``heat_one``, the
    Taichi function that computes the heat at a few cells of one grid in them (each grid being
    worked on at the same time needs its own part of the scratch). Returns ``(heat_one, tree)``,
    ``tree`` the fields' SNode tree. ``part_entries``: the size of each part, every part starting
    at a multiple of it (as :func:`heat_pool`'s do); ``decide`` needs it.

    ``heat_one(mb, sb, known, kb, blocked, bb, thr, region, rb, hr, hc, targets, tb, n_targets,
    vals, vb, alpha, big_t, h, w, decide)``: the grid's known map at ``known[kb:]``, its blocked
    cells where ``blocked[bb + cell] > thr``, its region at ``region[rb:]``, the agent's cell
    ``(hr, hc)`` (on the grid) and ``n_targets`` targets as (row, col) pairs at ``targets[tb:]``.
    The values go to ``vals[vb:]`` (0 for a target off the grid, all 0 when nothing is
    reachable); it returns 1 when an unknown cell is reachable, else 0. Its scratch: the grid
    entries ``mb .. mb + (H + 2) * (W + 2)`` and the slots ``sb .. sb + H * W + n_targets``.

    With ``decide`` (a compile-time flag) it answers only the selector's question, which target (on the
    grid) holds the largest value, the first of equal ones: ``vals`` then holds 1 there and 0
    elsewhere. It stops sweeping as soon as the answer is certain. The Jacobi update is a
    contraction: with ``rho = 4 / (4 + alpha)`` and ``d_t`` the largest change of sweep ``t``,
    later sweeps move any value by at most ``rho d_t / (1 - rho)``, plus the rounding of each
    remaining sweep (each value is formed by four additions of non-negative terms and one
    division, so within 6 units of 2**-53 of its exact update, the field is below
    ``U = S / alpha``). The targets' next values, formed from ``u_t``, then lie within ``R`` of
    their values at sweep ``T``, ``R = (rho d_t + (T - t + 2) 16 2**-53 U) / (1 - rho)`` (a
    generous bound); once the largest is more than ``2 R`` above every other, it stays the
    largest. The Green bound (``_green_weights``) settles most of the rest. Otherwise (values
    that stay close) the sweeps go on to the fixed point or ``T`` and the answer comes from the
    exact values, as without ``decide``. A single target is the answer without any sweep.
    ``decide`` takes a target that is an earlier one's twin off the grid, in ``targets`` too
    (``_drop_twins``).
    """
    ti = ensure_init()
    fb = ti.FieldsBuilder()

    def field(dtype, size):
        f = ti.field(dtype)
        fb.dense(ti.i, size).place(f)
        return f

    mk = field(ti.i8, cap_g)
    dist, slot, queue = (field(ti.i32, cap_g) for _ in range(3))
    cell, lvl, nb0, nb1, nb2, nb3 = (field(ti.i32, cap_s) for _ in range(6))
    sv, dv, ua, ub = (field(ti.f64, cap_s) for _ in range(4))
    # the local decision's own: visit stamps per grid entry (the last entry of each part of
    # part_entries holds its counter; decide needs parts) and the upper bound's values per slot
    seen = field(ti.i32, cap_g)
    uw = field(ti.f64, cap_s)
    # the refined decision's: each slot's distance from the targets, and per distance the
    # largest change and the largest value
    sd = field(ti.i32, cap_s)
    le, lv = (field(ti.f64, cap_s) for _ in range(2))
    # the Green bound's (see _green_weights): per distance level, the largest weight a listed
    # cell there gets from its neighbours one level nearer, at its own level and one farther,
    # and the weight the targets' rows give it
    w_in, w_same, w_out, w_rows = (field(ti.f64, cap_s) for _ in range(4))
    tree = fb.finalize()

    @ti.func
    def _nb(x, k: ti.template(), wp):
        # neighbour k (down, up, right, left) of padded cell x
        return x + ti.static((1, -1, 0, 0)[k]) * wp + ti.static((0, 0, 1, -1)[k])

    @ti.func
    def _target_rc(targets: ti.template(), tb, k, h, w):
        # target k's (row, col), and whether it lies on the grid
        r = targets[tb + 2 * k]
        c = targets[tb + 2 * k + 1]
        return r, c, r >= 0 and r < h and c >= 0 and c < w

    @ti.func
    def _target(targets: ti.template(), tb, h, w, wp):
        # the padded cell of the target at targets[tb], or -1 when it lies outside the grid
        r, c, on = _target_rc(targets, tb, 0, h, w)
        x = -1
        if on:
            x = (r + 1) * wp + c + 1
        return x

    @ti.func
    def _visit(mb, j, d1, tail, unseen):
        # branch-free BFS step into padded cell j of the run at mb: entered when open and
        # ``unseen``; the queue entry is written either way (the queue has one spare entry)
        ok = ti.cast(mk[mb + j] <= 0, ti.i32) & unseen
        dist[mb + j] = ti.select(ok, d1, dist[mb + j])
        queue[mb + tail] = j
        return tail + ok

    @ti.func
    def _slot_row(mb, sb, x, zero, s_val, alpha, wp):
        # the row of a slot computing padded cell x: its neighbours' slots (the zero slot where
        # closed or not listed), source term and divisor, as the reference counts them
        cnt = 0
        nbs = ti.Vector([zero, zero, zero, zero])
        for k in ti.static(range(4)):
            j = _nb(x, k, wp)
            is_open = ti.cast(mk[mb + j] <= 0, ti.i32)
            listed = (is_open & ti.cast(dist[mb + j] >= 0, ti.i32)
                      & ti.cast(slot[mb + j] >= 0, ti.i32))
            nbs[k] = ti.select(listed, sb + slot[mb + j], zero)
            cnt += is_open
        return nbs, ti.select(mk[mb + x] == -1, s_val, 0.0), ti.cast(cnt, ti.f64) + alpha

    @ti.func
    def _value(u: ti.template(), j):
        # the reference's (((((0 + a) + b) + c) + d) + s) / div at slot j; 0 + a == a as every
        # value is >= +0
        return (u[nb0[j]] + u[nb1[j]] + u[nb2[j]] + u[nb3[j]] + sv[j]) / dv[j]

    @ti.func
    def _four(u_in: ti.template(), u_out: ti.template(), j):
        # slots j..j+3 of one Jacobi update: the four values formed before any is stored (see
        # _sweep), stored, and returned
        a = _value(u_in, j)
        b = _value(u_in, j + 1)
        c = _value(u_in, j + 2)
        d = _value(u_in, j + 3)
        u_out[j] = a
        u_out[j + 1] = b
        u_out[j + 2] = c
        u_out[j + 3] = d
        return a, b, c, d

    @ti.func
    def _sweep(u_in: ti.template(), u_out: ti.template(), lo, hi, track: ti.template()):
        # u_out = one Jacobi update of u_in on slots lo..hi-1; returns the first of them whose
        # value changed (hi if none) and, with track, the largest change (else 0). Four values
        # are formed before any is stored: one reload of the root pointer per four, and the
        # backend packs their sums and divisions into 4-wide operations (each lane in the same
        # order, so the same bits). With track, the changes are taken from the values while
        # they are formed (one pass, four independent maxima: a maximum is exact, so any order
        # gives the same dmax; every value is finite, so no NaN to care for).
        n4 = (hi - lo) // 4
        first = hi
        dmax = 0.0
        if ti.static(track):
            m0 = 0.0
            m1 = 0.0
            m2 = 0.0
            m3 = 0.0
            for q in range(n4):
                j = lo + 4 * q
                a, b, c, d = _four(u_in, u_out, j)
                da = ti.abs(a - u_in[j])
                db = ti.abs(b - u_in[j + 1])
                dc = ti.abs(c - u_in[j + 2])
                dd = ti.abs(d - u_in[j + 3])
                m0 = ti.select(da > m0, da, m0)
                m1 = ti.select(db > m1, db, m1)
                m2 = ti.select(dc > m2, dc, m2)
                m3 = ti.select(dd > m3, dd, m3)
                if first == hi:
                    if da > 0.0 or db > 0.0 or dc > 0.0 or dd > 0.0:
                        first = ti.select(da > 0.0, j, ti.select(db > 0.0, j + 1,
                                                                 ti.select(dc > 0.0, j + 2, j + 3)))
            for j in range(lo + 4 * n4, hi):
                a = _value(u_in, j)
                da = ti.abs(a - u_in[j])
                u_out[j] = a
                m0 = ti.select(da > m0, da, m0)
                if da > 0.0 and first == hi:
                    first = j
            m0 = ti.select(m1 > m0, m1, m0)
            m2 = ti.select(m3 > m2, m3, m2)
            dmax = ti.select(m2 > m0, m2, m0)
        else:
            for q in range(n4):
                j = lo + 4 * q
                a, b, c, d = _four(u_in, u_out, j)
            for j in range(lo + 4 * n4, hi):
                u_out[j] = _value(u_in, j)
            for j in range(lo, hi):
                if u_out[j] != u_in[j]:
                    first = j
                    break
        return first, dmax

    @ti.func
    def _mval_in(known: ti.template(), kb, blocked: ti.template(), bb, thr, region: ti.template(),
                 rb, i):
        # the masked map's value at cell i = r * w + c of the grid: 1 outside the region or
        # blocked, else the known value (no bounds check: a neighbour of an open cell is on the
        # grid, the outer ring being walls on every map)
        v = 1
        if region[rb + i] != 0 and blocked[bb + i] <= thr:
            v = ti.cast(known[kb + i], ti.i32)
        return v

    @ti.func
    def _mval(known: ti.template(), kb, blocked: ti.template(), bb, thr, region: ti.template(),
              rb, r, c, h, w):
        # the masked map's value at (r, c) of the unpadded grid: _mval_in, and 1 off the grid
        v = 1
        if r >= 0 and r < h and c >= 0 and c < w:
            v = _mval_in(known, kb, blocked, bb, thr, region, rb, r * w + c)
        return v

    @ti.func
    def _dir(k):
        # neighbour k's offset (down, up, right, left), for runtime loops (one copy of their
        # body in the kernel: the local decision's loops are many, its compile time grows
        # with each unrolled copy)
        return ti.select(k == 0, 1, ti.select(k == 1, -1, 0)), ti.select(k == 2, 1, ti.select(k == 3, -1, 0))

    @ti.func
    def _local_f(u: ti.template(), j):
        # F at local slot row j (targets' rows too): its neighbours' values down, up, right,
        # left plus the source term, over the divisor
        return (u[nb0[j]] + u[nb1[j]] + u[nb2[j]] + u[nb3[j]] + sv[j]) / dv[j]

    @ti.func
    def _ball_join(mb, sb, st, i, x, r, c, d, v, s_val):
        # cell x = (r, c), at path length d from the targets and of masked value v, joins the
        # ball in slot i (seen this step; its row is written when it leaves the queue, and until
        # then nb0 holds its row number, lvl its column)
        seen[mb + x] = st
        slot[mb + x] = i
        dist[mb + x] = d
        cell[sb + i] = x
        lvl[sb + i] = c
        nb0[sb + i] = r
        sv[sb + i] = ti.select(v == -1, s_val, 0.0)

    @ti.func
    def _local_row(mb, sb, st, j, r, c, zero, bnd, known: ti.template(), kb,
                   blocked: ti.template(), bb, thr, region: ti.template(), rb, s_val, alpha,
                   h, w):
        # slot row j for cell (r, c): a neighbour in the ball is its slot, an open one outside
        # it the boundary slot, a closed one the zero slot; the source term and divisor as the
        # reference counts them (open neighbours only)
        cnt = 0
        for k in range(4):
            dr, dc = _dir(k)
            rr = r + dr
            cc = c + dc
            v = zero
            if _mval(known, kb, blocked, bb, thr, region, rb, rr, cc, h, w) <= 0:
                cnt += 1
                x = rr * w + cc
                v = bnd
                if seen[mb + x] == st:
                    v = sb + slot[mb + x]
            if k == 0:
                nb0[j] = v
            elif k == 1:
                nb1[j] = v
            elif k == 2:
                nb2[j] = v
            else:
                nb3[j] = v
        sv[j] = 0.0
        if _mval(known, kb, blocked, bb, thr, region, rb, r, c, h, w) == -1:  # (1 off the grid)
            sv[j] = s_val
        dv[j] = ti.cast(cnt, ti.f64) + alpha

    @ti.func
    def _g_chain(s):
        # the relative rounding a float value can collect over a chain of s updates, to first
        # order: s g, g = 6 units of 2**-53 (each update four additions of non-negative terms
        # and a division)
        return ti.cast(s, ti.f64) * (6.0 * 1.1102230246251565e-16)

    @ti.func
    def _least_at_end(v, s, big_t):
        # the least the reference's u_T can be where v, a float formed through a chain of s
        # updates, bounds its exact value from below (the reference's own rounding: T sweeps)
        return v * (1.0 - _g_chain(s)) * (1.0 - _g_chain(big_t)) * (1.0 - 1e-9)

    @ti.func
    def _most_at_end(x, big_t):
        # the most the reference's u_T can be where x bounds its exact value from above
        return x * (1.0 + 2.0 * _g_chain(big_t)) * (1.0 + 1e-9)

    @ti.func
    def _local(mb, sb, known: ti.template(), kb, blocked: ti.template(), bb, thr,
               region: ti.template(), rb, hr, hc, targets: ti.template(), tb, n_targets,
               vals: ti.template(), vb, alpha, big_t, h, w):
        # The decision on a ball around the targets, without the whole grid's masked map,
        # cone and list: 1 when it settled the answer (vals written as heat_one's decide
        # writes them, or all 0 when no unknown cell is reachable), 0 when the full
        # computation must run. Bounds, in exact arithmetic: F (the Jacobi update) is
        # monotone, u_t rises from 0 to the fixed point u* <= U = S / alpha. On a ball B of
        # open cells, l_t (from 0, cells outside B held at 0, Jacobi) stays <= u_t, and w_t
        # (from U, cells outside B held at U, in place) stays >= u* >= u_T; so at a target,
        # F(l_t) <= u_T <= F(w_t) for t <= T - 1. Each computed value is within 6 units of
        # 2**-53 of U of its exact update and errors contract by rho, so every float value
        # involved (the reference's u_T included) is within E = 6 2**-53 U / (1 - rho) of its
        # exact value; a target whose lower bound exceeds every other's upper bound by more
        # than 4 E (64 units here) holds the strictly largest value of the reference.
        hw = h * w
        done = 0
        # visit stamps: this call's five (the far stage's ball at st - 4, the full
        # computation's cone at st - 3, which _full reads back from the counter, the reach
        # search's, the first two stages' balls). The part's
        # counter sits at its last grid entry, which no grid's cells reach (a part serves grids
        # of every size, so a counter at a grid-dependent entry could land on another grid's
        # cell stamps); stamps rise until the counter is reset with the whole part
        ci = mb + ti.static(part_entries - 1)
        st = seen[ci] + 5
        if st >= 1 << 30:
            for x in range(ti.static(part_entries)):
                seen[mb + x] = 0
            st = 5
        seen[ci] = st
        st_r = st - 2
        # reach: an unknown cell connected to the agent's cell through open cells (the
        # agent's cell is the start whatever it holds)
        h0 = hr * w + hc
        found = ti.cast(_mval(known, kb, blocked, bb, thr, region, rb, hr, hc, h, w) == -1, ti.i32)
        seen[mb + h0] = st_r
        lvl[sb] = hc
        cell[sb] = hr
        head = 0
        tail = 1
        # src_d: the path length from the agent's cell to the nearest reachable unknown cell
        # (the queue's cells before level_end lie at depth, those after at depth + 1)
        depth = 0
        level_end = 1
        src_d = 0
        while head < tail and found == 0:
            if head == level_end:
                depth += 1
                level_end = tail
            c0 = lvl[sb + head]
            r0 = cell[sb + head]
            head += 1
            src_d = depth + 1
            for k in range(4):
                dr, dc = _dir(k)
                rr = r0 + dr
                cc = c0 + dc
                j = rr * w + cc
                v = _mval_in(known, kb, blocked, bb, thr, region, rb, j)
                if v <= 0:
                    if seen[mb + j] != st_r:
                        seen[mb + j] = st_r
                        lvl[sb + tail] = cc
                        cell[sb + tail] = rr
                        tail += 1
                        if v == -1:
                            found = 1
        n_valid = 0
        best = -1
        seeds_open = 1  # every target on the grid open: each seeds the balls at 0
        for k in range(n_targets):
            r, c, on = _target_rc(targets, tb, k, h, w)
            if on:
                n_valid += 1
                best = k
                if _mval(known, kb, blocked, bb, thr, region, rb, r, c, h, w) > 0:
                    seeds_open = 0
        if found == 0:
            done = 1  # no reachable unknown cell: every value 0 (heat_one's answer)
        elif n_valid <= 1:
            done = 1  # a single target (or none) is the answer without any sweep
            for k in range(n_targets):
                vals[vb + k] = ti.select(k == best, 1.0, 0.0)
        elif big_t >= 3:
            # the field is S times the field with a source term of 1 (the update is linear
            # in the sources, S the same for all), and so are its exact bounds: the decision
            # needs no S, and the margin scales with it
            s_val = 1.0
            u_top = 1.0 / alpha * (1.0 + 1e-6)
            rho = 4.0 / (4.0 + alpha) * (1.0 + 1e-12)
            margin = 64.0 * 1.1102230246251565e-16 * u_top / (1.0 - rho)
            # Two stages: a ball of radius FIRST_RADIUS and as many sweeps, then one of
            # LOCAL_RADIUS and LOCAL_SWEEPS sweeps. A ball's values at the cells within d of
            # the targets after sweep s are those of any larger ball while d + s <= radius + 1
            # (what lies farther has not reached them yet; the in-place w sweep goes outwards
            # in slot order, so it too reaches one level farther a sweep), and the check at
            # sweep t reads cells within 1 of the targets: so the first stage's checks are the
            # second's first FIRST_RADIUS checks, and it settles those calls (about half on
            # 30x30 mazes) on a ball of a few dozen cells. Its answer is exact in any case.
            # A stage can settle nothing when its ball holds no unknown cell: its lower
            # bounds then stay exactly +0.0 and no target's can exceed another's upper bound.
            # An open target is a neighbour of the agent's cell, so a ball seeded by open
            # targets only reaches unknown cells within radius + 1 of the agent's cell: when
            # the nearest is farther (src_d), the stage is skipped; otherwise its sweeps are,
            # when the ball it built holds no unknown cell.
            # A third, far stage runs where the nearest unknown cell lies beyond the second's
            # reach (src_d > LOCAL_RADIUS + 1): a ball FAR_EXTRA levels past it, one sweep more
            # than its radius. Its values are some 12^-src_d of the first stages' (the field
            # falls by about 1/12 a step in a corridor), far below their absolute margin, so
            # its test is relative (below). It settles about 97% of these calls on 30x30
            # mazes, which otherwise take the whole computation (the cone and list of every
            # cell within T - 1, the Green weights, S).
            for stage in range(3):
                radius = ti.select(stage == 0, ti.static(FIRST_RADIUS),
                                   ti.select(stage == 1, ti.static(LOCAL_RADIUS),
                                             src_d + ti.static(FAR_EXTRA)))
                run = 0
                if done == 0:
                    if stage < 2:
                        run = ti.cast(seeds_open == 0 or src_d <= radius + 1, ti.i32)
                    elif src_d > ti.static(LOCAL_RADIUS) + 1 and radius <= ti.static(FAR_MAX):
                        run = ti.cast(radius + 1 <= big_t - 1, ti.i32)
                if run != 0:
                    sweeps = ti.select(stage == 0, ti.static(FIRST_RADIUS),
                                       ti.select(stage == 1, ti.static(LOCAL_SWEEPS), radius + 1))
                    st_b = ti.select(stage == 2, st - 4, st - 1 + stage)  # the stage's ball stamp
                    # the ball: open cells within radius of the targets (open targets at 0, the
                    # open neighbours of closed ones at 1), at most hw - 2 of them; slot = queue
                    # position. The boundary slot (0 below, U above) is the last of the grid's
                    # (hw - 1), the targets' rows at hw + k and the zero slot at hw + n_targets (as
                    # heat_one's). A slot's row is written when it leaves the queue: every neighbour
                    # of a cell inside the radius is found then, and every cell of the ball once the
                    # shell (at the radius) is reached. Until then nb0 holds the cell's row.
                    bnd = sb + hw - 1
                    zero = sb + hw + n_targets
                    n_b = 0
                    n_src = 0  # the ball's unknown cells
                    for k in range(n_targets):
                        r, c, on = _target_rc(targets, tb, k, h, w)
                        if on:
                            x = r * w + c
                            v = _mval(known, kb, blocked, bb, thr, region, rb, r, c, h, w)
                            if v <= 0 and seen[mb + x] != st_b:
                                _ball_join(mb, sb, st_b, n_b, x, r, c, 0, v, s_val)
                                n_b += 1
                                n_src += ti.cast(v == -1, ti.i32)
                    for k in range(n_targets):
                        r, c, on = _target_rc(targets, tb, k, h, w)
                        if on:
                            if _mval(known, kb, blocked, bb, thr, region, rb, r, c, h, w) > 0:
                                for kk in range(4):
                                    dr, dc = _dir(kk)
                                    rr = r + dr
                                    cc = c + dc
                                    v = _mval(known, kb, blocked, bb, thr, region, rb, rr, cc, h, w)
                                    if v <= 0:
                                        x = rr * w + cc
                                        if seen[mb + x] != st_b and n_b < hw - 2:
                                            _ball_join(mb, sb, st_b, n_b, x, rr, cc, 1, v, s_val)
                                            n_b += 1
                                            n_src += ti.cast(v == -1, ti.i32)
                    head = 0
                    top = 0  # the ball's outermost level
                    while head < n_b:
                        q = sb + head
                        x = cell[q]
                        c0 = lvl[q]
                        r0 = nb0[q]
                        d1 = dist[mb + x] + 1
                        head += 1
                        sd[sb + d1 - 1] = head  # (the slots at distance <= d1 - 1, so far)
                        top = d1 - 1
                        if d1 <= radius:
                            cnt = 0
                            n0 = zero
                            n1 = zero
                            n2 = zero
                            n3 = zero
                            for k in range(4):
                                dr, dc = _dir(k)
                                rr = r0 + dr
                                cc = c0 + dc
                                j = x + dr * w + dc
                                v = _mval_in(known, kb, blocked, bb, thr, region, rb, j)
                                nv = zero
                                if v <= 0:
                                    cnt += 1
                                    nv = bnd
                                    if seen[mb + j] == st_b:
                                        nv = sb + slot[mb + j]
                                    elif n_b < hw - 2:
                                        _ball_join(mb, sb, st_b, n_b, j, rr, cc, d1, v, s_val)
                                        nv = sb + n_b
                                        n_b += 1
                                        n_src += ti.cast(v == -1, ti.i32)
                                if k == 0:
                                    n0 = nv
                                elif k == 1:
                                    n1 = nv
                                elif k == 2:
                                    n2 = nv
                                else:
                                    n3 = nv
                            nb0[q] = n0
                            nb1[q] = n1
                            nb2[q] = n2
                            nb3[q] = n3
                            dv[q] = ti.cast(cnt, ti.f64) + alpha
                        else:
                            _local_row(mb, sb, st_b, q, r0, c0, zero, bnd, known, kb, blocked, bb, thr,
                                       region, rb, s_val, alpha, h, w)
                        ua[q] = 0.0
                        ub[q] = 0.0
                        uw[q] = u_top
                    for k in range(n_targets):
                        r, c, on = _target_rc(targets, tb, k, h, w)
                        if on:
                            _local_row(mb, sb, st_b, sb + hw + k, r, c, zero, bnd, known, kb, blocked, bb,
                                       thr, region, rb, s_val, alpha, h, w)
                    ua[bnd] = 0.0
                    ub[bnd] = 0.0
                    uw[bnd] = u_top
                    ua[zero] = 0.0
                    ub[zero] = 0.0
                    uw[zero] = 0.0
                    # Sweep t need update only the cells within 1 + last - t of the targets
                    # (last: the stage's last sweep): a check reads cells within 1 of them,
                    # and a value reaches one level nearer a sweep (w too: its in-place sweep
                    # goes outwards in slot order, which is by distance). The cells farther
                    # out keep stale values that no check reads, so every check is the same
                    # as with whole sweeps, bit for bit. sd[sb + d]: the slots within d.
                    last = ti.min(big_t - 1, sweeps)
                    for t in range(1, ti.min(big_t, sweeps + 1)):
                        if done != 0 or n_src == 0:
                            break
                        n_up = n_b
                        if 1 + last - t < top:
                            n_up = sd[sb + 1 + last - t]
                        # l_t (Jacobi, ping-pong) and w_t (in place)
                        # (one loop: the two are independent; w goes in place, in slot order)
                        if t % 2 == 1:
                            for q in range(n_up):
                                ub[sb + q] = _local_f(ua, sb + q)
                                uw[sb + q] = _local_f(uw, sb + q)
                        else:
                            for q in range(n_up):
                                ua[sb + q] = _local_f(ub, sb + q)
                                uw[sb + q] = _local_f(uw, sb + q)
                        # the targets' bounds: the largest lower bound (the first of equal ones), and
                        # whether it beats every other upper bound by the margin
                        lo_best = -1.0
                        b = -1
                        for k in range(n_targets):
                            r, c, on = _target_rc(targets, tb, k, h, w)
                            if on:
                                lo = 0.0
                                if t % 2 == 1:
                                    lo = _local_f(ub, sb + hw + k)
                                else:
                                    lo = _local_f(ua, sb + hw + k)
                                if lo > lo_best:
                                    lo_best = lo
                                    b = k
                        # The far stage's test is relative, as the Green bound's: a float
                        # value formed through a chain of s updates lies within a relative
                        # (1 +- g)^s of its exact counterpart (g = 6 units of 2**-53; every
                        # term is >= 0, and F(c u) <= c F(u) for c >= 1). That is s = t + 1
                        # for l (Jacobi) at the targets' rows, at most (t + 1) (n_b + 1) for w
                        # (in place: a sweep's chain can run through every slot), and T for the
                        # reference's u_T. So the leader's u_T is at least low, and another's at
                        # most its raised upper bound. The first stages keep the absolute margin.
                        low = 0.0
                        g_w = 0.0
                        if stage == 2:
                            low = _least_at_end(lo_best, t + 1, big_t)
                            g_w = _g_chain(t + 1) * ti.cast(n_b + 1, ti.f64)
                        apart = 1
                        for k in range(n_targets):
                            r, c, on = _target_rc(targets, tb, k, h, w)
                            if k != b and on:
                                up = _local_f(uw, sb + hw + k)
                                if stage == 2:
                                    if not (low > _most_at_end(up * (1.0 + 2.0 * g_w), big_t)):
                                        apart = 0
                                elif not (lo_best - up > margin):
                                    apart = 0
                        if apart != 0:
                            done = 1
                            for k in range(n_targets):
                                vals[vb + k] = ti.select(k == b, 1.0, 0.0)
        return done, found

    @ti.func
    def _refined(sb, m, max_d, rho, dmax, u_max, t, big_t):
        # How far a target's value can still move after sweep t, weighing by distance. With
        # e_s = u_{s+1} - u_s (floats) and d(y) the distance of y from the targets (the cone's),
        # |e_{s+1}(x)| <= rho max |e_s| over x's open neighbours + 3 g V(x), g = 6 units of
        # 2**-53 (each value is its exact update of the previous floats within a relative g:
        # four additions of non-negative terms and a division), V(x) a bound of x's values
        # from sweep t on. Unrolled from the changes of sweep t, E(y) = |u_t(y) - u_{t-1}(y)|:
        # |u_T(g) - u_{t+1}(g)| <= sum_{j>=1} rho^j max_{d <= j} E + 3 g (T - t) sum_{i>=0}
        # rho^i max_{d <= i} V. V(y) <= (u_t(y) + C) (1 + 1e-4) with C = rho (dmax + 2 (t + 1) g
        # u_max) / (1 - rho) the growth the contraction allows (floats within (t + 1) g of the
        # exact iterates, relatively; T g < 1e-4). Every listed slot holds u_t and u_{t-1} in
        # the two buffers (the window's just computed, the others equal or +0.0), a cell not
        # listed is +0.0 while it is needed. The rounding term is doubled (a closed target's
        # own update). Changes and values near the targets are small where the targets are
        # far from every source, which the sup-norm bound cannot see.
        for l in range(max_d + 1):
            le[sb + l] = 0.0
            lv[sb + l] = 0.0
        for q in range(m):
            a = ua[sb + q]
            b = ub[sb + q]
            l = sb + sd[sb + q]
            e = ti.abs(a - b)
            v = ti.max(a, b)
            le[l] = ti.max(le[l], e)
            lv[l] = ti.max(lv[l], v)
        g6 = 6.0 * 1.1102230246251565e-16
        c_grow = rho * (dmax * (1.0 + 1e-9) + 2.0 * ti.cast(t + 1, ti.f64) * g6 * u_max) / (1.0 - rho)
        pe = 0.0
        pv = 0.0
        se = 0.0
        sv_ = 0.0
        r = 1.0
        for l in range(max_d + 1):
            pe = ti.max(pe, le[sb + l])
            pv = ti.max(pv, lv[sb + l])
            if l >= 1:
                se += r * pe
            sv_ += r * (pv + c_grow)
            r *= rho
        # beyond the largest distance the maxima stay: the rest of the series
        se += pe * r / (1.0 - rho)
        sv_ += (pv + c_grow) * r / (1.0 - rho)
        return (se * (1.0 + 1e-9) + 6.0 * g6 * ti.cast(big_t - t + 2, ti.f64) * sv_ * 1.001) * (1.0 + 1e-9)

    @ti.func
    def _row_slot(y, k: ti.template()):
        # slot row y's neighbour slot k (down, up, right, left)
        x = nb0[y]
        if ti.static(k == 1):
            x = nb1[y]
        elif ti.static(k == 2):
            x = nb2[y]
        elif ti.static(k == 3):
            x = nb3[y]
        return x

    @ti.func
    def _row_pair(y, zero):
        # slot row y's neighbour slots other than the zero slot: (how many, the lower, the
        # higher), the last two meaningful when there are at most two
        n = 0
        a = zero
        b = zero
        for k in ti.static(range(4)):
            x = _row_slot(y, k)
            if x != zero:
                n += 1
                if n == 1:
                    a = x
                else:
                    b = x
        return n, ti.min(a, b), ti.max(a, b)

    @ti.func
    def _drop_twins(sb, hw, zero, targets: ti.template(), tb, n_targets, h, w, wp):
        # Takes off the grid (row -1) each target whose row is an earlier target's twin: the
        # same source term and divisor, and the same slots read, at most two of them besides
        # the zero slot (+0.0). A value is ((((down + up) + right) + left) + s) / div: with at
        # most two terms that are not +0.0 every order gives the same sum, so twins hold equal
        # values bit for bit at every sweep (two cells share at most two neighbours). The
        # answer is the first of equal largest values, never a later twin; and without them
        # no bound has to part two values that never part.
        for k2 in range(1, n_targets):
            if _target(targets, tb + 2 * k2, h, w, wp) >= 0:
                y2 = sb + hw + k2
                n2, a2, b2 = _row_pair(y2, zero)
                twin = 0
                for k1 in range(k2):
                    if twin == 0 and n2 <= 2 and _target(targets, tb + 2 * k1, h, w, wp) >= 0:
                        y1 = sb + hw + k1
                        n1, a1, b1 = _row_pair(y1, zero)
                        if n1 == n2 and a1 == a2 and (n2 < 2 or b1 == b2) and sv[y1] == sv[y2] \
                                and dv[y1] == dv[y2]:
                            twin = 1
                if twin != 0:
                    targets[tb + 2 * k2] = -1

    @ti.func
    def _green_weights(sb, m, max_d, n_targets, zero, hw, targets: ti.template(), tb, h, w,
                       alpha):
        # Weights Z_d per distance level d from the targets (in lv), for a bound of how far
        # every target can still rise (_green_rise). The list's sweeps are u_{s+1} = P u_s + b
        # with P >= 0 (P[y][x] = 1 / dv(y) for each listed neighbour x of a listed y), so in
        # exact arithmetic the changes e_s = u_s - u_{s-1} are >= 0 and e_{s+1} = P e_s. A
        # target g's value, its row r_g applied to u_{T-1}, then still rises after sweep t by
        # r_g (u_{T-1} - u_t) <= q e_t, q the solution of q = q0 + q P (q0 the rows' weights
        # 1 / dv(g) at the cells they read, summed over the targets), that is
        # q(y) = q0(y) + sum of q(x) / dv(x) over y's listed neighbours x. Any q' >= q0 + q' P
        # is at least q: here q' is Z_d at every listed cell of level d, from the largest weights per
        # level towards each neighbouring level (a listed neighbour's level differs by at most
        # one), so Z needs (1 - B_d) Z_d >= Q_d + A_d Z_{d-1} + C_d Z_{d+1}. That tridiagonal
        # system is solved with coefficients raised by a relative 1e-6, and each inequality
        # is then checked with the unraised ones and a margin over the check's own rounding.
        # Z falls by about the field's own decay a level (1/12 in a corridor), where a bound
        # by the contraction factor (4/14 a step) falls far slower than the values it must
        # separate. Returns 1 when Z holds, -1 when not (small alpha: a level's system is then
        # not diagonally dominant).
        ok = 1
        # a listed cell's 1 / dv from its divisor (open count + alpha), without a division
        inv0 = 1.0 / alpha
        inv1 = 1.0 / (1.0 + alpha)
        inv2 = 1.0 / (2.0 + alpha)
        inv3 = 1.0 / (3.0 + alpha)
        inv4 = 1.0 / (4.0 + alpha)
        for l in range(max_d + 2):
            w_in[sb + l] = 0.0
            w_same[sb + l] = 0.0
            w_out[sb + l] = 0.0
            w_rows[sb + l] = 0.0
        for q in range(m):
            y = sb + q
            dy = sd[y]
            a = 0.0
            b = 0.0
            c = 0.0
            for k in ti.static(range(4)):
                x = _row_slot(y, k)
                if x != zero:
                    # P[x][y]: y is x's listed neighbour too
                    n_open = ti.cast(dv[x] - alpha + 0.5, ti.i32)
                    wx = ti.select(n_open <= 1, ti.select(n_open == 0, inv0, inv1),
                                   ti.select(n_open == 2, inv2, ti.select(n_open == 3, inv3, inv4)))
                    dx = sd[x]
                    if dx == dy - 1:
                        a += wx
                    elif dx == dy:
                        b += wx
                    elif dx == dy + 1:
                        c += wx
                    else:
                        ok = 0
            w_in[sb + dy] = ti.max(w_in[sb + dy], a)
            w_same[sb + dy] = ti.max(w_same[sb + dy], b)
            w_out[sb + dy] = ti.max(w_out[sb + dy], c)
        for k in range(n_targets):
            r, c, on = _target_rc(targets, tb, k, h, w)
            if on:
                t_s = sb + hw + k
                for kk in ti.static(range(4)):
                    x = _row_slot(t_s, kk)
                    if x != zero:
                        w_rows[sb + sd[x]] += 1.0 / dv[t_s]
        # Thomas's algorithm: forward (le: gamma_d, lv: the right-hand side), then back (lv: Z)
        up = 1.0 + 1e-6
        gam = 0.0
        rhs = 0.0
        for d in range(max_d + 1):
            if ok != 0:
                den = 1.0 - w_same[sb + d] * up - w_in[sb + d] * up * gam
                if den < 1e-3:
                    ok = 0
                else:
                    gam = w_out[sb + d] * up / den
                    rhs = (w_rows[sb + d] * up + w_in[sb + d] * up * rhs) / den
                    le[sb + d] = gam
                    lv[sb + d] = rhs
        if ok != 0:
            z = 0.0
            lb = max_d
            while lb >= 0:
                z = lv[sb + lb] + le[sb + lb] * z
                lv[sb + lb] = z
                lb -= 1
            lv[sb + max_d + 1] = 0.0
            for d in range(max_d + 1):
                z_in = 0.0
                if d >= 1:
                    z_in = lv[sb + d - 1]
                terms = (w_rows[sb + d] + w_in[sb + d] * z_in + w_same[sb + d] * lv[sb + d]
                         + w_out[sb + d] * lv[sb + d + 1])
                if not (lv[sb + d] - terms >= 1e-9 * (lv[sb + d] + terms)):
                    ok = 0
        return ti.select(ok != 0, 1, -1)

    @ti.func
    def _green_rise(sb, m, max_d, t):
        # An upper bound of every target's rise from u_{t+1} to u_T in exact arithmetic:
        # sum_y Z_{d(y)} E(y) (_green_weights), E(y) a bound of the exact change e_t(y) from the
        # floats u_t, u_{t-1} in the two buffers. Each float value lies within a relative
        # (1 +- g)^s of the exact iterate u_s, g = 6 units of 2**-53: a value is its exact
        # update of the previous floats within a relative g (four additions of non-negative
        # terms and a division), and F(c u) <= c F(u) for c >= 1 (>= for c <= 1), F monotone.
        # So e_t <= |u_t - u_{t-1}| + 3 t g max(u_t, u_{t-1}).
        for l in range(max_d + 1):
            le[sb + l] = 0.0
        slack = 3.0 * ti.cast(t, ti.f64) * 6.0 * 1.1102230246251565e-16
        for q in range(m):
            a = ua[sb + q]
            b = ub[sb + q]
            l = sb + sd[sb + q]
            le[l] += ti.abs(a - b) + slack * ti.max(a, b)
        rise = 0.0
        for l in range(max_d + 1):
            rise += lv[sb + l] * le[sb + l]
        return rise * (1.0 + 1e-9)

    @ti.func
    def _open_at(lazy: ti.template(), mb, j, known: ti.template(), kb, blocked: ti.template(),
                 bb, thr, region: ti.template(), rb):
        # 1 when cell j is open: the padded masked map's entry, or with lazy the masked value
        # read from the maps (j on the unpadded grid: a neighbour of an open cell always is)
        o = 0
        if ti.static(lazy):
            o = ti.cast(_mval_in(known, kb, blocked, bb, thr, region, rb, j) <= 0, ti.i32)
        else:
            o = ti.cast(mk[mb + j] <= 0, ti.i32)
        return o

    @ti.func
    def _cone_join(lazy: ti.template(), mb, st_c, j, d, v, tail):
        # cell j, open with masked value v, joins the cone at distance d from the targets
        dist[mb + j] = d
        queue[mb + tail] = j
        if ti.static(lazy):
            seen[mb + j] = st_c
            mk[mb + j] = ti.cast(v, ti.i8)
        return tail + 1

    @ti.func
    def _in_cone(lazy: ti.template(), mb, st_c, j):
        # 1 when cell j is in the cone: this call's stamp (lazy), or a distance >= 0
        o = 0
        if ti.static(lazy):
            o = ti.cast(seen[mb + j] == st_c, ti.i32)
        else:
            o = ti.cast(dist[mb + j] >= 0, ti.i32)
        return o

    @ti.func
    def _masked_known_cells(known: ti.template(), kb, blocked: ti.template(), bb, thr,
                            region: ti.template(), rb, hw):
        # S: the masked map's known cells, every cell of the grid but the unknown ones in the
        # region and not blocked (a cell outside the region or blocked is a wall there)
        n = hw
        for i in range(hw):
            if region[rb + i] != 0 and blocked[bb + i] <= thr:
                n -= ti.cast(known[kb + i] == -1, ti.i32)
        return n

    @ti.func
    def _target_row(mb, sb, st_c, t_s, r, c, zero, s_val, alpha, known: ti.template(), kb,
                    blocked: ti.template(), bb, thr, region: ti.template(), rb, h, w):
        # the lazy form's target row at slot t_s for on-grid target (r, c), as _slot_row
        # forms it on the padded map (off the grid is closed)
        cnt = 0
        nbs = ti.Vector([zero, zero, zero, zero])
        for k in ti.static(range(4)):
            rr = r + ti.static((1, -1, 0, 0)[k])
            cc = c + ti.static((0, 0, 1, -1)[k])
            if _mval(known, kb, blocked, bb, thr, region, rb, rr, cc, h, w) <= 0:
                cnt += 1
                j = rr * w + cc
                if seen[mb + j] == st_c and slot[mb + j] >= 0:
                    nbs[k] = sb + slot[mb + j]
        nb0[t_s] = nbs[0]
        nb1[t_s] = nbs[1]
        nb2[t_s] = nbs[2]
        nb3[t_s] = nbs[3]
        sv[t_s] = ti.select(_mval(known, kb, blocked, bb, thr, region, rb, r, c, h, w) == -1,
                            s_val, 0.0)
        dv[t_s] = ti.cast(cnt, ti.f64) + alpha

    @ti.func
    def _full(mb, sb, known: ti.template(), kb, blocked: ti.template(), bb, thr,
              region: ti.template(), rb, hr, hc, targets: ti.template(), tb, n_targets,
              vals: ti.template(), vb, alpha, big_t, h, w, decide: ti.template()):
        # heat_one's whole computation (see heat_funcs). With decide it follows _local, which
        # found an unknown cell reachable: it then works on the unpadded grid and builds no
        # masked map (each cell's masked value is read from the maps where needed, the cone
        # marked by a visit stamp, S counted only when a source lies in the cone), so a call
        # costs the cells within T - 1 of the targets, not the grid
        lazy = ti.static(decide)
        hw = h * w
        wp = w + 2
        ws = wp  # the row stride of the cells' numbering
        if ti.static(lazy):
            ws = w
        m1 = hw + n_targets + 1
        for k in range(n_targets):
            vals[vb + k] = 0.0
        found = 1
        s_val = 0.0
        st_c = 0  # the cone's visit stamp (lazy: the one _local left for it)
        if ti.static(lazy):
            st_c = seen[mb + ti.static(part_entries - 1)] - 3
        else:
            # the padded masked map, S (its known cells), distances reset
            known_cells = 0
            for pr in range(h + 2):
                for pc in range(wp):
                    v = ti.cast(1, ti.i8)
                    if pr >= 1 and pr <= h and pc >= 1 and pc <= w:
                        i = (pr - 1) * w + pc - 1
                        if region[rb + i] != 0 and blocked[bb + i] <= thr:
                            v = known[kb + i]
                        known_cells += ti.cast(v >= 0, ti.i32)
                    mk[mb + pr * wp + pc] = v
                    dist[mb + pr * wp + pc] = -1
            s_val = ti.cast(known_cells, ti.f64)

            # reach: an unknown cell on the masked map connected to the agent's cell through
            # open cells (the agent's cell is the start whatever it holds); visited cells are
            # marked -2, which the cone BFS below treats as unvisited
            h0 = (hr + 1) * wp + hc + 1
            found = ti.cast(mk[mb + h0] == -1, ti.i32)
            dist[mb + h0] = -2
            queue[mb] = h0
            head = 0
            tail = 1
            while head < tail and found == 0:
                x = queue[mb + head]
                head += 1
                for k in ti.static(range(4)):
                    j = _nb(x, k, wp)
                    t0 = tail
                    tail = _visit(mb, j, -2, tail, ti.cast(dist[mb + j] == -1, ti.i32))
                    found = found | (ti.cast(mk[mb + j] == -1, ti.i32) & (tail - t0))

        if found != 0:
            # backward cone: BFS from the targets through open cells, depth <= T - 1;
            # open targets at 0, then the open neighbours of closed targets at 1
            tail = 0
            for k in range(n_targets):
                r, c, on = _target_rc(targets, tb, k, h, w)
                if on:
                    x = (r + 1) * wp + c + 1
                    if ti.static(lazy):
                        x = r * w + c
                    v = _mval(known, kb, blocked, bb, thr, region, rb, r, c, h, w)
                    if v <= 0 and _in_cone(lazy, mb, st_c, x) == 0:
                        tail = _cone_join(lazy, mb, st_c, x, 0, v, tail)
            if big_t >= 2:
                for k in range(n_targets):
                    r, c, on = _target_rc(targets, tb, k, h, w)
                    if on and _mval(known, kb, blocked, bb, thr, region, rb, r, c, h, w) > 0:
                        for kk in ti.static(range(4)):
                            rr = r + ti.static((1, -1, 0, 0)[kk])
                            cc = c + ti.static((0, 0, 1, -1)[kk])
                            v = _mval(known, kb, blocked, bb, thr, region, rb, rr, cc, h, w)
                            if v <= 0:
                                j = (rr + 1) * wp + cc + 1
                                if ti.static(lazy):
                                    j = rr * w + cc
                                if _in_cone(lazy, mb, st_c, j) == 0:
                                    tail = _cone_join(lazy, mb, st_c, j, 1, v, tail)
            head = 0
            while head < tail:
                x = queue[mb + head]
                head += 1
                d1 = dist[mb + x] + 1
                if d1 <= big_t - 1:
                    for k in ti.static(range(4)):
                        j = _nb(x, k, ws)
                        if ti.static(lazy):
                            v = _mval_in(known, kb, blocked, bb, thr, region, rb, j)
                            if v <= 0 and seen[mb + j] != st_c:
                                tail = _cone_join(lazy, mb, st_c, j, d1, v, tail)
                        else:
                            tail = _visit(mb, j, d1, tail, ti.cast(dist[mb + j] < 0, ti.i32))
            cone = tail  # queue[0:cone]: the cone cells

            # the list, by one BFS from the sources in the cone through listed cells:
            # a cell joins (its slot: its queue position) when dsrc + 1 <= T - dist and
            # dsrc <= T - 2. When a slot leaves the queue, every neighbour that will ever
            # join has joined (its dsrc is at most one more), so its row is final:
            # neighbour slots (the zero slot where closed or not listed), source term,
            # divisor and two +0.0 values; lvl[k] is the first slot with dsrc >= k (the
            # slots of level k + 1 have all joined once level k is reached).
            zero = sb + m1 - 1
            m = 0
            for q in range(cone):
                x = queue[mb + q]
                slot[mb + x] = -1
                if mk[mb + x] == -1:
                    slot[mb + x] = m
                    cell[sb + m] = x
                    m += 1
            if ti.static(lazy):
                if m > 0:  # no source in the cone: every value is 0 whatever S is
                    s_val = ti.cast(_masked_known_cells(known, kb, blocked, bb, thr, region, rb,
                                                        hw), ti.f64)
            n_lvl = 0
            max_d = 0  # the largest distance from the targets of a listed cell
            end = 0  # the end of level n_lvl - 1
            s = 0
            while s < m:
                if s == end:
                    lvl[sb + n_lvl] = s
                    n_lvl += 1
                    end = m
                x = cell[sb + s]
                ds = n_lvl - 1
                if ti.static(decide):
                    sd[sb + s] = dist[mb + x]
                    max_d = ti.max(max_d, dist[mb + x])
                cnt = 0
                nbs = ti.Vector([zero, zero, zero, zero])
                for k in ti.static(range(4)):
                    j = _nb(x, k, ws)
                    # branch-free: a cell outside the cone has no slot entry to trust, so it
                    # is read and written back unchanged
                    d_j = dist[mb + j]
                    in_cone = _in_cone(lazy, mb, st_c, j)
                    sl = slot[mb + j]
                    join = (in_cone & ti.cast(sl < 0, ti.i32)
                            & ti.cast(ds + 1 + d_j <= big_t - 1, ti.i32)
                            & ti.cast(ds + 1 <= big_t - 2, ti.i32))
                    sl = ti.select(join, m, sl)
                    slot[mb + j] = sl
                    cell[sb + m] = j
                    m += join
                    listed = in_cone & ti.cast(sl >= 0, ti.i32)
                    nbs[k] = ti.select(listed, sb + sl, zero)
                    cnt += _open_at(lazy, mb, j, known, kb, blocked, bb, thr, region, rb)
                nb0[sb + s] = nbs[0]
                nb1[sb + s] = nbs[1]
                nb2[sb + s] = nbs[2]
                nb3[sb + s] = nbs[3]
                sv[sb + s] = ti.select(mk[mb + x] == -1, s_val, 0.0)
                dv[sb + s] = ti.cast(cnt, ti.f64) + alpha
                ua[sb + s] = 0.0
                ub[sb + s] = 0.0
                s += 1
            lvl[sb + n_lvl] = m
            # slots H*W..H*W+K-1: the targets' last update; the zero slot, m1 - 1
            for k in range(n_targets):
                t_s = sb + hw + k
                if ti.static(lazy):
                    r, c, on = _target_rc(targets, tb, k, h, w)
                    if on:
                        _target_row(mb, sb, st_c, t_s, r, c, zero, s_val, alpha, known, kb,
                                    blocked, bb, thr, region, rb, h, w)
                else:
                    x = _target(targets, tb + 2 * k, h, w, wp)
                    nbs, s_t, div = _slot_row(mb, sb, ti.max(x, wp + 1), zero, s_val, alpha,
                                              wp)
                    nb0[t_s] = nbs[0]
                    nb1[t_s] = nbs[1]
                    nb2[t_s] = nbs[2]
                    nb3[t_s] = nbs[3]
                    sv[t_s] = s_t
                    dv[t_s] = div
            ua[zero] = 0.0
            ub[zero] = 0.0

            # with decide: the target that will hold the largest value, as soon as that is
            # certain (see decide_bound); a single target needs no sweep at all
            decided = 0
            best = -1
            if ti.static(decide):
                _drop_twins(sb, hw, zero, targets, tb, n_targets, h, w, wp)
                n_valid = 0
                for k in range(n_targets):
                    if _target(targets, tb + 2 * k, h, w, wp) >= 0:
                        n_valid += 1
                        best = k
                if n_valid <= 1:
                    decided = 1
            rho = 4.0 / (4.0 + alpha) * (1.0 + 1e-12)
            u_max = s_val / alpha * (1.0 + 1e-6)
            # sweeps 1..T-1 over the window k_chg - 1 <= dsrc <= t - 1 (see the module doc)
            last = 0
            k_chg = 0
            next_check = 4  # the first sweep the distance-weighted bounds may be tried
            green = 0  # the Green bound's weights: 0 not made yet, 1 made, -1 they do not hold
            for t in range(1, big_t):
                if decided != 0:
                    break
                lo = sb + lvl[sb + ti.max(k_chg - 1, 0)]
                hi = sb + lvl[sb + ti.min(t, n_lvl)]
                first = hi
                dmax = 0.0
                if t % 2 == 1:
                    first, dmax = _sweep(ua, ub, lo, hi, decide)
                else:
                    first, dmax = _sweep(ub, ua, lo, hi, decide)
                last = t
                if first == hi:
                    break  # a fixed point: u_T = ... = u_t
                if ti.static(decide):
                    # the targets' next values from u_t, and how far they can still move
                    bound = (rho * dmax * (1.0 + 1e-9) + ti.cast(big_t - t + 2, ti.f64) * 16.0
                             * 1.1102230246251565e-16 * u_max) / (1.0 - rho)
                    vb_best = -1.0
                    b = -1
                    for k in range(n_targets):
                        if _target(targets, tb + 2 * k, h, w, wp) >= 0:
                            v = 0.0
                            if t % 2 == 1:
                                v = _value(ub, sb + hw + k)
                            else:
                                v = _value(ua, sb + hw + k)
                            vals[vb + k] = v
                            if v > vb_best:
                                vb_best = v
                                b = k
                    apart = 1
                    gap = 1e300
                    for k in range(n_targets):
                        if k != b and _target(targets, tb + 2 * k, h, w, wp) >= 0:
                            gap = ti.min(gap, vb_best - vals[vb + k])
                            if not (vb_best - vals[vb + k] > 2.0 * bound):
                                apart = 0
                    if apart == 0 and gap > 0.0 and t >= next_check:
                        # tried once the leader is ahead at all, then every third sweep: the
                        # Green bound (_green_weights), or where its weights do not hold the
                        # refined one (_refined), which weighs each change and value by the
                        # contraction factor to the power of its distance from the targets
                        next_check = t + 3
                        if green == 0:
                            green = _green_weights(sb, m, max_d, n_targets, zero, hw, targets,
                                                   tb, h, w, alpha)
                        apart = 1
                        if green > 0:
                            # the leader's float value at T is at least its value now, less the
                            # rounding of sweeps t + 1 .. T; another's at most its value now plus
                            # its exact rise, plus the same rounding
                            rise = _green_rise(sb, m, max_d, t)
                            low = _least_at_end(vb_best, t + 1, big_t)
                            for k in range(n_targets):
                                if k != b and _target(targets, tb + 2 * k, h, w, wp) >= 0:
                                    high = _most_at_end(vals[vb + k] * (1.0 + 2.0 * _g_chain(t + 1))
                                                        + rise, big_t)
                                    if not (low > high):
                                        apart = 0
                        else:
                            bound2 = _refined(sb, m, max_d, rho, dmax, u_max, t, big_t)
                            for k in range(n_targets):
                                if k != b and _target(targets, tb + 2 * k, h, w, wp) >= 0:
                                    if not (vb_best - vals[vb + k] > 2.0 * bound2):
                                        apart = 0
                    if apart != 0:
                        decided = 1
                        best = b
                # k_chg: the level of slot first, at or above the window's lowest
                k_chg = ti.max(k_chg - 1, 0)
                while lvl[sb + k_chg + 1] <= first - sb:
                    k_chg += 1
            if decided != 0:
                # the decision only: 1 at the target that will hold the largest value
                for k in range(n_targets):
                    vals[vb + k] = ti.select(k == best, 1.0, 0.0)
            else:
                # sweep T at the targets, from u_{T-1} = u_last (the others keep their +0.0;
                # a decision's interim values were written at targets only)
                for k in range(n_targets):
                    if _target(targets, tb + 2 * k, h, w, wp) >= 0:
                        t_s = sb + hw + k
                        v = 0.0
                        if last % 2 == 0:
                            v = _value(ua, t_s)
                        else:
                            v = _value(ub, t_s)
                        vals[vb + k] = v
        return found

    @ti.func
    def heat_one(mb, sb, known: ti.template(), kb, blocked: ti.template(), bb, thr,
                 region: ti.template(), rb, hr, hc, targets: ti.template(), tb, n_targets,
                 vals: ti.template(), vb, alpha, big_t, h, w, decide: ti.template()):
        for k in range(n_targets):
            vals[vb + k] = 0.0
        found = 0
        full = 1
        if ti.static(decide):
            ti.static_assert(part_entries > 0, "decide needs the scratch in parts (heat_pool)")
            # first the decision on a ball around the targets (_local); the whole
            # computation only where that leaves it open
            done, found = _local(mb, sb, known, kb, blocked, bb, thr, region, rb, hr, hc,
                                 targets, tb, n_targets, vals, vb, alpha, big_t, h, w)
            full = 1 - done
        if full != 0:
            found = _full(mb, sb, known, kb, blocked, bb, thr, region, rb, hr, hc, targets, tb,
                          n_targets, vals, vb, alpha, big_t, h, w, decide)
        return found

    return heat_one, tree


#: a whole-run kernel holds each run's heat scratch in a part of one of these sizes (grid entries
#: and as many slots, about 130 bytes an entry): the smallest that holds the grid's
#: (H + 2) * (W + 2) + 1 entries, so about 179 x 179, 360 x 360, 722 x 722 and 1022 x 1022 cells.
#: Each size is its own compiled kernel and scratch, made on first use.
HEAT_SLOTS = (1 << 15, 1 << 17, 1 << 19, 1 << 20)
#: the smallest part (the one every grid up to about 179 x 179 uses)
HEAT_SLOT = HEAT_SLOTS[0]
_POOLS: dict = {}


def heat_slot_for(h: int, w: int, sizes: tuple[int, ...] = HEAT_SLOTS) -> int | None:
    """The smallest of ``sizes`` whose part holds an ``h x w`` grid, or ``None``."""
    need = (h + 2) * (w + 2) + 1
    return next((s for s in sizes if need <= s), None)


def heat_pool(n_parts: int, part_entries: int = HEAT_SLOT):
    """Heat scratch of ``n_parts`` parts of ``part_entries`` entries (one of :data:`HEAT_SLOTS`)
    for kernels that work on several grids at once, built once per part count and size:
    ``(heat_one, busy)``, ``busy`` an int32 field with one flag per part (``acquire_part``/
    ``release_part`` in the kernel, or one part per launch when it runs serially). Launches
    that share the pool must not overlap."""
    _first_trees()
    got = _POOLS.get((n_parts, part_entries))
    if got is None:
        ti = ensure_init()
        heat_one, _ = heat_funcs(n_parts * part_entries, n_parts * part_entries, part_entries)
        fb = ti.FieldsBuilder()  # a tree of its own, not the default root (see _first_trees)
        busy = ti.field(ti.i32)
        fb.dense(ti.i, n_parts).place(busy)
        fb.finalize()
        got = _POOLS[(n_parts, part_entries)] = (heat_one, busy)
    return got


_FIRST: list = []  # not empty once the process made its first heat scratch (_first_trees)


def _first_trees() -> None:
    """Make the heat scratch a process uses first, always in one order and before any other:
    the smallest part's pool for this thread mode (one part with one thread, else one a thread,
    as the whole-run kernels take it), then heat_at's smallest scratch. Taichi's kernel cache
    keys a kernel by its code, which names the fields it reads by SNode ids, numbered in the
    order a process makes its fields (after the default root, which ``ensure_init`` makes
    first). Made as each use came, a sweep worker that had run other selectors (or the step
    path) first numbered the heat selector's whole-run kernel's fields differently from
    ``make``'s warm-up, and compiled it again: minutes in every worker of every study."""
    if _FIRST:
        return
    from mazex.kernels.frame import n_threads  # the whole-run kernels' part count

    _FIRST.append(True)
    ensure_init()  # (the thread mode is Taichi's once started)
    heat_pool(n_threads(), HEAT_SLOT)
    with _LOCK:
        _build(0, 0)


def _build(n_grid: int, n_slot: int):
    """The kernel launcher, with scratch fields for at least ``n_grid`` grid entries and
    ``n_slot`` slots (callers hold ``_LOCK``)."""
    got = _K.get("heat_at")
    if got is not None and got[0] >= n_grid and got[1] >= n_slot:
        return got[2]
    ti = ensure_init()
    from mazex.kernels.ops import _Launcher

    cap_g, cap_s = max(n_grid, _MIN_ENTRIES), max(n_slot, _MIN_ENTRIES)
    if got is not None:
        cap_g, cap_s = max(cap_g, 2 * got[0]), max(cap_s, 2 * got[1])
        _K.clear()
        got[3].destroy()
    heat_one, tree = heat_funcs(cap_g, cap_s)
    serial = (configured_threads() or os.cpu_count() or 1) == 1
    i8 = ti.types.ndarray(dtype=ti.i8, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    f64 = ti.types.ndarray(dtype=ti.f64, ndim=1)
    A8 = (np.dtype(np.int8), 1)
    A32 = (np.dtype(np.int32), 1)
    AF = (np.dtype(np.float64), 1)

    @ti.kernel
    def heat_at_k(known: i8, blocked: i8, region: i8, here: i32, targets: i32, n_targets: ti.i32,
                  alpha: ti.f64, iterations: ti.i32, active: i8, reach: i8, vals: f64,
                  h: ti.i32, w: ti.i32):
        n_runs = active.shape[0]
        hw = h * w
        g = (h + 2) * (w + 2)
        m1 = hw + n_targets + 1
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            reach[n] = ti.cast(0, ti.i8)
            for k in range(n_targets):
                vals[n * n_targets + k] = 0.0
            hr = here[2 * n]
            hc = here[2 * n + 1]
            if active[n] != 0 and (hr < 0 or hr >= h or hc < 0 or hc >= w):
                reach[n_runs] = ti.cast(1, ti.i8)  # the caller raises
            elif active[n] != 0:
                # run n's part of the scratch: grid entries from n * (g + 1), slots from n * m1
                found = heat_one(n * (g + 1), n * m1, known, n * hw, blocked, n * hw, 0, region,
                                 n * hw, hr, hc, targets, 2 * n * n_targets, n_targets, vals,
                                 n * n_targets, alpha, iterations, h, w, False)
                reach[n] = ti.cast(found, ti.i8)

    launch = _Launcher(heat_at_k, (A8, A8, A8, A32, A32, int, float, int, A8, A8, AF, int, int))
    _K["heat_at"] = (cap_g, cap_s, launch, tree)
    return launch


def _i8(a) -> np.ndarray:
    """``a`` as a C-contiguous int8 array (a bool array is viewed, not converted)."""
    a = np.ascontiguousarray(a)
    if a.dtype == np.bool_:
        return a.view(np.int8)
    return a if a.dtype == np.int8 else a.astype(np.int8)


def heat_at(known, blocked, region, here, targets, alpha: float, iterations: int, active=None):
    """The heat field at a few cells per grid, bit-identical to the full field.

    The masked map is ``known`` with the ``blocked`` cells and the cells outside ``region`` as
    walls; the source strength ``S`` is its number of known cells (``masked >= 0``). Where an
    unknown cell of the masked map is reachable from ``here`` through open cells (``reach``), the
    values are those of ``heat_field(masked, S, alpha, iterations)`` at ``targets``, bit for bit
    (see the module doc); elsewhere they are 0, as the selector leaves them.

    :param known: ``(N, H, W)`` known maps (-1 unknown, 0 free, 1 wall, 2 agent).
    :param blocked: ``(N, H, W)`` bool, cells turned into walls (the anti-revisit cells).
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
    known = _i8(known)
    n, h, w = known.shape
    targets = np.ascontiguousarray(targets, dtype=np.int32)
    kk = targets.shape[1]
    here = np.ascontiguousarray(here, dtype=np.int32)
    act = np.ones(n, dtype=np.int8) if active is None else _i8(active).reshape(n)
    vals = np.empty((n, kk), dtype=np.float64)
    reach = np.zeros(n + 1, dtype=np.int8)  # reach[n]: an active grid's 'here' is off the grid
    if n:
        hw = h * w
        _first_trees()
        with _LOCK:
            launch = _build(n * ((h + 2) * (w + 2) + 1), n * (hw + kk + 1))
            launch(known.reshape(-1), _i8(blocked).reshape(n * hw), _i8(region).reshape(n * hw),
                   here.reshape(n * 2), targets.reshape(n * kk * 2), kk, float(alpha),
                   int(iterations), act, reach, vals.reshape(-1), h, w)
        if reach[n]:
            raise ValueError("an active grid's 'here' lies outside the grid")
    return vals, reach[:n].view(np.bool_)
