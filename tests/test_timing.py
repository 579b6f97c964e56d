"""Timing measures the runs alone: kernel compilation or loading happens before the clock starts.

A process's first batch used to carry the loading of its kernels in ``compute_seconds`` and
``exploration_time`` (a sweep's first chunk per worker was about 50 times slower than the rest),
which corrupted the time figure, the composite index and Copeland."""

import json
import os
import subprocess
import sys

_SCRIPT = r"""
import json, statistics
from mazex.core import ExperimentConfig, run_batch
from mazex.core.study.executors import ChunkTask, run_chunk
cfg = ExperimentConfig(selector=SELECTOR, agents=2, size=15)
first = [r["compute_seconds"] for r in run_batch(cfg, range(6))]
again = [r["compute_seconds"] for r in run_batch(cfg, range(6))]
# a sweep's chunk in a process that has not loaded this configuration's kernels yet
cfg3 = ExperimentConfig(selector=SELECTOR, agents=3, size=15)
chunk = [o[2]["exploration_time"] / o[2]["rounds"] for o in run_chunk(ChunkTask(0, cfg3, tuple(range(6)), tuple(range(6))))]
chunk2 = [o[2]["exploration_time"] / o[2]["rounds"] for o in run_chunk(ChunkTask(0, cfg3, tuple(range(6)), tuple(range(6))))]
print(json.dumps([statistics.median(first), statistics.median(again),
                  statistics.median(chunk), statistics.median(chunk2)]))
"""


def _medians(selector: str) -> list[float]:
    out = subprocess.run([sys.executable, "-c", _SCRIPT.replace("SELECTOR", repr(selector))],
                         capture_output=True, text=True, timeout=300, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_first_batch_of_a_process_is_timed_like_later_ones():
    # the same seeds twice in a fresh process: the same work, so the first batch's times are
    # within noise of the second's (loading the kernels takes about a second or more, the runs
    # about a millisecond each)
    for selector in ("nf", "hedac"):
        first, again, chunk, chunk2 = _medians(selector)
        assert first <= 3 * again + 0.002, (selector, first, again)
        assert chunk <= 3 * chunk2 + 0.0005, (selector, chunk, chunk2)


_START = r"""
import inspect, sys
reads = []
frameinfo = inspect.getframeinfo
inspect.getframeinfo = lambda *a, **k: reads.append(1) or frameinfo(*a, **k)
from mazex.kernels import runtime
ti = runtime.ensure_init()
from taichi.lang import kernel_impl
print(len(reads), kernel_impl._inside_class is runtime._inside_class_body)
"""


def test_taichi_starts_without_reading_sources_for_its_own_decorations():
    # Taichi's check whether a decorated function sits in a class body reads the caller's source
    # (inspect.getframeinfo) for each of the ~90 ti.func/ti.kernel decorations of its own package
    # while it imports: replaced before they run, it reads none (about 60 ms of `import taichi`)
    out = subprocess.run([sys.executable, "-c", _START], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.split()[-2:] == ["0", "True"], out.stdout


def test_the_kernel_cache_holds_every_builtin_combination():
    # Taichi's default 100 MiB cache limit deletes the least recently used quarter when passed:
    # the built-in combinations' kernels (about 1 MB each) would push each other out and
    # compile again (15-90 s each) in every other process
    from taichi.lang import impl

    from mazex.kernels import runtime

    runtime.ensure_init()
    assert impl.current_cfg().offline_cache_max_size_of_files >= 1 << 30


def test_a_quick_exit_keeps_what_taichi_compiled(tmp_path):
    """``explore`` ends by stopping Taichi and freezing the garbage collector (a quicker exit,
    ``mazex.kernels.runtime.quick_exit``); Taichi's cache must still hold what the process
    compiled: a second process loads it and compiles nothing."""
    import os
    from pathlib import Path

    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(tmp_path / "cache")}
    exe = Path(sys.executable).with_name("explore")
    cmd = [str(exe), "map", "export", "--size", "41", "--seed", "1", "--out", str(tmp_path / "m.map")]
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 0, first.stderr
    cache = tmp_path / "cache"
    compiled = {p.name: p.stat().st_mtime_ns for p in cache.rglob("*.tic")}
    assert compiled and (cache / "ticache.tcb").exists() or list(cache.rglob("*.tcb"))
    again = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert again.returncode == 0, again.stderr
    assert {p.name: p.stat().st_mtime_ns for p in cache.rglob("*.tic")} == compiled


def test_make_compiles_each_of_the_paper_selectors_once():
    """``python -m mazex.core.warm`` (run by make) splits the paper's six selectors over its two
    processes: each exactly once."""
    from mazex.core.warm import GROUPS, SELECTORS

    assert len(GROUPS) == 2 and sorted(s for g in GROUPS for s in g) == sorted(SELECTORS)


def test_a_cache_held_by_another_process_is_not_reported_as_damaged(tmp_path):
    """Where another process holds the kernel cache's lock as this one exits (sweep workers or
    parallel tests exiting together), Taichi skips writing this process's kernels and warns that
    the cache needs cleaning, which it does not: ``explore`` says nothing of it unless verbose."""
    import os
    from pathlib import Path

    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / "ticache.lock").touch()  # held by "another process" for the whole run
    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache)}
    exe = str(Path(sys.executable).with_name("explore"))
    cmd = ["map", "export", "--size", "41", "--seed", "1", "--out", str(tmp_path / "m.map")]
    quiet = subprocess.run([exe, *cmd], capture_output=True, text=True, env=env, timeout=600)
    assert quiet.returncode == 0, quiet.stderr
    assert "Lock" not in quiet.stderr and "cache clean" not in quiet.stderr, quiet.stderr
    loud = subprocess.run([exe, "-v", *cmd], capture_output=True, text=True, env=env, timeout=600)
    assert loud.returncode == 0 and "ticache.lock failed" in loud.stderr, loud.stderr


