"""The ranges every input must lie in, and the memory a batch of runs needs.

Everything here raises :class:`~mazex.core.errors.ExploreError` with one line naming the value,
the accepted range and, for memory, the estimate and the limit, before anything is allocated.

Memory: a run of ``A`` agents on an ``H`` x ``W`` grid holds per agent a known map (int8), a region
(bool), the anti-revisit counts (int32), tie ranks (int32) and, in a whole goal-mode run on a grid
of 4,096 cells or more, a goal field (int32, :mod:`mazex.kernels.frame`), plus per grid the truth, the central
map, owners, the target area and the distance fields and scratch of a goal pick. The estimate is
``H * W * (BYTES_PER_AGENT_CELL * A + BYTES_PER_GRID_CELL)`` bytes per run, about twice the peak
measured (25-30 bytes per agent and cell, under 100 bytes per cell, for every built-in selector),
and a batch of ``B`` runs needs ``B`` times that. The limit is
``MAZEX_MEMORY_LIMIT`` (bytes, or with a ``K``/``M``/``G`` suffix) when set, else half of the memory
this process may use: the smallest of the machine's available memory, the cgroup's limit and
``RLIMIT_AS``.
"""

from __future__ import annotations

import os

from mazex.core.errors import ExploreError

#: seeds are non-negative 64-bit integers (they are stored in an int64 column)
SEED_MAX = 2**63 - 1
#: at most this many repetitions per cell (``--reps``)
REPS_MAX = 1_000_000
#: at most this many local worker processes (``--workers``)
WORKERS_MAX = 256
#: at most this many reps per chunk (``--chunk``)
CHUNK_MAX = 100_000
#: the largest grid a map file may declare or hold, in cells (rows x cols), and its largest side
MAP_CELLS_MAX = 4_000_000
MAP_SIDE_MAX = 20_000
#: the largest map file read, in bytes
MAP_BYTES_MAX = 64 * 2**20
#: the largest round cap, view range and revisit limit (int32 counters)
INT32_MAX = 2**31 - 1

BYTES_PER_AGENT_CELL = 48
BYTES_PER_GRID_CELL = 160


def check_range(name: str, value, lo: int, hi: int) -> int:
    """``value`` as an int in ``[lo, hi]``, else one line naming ``name`` and the range."""
    if isinstance(value, bool) or not isinstance(value, int):
        try:
            as_int = int(value)
        except (TypeError, ValueError, OverflowError):
            raise ExploreError(f"{name} must be an integer, got {value!r}") from None
        if as_int != value:
            raise ExploreError(f"{name} must be an integer, got {value!r}")
        value = as_int
    if not lo <= value <= hi:
        raise ExploreError(f"{name} must be in [{lo}, {hi}], got {value}")
    return value


def check_seed(seed, name: str = "seed") -> int:
    """A seed: an integer in ``[0, 2**63 - 1]``."""
    return check_range(name, seed, 0, SEED_MAX)


def check_seeds(seeds) -> list[int]:
    return [check_seed(s) for s in seeds]


def _parse_bytes(text: str) -> int:
    units = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}
    t = text.strip().upper().removesuffix("B").removesuffix("I")
    scale = units.get(t[-1:], 1)
    number = t[:-1] if t[-1:] in units else t
    try:
        value = float(number) * scale
    except ValueError:
        raise ExploreError(f"MAZEX_MEMORY_LIMIT must be a number of bytes (e.g. 8G), got {text!r}") from None
    if value <= 0:
        raise ExploreError(f"MAZEX_MEMORY_LIMIT must be positive, got {text!r}")
    return int(value)


def _available_bytes() -> int | None:
    """What this process may allocate: the least of MemAvailable, the cgroup limit, RLIMIT_AS."""
    found = []
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = open(path).read().strip()
            if text.isdigit() and int(text) < 2**60:
                found.append(int(text))
        except OSError:
            pass
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft not in (resource.RLIM_INFINITY, -1) and soft > 0:
            found.append(int(soft))
    except (ImportError, OSError, ValueError):
        pass
    return min(found) if found else None


def memory_limit() -> int:
    """Bytes one batch may use (see the module docstring)."""
    env = os.environ.get("MAZEX_MEMORY_LIMIT")
    if env:
        return _parse_bytes(env)
    avail = _available_bytes()
    return (avail // 2) if avail else 8 * 2**30


def run_bytes(rows: int, cols: int, agents: int) -> int:
    """The estimated bytes of one run (see the module docstring)."""
    return int(rows) * int(cols) * (BYTES_PER_AGENT_CELL * int(agents) + BYTES_PER_GRID_CELL)


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def check_memory(rows: int, cols: int, agents: int, runs: int = 1, what: str = "") -> None:
    """Refuse a batch of ``runs`` runs whose estimate exceeds :func:`memory_limit`."""
    need = run_bytes(rows, cols, agents) * max(1, int(runs))
    limit = memory_limit()
    if need > limit:
        batch = f"a batch of {runs} runs" if runs > 1 else "a run"
        raise ExploreError(f"{what or batch} on a {rows}x{cols} grid with {agents} agents needs about "
                           f"{_gib(need)}, more than the limit of {_gib(limit)} (half the available "
                           "memory, or MAZEX_MEMORY_LIMIT)")


def runs_that_fit(rows: int, cols: int, agents: int, share: int = 1) -> int:
    """How many runs of this kind fit in the limit when ``share`` batches run at once (at least 1)."""
    return max(1, memory_limit() // max(1, share) // max(1, run_bytes(rows, cols, agents)))
