"""Region helpers of SPEC section 6 shared by partitioners and the engine."""

from __future__ import annotations

import numpy as np


def voronoi_owner(interior: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """``(B, H, W)`` owner of each interior cell: the Manhattan-nearest start, lowest index on ties;
    ``-1`` on the border ring."""
    h, w = interior.shape
    rr, cc = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    d = (np.abs(rr[None, None] - starts[:, :, 0, None, None])
         + np.abs(cc[None, None] - starts[:, :, 1, None, None]))  # (B, A, H, W)
    owner = d.argmin(axis=1).astype(np.int16)  # argmin takes the first (lowest index) on ties
    owner[:, ~interior] = -1
    return owner


def merge_groups(region: np.ndarray, in_range: np.ndarray, active: np.ndarray) -> None:
    """Region merging: per agent ``i`` in order, its group starts with ``i`` and adds, in index
    order, every agent in range of ``i`` that is also in range of every member added so far; all
    members then hold the union of the group's regions. In place on ``region`` ``(B, A, H, W)``."""
    b, a = region.shape[:2]
    if a < 2:
        return
    for i in range(a):
        g = np.zeros((b, a), dtype=bool)
        g[:, i] = True
        for k in range(a):
            if k == i:
                continue
            ok = (in_range[:, :, k] | ~g).all(axis=1) & in_range[:, i, k]
            g[:, k] |= ok
        g &= active[:, None]
        multi = g.sum(axis=1) > 1
        if not multi.any():
            continue
        sel = np.nonzero(multi)[0]
        gm = g[sel][:, :, None, None]
        union = (region[sel] & gm).any(axis=1)
        region[sel] = np.where(gm, union[:, None], region[sel])


def label_map(region: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """``(B, H, W)`` label of each cell: the lowest-index agent whose region holds it, else its
    starting owner."""
    has = region.any(axis=1)
    first = region.argmax(axis=1).astype(np.int16)
    return np.where(has, first, owner)
