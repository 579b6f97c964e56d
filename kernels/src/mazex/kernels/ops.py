"""Batched kernels. Shapes: ``N`` runs (or agent slots), ``H`` x ``W`` grids, ``A`` agents.

Neighbour order, wherever it matters, is down, up, right, left.
"""


import numpy as np

from mazex.kernels.runtime import ensure_init

_K: dict = {}


def _build():
    if _K:
        return _K
    ti = ensure_init()
    i8 = ti.types.ndarray(dtype=ti.i8, ndim=3)
    i32_3 = ti.types.ndarray(dtype=ti.i32, ndim=3)
    i32_2 = ti.types.ndarray(dtype=ti.i32, ndim=2)

    @ti.func
    def _dr(k):
        r = 0
        if k == 0:
            r = 1
        elif k == 1:
            r = -1
        return r

    @ti.func
    def _dc(k):
        c = 0
        if k == 2:
            c = 1
        elif k == 3:
            c = -1
        return c

    @ti.kernel
    def bfs_k(passable: i8, src: i32_2, dist: i32_3, queue: i32_2):
        n_runs = dist.shape[0]
        h = dist.shape[1]
        w = dist.shape[2]
        for n in range(n_runs):
            for r, c in ti.ndrange(h, w):
                dist[n, r, c] = -1
            sr = src[n, 0]
            sc = src[n, 1]
            if sr >= 0:
                dist[n, sr, sc] = 0
                queue[n, 0] = sr * w + sc
                head = 0
                tail = 1
                while head < tail:
                    cell = queue[n, head]
                    head += 1
                    r = cell // w
                    c = cell % w
                    d = dist[n, r, c]
                    for k in ti.static(range(4)):
                        rr = r + _dr(k)
                        cc = c + _dc(k)
                        if 0 <= rr < h and 0 <= cc < w:
                            if dist[n, rr, cc] < 0 and passable[n, rr, cc] != 0:
                                dist[n, rr, cc] = d + 1
                                queue[n, tail] = rr * w + cc
                                tail += 1

    @ti.func
    def _step_back(dist: ti.template(), order: ti.template(), n, r, c, h, w):
        d = dist[n, r, c]
        nr = -1
        nc = -1
        found = 0
        for k in range(4):
            rr = r + order[k, 0]
            cc = c + order[k, 1]
            if found == 0 and 0 <= rr < h and 0 <= cc < w:
                if dist[n, rr, cc] == d - 1:
                    nr = rr
                    nc = cc
                    found = 1
        return nr, nc

    @ti.kernel
    def trace_sums_k(
        dist: i32_3,
        targets: ti.types.ndarray(dtype=ti.i32, ndim=3),
        values: i32_3,
        sums: ti.types.ndarray(dtype=ti.i64, ndim=2),
        first: ti.types.ndarray(dtype=ti.i32, ndim=3),
        order: i32_2,
    ):
        n_runs = targets.shape[0]
        n_targets = targets.shape[1]
        h = dist.shape[1]
        w = dist.shape[2]
        for n, j in ti.ndrange(n_runs, n_targets):
            r = targets[n, j, 0]
            c = targets[n, j, 1]
            sums[n, j] = 0
            first[n, j, 0] = -1
            first[n, j, 1] = -1
            if r >= 0:
                if dist[n, r, c] >= 0:
                    total = ti.cast(values[n, r, c], ti.i64)
                    fr = r
                    fc = c
                    while dist[n, r, c] > 0:
                        fr = r
                        fc = c
                        r, c = _step_back(dist, order, n, r, c, h, w)
                        total += ti.cast(values[n, r, c], ti.i64)
                    sums[n, j] = total
                    first[n, j, 0] = fr
                    first[n, j, 1] = fc

    @ti.kernel
    def trace_path_k(dist: i32_3, targets: i32_2, path: i8, first: i32_2, order: i32_2):
        n_runs = dist.shape[0]
        h = dist.shape[1]
        w = dist.shape[2]
        for n in range(n_runs):
            for r, c in ti.ndrange(h, w):
                path[n, r, c] = ti.cast(0, ti.i8)
            r = targets[n, 0]
            c = targets[n, 1]
            first[n, 0] = -1
            first[n, 1] = -1
            if r >= 0:
                if dist[n, r, c] >= 0:
                    path[n, r, c] = ti.cast(1, ti.i8)
                    fr = r
                    fc = c
                    while dist[n, r, c] > 0:
                        fr = r
                        fc = c
                        r, c = _step_back(dist, order, n, r, c, h, w)
                        path[n, r, c] = ti.cast(1, ti.i8)
                    first[n, 0] = fr
                    first[n, 1] = fc

    @ti.kernel
    def heat_k(
        masked: i8,
        source: ti.types.ndarray(dtype=ti.f64, ndim=1),
        alpha: ti.f64,
        iterations: ti.i32,
        active: ti.types.ndarray(dtype=ti.i8, ndim=1),
        u: ti.types.ndarray(dtype=ti.f64, ndim=3),
        tmp: ti.types.ndarray(dtype=ti.f64, ndim=3),
    ):
        n_runs = u.shape[0]
        h = u.shape[1]
        w = u.shape[2]
        for n in range(n_runs):
            for r, c in ti.ndrange(h, w):
                u[n, r, c] = 0.0
                tmp[n, r, c] = 0.0
            if active[n] != 0:
                s_val = source[n]
                for it in range(iterations):
                    # ping-pong: even sweeps read u and write tmp, odd sweeps the reverse
                    for r, c in ti.ndrange(h, w):
                        acc = 0.0
                        cnt = 0
                        for k in ti.static(range(4)):
                            rr = r + _dr(k)
                            cc = c + _dc(k)
                            if 0 <= rr < h and 0 <= cc < w:
                                if masked[n, rr, cc] <= 0:
                                    if it % 2 == 0:
                                        acc += u[n, rr, cc]
                                    else:
                                        acc += tmp[n, rr, cc]
                                    cnt += 1
                        s = 0.0
                        if masked[n, r, c] == -1:
                            s = s_val
                        val = (acc + s) / (ti.cast(cnt, ti.f64) + alpha)
                        if it % 2 == 0:
                            tmp[n, r, c] = val
                        else:
                            u[n, r, c] = val
                if iterations % 2 == 1:
                    for r, c in ti.ndrange(h, w):
                        u[n, r, c] = tmp[n, r, c]

    @ti.kernel
    def broadcast_k(
        known: ti.types.ndarray(dtype=ti.i8, ndim=4),
        pos: ti.types.ndarray(dtype=ti.i32, ndim=3),
        active: ti.types.ndarray(dtype=ti.i8, ndim=1),
        rng: ti.i32,
        pairs: ti.types.ndarray(dtype=ti.i32, ndim=1),
    ):
        n_runs = known.shape[0]
        n_agents = known.shape[1]
        h = known.shape[2]
        w = known.shape[3]
        for n in range(n_runs):
            pairs[n] = 0
            if active[n] != 0:
                for a, r, c in ti.ndrange(n_agents, h, w):
                    if known[n, a, r, c] == 2:
                        known[n, a, r, c] = ti.cast(0, ti.i8)
                for a in range(n_agents):
                    known[n, a, pos[n, a, 0], pos[n, a, 1]] = ti.cast(2, ti.i8)
                count = 0
                for a in range(n_agents):
                    for b in range(n_agents):
                        if a != b:
                            ar = pos[n, a, 0]
                            ac = pos[n, a, 1]
                            br = pos[n, b, 0]
                            bc = pos[n, b, 1]
                            if ti.abs(ar - br) + ti.abs(ac - bc) <= rng:
                                for r, c in ti.ndrange(h, w):
                                    if known[n, a, r, c] == -1:
                                        known[n, a, r, c] = known[n, b, r, c]
                                known[n, a, ar, ac] = ti.cast(2, ti.i8)
                                known[n, a, br, bc] = ti.cast(2, ti.i8)
                                count += 1
                pairs[n] = count

    @ti.kernel
    def unex_k(known: i8, view_range: ti.i32, out: i32_3):
        n_runs = known.shape[0]
        h = known.shape[1]
        w = known.shape[2]
        for n, r, c in ti.ndrange(n_runs, h, w):
            count = 0
            for d in ti.static(range(8)):
                dr = ti.static((1, -1, 0, 0, 1, 1, -1, -1)[d])
                dc = ti.static((0, 0, 1, -1, 1, -1, 1, -1)[d])
                alive = 1
                for k in range(1, view_range + 1):
                    if alive == 1:
                        rr = r + k * dr
                        cc = c + k * dc
                        if 0 <= rr < h and 0 <= cc < w:
                            v = known[n, rr, cc]
                            if v == -1:
                                count += 1
                            elif v == 1 or v == 2:
                                alive = 0
                        else:
                            alive = 0
            out[n, r, c] = count

    @ti.kernel
    def sense_k(
        known: ti.types.ndarray(dtype=ti.i8, ndim=4),
        truth: i8,
        pos: ti.types.ndarray(dtype=ti.i32, ndim=3),
        agent: ti.i32,
        view_range: ti.i32,
        active: ti.types.ndarray(dtype=ti.i8, ndim=1),
    ):
        n_runs = known.shape[0]
        h = known.shape[2]
        w = known.shape[3]
        for n in range(n_runs):
            if active[n] != 0:
                r0 = pos[n, agent, 0]
                c0 = pos[n, agent, 1]
                known[n, agent, r0, c0] = ti.cast(0, ti.i8)
                for d in ti.static(range(8)):
                    dr = ti.static((1, -1, 0, 0, 1, 1, -1, -1)[d])
                    dc = ti.static((0, 0, 1, -1, 1, -1, 1, -1)[d])
                    alive = 1
                    for k in range(1, view_range + 1):
                        if alive == 1:
                            rr = r0 + k * dr
                            cc = c0 + k * dc
                            if 0 <= rr < h and 0 <= cc < w:
                                v = truth[n, rr, cc]
                                known[n, agent, rr, cc] = v
                                if v == 1:
                                    alive = 0
                            else:
                                alive = 0

    @ti.kernel
    def group_merge_k(
        known: ti.types.ndarray(dtype=ti.i8, ndim=4),
        members: ti.types.ndarray(dtype=ti.i8, ndim=2),
        pos: ti.types.ndarray(dtype=ti.i32, ndim=3),
        agent: ti.i32,
    ):
        n_runs = known.shape[0]
        n_agents = known.shape[1]
        h = known.shape[2]
        w = known.shape[3]
        for n in range(n_runs):
            if members[n, agent] != 0:
                for k in range(n_agents):
                    if k != agent and members[n, k] != 0:
                        for r, c in ti.ndrange(h, w):
                            if known[n, agent, r, c] == -1:
                                known[n, agent, r, c] = known[n, k, r, c]
                for r, c in ti.ndrange(h, w):
                    if known[n, agent, r, c] == 2:
                        known[n, agent, r, c] = ti.cast(0, ti.i8)
                for k in range(n_agents):
                    if members[n, k] != 0:
                        known[n, agent, pos[n, k, 0], pos[n, k, 1]] = ti.cast(2, ti.i8)
                for k in range(n_agents):
                    if k != agent and members[n, k] != 0:
                        for r, c in ti.ndrange(h, w):
                            known[n, k, r, c] = known[n, agent, r, c]

    @ti.kernel
    def plan_k(
        known: ti.types.ndarray(dtype=ti.i8, ndim=4),
        steps_off: ti.types.ndarray(dtype=ti.i32, ndim=4),
        pos: ti.types.ndarray(dtype=ti.i32, ndim=3),
        goal: ti.types.ndarray(dtype=ti.i32, ndim=3),
        agent: ti.i32,
        limit: ti.i32,
        active: ti.types.ndarray(dtype=ti.i8, ndim=1),
        order: i32_2,
        dist: i32_3,
        queue: i32_2,
        nxt: i32_2,
    ):
        n_runs = known.shape[0]
        h = known.shape[2]
        w = known.shape[3]
        for n in range(n_runs):
            sr = pos[n, agent, 0]
            sc = pos[n, agent, 1]
            gr = goal[n, agent, 0]
            gc = goal[n, agent, 1]
            nxt[n, 0] = sr
            nxt[n, 1] = sc
            if active[n] != 0 and (gr != sr or gc != sc):
                for r, c in ti.ndrange(h, w):
                    dist[n, r, c] = -1
                dist[n, sr, sc] = 0
                queue[n, 0] = sr * w + sc
                head = 0
                tail = 1
                found = 0
                while head < tail and found == 0:
                    cell = queue[n, head]
                    head += 1
                    r = cell // w
                    c = cell % w
                    d = dist[n, r, c]
                    for k in ti.static(range(4)):
                        rr = r + _dr(k)
                        cc = c + _dc(k)
                        if 0 <= rr < h and 0 <= cc < w:
                            if dist[n, rr, cc] < 0:
                                v = known[n, agent, rr, cc]
                                ok = v != 1 and v != 2
                                if limit >= 0 and steps_off[n, agent, rr, cc] > limit:
                                    ok = False
                                if ok:
                                    dist[n, rr, cc] = d + 1
                                    queue[n, tail] = rr * w + cc
                                    tail += 1
                    if dist[n, gr, gc] >= 0:
                        found = 1
                if dist[n, gr, gc] > 0:
                    # stopping once the goal is reached is safe: every cell one level nearer was
                    # reached before it, so the trace-back sees the depths of a full BFS
                    r = gr
                    c = gc
                    fr = r
                    fc = c
                    while dist[n, r, c] > 0:
                        fr = r
                        fc = c
                        r, c = _step_back(dist, order, n, r, c, h, w)
                    nxt[n, 0] = fr
                    nxt[n, 1] = fc

    _K.update(
        bfs=bfs_k,
        trace_sums=trace_sums_k,
        trace_path=trace_path_k,
        heat=heat_k,
        broadcast=broadcast_k,
        unex=unex_k,
        sense=sense_k,
        group_merge=group_merge_k,
        plan=plan_k,
    )
    return _K


