"""Compile the built-in plugins' kernels once, so that later processes load them from Taichi's cache.

    python -m mazex.core.warm

``make`` runs it after installing. It compiles what the paper's study and a first ``explore run``
use: each of the paper's six selectors' whole-run kernel (composed with ``broadcast`` and
``voronoi``) and the step-by-step path's small kernels, each 10-20 s on a small machine with
Taichi's control-flow-graph pass off (``mazex.kernels.runtime``; with it, hedac's took 386 s and
cu-lvp's 611 s), in two processes that take about the same time (:data:`GROUPS`).
They compile the one-thread variant, which single runs (``explore run``) and the study's workers
use. The test suite compiles its own kernels, with Taichi's plain optimisation (see
tests/conftest.py), and loads these only to check that they give the same runs. The other
combinations (``--partitioner none``, minpos, hungarian, geodesic-voronoi, dropout, ...) compile
on first use (a note on stderr says so), which keeps a cold ``make run`` to about three minutes
(163-204 s in fresh clones on 2026-12-25); so does a batch of several runs in a process with
several Taichi threads, for its own variant. ``MAZEX_ADVANCED_OPT=0`` compiles about twice as
fast, for runs about 10% slower.
"""

import os
import subprocess
import sys
import time

SELECTORS = ("nf", "cu-mnm", "cu-jgr", "cu-bso", "cu-lvp", "hedac")
#: the two processes' shares, about equal in compile time (2026-12-25, one process in a fresh
#: cache: hedac 20.9 s and nf 30.0 s with the step path's small kernels, against cu-bso 16.5,
#: cu-lvp 17.0, cu-mnm 15.2 and cu-jgr 15.3 s); this process takes the first and the kernel
#: benchmark's kernels
GROUPS = (("hedac", "nf"), ("cu-bso", "cu-lvp", "cu-mnm", "cu-jgr"))


def warm(selectors=SELECTORS, bench: bool = True) -> float:
    """Run a tiny run of each selector (its whole-run kernels, and the step-by-step path's small
    kernels), and with ``bench`` the kernel benchmark's kernels; returns the seconds it took."""
    from mazex.core import ExperimentConfig, ModelOptions, run_batch

    t0 = time.perf_counter()
    for selector in selectors:
        for fused in (True, False):
            run_batch(ExperimentConfig(selector=selector, agents=2, size=7, obstacle_prob=0.5,
                                       options=ModelOptions(fused=fused)), [0])
    if bench:
        from mazex.kernels import bench as kernel_bench

        kernel_bench.kernel_throughput(batches=(1,), repeats=1)
    return time.perf_counter() - t0


def main() -> int:
    """Compile one group of selectors here and the other in a child process, at the same time
    (each compile uses one core)."""
    print("compiling the kernels once (cached by Taichi for later processes) ...", file=sys.stderr)
    t0 = time.perf_counter()
    mine, theirs = GROUPS
    child = subprocess.Popen([sys.executable, "-c",
                              f"from mazex.core.warm import warm; warm({theirs!r}, bench=False)"],
                             env={**os.environ, "MAZEX_THREADS": "1"})
    os.environ.setdefault("MAZEX_THREADS", "1")
    warm(mine)
    if child.wait() != 0:
        print("error: compiling the kernels failed", file=sys.stderr)
        return 1
    print(f"kernels ready in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
