"""Kernel throughput: the batched Taichi kernels against their plain numpy references.

Times are medians of several repeats after a warm-up call (compilation is timed apart), each
stopped after ``ti.sync()``. Throughput is grids per second.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from mazex.kernels import ops, reference
from mazex.kernels.runtime import ensure_init, sync


def _maze_like(batch: int, size: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    grid = (rng.random((batch, size, size)) < 0.3).astype(np.int8)
    grid[:, 0, :] = grid[:, -1, :] = grid[:, :, 0] = grid[:, :, -1] = 1
    mid = size // 2
    grid[:, mid, mid] = 0
    return grid


def _timed(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        sync()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def kernel_throughput(batches=(1, 16, 256, 4096), size: int = 31, iterations: int = 100,
                      repeats: int = 5, reference_limit: float = 2.0) -> list[dict]:
    """One row per (kernel, batch): Taichi grids/s, numpy reference grids/s and their ratio.

    :param batches: batch sizes to time.
    :param size: grid side (31 for the paper's 30x30 mazes).
    :param iterations: Jacobi sweeps of the heat field (100 by default in SPEC section 5).
    :param repeats: timed repeats per point (the median is reported).
    :param reference_limit: the numpy reference is timed on at most as many grids as fit in about
        this many seconds (it is per-grid Python), then scaled to grids per second.
    """
    ensure_init()
    rows = []
    t0 = time.perf_counter()
    g = _maze_like(2, size)
    ops.bfs(g == 0, np.full((2, 2), size // 2))
    compile_bfs = time.perf_counter() - t0
    t0 = time.perf_counter()
    ops.heat_field(np.where(g == 1, 1, -1).astype(np.int8), np.full(2, 100.0), 10.0, iterations)
    compile_heat = time.perf_counter() - t0
    for batch in batches:
        grid = _maze_like(batch, size, seed=batch)
        passable = (grid == 0).astype(np.int8)
        src = np.full((batch, 2), size // 2, dtype=np.int32)
        masked = np.where(grid == 1, 1, -1).astype(np.int8)
        source = np.full(batch, float(masked.size // batch))
        for name, fast, slow, compile_s in (
            ("bfs", lambda: ops.bfs(passable, src),
             lambda n: reference.bfs_ref(passable[:n], src[:n]), compile_bfs),
            ("heat", lambda: ops.heat_field(masked, source, 10.0, iterations),
             lambda n: reference.heat_field_ref(masked[:n], source[:n], 10.0, iterations), compile_heat),
        ):
            fast_s = _timed(fast, repeats)
            t1 = time.perf_counter()
            slow(1)
            one = max(time.perf_counter() - t1, 1e-6)
            n_ref = int(max(1, min(batch, reference_limit / one)))
            ref_s = _timed(lambda: slow(n_ref), max(1, min(repeats, 3))) / n_ref
            rows.append({
                "kernel": name, "batch": batch, "size": size,
                "taichi_grids_per_s": batch / fast_s, "numpy_grids_per_s": 1.0 / ref_s,
                "speedup": (batch / fast_s) * ref_s, "compile_s": compile_s,
            })
    return rows


def format_table(rows: list[dict]) -> str:
    lines = [f"{'kernel':6} {'batch':>6} {'taichi grids/s':>15} {'numpy grids/s':>14} {'speedup':>8}"]
    for r in rows:
        lines.append(f"{r['kernel']:6} {r['batch']:6d} {r['taichi_grids_per_s']:15.0f} "
                     f"{r['numpy_grids_per_s']:14.1f} {r['speedup']:7.1f}x")
    comp = {r["kernel"]: r["compile_s"] for r in rows}
    lines.append("compile (first call, apart): " + ", ".join(f"{k} {v:.2f}s" for k, v in comp.items()))
    return "\n".join(lines)
