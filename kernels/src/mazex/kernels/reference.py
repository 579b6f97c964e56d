"""Plain numpy / Python references for every kernel in :mod:`mazex.kernels.ops`.

They are slow and obvious on purpose: the tests compare the kernels against them cell for cell.
"""

from __future__ import annotations

from collections import deque

import numpy as np

NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def bfs_ref(passable: np.ndarray, sources: np.ndarray) -> np.ndarray:
    passable = np.asarray(passable)
    n, h, w = passable.shape
    dist = np.full((n, h, w), -1, dtype=np.int32)
    for i in range(n):
        sr, sc = (int(v) for v in sources[i])
        if sr < 0:
            continue
        dist[i, sr, sc] = 0
        queue = deque([(sr, sc)])
        while queue:
            r, c = queue.popleft()
            for dr, dc in NEIGHBOURS:
                rr, cc = r + dr, c + dc
                if 0 <= rr < h and 0 <= cc < w and dist[i, rr, cc] < 0 and passable[i, rr, cc]:
                    dist[i, rr, cc] = dist[i, r, c] + 1
                    queue.append((rr, cc))
    return dist


def trace_ref(dist2d: np.ndarray, target, order=NEIGHBOURS) -> list[tuple[int, int]]:
    """Cells of the traced-back path from ``target`` to the source (target first); [] if unreachable."""
    h, w = dist2d.shape
    r, c = (int(v) for v in target)
    if r < 0 or dist2d[r, c] < 0:
        return []
    path = [(r, c)]
    while dist2d[r, c] > 0:
        d = dist2d[r, c]
        for dr, dc in order:
            rr, cc = r + dr, c + dc
            if 0 <= rr < h and 0 <= cc < w and dist2d[rr, cc] == d - 1:
                r, c = rr, cc
                break
        path.append((r, c))
    return path


def trace_sums_ref(dist, targets, values, order=NEIGHBOURS):
    n, k = targets.shape[:2]
    sums = np.zeros((n, k), dtype=np.int64)
    first = np.full((n, k, 2), -1, dtype=np.int32)
    for i in range(n):
        for j in range(k):
            path = trace_ref(dist[i], targets[i, j], order)
            if not path:
                continue
            sums[i, j] = sum(int(values[i, r, c]) for r, c in path)
            first[i, j] = path[-2] if len(path) > 1 else path[0]
    return sums, first


def heat_field_ref(masked, source, alpha, iterations, active=None):
    masked = np.asarray(masked)
    n, h, w = masked.shape
    out = np.zeros((n, h, w), dtype=np.float64)
    for i in range(n):
        if active is not None and not active[i]:
            continue
        open_ = masked[i] <= 0
        s = np.where(masked[i] == -1, float(source[i]), 0.0)
        u = np.zeros((h, w))
        for _ in range(iterations):
            acc = np.zeros((h, w))
            cnt = np.zeros((h, w))
            for dr, dc in NEIGHBOURS:
                shifted_u = np.zeros((h, w))
                shifted_open = np.zeros((h, w), dtype=bool)
                dst = (slice(max(0, -dr), h - max(0, dr)), slice(max(0, -dc), w - max(0, dc)))
                src = (slice(max(0, dr), h - max(0, -dr)), slice(max(0, dc), w - max(0, -dc)))
                shifted_u[dst] = u[src]
                shifted_open[dst] = open_[src]
                acc = acc + np.where(shifted_open, shifted_u, 0.0)
                cnt = cnt + shifted_open
            u = (acc + s) / (cnt + alpha)
        out[i] = u
    return out


def exchange_ref(known, pos, in_range, active=None):
    n, a_count = known.shape[:2]
    pairs = np.zeros(n, dtype=np.int32)
    for i in range(n):
        if active is not None and not active[i]:
            continue
        k = known[i]
        k[k == 2] = 0
        for a in range(a_count):
            k[a, pos[i, a, 0], pos[i, a, 1]] = 2
        for a in range(a_count):
            for b in range(a_count):
                if a == b:
                    continue
                if in_range[i, a, b]:
                    unknown = k[a] == -1
                    k[a][unknown] = k[b][unknown]
                    k[a, pos[i, a, 0], pos[i, a, 1]] = 2
                    k[a, pos[i, b, 0], pos[i, b, 1]] = 2
                    pairs[i] += 1
    return pairs


RAYS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


def sense_ref(known, truth, pos, agent, view_range, active):
    n, _, h, w = known.shape
    for i in range(n):
        if not active[i]:
            continue
        r0, c0 = (int(v) for v in pos[i, agent])
        known[i, agent, r0, c0] = 0
        for dr, dc in RAYS:
            for k in range(1, view_range + 1):
                r, c = r0 + k * dr, c0 + k * dc
                if not (0 <= r < h and 0 <= c < w):
                    break
                known[i, agent, r, c] = truth[i, r, c]
                if truth[i, r, c] == 1:
                    break


