"""A third-party selector's speed against the built-ins: the kernel protocol's target.

    python benchmarks/plugin_speed.py [--reps 400] [--repeats 3]

Sweeps the example third-party selector ``farthest`` (``examples/farthest-frontier``, registered
at run time from its source) and the built-in ``cu-jgr`` (which also scores every reachable
candidate) over the same 30x30 cells (obstacle probability 0.85, 4 and 10 agents, ``--reps``
runs each, so 800 runs at the default), in this process, one Taichi thread: ``farthest`` with its
kernel form (the default path), ``farthest`` with its numpy ``select`` (``ModelOptions(fused=False)``,
the path every third-party plugin took before), and ``cu-jgr``. Each figure is the median wall
time of ``--repeats`` sweeps; the target is ``farthest``'s kernel form within 1.5 times ``cu-jgr``.
Kernel loading is done before the clock starts (one tiny run each).
"""

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 1.5


def _registry():
    from mazex.core.plugins import Entry, build_registry

    sys.path.insert(0, str(ROOT / "examples" / "farthest-frontier" / "src"))
    import mazex_farthest

    reg = build_registry()
    if "farthest" not in reg.entries["selector"]:
        reg.entries["selector"]["farthest"] = Entry("selector", "farthest", mazex_farthest.Farthest,
                                                    "mazex-farthest-frontier", "0.1.0")
    return reg


def sweep_seconds(selector: str, reps: int, fused: bool, reg) -> float:
    """Wall time of the cells (30x30, 0.85, 4 and 10 agents), ``reps`` seeded runs each, in
    chunks of 50 runs as ``explore sweep`` makes them."""
    from mazex.core import ExperimentConfig, ModelOptions, run_batch
    from mazex.core.study.plan import rep_seed

    t0 = time.perf_counter()
    for agents in (4, 10):
        config = ExperimentConfig(selector=selector, agents=agents, size=30, obstacle_prob=0.85,
                                  options=ModelOptions(fused=fused))
        seeds = [rep_seed(0, 30, 0.85, agents, r) for r in range(reps)]
        for start in range(0, reps, 50):
            run_batch(config, seeds[start:start + 50], registry=reg)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    os.environ["MAZEX_THREADS"] = "1"
    reg = _registry()
    cases = (("farthest", True, "farthest, kernel form"), ("farthest", False, "farthest, numpy select"),
             ("cu-jgr", True, "cu-jgr (built-in)"))
    for selector, fused, _ in cases:  # load (or compile) the kernels outside the clock
        sweep_seconds(selector, 1, fused, reg)
    times = {label: [] for *_, label in cases}
    for _ in range(args.repeats):  # interleaved, so that a slow phase of the machine hits all
        for selector, fused, label in cases:
            times[label].append(sweep_seconds(selector, args.reps, fused, reg))
    runs = 2 * args.reps
    print(f"{runs} runs a sweep (30x30, 0.85, 4 and 10 agents), one thread, median of {args.repeats}:")
    med = {label: statistics.median(v) for label, v in times.items()}
    base = med["cu-jgr (built-in)"]
    for label, sec in med.items():
        print(f"  {label:<24} {sec:7.2f} s  {sec / base:5.2f}x cu-jgr")
    ratio = med["farthest, kernel form"] / base
    print(f"kernel form / cu-jgr: {ratio:.2f}x (target at most {TARGET}x): "
          f"{'met' if ratio <= TARGET else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
