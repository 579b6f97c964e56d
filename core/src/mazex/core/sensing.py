"""Sensing (SPEC section 3): 8 rays of length ``R``; a wall stops a ray after it is seen."""

from __future__ import annotations

import numpy as np

from mazex.core.api import FREE, RAYS, WALL


def sense(known_i: np.ndarray, truth: np.ndarray, pos_i: np.ndarray, view_range: int,
          active: np.ndarray) -> None:
    """Update one agent's known maps in place, for every active run.

    :param known_i: ``(B, H, W)`` int8 view of agent ``i``'s known maps (written in place).
    :param truth: ``(B, H, W)`` ground truth.
    :param pos_i: ``(B, 2)`` the agent's cells.
    :param view_range: ``R``.
    :param active: ``(B,)`` bool, runs to update.
    """
    b_idx = np.nonzero(active)[0]
    if b_idx.size == 0:
        return
    h, w = truth.shape[1:]
    r0 = pos_i[b_idx, 0].astype(np.int64)
    c0 = pos_i[b_idx, 1].astype(np.int64)
    known_i[b_idx, r0, c0] = FREE
    for dr, dc in RAYS:
        alive = np.ones(b_idx.size, dtype=bool)
        for k in range(1, view_range + 1):
            r = r0 + k * dr
            c = c0 + k * dc
            alive &= (r >= 0) & (r < h) & (c >= 0) & (c < w)
            if not alive.any():
                break
            bb, rr, cc = b_idx[alive], r[alive], c[alive]
            v = truth[bb, rr, cc]
            known_i[bb, rr, cc] = v
            hit = np.zeros_like(alive)
            hit[alive] = v == WALL
            alive &= ~hit
