"""The study benchmark: the paper's 30x30 grid at a few runs a cell, extrapolated to 500.

    python benchmarks/study.py [--reps 20] [--workers 2] [--selectors ...] [--agents ...]

Runs every (selector, agent count, obstacle probability) cell as one batch of ``--reps`` seeded
runs, cells spread over ``--workers`` spawned processes (one Taichi thread each), and prints runs/s
per selector, the wall-clock time of the whole sweep and the full study's (500 runs a cell)
time extrapolated linearly from it (conservative: larger batches amortise more). It also prints
per-run seconds against the reference's per-run times quoted in the speed issue (measured on this
machine: CU-BSO with 4 agents about 580 s a run, HEDAC about 390 s, CU-LVP about 2 s).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor

SELECTORS = "nf,cu-mnm,cu-jgr,cu-bso,hedac,cu-lvp"
AGENTS = "1,2,4,6,8,10,15,20"
REFERENCE_SECONDS = {("cu-bso", 4): 580.0, ("hedac", 4): 390.0, ("cu-lvp", 4): 2.0}


_WARM = {"seconds": 0.0}


def _init_worker(selectors):
    """One Taichi thread per worker; start-up (imports, kernel compilation or cache loading) is
    done here, on a tiny maze per selector, and timed apart from the sweep."""
    os.environ["MAZEX_THREADS"] = "1"
    t = time.perf_counter()
    from mazex.core import ExperimentConfig, run_batch

    for sel in selectors:
        run_batch(ExperimentConfig(selector=sel, agents=2, size=7, obstacle_prob=0.5), [0])
    _WARM["seconds"] = time.perf_counter() - t


def _ready(_):
    time.sleep(0.5)  # long enough that every worker takes one
    return os.getpid(), _WARM["seconds"]


def _cell(task):
    from mazex.core import ExperimentConfig, run_batch

    selector, agents, p, size, reps, seed = task
    t0 = time.perf_counter()
    rows = run_batch(ExperimentConfig(selector=selector, agents=agents, size=size, obstacle_prob=p),
                     [seed + 1000 * agents + int(p * 100) * 100_000 + r for r in range(reps)])
    return selector, agents, p, time.perf_counter() - t0, len(rows), sum(r["compute_seconds"] for r in rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--selectors", default=SELECTORS)
    ap.add_argument("--agents", default=AGENTS)
    ap.add_argument("--probs", default="0.85,0.15")
    ap.add_argument("--size", type=int, default=30)
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    selectors = args.selectors.split(",")
    tasks = [(s, int(a), float(p), args.size, args.reps, args.seed)
             for s in selectors for a in args.agents.split(",") for p in args.probs.split(",")]
    # largest cells first so the pool ends evenly
    tasks.sort(key=lambda t: (t[0] in ("hedac", "cu-bso"), t[1]), reverse=True)
    busy = defaultdict(float)
    runs = defaultdict(int)
    with ProcessPoolExecutor(args.workers, mp_context=mp.get_context("spawn"),
                             initializer=_init_worker, initargs=(selectors,)) as pool:
        warm = dict(pool.map(_ready, range(args.workers)))
        print("worker start-up (imports, kernel compilation or cache), apart from the sweep: "
              + ", ".join(f"{s:.1f} s" for s in warm.values()), file=sys.stderr)
        t0 = time.perf_counter()
        for sel, agents, p, sec, n, _ in pool.map(_cell, tasks):
            busy[sel] += sec
            runs[sel] += n
            print(f"  {sel:7} agents {agents:2d} p {p:.2f}: {n} runs in {sec:6.2f} s", file=sys.stderr)
    wall = time.perf_counter() - t0
    total = sum(runs.values())
    print(f"{'selector':8} {'runs':>6} {'cpu s':>8} {'runs/s/core':>12}")
    for sel in selectors:
        print(f"{sel:8} {runs[sel]:6d} {busy[sel]:8.1f} {runs[sel] / busy[sel]:12.2f}")
    print(f"sweep: {total} runs in {wall:.1f} s wall on {args.workers} workers ({total / wall:.1f} runs/s)")
    full = wall * 500 / args.reps
    print(f"full study at 500 runs a cell (linear extrapolation): {full / 60:.1f} min")
    if args.reps == 20 and len(tasks) == 96:
        print(f"target (the speed issue): 1,920 runs in at most 24 s: {'met' if wall <= 24 else 'NOT met'}")
    from mazex.core import ExperimentConfig, run_batch

    # per-run time against the reference's quoted per-run times (4 agents, 30x30, one core):
    # medians of 3 repetitions, each over its own 20 seeds, run one at a time (batch 1) and as
    # one batch (batch 20)
    os.environ["MAZEX_THREADS"] = "1"
    print(f"{'selector':8} {'ours s/run (batch 1)':>21} {'ours s/run (batch 20)':>22} "
          f"{'reference s/run':>16} {'ratio (batch 1)':>16} {'ratio (batch 20)':>17}")
    for (sel, agents), ref_s in REFERENCE_SECONDS.items():
        if sel not in selectors:
            continue
        cfg = ExperimentConfig(selector=sel, agents=agents, size=args.size, obstacle_prob=0.85)
        run_batch(cfg, [0])  # warm-up: kernels compiled
        ones, pers = [], []
        for rep in range(3):
            seeds = list(range(10 + 20 * rep, 30 + 20 * rep))
            t = time.perf_counter()
            for seed in seeds:
                run_batch(cfg, [seed])
            ones.append((time.perf_counter() - t) / len(seeds))
            t = time.perf_counter()
            run_batch(cfg, seeds)
            pers.append((time.perf_counter() - t) / len(seeds))
        one, per = statistics.median(ones), statistics.median(pers)
        print(f"{sel:8} {one:21.3f} {per:22.3f} {ref_s:16.0f} {ref_s / one:15.0f}x {ref_s / per:16.0f}x")
    print("targets (the speed issue): cu-lvp at least 200x, hedac at least 2,000x the reference")
    return 0


if __name__ == "__main__":
    sys.exit(main())