def test_a_lock_left_by_a_killed_process_is_cleared(tmp_path):
    """A process killed while it wrote the kernel cache leaves Taichi's lock file behind, and
    Taichi never removes it: every later process would load and save nothing (compiling every
    kernel again). A lock older than runtime.STALE_LOCK_SECONDS is removed at Taichi's start;
    a fresh one (a live process's, the test above) is left alone."""
    import time
    from pathlib import Path

    cache = tmp_path / "cache"
    cache.mkdir()
    lock = cache / "ticache.lock"
    lock.touch()
    old = time.time() - 3600
    os.utime(lock, (old, old))
    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache)}
    exe = str(Path(sys.executable).with_name("explore"))
    cmd = ["-v", "map", "export", "--size", "41", "--seed", "1", "--out", str(tmp_path / "m.map")]
    got = subprocess.run([exe, *cmd], capture_output=True, text=True, env=env, timeout=600)
    assert got.returncode == 0, got.stderr
    assert "ticache.lock failed" not in got.stderr, got.stderr
    assert not lock.exists() and list(cache.glob("*.tic")), sorted(p.name for p in cache.iterdir())


_STOP_THEN_DIE = r"""
import os, sys
from mazex.core import ExperimentConfig, ModelOptions, run_batch
from mazex.kernels import runtime
run_batch(ExperimentConfig(selector="nf", agents=2, size=7, options=ModelOptions(fused=False)), [0])
runtime.stop(quiet=True)
print(len([f for f in os.listdir(sys.argv[1]) if f.endswith(".tic")]), flush=True)
os._exit(0)  # no interpreter exit: what is not written by now is lost
"""


def test_stopping_taichi_writes_the_kernel_cache_before_the_process_exits(tmp_path):
    """``runtime.stop()`` writes the cache at once; tests/conftest.py calls it when a pytest
    session ends, because pytest-xdist kills a worker still busy ten seconds later, and one
    killed in Taichi's own write at exit left the cache's lock behind."""
    cache = tmp_path / "cache"
    cache.mkdir()
    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache), "MAZEX_PYTHON_FIRST": "0"}
    out = subprocess.run([sys.executable, "-c", _STOP_THEN_DIE, str(cache)], capture_output=True,
                         text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.split()[-1]) > 0 and not (cache / "ticache.lock").exists()


_FIELD_IDS = r"""
import sys
from mazex.core import ExperimentConfig, ModelOptions, run_batch
first = sys.argv[1]
if first != "nothing":
    selector, path = first.split(":")
    run_batch(ExperimentConfig(selector=selector, agents=2, size=7, obstacle_prob=0.5,
                               options=ModelOptions(fused=path == "fused")), [0])
from mazex.kernels.heat_cone import HEAT_SLOT, heat_pool
print(heat_pool(1, HEAT_SLOT)[1].snode.ptr.id)
"""


def test_the_heat_scratch_has_the_same_field_ids_whatever_a_process_ran_first():
    # Taichi's kernel cache names a kernel's fields by SNode ids, numbered in the order a process
    # makes fields: the heat selector's whole-run kernel must get the ids make's warm-up gave it
    # (its kernel first) in a sweep worker that ran other selectors, or the step path, first;
    # otherwise every worker compiles it again (minutes a study)
    ids = set()
    for first in ("nothing", "nf:fused", "hedac:step", "hedac:fused"):
        out = subprocess.run([sys.executable, "-c", _FIELD_IDS, first], capture_output=True,
                             text=True, timeout=300, check=True,
                             env={**os.environ, "MAZEX_THREADS": "1", "MAZEX_QUIET": "1"})
        ids.add((first, out.stdout.strip().splitlines()[-1]))
    assert len({got for _, got in ids}) == 1, sorted(ids)
