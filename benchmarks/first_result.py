"""How long a newcomer waits for a first result: ``explore run`` in a fresh process.

    python benchmarks/first_result.py [--repeats 5]

Runs ``explore run`` with the defaults (cu-lvp, 4 agents, 30x30) and with ``--selector hedac``,
each ``--repeats`` times in a fresh process with a warm kernel cache, and prints the median wall
time (target: at most 1.0 s each). Then it splits one fresh process's time into its parts:
Python and the imports, Taichi's start, each kernel's tracing (Taichi's Python front end, which
runs even when the compiled kernel comes from its cache) and first launch (loading and linking the
cached code), the run itself, and the rest.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

EXPLORE = Path(sys.executable).with_name("explore")
TARGET = 1.0

_PROBE = r"""
import time, json, sys
t0 = time.perf_counter()
from taichi.lang import kernel_impl
marks = {"imports": 0.0}
orig_mat, orig_launch = kernel_impl.Kernel.materialize, kernel_impl.Kernel.launch_kernel
def mat(self, *a, **k):
    t = time.perf_counter(); r = orig_mat(self, *a, **k)
    key = "trace " + self.func.__name__
    marks[key] = marks.get(key, 0.0) + time.perf_counter() - t
    return r
def launch(self, *a, **k):
    t = time.perf_counter(); r = orig_launch(self, *a, **k)
    key = "launch " + self.func.__name__
    marks[key] = marks.get(key, 0.0) + time.perf_counter() - t
    return r
kernel_impl.Kernel.materialize, kernel_impl.Kernel.launch_kernel = mat, launch
t_taichi_import = time.perf_counter()
import mazex.cli.app
from mazex.core import ExperimentConfig, run_batch
from mazex.kernels import runtime
t1 = time.perf_counter()
runtime.ensure_init()
t2 = time.perf_counter()
row = run_batch(ExperimentConfig(selector=SELECTOR), [0])[0]
t3 = time.perf_counter()
parts = {"python, imports (taichi, numpy, mazex, typer)": t1 - t0, "taichi start (ti.init)": t2 - t1}
kernels = {k: v for k, v in marks.items() if k != "imports"}
parts.update(kernels)
parts["run itself (compute_seconds)"] = row["compute_seconds"]
parts["the rest (maze, set-up, metrics, python glue)"] = (t3 - t2) - sum(kernels.values()) - row["compute_seconds"]
print(json.dumps(parts))
"""


def wall(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([str(EXPLORE), *args], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def breakdown(selector: str) -> dict:
    out = subprocess.run([sys.executable, "-c", _PROBE.replace("SELECTOR", repr(selector))],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    os.environ.pop("MAZEX_THREADS", None)
    cases = (("explore run", []), ("explore run --selector hedac", ["--selector", "hedac"]))
    for _, extra in cases:
        wall(["run", *extra])  # the kernel cache warm for both
    for label, extra in cases:
        times = [wall(["run", *extra]) for _ in range(args.repeats)]
        med = statistics.median(times)
        print(f"{label:<30} median {med:.2f} s of {args.repeats} "
              f"({', '.join(f'{t:.2f}' for t in times)}): "
              f"{'met' if med <= TARGET else 'NOT met'} (target {TARGET} s)")
    for selector in ("cu-lvp", "hedac"):
        parts = breakdown(selector)
        print(f"where a fresh process's time goes ({selector}, {sum(parts.values()):.2f} s in all):")
        for name, sec in parts.items():
            print(f"  {name:<50} {sec:6.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