def _c(a, dtype):
    return np.ascontiguousarray(a, dtype=dtype)


#: Trace-back orders: the SPEC's (down, up, right, left) and the reference nearest-frontier's
#: Dijkstra parent rule, which amounts to the smallest (row, col) predecessor (up, left, right, down).
TRACE_ORDERS = {
    "durl": ((1, 0), (-1, 0), (0, 1), (0, -1)),
    "ulrd": ((-1, 0), (0, -1), (0, 1), (1, 0)),
}


def _order(order) -> np.ndarray:
    if isinstance(order, str):
        try:
            order = TRACE_ORDERS[order]
        except KeyError:
            raise ValueError(f"unknown trace order {order!r} (valid: {', '.join(TRACE_ORDERS)})") from None
    arr = np.ascontiguousarray(order, dtype=np.int32).reshape(4, 2)
    return arr


def bfs(passable: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """Breadth-first (wavefront) distances for a batch of grids.

    :param passable: ``(N, H, W)`` non-zero where a cell may be entered.
    :param sources: ``(N, 2)`` start cell per grid; a row below 0 leaves that grid all ``-1``.
    :returns: ``(N, H, W)`` int32 path lengths from the source, ``-1`` where unreachable. The source
        itself is at distance 0 even when it is not passable.
    """
    k = _build()
    passable = _c(passable, np.int8)
    n, h, w = passable.shape
    dist = np.empty((n, h, w), dtype=np.int32)
    queue = np.empty((n, h * w), dtype=np.int32)
    if n:
        k["bfs"](passable, _c(sources, np.int32).reshape(n, 2), dist, queue)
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
        k["trace_sums"](dist, targets, _c(values, np.int32), sums, first, _order(order))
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
        k["trace_path"](dist, _c(targets, np.int32).reshape(n, 2), path, first, _order(order))
    return path.astype(bool), first


def heat_field(masked: np.ndarray, source: np.ndarray, alpha: float, iterations: int, active=None):
    """HEDAC heat field by Jacobi sweeps from ``u = 0`` (SPEC section 5, hedac).

    ``u'(c) = (sum of u(l) over in-bounds 4-neighbours l with masked(l) <= 0, plus s(c)) /
    (that neighbour count + alpha)`` with ``s(c) = source`` where ``masked(c) == -1``, else 0.

    :param masked: ``(N, H, W)`` masked known map (-1 unknown, 0 free, 1 wall, 2 agent).
    :param source: ``(N,)`` the source strength ``S`` per grid.
    :param alpha: the damping constant (HEDAC's ``alpha``).
    :param iterations: number of Jacobi sweeps.
    :param active: optional ``(N,)`` mask; inactive grids are returned as zeros.
    :returns: ``(N, H, W)`` float64 field.
    """
    k = _build()
    masked = _c(masked, np.int8)
    n, h, w = masked.shape
    u = np.empty((n, h, w), dtype=np.float64)
    tmp = np.empty_like(u)
    act = np.ones(n, dtype=np.int8) if active is None else _c(active, np.int8)
    if n:
        k["heat"](masked, _c(source, np.float64), float(alpha), int(iterations), act, u, tmp)
    return u


def broadcast_exchange(known: np.ndarray, pos: np.ndarray, comm_range: int, active=None) -> np.ndarray:
    """The broadcast exchange of SPEC section 4.5, in place on ``known``.

    Every agent forgets old agent marks (2 -> 0) and marks its own cell 2; then for every ordered
    pair ``(a, b)``, ``a != b`` (outer loop over ``a``) within Manhattan distance ``comm_range``,
    ``a`` copies ``b``'s values into its unknown cells and marks both cells 2.

    :param known: ``(N, A, H, W)`` int8 known maps, modified in place.
    :param pos: ``(N, A, 2)`` agent cells.
    :param comm_range: the broadcast range ``B``.
    :param active: optional ``(N,)`` mask of grids to process.
    :returns: ``(N,)`` int32 number of ordered pairs that exchanged.
    """
    k = _build()
    if known.dtype != np.int8 or not known.flags.c_contiguous:
        raise TypeError("known must be a C-contiguous int8 array (it is updated in place)")
    n = known.shape[0]
    pairs = np.zeros(n, dtype=np.int32)
    act = np.ones(n, dtype=np.int8) if active is None else _c(active, np.int8)
    if n:
        k["broadcast"](known, _c(pos, np.int32), act, int(comm_range), pairs)
    return pairs


def unex(known: np.ndarray, view_range: int) -> np.ndarray:
    """``(N, H, W)`` int32: unknown cells on the 8 rays of length ``view_range`` from each cell
    (the cell itself not counted); a ray stops at a known wall (1), an agent cell (2) or the edge."""
    k = _build()
    known = _c(known, np.int8)
    out = np.zeros(known.shape, dtype=np.int32)
    if known.size:
        k["unex"](known, int(view_range), out)
    return out


def sense(known: np.ndarray, truth: np.ndarray, pos: np.ndarray, agent: int, view_range: int,
          active: np.ndarray) -> None:
    """Sensing of SPEC section 3 for agent ``agent`` of every active run, in place on ``known``
    ``(N, A, H, W)``: its own cell becomes free, then along 8 rays up to ``view_range`` cells take
    their true value, a wall ending its ray."""
    k = _build()
    if known.dtype != np.int8 or not known.flags.c_contiguous:
        raise TypeError("known must be a C-contiguous int8 array (it is updated in place)")
    if known.shape[0]:
        k["sense"](known, _c(truth, np.int8), _c(pos, np.int32), int(agent), int(view_range),
                   _c(active, np.int8))


def group_merge(known: np.ndarray, members: np.ndarray, pos: np.ndarray, agent: int) -> None:
    """The goal update's map merge (SPEC section 5) for the group of ``agent``, in place.

    In every run where ``members[n, agent]`` is set: the agent's map takes, cell by cell, the first
    known value among the members' maps in index order (its own first); agent marks are then
    forgotten, every member's cell is marked 2, and every member's map becomes that merged map.
    """
    k = _build()
    if known.dtype != np.int8 or not known.flags.c_contiguous:
        raise TypeError("known must be a C-contiguous int8 array (it is updated in place)")
    if known.shape[0]:
        k["group_merge"](known, _c(members, np.int8), _c(pos, np.int32), int(agent))


def plan(known: np.ndarray, steps_off: np.ndarray, pos: np.ndarray, goal: np.ndarray, agent: int,
         limit: int | None, active: np.ndarray, order="durl") -> np.ndarray:
    """The planning step of SPEC section 4.2 for agent ``agent`` of every active run.

    BFS on the agent's known map from its cell (unknown and free passable; walls, agent marks and
    cells stepped off more than ``limit`` times blocked) up to its goal, then the trace-back in
    ``order``. Returns ``(N, 2)`` the next cell: the first step of the path, or the agent's own cell
    when the goal is its own cell, unreachable, or the run inactive.
    """
    k = _build()
    n, _, h, w = known.shape
    nxt = np.empty((n, 2), dtype=np.int32)
    if n:
        dist = np.empty((n, h, w), dtype=np.int32)
        queue = np.empty((n, h * w), dtype=np.int32)
        k["plan"](_c(known, np.int8), _c(steps_off, np.int32), _c(pos, np.int32), _c(goal, np.int32),
                  int(agent), -1 if limit is None else int(limit), _c(active, np.int8), _order(order),
                  dist, queue, nxt)
    return nxt