def unex_ref(known, view_range):
    n, h, w = known.shape
    out = np.zeros((n, h, w), dtype=np.int32)
    for i in range(n):
        for r in range(h):
            for c in range(w):
                count = 0
                for dr, dc in RAYS:
                    for k in range(1, view_range + 1):
                        rr, cc = r + k * dr, c + k * dc
                        if not (0 <= rr < h and 0 <= cc < w):
                            break
                        v = known[i, rr, cc]
                        if v == -1:
                            count += 1
                        elif v in (1, 2):
                            break
                out[i, r, c] = count
    return out


def group_merge_ref(known, members, pos, agent):
    n, a = known.shape[:2]
    for i in range(n):
        if not members[i, agent]:
            continue
        merged = known[i, agent].copy()
        for k in range(a):
            if k != agent and members[i, k]:
                unknown = merged == -1
                merged[unknown] = known[i, k][unknown]
        merged[merged == 2] = 0
        for k in range(a):
            if members[i, k]:
                merged[pos[i, k, 0], pos[i, k, 1]] = 2
        for k in range(a):
            if members[i, k]:
                known[i, k] = merged


def trace_rank_ref(dist2d, target, rank2d):
    """Like :func:`trace_ref`, stepping to the nearer neighbour of lowest rank."""
    h, w = dist2d.shape
    r, c = (int(v) for v in target)
    if dist2d[r, c] < 0:
        return []
    path = [(r, c)]
    while dist2d[r, c] > 0:
        d = dist2d[r, c]
        options = [(rank2d[r + dr, c + dc], r + dr, c + dc) for dr, dc in NEIGHBOURS
                   if 0 <= r + dr < h and 0 <= c + dc < w and dist2d[r + dr, c + dc] == d - 1]
        _, r, c = min(options)
        path.append((r, c))
    return path


def plan_ref(known, steps_off, pos, goal, agent, limit, active, order=NEIGHBOURS, rank=None):
    n, _, h, w = known.shape
    nxt = pos[:, agent].astype(np.int32).copy()
    for i in range(n):
        if not active[i] or tuple(goal[i, agent]) == tuple(pos[i, agent]):
            continue
        k = known[i, agent]
        passable = (k != 1) & (k != 2)
        if limit is not None:
            passable &= steps_off[i, agent] <= limit
        dist = bfs_ref(passable[None], pos[i, agent][None])[0]
        if rank is None:
            path = trace_ref(dist, goal[i, agent], order)
        else:
            path = trace_rank_ref(dist, goal[i, agent], rank[i])
        if len(path) > 1:
            nxt[i] = path[-2]
    return nxt


def region_merge_ref(region, in_range, active):
    n, a = region.shape[:2]
    for i in range(n):
        if not active[i]:
            continue
        for agent in range(a):
            group = [agent]
            for k in range(a):
                if k != agent and all(in_range[i, j, k] for j in group):
                    group.append(k)
            if len(group) > 1:
                union = np.zeros(region.shape[2:], dtype=bool)
                for j in group:
                    union |= region[i, j]
                for j in group:
                    region[i, j] = union


def walk_ref(perms, h: int, w: int, reenter_start: bool = True) -> np.ndarray:
    """:func:`mazex.kernels.maze.walk` step by step in Python."""
    g = np.ones((2 * h + 1, 2 * w + 1), dtype=np.int8)
    if not reenter_start:
        g[1, 1] = 0
    stack = [(0, 0)]
    step = 0
    while stack:
        x, y = stack[-1]
        order = perms[step]
        step += 1
        for k in order:
            dx, dy = NEIGHBOURS[k]
            nx, ny = x + dx, y + dy
            if 0 <= nx < h and 0 <= ny < w and g[2 * nx + 1, 2 * ny + 1] == 1:
                g[2 * nx + 1, 2 * ny + 1] = 0
                g[2 * x + 1 + dx, 2 * y + 1 + dy] = 0
                stack.append((nx, ny))
                break
        else:
            stack.pop()
    assert step == len(perms)
    return g


def untrap_ref(g: np.ndarray, enabled: bool = True) -> np.ndarray:
    """:func:`mazex.kernels.maze.untrap` in Python, on a copy."""
    g = g.copy()

    def rewall():
        g[0, :] = g[-1, :] = 1
        g[:, 0] = g[:, -1] = 1

    rewall()
    if enabled:
        for r in range(1, g.shape[0] - 1):
            for c in range(1, g.shape[1] - 1):
                if g[r + 1, c] and g[r - 1, c] and g[r, c + 1] and g[r, c - 1]:
                    g[r + 1, c] = g[r - 1, c] = g[r, c + 1] = g[r, c - 1] = 0
    rewall()
    return g
