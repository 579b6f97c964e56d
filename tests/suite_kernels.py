"""Compile, before pytest-xdist starts its workers, the kernels that several of the suite's
processes use.

Taichi writes the kernels a process compiled to its cache only when that process stops. So under
``make test`` each worker, and each process a test starts (``explore run``, a sweep's workers), that
needs a kernel nobody has written yet compiles it again. From an empty cache (2026-12-25,
``pytest -n 2 --dist loadfile``, every first launch logged) the suite compiled 38 whole-run
kernels 77 times: 39 compiles, 365 s of its CPU time, were repeats of a kernel another process
had compiled but not yet written. A kernel loaded from the cache takes about 2 s, a compile 7-15 s.

:func:`warm_before_workers` (called by ``tests/conftest.py`` in pytest's own process, only when
the suite runs on workers) compiles the combinations of :data:`SHARED` in two processes, each
writing its kernels to the cache as it stops, and only then lets the workers start; they load
those kernels. A stamp in the cache folder, named for a hash of every kernel source and of the
Taichi settings, lets a later run skip the step (a second or two) while nothing has changed;
``MAZEX_SUITE_WARM=0`` turns the step off. The kernels are those the suite itself would compile:
the same environment (one thread, Taichi's plain optimisation, tests/conftest.py) and the same
calls. Nothing here changes what a test checks: a kernel missing from the cache is compiled by
whoever needs it, as before.

    python tests/suite_kernels.py GROUP    # compile one group (0 or 1), as warm_before_workers does
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import time
from pathlib import Path

from mazex.core.warm import SELECTORS

ROOT = Path(__file__).resolve().parent.parent

#: the combinations (selector, comm, partitioner, faults) that two or more of the suite's
#: processes used in two runs from an empty cache on 2026-12-25 (which process runs what changes
#: from run to run), with the seconds a compile took then (for the groups' balance only); the
#: paper's six selectors also run step by step (their small kernels)
SHARED = (
    ("nf", "broadcast", "voronoi", "none", 13.0),
    ("cu-lvp", "broadcast", "voronoi", "none", 13.0),
    ("cu-bso", "broadcast", "voronoi", "none", 12.0),
    ("cu-jgr", "broadcast", "voronoi", "none", 9.0),
    ("cu-mnm", "broadcast", "voronoi", "none", 8.5),
    ("hedac", "broadcast", "voronoi", "none", 7.0),
    ("nf", "broadcast", "none", "none", 8.0),
    ("cu-lvp", "broadcast", "none", "none", 10.0),
    ("cu-bso", "broadcast", "none", "none", 9.0),
    ("cu-jgr", "broadcast", "none", "none", 7.0),
    ("cu-mnm", "broadcast", "none", "none", 6.5),
    ("hedac", "broadcast", "none", "none", 5.5),
    ("nf", "lossy", "voronoi", "none", 10.0),
    ("cu-lvp", "lossy", "voronoi", "none", 8.5),
    ("minpos", "lossy", "voronoi", "none", 7.8),
    ("nf", "broadcast", "voronoi", "dropout", 9.5),
    ("minpos", "broadcast", "voronoi", "none", 10.0),
    ("hungarian", "broadcast", "voronoi", "none", 8.5),
    ("nf", "broadcast", "geodesic-voronoi", "none", 10.5),
    ("cu-lvp", "broadcast", "geodesic-voronoi", "none", 10.0),
    ("minpos", "broadcast", "geodesic-voronoi", "none", 12.0),
    ("hungarian", "broadcast", "geodesic-voronoi", "none", 11.5),
)
#: selectors whose step-by-step kernels are compiled too: the paper's six, as ``make`` warms them
STEP_BY_STEP = SELECTORS
#: the environment switches that choose which kernels a process compiles
SWITCHES = ("MAZEX_THREADS", "MAZEX_ADVANCED_OPT", "MAZEX_CFG_OPT", "MAZEX_PYTHON_FIRST")
#: the most seconds the step may take before the suite goes on without it
TIMEOUT = 900


def groups() -> tuple[tuple, tuple]:
    """:data:`SHARED` in two groups of about equal compile time (longest first, each to the
    group with less so far)."""
    parts: tuple[list, list] = ([], [])
    load = [0.0, 0.0]
    for combo in sorted(SHARED, key=lambda c: -c[-1]):
        k = 0 if load[0] <= load[1] else 1
        parts[k].append(combo[:4])
        load[k] += combo[-1]
    return tuple(parts[0]), tuple(parts[1])


def source_hash() -> str:
    """A hash of every kernel's source (the kernels, the core and the plugins' packages), of the
    Python and Taichi versions, the switches and :data:`SHARED`: a stamp made with another hash
    says nothing about the cache."""
    import taichi

    h = hashlib.sha256()
    folders = [ROOT / "kernels" / "src", ROOT / "core" / "src"]
    folders += sorted((ROOT / "plugins").glob("*/src"))
    for folder in folders:
        for path in sorted(folder.rglob("*.py")):
            h.update(str(path.relative_to(ROOT)).encode())
            h.update(path.read_bytes())
    h.update(repr((sys.version, taichi.__version__, SHARED, STEP_BY_STEP,
                   [os.environ.get(k) for k in SWITCHES])).encode())
    return h.hexdigest()[:16]


def _paths(combo: tuple) -> tuple[bool, ...]:
    """The ``fused`` options a combination runs with: the whole-run kernel, and for the paper's
    selectors with the paper's comm model and partitioner also the step-by-step path."""
    selector, comm, partitioner, faults = combo
    paper = (comm, partitioner, faults) == ("broadcast", "voronoi", "none")
    return (True, False) if paper and selector in STEP_BY_STEP else (True,)


