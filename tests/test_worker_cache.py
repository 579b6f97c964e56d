"""A sweep's worker processes stop Taichi when they exit, so that the kernels they compiled reach
Taichi's disk cache (before, a worker's interpreter ended without stopping it, and every later
sweep compiled again whatever `make` had not compiled)."""

import atexit
import os

from mazex.core.study import executors
from mazex.kernels.runtime import quick_exit


class _NoThread:
    def __init__(self, *args, **kwargs):
        pass

    def start(self):
        pass


def test_a_worker_stops_taichi_when_it_exits(monkeypatch):
    registered = []
    monkeypatch.setattr(atexit, "register", lambda f, *a, **k: registered.append(f))
    monkeypatch.setattr(executors.threading, "Thread", _NoThread)
    monkeypatch.setattr(executors.signal, "signal", lambda *a: None)
    monkeypatch.setenv("MAZEX_THREADS", "2")
    executors._worker_init(os.getppid())
    assert registered == [quick_exit]
    assert os.environ["MAZEX_THREADS"] == "1"
