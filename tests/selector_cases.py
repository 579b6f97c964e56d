"""Build a GoalContext / MoveContext by hand for selector unit tests."""

import numpy as np

from mazex.core import GoalContext, MoveContext
from mazex.core.api import Kernels


def known_from(text):
    """``#`` wall, ``.`` free, ``?`` unknown, ``A`` agent mark."""
    table = {"#": 1, ".": 0, "?": -1, "A": 2}
    rows = [line.strip() for line in text.strip().splitlines()]
    return np.array([[table[ch] for ch in row] for row in rows], dtype=np.int8)


def goal_ctx(known, pos, agent=0, region=None, group=None, exclude=None, view_range=2):
    known = known[None].copy()
    pos = np.asarray(pos, dtype=np.int32)[None]
    a = pos.shape[1]
    if region is None:
        region = np.ones(known.shape, dtype=bool)
    else:
        region = np.asarray(region, dtype=bool)[None]
    if group is None:
        group = np.ones((1, a), dtype=np.int64)
        group[0, agent] = 2
    else:
        group = np.asarray(group)[None]
    k = Kernels()
    passable = k.planning_passable(known)
    dist = k.bfs(passable, pos[:, agent])
    cand = (known == -1) & region & (dist >= 0)
    if exclude is not None:
        for r, c in exclude:
            cand[0, r, c] = False
    return GoalContext(agent=agent, need=np.array([True]), known=known, region=region, pos=pos,
                       group=group, dist=dist, candidates=cand, view_range=view_range, kernels=k)


def move_ctx(known, pos, agent=0, region=None, blocked=None):
    known = known[None].copy()
    pos = np.asarray(pos, dtype=np.int32)[None]
    region = np.ones(known.shape, dtype=bool) if region is None else np.asarray(region, dtype=bool)[None]
    blocked = np.zeros(known.shape, dtype=bool) if blocked is None else np.asarray(blocked, dtype=bool)[None]
    return MoveContext(agent=agent, need=np.array([True]), known=known, region=region, pos=pos,
                       blocked=blocked, view_range=2, kernels=Kernels())


def goal_of(registry, name, ctx, **params):
    sel = registry.create("selector", name, params)
    return tuple(int(v) for v in sel.select(ctx)[0])
