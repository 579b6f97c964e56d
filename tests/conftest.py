import os

import numpy as np
import pytest

# one Taichi thread: the variant single runs and sweep workers use (test_kernel_protocol.py runs two)
os.environ.setdefault("MAZEX_THREADS", "1")
# Taichi's plain optimisation: the suite checks what runs do, which the advanced one does not change
# (fast_math is off, so f64 arithmetic is exactly as written), and its kernels compile about twice as
# fast (with an empty kernel cache, one process: past CI's 90 minutes with the advanced one while
# its control-flow-graph pass was on, 22.5 minutes here with the plain one).
# tests/test_advanced_opt.py checks that the kernels `make` compiles, with the advanced
# optimisation, give the same runs.
os.environ.setdefault("MAZEX_ADVANCED_OPT", "0")
# every call takes the kernel, so that the tests comparing kernels with their references compare
# the kernels (tests/test_maze.py checks the Python-first tier of mazex.kernels.tiers itself)
os.environ.setdefault("MAZEX_PYTHON_FIRST", "0")


#: the longest test files (minutes each, mostly subprocesses), run first: `make test` hands whole
#: files to its workers in this order, so none of them is left for the end on one worker
LONGEST_FIRST = ("test_readme.py", "test_faults.py", "test_baselines.py", "test_comm_models.py",
                 "test_robot_failures.py", "test_fused.py", "test_study.py")


def pytest_configure(config):
    # on pytest-xdist's workers, the kernels several processes use are compiled beforehand, here,
    # in pytest's own process (tests/suite_kernels.py; MAZEX_SUITE_WARM=0: not)
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    if os.environ.get("MAZEX_SUITE_WARM", "1") == "0" or config.option.collectonly:
        return
    from suite_kernels import warm_before_workers  # tests/ is on sys.path, as for conftest.py

    warm_before_workers()


def pytest_collection_modifyitems(items):
    def rank(item):
        name = item.path.name
        return LONGEST_FIRST.index(name) if name in LONGEST_FIRST else len(LONGEST_FIRST)

    items.sort(key=rank)  # stable: each file keeps its own order


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session, exitstatus):
    # write the kernel cache now, before pytest-xdist hears that this worker is done: it kills a
    # worker still running ten seconds after that, and Taichi's own write at the interpreter's
    # exit, of every kernel the worker compiled, can take longer (killed in it, a worker of
    # `make test` left the cache's lock behind: for two minutes every process loaded and saved
    # nothing)
    from mazex.kernels import runtime

    runtime.stop(quiet=True)


@pytest.fixture(scope="session")
def registry():
    from mazex.core import default_registry

    return default_registry()


def within(pos, comm_range):
    """``(N, A, A)`` bool: agents within Manhattan distance ``comm_range`` (broadcast's rule)."""
    pos = np.asarray(pos)
    return np.abs(pos[:, :, None, :] - pos[:, None, :, :]).sum(axis=-1) <= comm_range


def broadcast_exchange(known, pos, comm_range, active=None):
    """The kernels' map exchange among the pairs within ``comm_range``."""
    from mazex.kernels import exchange_maps

    return exchange_maps(known, pos, within(pos, comm_range), active)


def broadcast_ref(known, pos, comm_range, active=None):
    """The same exchange, by the numpy reference."""
    from mazex.kernels import reference as ref

    return ref.exchange_ref(known, pos, within(pos, comm_range), active)


def grid_from(text: str) -> np.ndarray:
    """``#`` wall, ``.`` free -> int8 grid."""
    rows = [line.strip() for line in text.strip().splitlines()]
    return np.array([[1 if ch == "#" else 0 for ch in row] for row in rows], dtype=np.int8)


# --------------------------------------------------------------------------- Hypothesis profiles
# ``default`` (``make test``): few examples, derandomized (every run of the suite draws the same
# ones), no example database. ``long`` (MAZEX_HYPOTHESIS_PROFILE=long): 20 times as many, random.
# Tests ask for their number of examples through ``examples(n)``.
from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile("default", deadline=None, derandomize=True, database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("long", deadline=None, database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
PROFILE = os.environ.get("MAZEX_HYPOTHESIS_PROFILE", "default")
settings.load_profile(PROFILE)
EXAMPLES_SCALE = {"default": 1, "long": 20}.get(PROFILE, 1)


def examples(n: int) -> int:
    """The examples a property test runs: ``n`` in the default profile, ``20 n`` in ``long``."""
    return n * EXAMPLES_SCALE
