"""How the cost of a run grows with maze size and agent count, and the scale targets.

    python benchmarks/scaling.py [--selector cu-lvp] [--runs 5] [--sizes 15,30,50,100] [--agents 1,5,10,20,50]
    python benchmarks/scaling.py --fit [--selector cu-lvp]
    python benchmarks/scaling.py --targets [--only 1,3] [--repeats 3]

The table: each point is one batch of ``--runs`` seeded runs; it prints the mean rounds, seconds per
run (batch wall time / runs) and milliseconds per round.

``--fit`` measures a round's CPU cost on a grid of sizes and agent counts (one run a point, the
paper's maze at 0.85, one thread) and prints the fitted exponents of ``ms/round ~ area^a *
agents^b`` and each run's peak memory (the process's maximum resident set; each point runs in its
own process).

``--targets`` runs the scale targets of the scaling issue, each in a fresh process (one Taichi
thread, a warm kernel cache: a process before it compiles what the cache lacks, untimed) stopped
at its limit, and prints met or NOT met:

1. a 512 x 512 ``corridors`` maze of width 2, 64 agents, cu-lvp: at most 30 s a run;
2. the same with hedac: at most 120 s;
3. 256 agents on a 256 x 256 ``rooms`` map, cu-lvp: at most 60 s;
4. target 2's run with ``stall_rounds=1000`` (``--stall-rounds``, not the paper's rule): under the
   paper's rules that run never ends (hedac's agents stop finding cells at about 69% coverage and
   walk on to the round cap), so this is the figure a researcher gets with the stall rule, and it
   does not make target 2 met.

``--repeats N`` runs each target N times in turn and judges it by the median wall time (this
machine's speed varies by 20% or more from one stretch to the next), printing every run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

import numpy as np

#: (selector, maze, maze parameters, size, agents, limit in seconds, model options)
TARGETS = (
    ("cu-lvp", "corridors", {"width": 2}, 512, 64, 30.0, {}),
    ("hedac", "corridors", {"width": 2}, 512, 64, 120.0, {}),
    ("cu-lvp", "rooms", {}, 256, 256, 60.0, {}),
    ("hedac", "corridors", {"width": 2}, 512, 64, 120.0, {"stall_rounds": 1000}),
)

# one run in a fresh process: warm-up (kernel loading: two rounds of the same run), then the timed run
_ONE_RUN = r"""
import json, os, resource, sys, time
os.environ["MAZEX_THREADS"] = "1"
from mazex.core import ExperimentConfig, ModelOptions, run_batch
sel, maze, params, size, agents, p, model, warm_only = json.loads(sys.argv[1])
def config(**options):
    return ExperimentConfig(selector=sel, agents=agents, size=size, obstacle_prob=p,
                            maze_generator=maze, maze_params=params,
                            options=ModelOptions(**{**model, **options}))
# warm-up: two rounds of the same run load the kernels it uses (some forms size theirs to the grid)
run_batch(config(round_cap=2), [1])
if warm_only:
    sys.exit(0)