def compile_group(index: int) -> int:
    """Compile group ``index``'s kernels (nothing when its stamp is there), write them to the
    cache and then the stamp; returns an exit status."""
    import fcntl

    from mazex.core import ExperimentConfig, ModelOptions, run_batch
    from mazex.kernels import runtime

    runtime.ensure_init()
    folder = Path(runtime.cache_folder())
    stamp = folder / f"mazex-suite-{index}-{source_hash()}"
    if stamp.exists():
        return 0
    for combo in groups()[index]:
        selector, comm, partitioner, faults = combo
        for fused in _paths(combo):
            run_batch(ExperimentConfig(selector=selector, comm=comm, partitioner=partitioner,
                                       faults=faults, agents=2, size=7, obstacle_prob=0.5,
                                       options=ModelOptions(fused=fused)), [0])
    # one group writes the cache at a time: Taichi skips a process's write while another holds
    # the cache's lock
    with open(folder / "mazex-suite.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        runtime.stop(quiet=True)
    for old in folder.glob(f"mazex-suite-{index}-*"):
        old.unlink(missing_ok=True)
    stamp.touch()
    return 0


def warm_before_workers() -> None:
    """Compile both groups at once, in two processes, and wait for them (see the module's
    docstring). A group that fails or runs past :data:`TIMEOUT` is only reported: its kernels
    are then compiled where the tests need them."""
    t0 = time.perf_counter()
    env = {**os.environ, "MAZEX_QUIET": "1"}
    children = [subprocess.Popen([sys.executable, __file__, str(k)], env=env, cwd=ROOT,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                for k in (0, 1)]
    failed = []
    for k, child in enumerate(children):
        try:
            _, err = child.communicate(timeout=max(1.0, TIMEOUT - (time.perf_counter() - t0)))
        except subprocess.TimeoutExpired:
            child.kill()
            child.communicate()
            failed.append(f"group {k} ran past {TIMEOUT} s")
            continue
        if child.returncode != 0:
            lines = [line for line in err.splitlines() if line.strip()]
            failed.append(f"group {k}: {lines[-1] if lines else f'exit {child.returncode}'}")
    took = time.perf_counter() - t0
    if failed:
        print(f"suite kernels: not all compiled beforehand ({'; '.join(failed)}); the tests "
              f"compile what they need", file=sys.stderr)
    elif took > 5:
        print(f"suite kernels: the shared kernels compiled in {took:.0f} s, before the workers",
              file=sys.stderr)


if __name__ == "__main__":
    sys.exit(compile_group(int(sys.argv[1])))
