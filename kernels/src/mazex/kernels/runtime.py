"""Lazy Taichi start-up.

Taichi prints a banner on import and must not be initialised before a process forks (the child
hangs). This module imports Taichi only when a kernel is first needed, drops the banner (it goes to
stderr when ``MAZEX_VERBOSE=1``, which ``explore --verbose`` sets), and refuses, with a clear error,
to run kernels in a forked child of an initialised parent.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import threading
import time

_lock = threading.Lock()
_state: dict = {"ti": None, "pid": None, "threads": None}


class TaichiForkError(RuntimeError):
    """Raised when kernels are used in a process forked after Taichi was initialised."""


def _threads_from_env() -> int | None:
    value = os.environ.get("MAZEX_THREADS")
    if value:
        return max(1, int(value))
    return None


#: Taichi's own limit on its kernel cache is 100 MiB, past which it deletes the least recently used
#: quarter: about as much as the built-in combinations' compiled kernels take (about 1 MB each, per
#: thread mode), so they pushed each other out and were compiled again (15-90 s each).
CACHE_LIMIT_MB = 1024


#: a kernel cache lock older than this (seconds) was left by a process that died holding it:
#: Taichi holds it only while it reads or writes the cache's index and files, a second or two
STALE_LOCK_SECONDS = 120


def cache_folder() -> str:
    """Taichi's kernel cache folder: ``TI_OFFLINE_CACHE_FILE_PATH``, else Taichi's default
    (Taichi must be imported)."""
    from taichi.lang import impl

    return os.environ.get("TI_OFFLINE_CACHE_FILE_PATH") or impl.default_cfg().offline_cache_file_path


def _clear_stale_cache_lock() -> None:
    """Remove the kernel cache's lock when a process that was killed while it held it (at its
    exit, writing what it compiled) left it behind. Taichi never removes such a lock: every
    later process then warns that the lock failed, loads nothing from the cache and saves
    nothing to it, so each compiles every kernel again (minutes), until someone cleans it."""
    lock = os.path.join(cache_folder(), "ticache.lock")
    try:
        if time.time() - os.path.getmtime(lock) > STALE_LOCK_SECONDS:
            os.remove(lock)
    except OSError:
        pass  # no lock (the usual case), or another process removed it first


def _cache_limit_bytes() -> int:
    """The kernel cache's size limit: ``MAZEX_KERNEL_CACHE_MB`` (MiB), else :data:`CACHE_LIMIT_MB`."""
    raw = os.environ.get("MAZEX_KERNEL_CACHE_MB", "")
    mb = int(raw) if raw.strip().isdigit() and int(raw) > 0 else CACHE_LIMIT_MB
    return min(mb, 2047) * 1024 * 1024  # Taichi keeps the limit in a 32-bit int


def _flag(name: str, default: bool) -> bool:
    """An on/off environment switch: ``0`` is off, any other value on, unset ``default``."""
    raw = os.environ.get(name)
    return default if raw is None else raw != "0"


def _banner_stream():
    """Where Taichi's start-up banner goes: stderr with ``MAZEX_VERBOSE=1``, else nowhere."""
    return sys.stderr if os.environ.get("MAZEX_VERBOSE") == "1" else io.StringIO()


