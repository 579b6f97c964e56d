"""Region helpers of SPEC section 6 shared by partitioners and the engine."""

from __future__ import annotations

import numpy as np

from mazex.kernels import region_merge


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
