"""Time limits on runs: a run that exceeds its limit is stopped and recorded as failed.

:func:`time_limit` raises :class:`RunTimeout` in the running code once the limit has passed:

- in a process's main thread (the in-process executor, every local worker process) through
  ``SIGALRM``, which also interrupts a plugin blocked in a sleep or a system call;
- in any other thread (a Dask worker's task threads) through an asynchronous exception, which
  Python raises at the next bytecode: a plugin blocked inside a single C call (one long
  ``time.sleep``, say) is stopped only when that call returns.

:class:`RunTimeout` derives from ``BaseException``, so neither the engine's plugin-error wrapper
nor a plugin's ``except Exception`` swallows it.
"""

from __future__ import annotations

import ctypes
import math
import signal
import threading
from contextlib import contextmanager

#: the default limit: this many seconds, plus ``SECONDS_PER_AGENT_ROUND`` per agent and round of
#: the round cap (a run that reaches the cap takes at most a few milliseconds per agent-round)
BASE_SECONDS = 60.0
SECONDS_PER_AGENT_ROUND = 0.002


class RunTimeout(BaseException):
    """A run (or a batch) went past its time limit."""


def default_run_timeout(rows: int, cols: int, agents: int, round_cap: int | None = None) -> float:
    """The default limit of one run: ``60 s + 2 ms x agents x round cap`` (the cap defaulting to
    ``10 * rows * cols``): about 7.4 minutes for 20 agents on the paper's 31x31 grid."""
    cap = round_cap or 10 * rows * cols
    return BASE_SECONDS + SECONDS_PER_AGENT_ROUND * agents * cap


#: the kernels' loading (one round of a chunk's first seed, before its runs) may take at least
#: this long: loading from Taichi's cache takes 5-10 s, a compile without the cache 15-30 s (up
#: to ten minutes with Taichi's control-flow-graph pass on: MAZEX_CFG_OPT=1)
LOAD_SECONDS = 300.0


def load_limit(run_limit: float | None) -> float | None:
    """The limit of the kernels' loading: ``max(run limit, LOAD_SECONDS)`` (``None``: none)."""
    return None if run_limit is None else max(run_limit, LOAD_SECONDS)


def timeout_text(seconds: float) -> str:
    return f"timed out after {seconds:g} s"


@contextmanager
def time_limit(seconds: float | None):
    """Raise :class:`RunTimeout` in this thread once ``seconds`` have passed (``None``: no limit)."""
    if seconds is None or not math.isfinite(seconds):
        yield
        return
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer"):
        with _alarm(seconds):
            yield
    else:
        with _async_raise(seconds):
            yield


@contextmanager
def _alarm(seconds: float):
    def handler(signum, frame):
        raise RunTimeout()

    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, max(seconds, 1e-3))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


_set_async_exc = ctypes.pythonapi.PyThreadState_SetAsyncExc
_set_async_exc.argtypes = (ctypes.c_ulong, ctypes.py_object)


@contextmanager
def _async_raise(seconds: float):
    target = threading.get_ident()
    lock = threading.Lock()
    state = {"armed": True}

    def fire():
        with lock:
            if state["armed"]:
                _set_async_exc(target, RunTimeout)

    timer = threading.Timer(seconds, fire)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        with lock:
            state["armed"] = False
            timer.cancel()
            _set_async_exc(target, ctypes.py_object())  # drop one that fired but is not raised yet
