"""Per-agent-step cost of selectors against cu-lvp's on the paper's 30x30 mazes (issue 14).

    MAZEX_THREADS=1 python benchmarks/per_step.py [--seeds 100] [--repeats 1]
        [--selectors cu-lvp,hedac,cu-bso] [--agents 4,10] [--probs 0.15,0.5,0.85]

For every cell (selector, agents, obstacle probability) it runs ``run_batch`` over the same
``--seeds`` seeds (one warm-up call first, so kernel loading is not timed) and reports the
seconds per agent step, ``sum(compute_seconds) / sum(rounds * agents)``, in microseconds, and
its ratio to the first selector's (cu-lvp) in the same cell. With ``--repeats`` above 1 each
cell's figure is the median of the repeats. The last lines give each selector's cost over the
whole grid of cells, every cell weighted by its agent steps (the study's own measure of a
selector's cost per step), and its ratio to the first's. ``--study`` takes the paper study's
cells (agents 1, 2, 4, 6, 8, 10, 15 and 20; obstacle probabilities 0.15 and 0.85) instead of
``--agents`` and ``--probs``. ``--digest`` also prints a digest of every result row's
deterministic metrics (rounds, moves, coverage curve), which must not change.
"""

import argparse
import hashlib
import json
import os
import statistics
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--selectors", default="cu-lvp,hedac,cu-bso")
    ap.add_argument("--agents", default="4,10")
    ap.add_argument("--probs", default="0.15,0.5,0.85")
    ap.add_argument("--study", action="store_true",
                    help="the study's cells: agents 1,2,4,6,8,10,15,20 and probabilities 0.15,0.85")
    ap.add_argument("--digest", action="store_true")
    args = ap.parse_args(argv)
    if args.study:
        args.agents, args.probs = "1,2,4,6,8,10,15,20", "0.15,0.85"
    os.environ.setdefault("MAZEX_THREADS", "1")
    from mazex.core import ExperimentConfig, run_batch

    selectors = args.selectors.split(",")
    agents_list = [int(a) for a in args.agents.split(",")]
    probs = [float(p) for p in args.probs.split(",")]
    seeds = list(range(args.seeds))
    for s in selectors:  # warm-up: load every kernel before any clock starts
        run_batch(ExperimentConfig(selector=s, agents=4, size=30, obstacle_prob=0.85), [0])
    us: dict = {}
    steps_of: dict = {}
    digest = hashlib.sha256()
    t_all = time.perf_counter()
    for agents in agents_list:
        for p in probs:
            for s in selectors:
                vals = []
                for _ in range(args.repeats):
                    rows = run_batch(ExperimentConfig(selector=s, agents=agents, size=30,
                                                      obstacle_prob=p), seeds)
                    secs = sum(r["compute_seconds"] for r in rows)
                    steps = sum(r["rounds"] * agents for r in rows)
                    vals.append(1e6 * secs / steps)
                if args.digest:
                    for r in rows:
                        digest.update(json.dumps([s, agents, p, r["rounds"], r["agent_distance"],
                                                  r["coverage_curve"], r["comm_cost_bits"]]).encode())
                us[(s, agents, p)] = statistics.median(vals)
                steps_of[(s, agents, p)] = steps
    base = selectors[0]
    head = f"{'agents':>6} {'p':>5} " + " ".join(f"{s + ' us':>11}" for s in selectors) + " " + \
        " ".join(f"{s + '/' + base:>14}" for s in selectors[1:])
    print(head)
    for agents in agents_list:
        for p in probs:
            b = us[(base, agents, p)]
            line = f"{agents:>6} {p:>5} " + " ".join(f"{us[(s, agents, p)]:>11.2f}" for s in selectors)
            line += " " + " ".join(f"{us[(s, agents, p)] / b:>14.2f}" for s in selectors[1:])
            print(line)
    def over_grid(s):
        # microseconds per agent step over every cell, each weighted by its agent steps
        cells = [(a, p) for a in agents_list for p in probs]
        steps = sum(steps_of[(s, a, p)] for a, p in cells)
        return sum(us[(s, a, p)] * steps_of[(s, a, p)] for a, p in cells) / steps

    for s in selectors:
        line = f"over the grid: {s} {over_grid(s):.2f} us"
        if s != base:
            line += f", {over_grid(s) / over_grid(base):.2f} x {base}"
        print(line)
    print(f"total wall {time.perf_counter() - t_all:.1f} s")
    if args.digest:
        print("digest", digest.hexdigest()[:16])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
