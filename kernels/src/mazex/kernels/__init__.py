"""Batched Taichi CPU kernels and their plain numpy references.

Every kernel works on a leading batch axis ``N`` and takes ``ti.types.ndarray`` arguments, so a new
maze size or batch size never triggers a recompilation. Taichi is initialised lazily, on the first
kernel call (see :mod:`mazex.kernels.runtime`), never at import.
"""

from mazex.kernels.runtime import ensure_init, is_initialised, sync
from mazex.kernels.ops import (
    bfs,
    exchange_maps,
    group_merge,
    heat_field,
    plan,
    region_merge,
    sense,
    trace_path,
    trace_sums,
    unex,
)

__all__ = [
    "bfs",
    "exchange_maps",
    "group_merge",
    "plan",
    "region_merge",
    "sense",
    "unex",
    "ensure_init",
    "heat_field",
    "is_initialised",
    "sync",
    "trace_path",
    "trace_sums",
]