def ensure_init(threads: int | None = None):
    """Import and initialise Taichi on the CPU backend once per process; return the module.

    :param threads: number of CPU threads Taichi may use; ``None`` reads ``MAZEX_THREADS`` and falls
        back to every core. Ignored once Taichi is running.
    """
    if _state["ti"] is not None:
        if _state["pid"] != os.getpid():
            raise TaichiForkError(
                "Taichi was initialised before this process was forked; start workers with the "
                "'spawn' or 'forkserver' method instead"
            )
        return _state["ti"]
    with _lock:
        if _state["ti"] is None:
            # Taichi's import logs at info level before ti.init can lower it
            os.environ.setdefault("TI_LOG_LEVEL", "warn")
            with contextlib.redirect_stdout(_banner_stream()):
                if _cheap_front_end():
                    _patch_on_import("taichi.lang.kernel_impl", _no_source_class_check)
                import taichi as ti

                _clear_stale_cache_lock()
                if threads is None:
                    threads = _threads_from_env()
                # fast_math off: f64 arithmetic exactly as written (bit-identical to the numpy
                # references whatever LLVM decides to reorder). Taichi's advanced IR optimisation
                # makes runs about 10% faster (MAZEX_ADVANCED_OPT=0 turns it off). Its
                # control-flow-graph pass (store forwarding and dead stores across branches,
                # cfg_optimization) is off unless MAZEX_CFG_OPT=1: its reaching-definition
                # analysis grows faster than the kernel: the built-in selectors' whole-run
                # kernels compiled in 6-10 minutes with it and 15-20 s without, for runs no
                # slower (the README's Compiling paragraph)
                kwargs = dict(arch=ti.cpu, default_ip=ti.i32, default_fp=ti.f64, fast_math=False,
                              advanced_optimization=_flag("MAZEX_ADVANCED_OPT", True),
                              cfg_optimization=_flag("MAZEX_CFG_OPT", False),
                              offline_cache_max_size_of_files=_cache_limit_bytes())
                if threads is not None:
                    kwargs["cpu_max_num_threads"] = threads
                ti.init(**kwargs)
                # the default root of fields, empty, is made now rather than at the first
                # launch: it takes the first SNode ids, so the fields made later (the heat
                # scratch, mazex.kernels.heat_cone._first_trees) get the same ids, and their
                # kernels the same cache keys, in every process whatever it launched first
                from taichi.lang import impl

                impl.get_runtime().materialize()
                if _cheap_front_end():
                    _short_source_positions()
                    _remembered_sources()
            _state.update(ti=ti, pid=os.getpid(), threads=threads)
    return _state["ti"]


def _short_source_positions() -> None:
    """Make Taichi's per-node source positions cheap.

    While it traces a kernel (on every first launch in a process, even when the compiled kernel
    then comes from its offline cache) Taichi formats, for each of some 25,000 AST nodes of a
    whole-run kernel, an error-message text that re-wraps the node's source lines with
    ``textwrap``: about half of the Python time of a first launch. This keeps the file, the line
    and the source line of each node (what an error message needs to point at the code) and
    drops the wrapped caret lines under it. The compiled code, and so the cache key, do not
    change. ``MAZEX_TAICHI_FULL_ERRORS=1`` keeps Taichi's own texts (and its source look-ups,
    :func:`_remembered_sources`)."""
    from taichi.lang.ast import ast_transformer_utils as utils

    def source_position(self, node):
        line = node.lineno + self.lineno_offset
        src = self.src[node.lineno - 1] if 0 < node.lineno <= len(self.src) else ""
        return f'File "{self.file}", line {line}, in {self.func.func.__name__}:\n{src}\n'

    utils.ASTTransformerContext.get_pos_info = source_position


def _remembered_sources() -> None:
    """Look up each Taichi function's source once per process.

    Taichi inlines a ``ti.func`` at every call site, and at each one it asks ``inspect`` again for
    the function's file and source lines (``inspect.getmodule`` walks every loaded module, and
    finding the end of the function tokenizes its file): about 0.3 s of a whole-run kernel's
    first launch. The source of a function does not change while a process runs, so the answers
    are kept per function. Likewise each ``@ti.func`` decoration reads its caller's source to
    tell whether it sits in a class body; the frame's locals say so at once. The traced kernel is
    the same; ``MAZEX_TAICHI_FULL_ERRORS=1`` leaves Taichi as it is."""
    from taichi.lang import kernel_impl

    file_of, lines_of = kernel_impl.getsourcefile, kernel_impl.getsourcelines
    files: dict = {}
    lines: dict = {}

    def getsourcefile(obj):
        if obj not in files:
            files[obj] = file_of(obj)
        return files[obj]

    def getsourcelines(obj):
        if obj not in lines:
            lines[obj] = lines_of(obj)
        src, start = lines[obj]
        return list(src), start

    kernel_impl.getsourcefile, kernel_impl.getsourcelines = getsourcefile, getsourcelines
    _no_source_class_check(kernel_impl)  # where Taichi was imported before ensure_init


