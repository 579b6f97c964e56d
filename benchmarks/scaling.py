"""How the cost of a run grows with maze size and agent count.

    python benchmarks/scaling.py [--selector cu-lvp] [--runs 5] [--sizes 15,30,50,100] [--agents 1,5,10,20,50]

Each point is one batch of ``--runs`` seeded runs; it prints the mean rounds, seconds per run
(batch wall time / runs) and milliseconds per round.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mazex.core import ExperimentConfig, run_batch


def point(selector: str, size: int, agents: int, runs: int, p: float) -> tuple[float, float]:
    cfg = ExperimentConfig(selector=selector, agents=agents, size=size, obstacle_prob=p)
    t = time.perf_counter()
    rows = run_batch(cfg, list(range(runs)))
    sec = (time.perf_counter() - t) / runs
    return float(np.mean([r["rounds"] for r in rows])), sec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--selector", default="cu-lvp")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--p", type=float, default=0.85)
    ap.add_argument("--sizes", default="15,30,50,100")
    ap.add_argument("--agents", default="1,5,10,20,50")
    ap.add_argument("--fixed-agents", type=int, default=4)
    ap.add_argument("--fixed-size", type=int, default=30)
    args = ap.parse_args()
    run_batch(ExperimentConfig(selector=args.selector, size=9, agents=2), [0])  # compile kernels
    print(f"{args.selector}, obstacle_prob {args.p}, {args.runs} runs a point (one batch)")
    print(f"{'size':>5} {'agents':>6} {'rounds':>8} {'s/run':>8} {'ms/round':>9}")
    for size in (int(s) for s in args.sizes.split(",")):
        rounds, sec = point(args.selector, size, args.fixed_agents, args.runs, args.p)
        print(f"{size:5d} {args.fixed_agents:6d} {rounds:8.1f} {sec:8.3f} {1000 * sec / rounds:9.2f}")
    for agents in (int(a) for a in args.agents.split(",")):
        rounds, sec = point(args.selector, args.fixed_size, agents, args.runs, args.p)
        print(f"{args.fixed_size:5d} {agents:6d} {rounds:8.1f} {sec:8.3f} {1000 * sec / rounds:9.2f}")


if __name__ == "__main__":
    main()
