"""Region helpers of SPEC section 6 shared by partitioners and the engine."""

from __future__ import annotations

import numpy as np

from mazex.kernels import region_merge


def voronoi_owner(interior: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """``(B, H, W)`` owner of each interior cell: the Manhattan-nearest start, lowest index on ties;
    ``-1`` on the border ring."""
    h, w = interior.shape
    b, a = starts.shape[:2]
    rows = np.arange(h, dtype=np.int32)[None, :, None]
    cols = np.arange(w, dtype=np.int32)[None, None, :]
    owner = np.zeros((b, h, w), dtype=np.int16)
    nearest = np.full((b, h, w), np.iinfo(np.int32).max, dtype=np.int32)
    for k in range(a):  # a strictly nearer start takes the cell: the lowest index wins ties
        d = (np.abs(rows - starts[:, k, 0, None, None].astype(np.int32))
             + np.abs(cols - starts[:, k, 1, None, None].astype(np.int32)))
        nearer = d < nearest
        nearest = np.where(nearer, d, nearest)
        owner[nearer] = k
    owner[:, ~interior] = -1
    return owner


def merge_groups(region: np.ndarray, in_range: np.ndarray, active: np.ndarray) -> None:
    """Region merging: per agent ``i`` in order, its group starts with ``i`` and adds, in index
    order, every agent in range of ``i`` that is also in range of every member added so far; all
    members then hold the union of the group's regions. In place on ``region`` ``(B, A, H, W)``.

    One kernel launch for the whole batch (:func:`mazex.kernels.region_merge`)."""
    if region.dtype == np.bool_ and region.flags.c_contiguous:
        region_merge(region, in_range, active)
        return
    work = np.ascontiguousarray(region, dtype=bool)
    region_merge(work, in_range, active)
    region[...] = work


def label_map(region: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """``(B, H, W)`` label of each cell: the lowest-index agent whose region holds it, else its
    starting owner."""
    has = region.any(axis=1)
    first = region.argmax(axis=1).astype(np.int16)
    return np.where(has, first, owner)