def _cheap_front_end() -> bool:
    """Whether Taichi's front end gets this module's cheaper source look-ups (the default);
    ``MAZEX_TAICHI_FULL_ERRORS=1`` leaves Taichi as it is."""
    return os.environ.get("MAZEX_TAICHI_FULL_ERRORS", "0") == "0"


def _inside_class_body(level_of_class_stackframe):
    """Whether the function being decorated is defined in a class body (that frame's locals hold
    the class's ``__module__`` and ``__qualname__``). Taichi's own check reads the caller's
    source lines for every ``ti.func`` and ``ti.kernel`` decoration, about 1 ms each: some 90 of
    them run inside ``import taichi`` itself, about 60 ms of it."""
    try:
        frame = sys._getframe(level_of_class_stackframe)
    except ValueError:
        return False
    return "__module__" in frame.f_locals and "__qualname__" in frame.f_locals


def _no_source_class_check(kernel_impl) -> None:
    kernel_impl._inside_class = _inside_class_body


class _PatchOnImport:
    """A one-shot import finder: lets the module ``name`` execute as usual, then hands it to
    ``patch`` before any other module can use it (so before the rest of its package loads)."""

    def __init__(self, name: str, patch) -> None:
        self.name, self.patch = name, patch

    def find_spec(self, name, path, target=None):
        if name != self.name:
            return None
        sys.meta_path.remove(self)
        from importlib.machinery import PathFinder

        spec = PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None:
            return spec
        execute = spec.loader.exec_module

        def execute_then_patch(module):
            execute(module)
            self.patch(module)

        spec.loader.exec_module = execute_then_patch
        return spec


def _patch_on_import(name: str, patch) -> None:
    """Patch module ``name`` as soon as it is first imported (now, if it already was)."""
    if name in sys.modules:
        patch(sys.modules[name])
    else:
        sys.meta_path.insert(0, _PatchOnImport(name, patch))


def configured_threads() -> int | None:
    """The ``cpu_max_num_threads`` Taichi was started with (``None``: every core, or not started)."""
    return _state["threads"]


def is_initialised() -> bool:
    """Whether this process has started Taichi."""
    return _state["ti"] is not None


def sync() -> None:
    """Wait for every launched kernel (``ti.sync()``); a no-op before start-up."""
    if _state["ti"] is not None:
        _state["ti"].sync()


def quick_exit() -> None:
    """Make the coming interpreter exit quick; call it last, when the process is about to end.

    Taichi is stopped first (``ti.reset()``: it writes what its offline cache learnt, as it would
    while the interpreter tears down), then every remaining object is frozen out of the garbage
    collector (``gc.freeze()``): the collector otherwise scans every object, Taichi's traced
    kernels included, several times while the interpreter tears down, 0.05-0.1 s of a short
    ``explore run``. The memory goes back to the system with the process.
    """
    import gc

    stop(quiet=os.environ.get("MAZEX_VERBOSE") != "1")
    gc.freeze()


def stop(quiet: bool = False) -> None:
    """Stop Taichi now (``ti.reset()``), which writes what its offline cache learnt; a later
    kernel starts it again. Taichi would do it while the interpreter tears down, but a process
    that is killed while it writes (``pytest-xdist`` kills a worker still running ten seconds
    after its session ended, and writing a worker's kernels can take longer) leaves the cache's
    lock behind (:func:`_clear_stale_cache_lock`) and its kernels unsaved.

    :param quiet: hide Taichi's warning that the cache's lock failed: another process writing
        the cache at the same moment (sweep workers, parallel tests) holds it, and Taichi then
        skips this process's part, saying the cache needs cleaning (it does not; that part
        compiles again when next needed), two misleading lines in a command's output."""
    if _state["ti"] is not None and _state["pid"] == os.getpid():
        if quiet:
            _state["ti"].set_logging_level(_state["ti"].ERROR)
        _state["ti"].reset()
        _state["ti"] = None
