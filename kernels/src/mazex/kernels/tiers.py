"""Python first, kernel after: how a kernel called a handful of times per process answers soonest.

Loading a compiled kernel from Taichi's cache costs 10-40 ms a kernel and process (Taichi traces
its Python, then optimises and compiles the cached LLVM IR again). A process that makes one run
on a small maze (``explore run``'s first result) calls the maze generator's kernels and the
target-area search once or twice each, on a few hundred cells, where their plain Python twins in
:mod:`mazex.kernels.reference` (the tests' oracles, equal to the kernels result for result) take
well under a millisecond. A :class:`PythonFirst` counter sends a kernel's first few small calls in a
process to its twin; every later call, and any large one, goes to the kernel, so a batch or a
sweep loads it at once and pays a few milliseconds in all.
"""


class PythonFirst:
    """Whether a call should take a kernel's Python twin: one of its first ``calls`` calls in this
    process on at most ``cells`` cells. ``MAZEX_PYTHON_FIRST=0`` turns it off (every call takes
    the kernel)."""

    __slots__ = ("calls_left", "cells")

    def __init__(self, calls: int = 4, cells: int = 32 * 32) -> None:
        self.calls_left, self.cells = calls, cells

    def __call__(self, cells: int) -> bool:
        if self.calls_left <= 0 or cells > self.cells or not _enabled():
            return False
        self.calls_left -= 1
        return True


def _enabled() -> bool:
    import os

    return os.environ.get("MAZEX_PYTHON_FIRST", "1") != "0"