cpu, wall = time.process_time(), time.perf_counter()
row = run_batch(config(), [1])[0]
print(json.dumps({"cpu": time.process_time() - cpu, "wall": time.perf_counter() - wall,
                  "rounds": row["rounds"], "completed": bool(row["completed"]),
                  "coverage": row["coverage"],
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def one_run(selector: str, maze: str, params: dict, size: int, agents: int, p: float = 0.85,
            limit: float | None = None, options: dict | None = None,
            warm: bool = True) -> dict | None:
    """One timed run in a fresh process (``options``: model options); ``None`` when it passed
    ``limit`` seconds.

    With a limit, a first process only loads the run's kernels, without a limit, and exits: a
    kernel that is not in the cache yet is compiled there (minutes, for some forms at 512 x 512)
    and written to the cache as the process ends. The timed process, stopped at the limit (plus a
    minute for loading the cached kernels), would otherwise count the compile against the run,
    and, being stopped, never write the cache: every later try would compile again and be
    stopped again. ``warm=False`` skips that first process (the caller has just run it)."""
    def arg(warm_only: bool) -> str:
        return json.dumps([selector, maze, params, size, agents, p, options or {}, warm_only])

    if limit is not None and warm:
        subprocess.run([sys.executable, "-c", _ONE_RUN, arg(True)], stdout=subprocess.DEVNULL,
                       check=True)
    try:
        out = subprocess.run([sys.executable, "-c", _ONE_RUN, arg(False)], capture_output=True,
                             text=True, timeout=None if limit is None else limit + 60, check=True)
    except subprocess.TimeoutExpired:
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def targets(only: set[int] | None, repeats: int = 1) -> None:
    """Each target's run, ``repeats`` times in turn (one fresh process each); with more than one,
    the verdict goes by the median wall time (a run stopped at its limit counts as over it)."""
    each = "one run each" if repeats == 1 else f"median of {repeats} runs each"
    print(f"scale targets ({each}, one thread, fresh process, warm kernel cache):")
    for i, (sel, maze, params, size, agents, limit, options) in enumerate(TARGETS, 1):
        if only and i not in only:
            continue
        what = f"{i}. {sel:6s} {maze}{params or ''} {size}x{size}, {agents} agents"
        if options:
            what += f", {options} (not the paper's rules)"
        walls, last = [], None
        for r in range(repeats):
            t = time.perf_counter()
            got = one_run(sel, maze, params, size, agents, limit=limit, options=options,
                          warm=r == 0)
            walls.append(float("inf") if got is None else got["wall"])
            if got is None and repeats == 1:
                spent = time.perf_counter() - t
                print(f"  {what}: > {spent:.0f} s (stopped), target {limit:.0f} s: NOT met",
                      flush=True)
            last = got or last
        if last is None:
            if repeats > 1:
                print(f"  {what}: every run stopped past {limit:.0f} s, target {limit:.0f} s: "
                      f"NOT met", flush=True)
            continue
        wall = statistics.median(walls)
        verdict = "met" if wall <= limit else "NOT met"
        runs = "" if repeats == 1 else \
            f" (runs {', '.join('stopped' if w == float('inf') else f'{w:.1f}' for w in walls)} s)"
        print(f"  {what}: {'> limit' if wall == float('inf') else f'{wall:.1f} s'}{runs} "
              f"({last['rounds']} rounds, coverage {last['coverage']:.4f}, "
              f"{1000 * last['cpu'] / last['rounds']:.1f} ms a round, {last['rss_mb']:.0f} MB), "
              f"target {limit:.0f} s: {verdict}", flush=True)


def fit(selector: str) -> None:
    sizes, agent_counts = (32, 64, 128), (8, 16, 32, 64)
    print(f"{selector}: a round's CPU cost, paper maze 0.85, one run a point")
    print(f"{'size':>5} {'agents':>6} {'rounds':>7} {'ms/round':>9} {'peak MB':>8}")
    xs, ys = [], []
    for size in sizes:
        for agents in agent_counts:
            got = one_run(selector, "paper", {}, size, agents)
            ms = 1000 * got["cpu"] / got["rounds"]
            print(f"{size:5d} {agents:6d} {got['rounds']:7d} {ms:9.2f} {got['rss_mb']:8.0f}", flush=True)
            xs.append((1.0, np.log((2 * (size // 2) + 1) ** 2), np.log(agents)))
            ys.append(np.log(ms))
    (c, area_exp, agents_exp), *_ = np.linalg.lstsq(np.array(xs), np.array(ys), rcond=None)
    print(f"fitted: ms/round ~ area^{area_exp:.2f} * agents^{agents_exp:.2f}")


def point(selector: str, size: int, agents: int, runs: int, p: float) -> tuple[float, float]:
    from mazex.core import ExperimentConfig, run_batch

    cfg = ExperimentConfig(selector=selector, agents=agents, size=size, obstacle_prob=p)
    t = time.perf_counter()
    rows = run_batch(cfg, list(range(runs)))
    sec = (time.perf_counter() - t) / runs
    return float(np.mean([r["rounds"] for r in rows])), sec


def table(args) -> None:
    from mazex.core import ExperimentConfig, run_batch

    run_batch(ExperimentConfig(selector=args.selector, size=9, agents=2), [0])  # compile kernels
    print(f"{args.selector}, obstacle_prob {args.p}, {args.runs} runs a point (one batch)")
    print(f"{'size':>5} {'agents':>6} {'rounds':>8} {'s/run':>8} {'ms/round':>9}")
    for size in (int(s) for s in args.sizes.split(",")):
        rounds, sec = point(args.selector, size, args.fixed_agents, args.runs, args.p)
        print(f"{size:5d} {args.fixed_agents:6d} {rounds:8.1f} {sec:8.3f} {1000 * sec / rounds:9.2f}")
    for agents in (int(a) for a in args.agents.split(",")):
        rounds, sec = point(args.selector, args.fixed_size, agents, args.runs, args.p)
        print(f"{args.fixed_size:5d} {agents:6d} {rounds:8.1f} {sec:8.3f} {1000 * sec / rounds:9.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--selector", default="cu-lvp")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--p", type=float, default=0.85)
    ap.add_argument("--sizes", default="15,30,50,100")
    ap.add_argument("--agents", default="1,5,10,20,50")
    ap.add_argument("--fixed-agents", type=int, default=4)
    ap.add_argument("--fixed-size", type=int, default=30)
    ap.add_argument("--fit", action="store_true", help="fitted exponents and peak memory")
    ap.add_argument("--targets", action="store_true", help="the scale targets, met or NOT met")
    ap.add_argument("--only", default="", help="with --targets: their numbers, e.g. 1,3")
    ap.add_argument("--repeats", type=int, default=1,
                    help="with --targets: runs of each, the verdict by their median")
    args = ap.parse_args()
    if args.targets:
        if args.repeats < 1:
            ap.error("--repeats must be at least 1")
        targets({int(x) for x in args.only.split(",") if x}, args.repeats)
    elif args.fit:
        fit(args.selector)
    else:
        table(args)


if __name__ == "__main__":
    main()
