"""Compile every kernel once, so that later processes load them from Taichi's offline cache.

    python -m mazex.core.warm

``make`` runs it after installing. The fused whole-run kernels take a few minutes to compile on a
small machine, twice (for several threads and for one, side by side; ``MAZEX_ADVANCED_OPT=0``
cuts that to under a minute for runs about 20% slower); every later process, each study worker
included, loads them from the cache in a few seconds.
"""

from __future__ import annotations

import sys
import time


def warm() -> float:
    """Run a tiny batch of every built-in selector (both implementations of the model) and the
    kernel benchmark's kernels; returns the seconds it took."""
    from mazex.core import ExperimentConfig, ModelOptions, run_batch
    from mazex.kernels import bench

    t0 = time.perf_counter()
    for selector in ("nf", "cu-mnm", "cu-jgr", "cu-bso", "cu-lvp", "hedac"):
        for fused in (True, False):
            run_batch(ExperimentConfig(selector=selector, agents=2, size=7, obstacle_prob=0.5,
                                       options=ModelOptions(fused=fused)), [0])
    bench.kernel_throughput(batches=(1,), repeats=1)
    return time.perf_counter() - t0


def main() -> int:
    """Warm this process's variant and, at the same time, the one-thread variant in a child (one
    Taichi thread compiles the outer loops serially: the study's workers and ``MAZEX_THREADS=1``
    runs); each compiles on one core."""
    import os
    import subprocess

    print("compiling the kernels once (cached by Taichi for later processes) ...", file=sys.stderr)
    t0 = time.perf_counter()
    child = None
    if os.environ.get("MAZEX_THREADS") != "1":
        child = subprocess.Popen([sys.executable, "-c", "from mazex.core.warm import warm; warm()"],
                                 env={**os.environ, "MAZEX_THREADS": "1"})
    warm()
    if child is not None and child.wait() != 0:
        print("error: compiling the one-thread kernels failed", file=sys.stderr)
        return 1
    print(f"kernels ready in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
