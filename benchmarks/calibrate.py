"""Compare mean rounds, cost and communication with the reference's published 15x15 figures.

    python benchmarks/calibrate.py [--selectors nf,cu-lvp] [--runs 200]

For every row of the reference's published 15x15 figures (500 reference runs a row; shipped as
``mazex/core/data/reference-15.csv`` in mazex-core) it runs ``--runs``
seeded runs here and prints ours, the reference, the relative difference and
``z = diff / sqrt(sd_ref^2/500 + sd_ours^2/n)``. A metric passes when it is within its relative
tolerance (rounds and cost 5%; communication 5% for nf, 10% for the other selectors) or |z| <= 3.
Exit status 1 when any row fails.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time

import numpy as np

from mazex.core import ExperimentConfig, run_batch

from importlib import resources

DEFAULT_CSV = resources.files("mazex.core") / "data" / "reference-15.csv"
METRICS = (("rounds", "rounds"), ("exploration_cost", "exploration_cost"), ("comm_cost_bits", "comm_cost_bits"))


def tolerance(selector: str, metric: str) -> float:
    if metric == "comm_cost_bits":
        return 0.05 if selector == "nf" else 0.10
    return 0.05


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", default=str(DEFAULT_CSV))
    ap.add_argument("--selectors", default="")
    ap.add_argument("--agents", default="")
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seed", type=int, default=12345)
    args = ap.parse_args(argv)
    try:
        with open(args.csv, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        print(f"error: calibration figures {args.csv}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    wanted = set(filter(None, args.selectors.split(",")))
    agents = set(int(a) for a in filter(None, args.agents.split(",")))
    failures = 0
    print(f"{'selector':8} {'p':>4} {'A':>2} | {'metric':6} {'ours':>10} {'ref':>10} {'diff%':>7} {'z':>6} ok")
    for k, row in enumerate(rows):
        sel = row["selector"]
        if wanted and sel not in wanted:
            continue
        a = int(row["agents"])
        if agents and a not in agents:
            continue
        p = float(row["obstacle_prob"])
        cfg = ExperimentConfig(selector=sel, agents=a, size=int(row["size"]), obstacle_prob=p)
        seeds = [args.seed + 100_000 * k + r for r in range(args.runs)]
        t = time.perf_counter()
        res = run_batch(cfg, seeds)
        dt = time.perf_counter() - t
        for metric, col in METRICS:
            ours = np.array([r[metric] for r in res], dtype=float)
            m, sd = ours.mean(), ours.std(ddof=1)
            ref_m, ref_sd = float(row[f"{col}_mean"]), float(row[f"{col}_std"])
            se = math.sqrt(ref_sd**2 / int(row["reps"]) + sd**2 / len(ours))
            diff = m - ref_m
            rel = diff / ref_m if ref_m else (0.0 if diff == 0 else math.inf)
            z = diff / se if se > 0 else (0.0 if diff == 0 else math.inf)
            ok = abs(rel) <= tolerance(sel, metric) or abs(z) <= 3
            failures += not ok
            short = {"rounds": "rounds", "exploration_cost": "cost", "comm_cost_bits": "comm"}[metric]
            print(f"{sel:8} {p:4.2f} {a:2d} | {short:6} {m:10.2f} {ref_m:10.2f} {100*rel:7.2f} {z:6.2f} "
                  f"{'yes' if ok else 'NO'}" + (f"   ({dt:.1f}s)" if metric == "rounds" else ""))
        sys.stdout.flush()
    print(f"rows failing: {failures}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
