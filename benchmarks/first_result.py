"""How long a newcomer waits for a first result: ``explore run`` in a fresh process.

    python benchmarks/first_result.py [--repeats 5]

Runs ``explore run`` with the defaults (cu-lvp, 4 agents, 30x30) and with ``--selector hedac``,
each ``--repeats`` times in a fresh process with a warm kernel cache (the cases taking turns), and
prints the median wall time (target: at most 1.0 s each). A single run that small takes the
step-by-step path by default (``single_run_is_fused`` in ``mazex.core.experiment``); the same two
commands with ``--fused`` (the whole-run kernel) are timed beside them. Then it splits one fresh process's time into its
parts: the interpreter's start and exit, the imports, the command line (typer, the plugins'
entry points, the checks), Taichi's start, the kernels' tracing (Taichi's Python front end, which
runs even when the compiled kernel comes from its cache) and first launches (Taichi optimises and
compiles the cached LLVM IR again), the run itself, and the rest.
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

# Runs `explore run ARGS` in this process as the console script would, and prints one JSON object
# of seconds per part.
_PROBE = r"""
import time, json, sys, io, contextlib
t0 = time.perf_counter()
import taichi
from taichi.lang import kernel_impl
kernels = {}
def timed(kind, orig):
    def wrapper(self, *a, **k):
        t = time.perf_counter()
        try:
            return orig(self, *a, **k)
        finally:
            key = (kind, self.func.__name__)
            kernels[key] = kernels.get(key, 0.0) + time.perf_counter() - t
    return wrapper
kernel_impl.Kernel.materialize = timed("trace", kernel_impl.Kernel.materialize)
kernel_impl.Kernel.launch_kernel = timed("launch", kernel_impl.Kernel.launch_kernel)
init = {"s": 0.0}
orig_init = taichi.init
def timed_init(*a, **k):
    t = time.perf_counter()
    try:
        return orig_init(*a, **k)
    finally:
        init["s"] += time.perf_counter() - t
taichi.init = timed_init
import mazex.cli.app as app
t1 = time.perf_counter()
marks = {}
rows = []
orig_load, orig_batch = app.load_kernels, app.run_batch
def load(*a, **k):
    marks.setdefault("command line", time.perf_counter())
    return orig_load(*a, **k)
def batch(*a, **k):
    out = orig_batch(*a, **k)
    rows.extend(out)
    return out
app.load_kernels, app.run_batch = load, batch
sys.argv = ["explore", "run"] + ARGS
with contextlib.redirect_stdout(io.StringIO()):
    try:
        app.main()
    except SystemExit:
        pass
t2 = time.perf_counter()
parts = {"imports (taichi, numpy, typer, mazex)": t1 - t0,
         "command line (typer, plugin entry points, checks)": marks["command line"] - t1,
         "taichi start (ti.init)": init["s"]}
small = {"trace": [0, 0.0], "launch": [0, 0.0]}
for (kind, name), sec in kernels.items():
    if sec >= 0.05:
        parts[f"{kind} {name}"] = sec
    else:
        small[kind][0] += 1
        small[kind][1] += sec
for kind, (n, sec) in small.items():
    if n:
        parts[f"{kind} {n} small kernels"] = sec
parts["run itself (compute_seconds)"] = rows[0]["compute_seconds"]
parts["the rest (maze, set-up, warm-up round, metrics)"] = (t2 - t0) - sum(parts.values())
print(json.dumps(parts))
"""


def wall(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([str(EXPLORE), *args], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def breakdown(extra: list[str]) -> tuple[dict, float]:
    """One fresh process's parts, and its wall time from outside."""
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _PROBE.replace("ARGS", repr(list(extra)))],
                         check=True, capture_output=True, text=True)
    whole = time.perf_counter() - t0
    parts = json.loads(out.stdout.strip().splitlines()[-1])
    return {"python start and exit": whole - sum(parts.values()), **parts}, whole


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    os.environ.pop("MAZEX_THREADS", None)
    cases = (("explore run", []), ("explore run --selector hedac", ["--selector", "hedac"]))
    fused = tuple((f"{label} --fused", [*extra, "--fused"]) for label, extra in cases)
    for _, extra in cases + fused:
        wall(["run", *extra])  # the kernel cache warm for each
    times = {label: [] for label, _ in cases + fused}
    for _ in range(args.repeats):  # the cases take turns, so that a slow spell of a shared machine
        for label, extra in cases + fused:  # falls on all of them alike
            times[label].append(wall(["run", *extra]))
    for label, extra in cases + fused:
        med = statistics.median(times[label])
        verdict = f"{'met' if med <= TARGET else 'NOT met'} (target {TARGET} s)" if "--fused" not in extra \
            else "(the whole-run kernel)"
        print(f"{label:<38} median {med:.2f} s of {args.repeats} "
              f"({', '.join(f'{t:.2f}' for t in times[label])}): {verdict}")
    for label, extra in cases + fused[:1]:
        parts, whole = breakdown(extra)
        print(f"where a fresh process's time goes ({label}, {whole:.2f} s):")
        for name, sec in parts.items():
            print(f"  {name:<52} {sec:6.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
