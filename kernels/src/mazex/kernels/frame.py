"""The whole-run frame: kernels composed from the chosen plugins' kernel forms.

The engine's step-by-step path (:mod:`mazex.core.engine` with ``ModelOptions(fused=False)``) is
the reference: numpy operations and small kernels per agent and per selector call. This module
does the same work inside Taichi, runs in parallel and each run's agents in order. What is
method-agnostic is here (agent steps, the exchange's knowledge flow, sensing, pushes, region
reassignment, tie ranks, goal passes, the end of a round); each rule that belongs to a method
comes from its plugin's kernel form (:mod:`mazex.kernels.protocol`): a selector's choice of goal
(or of next cell), a comm model's range and cost, a partitioner's merge.

- :class:`GoalUpdate`: the goal update of a round (SPEC 5), one launch: per agent ``i`` a *pass*
  merges the maps of ``i``'s group and lets every member that needs a goal choose one
  (the selector form's ``choose``).
- :class:`AgentSteps`: the ``A`` agent steps of a round (SPEC 4: plan, move, sense, exchange,
  push), one launch. Every map's unknown cells and agent marks, and the central map's unknown
  cells, are mirrored in bitsets (64 cells a word, kept equal to the maps at every write), so an
  exchanging pair or a push costs a few word operations plus the cells it really copies.
- :class:`Reassign`: region reassignment (SPEC 6) and the central known count, one launch.
- :class:`WholeRun`: every round of every run to its end in one launch: the agent steps, the
  partitioner's merge, reassignment, the tie ranks of changed regions and the goal update (goal
  mode), or the selector form's next cell per agent step (move mode).

Each combination of forms (their :meth:`~mazex.kernels.protocol.KernelForm.cache_key`) and
thread mode is one compiled kernel (:func:`compose`), which Taichi's offline cache keeps on disk.
The tie order ``set`` is CPython's iteration order of ``set(row-major list of (row, col)
tuples)`` (:func:`mazex.kernels.primitives` ``ranks_run``). All floating-point work is float64 in
the numpy path's order of operations (no fast math).
"""


import os
import sys
import threading
import warnings
from types import SimpleNamespace

import numpy as np

from mazex.kernels import primitives
from mazex.kernels.protocol import KernelForm, KernelFormError, pack_scalars
from mazex.kernels.runtime import configured_threads, ensure_init

# the context is a plain Python object made while Taichi traces a kernel
warnings.filterwarnings("ignore", message='.*Calling non-taichi function "(Context|context)"')

_COMPOSED: dict = {}
_BASE: dict = {}
_COMPOSE_LOCK = threading.Lock()
_EXCLUSIVE_LOCK = threading.Lock()

#: the frame's scalars (named; read once per launch)
FRAME_INTS = ("use_rank", "view_range", "distinct", "always", "start_quirk", "keep_central",
              "limit", "reset_stuck", "use_prank", "union", "stop_when_idle", "round_cap",
              "curve_cap", "set_table", "idle_limit", "do_start", "start_reselect", "n_agents",
              "h", "w", "guided", "field_payback", "repair_ratio", "detour_level", "stall_rounds",
              "field_margin")

# guided path searches (see _FrameScratch): whole goal-mode runs on grids of at least
# GUIDED_MIN_CELLS cells keep goal fields. A plain search builds its goal's field (about one
# search of the whole grid) when the cells it reached times its path's length (roughly what the
# field may save while the agent walks that path) is at least FIELD_PAYBACK grids. On the
# paper's 31 x 31 grids that makes the agent steps of a selector whose agents walk to far goals
# 17-25% cheaper and the others' 0-6%; on 15 x 15 grids it gains nothing (0-4% dearer), so
# they keep plain searches (the README's figures)
GUIDED_MIN_CELLS = 512
FIELD_PAYBACK = 2
# a guided search that reaches more than REPAIR_RATIO cells for each step of its path marks its
# field slack, and the agent's next guided search repairs the field first (field_repair): on the
# 512 x 512 corridors target most of the guided searches' cost came from a few fields left far
# below the distances by walls learned since; repairing before every guided search costs far
# more than it saves (the README's figures)
REPAIR_RATIO = 16
# a field built after a plain search that found its goal d cells away is cut at FIELD_MARGIN
# cells beyond d (field_build): the cells farther from the goal get the least distance above the
# cut of their parity, a lower bound; a cut field is built again in full where an exact one
# would be repaired (field_repair). Negative: fields in full
FIELD_MARGIN = 8
# a kept path blocked ahead (most often by the mark of an agent in radio range hundreds of cells
# on) is still followed without a search when its next step is provably the search's
# (detour_step): a search from the agent to depth L (the path's cells open ahead, at most
# DETOUR_LEVEL) shows that every cell at that depth which could lie on a shortest path leads
# back to the same first step. Each blocked run of the path's cells is bridged by a search of
# at most DETOUR_SLACK steps more than the run. 0 turns the shortcut off. On the 512 x 512
# corridors target 12 left the fewest steps to a search (6 and 24 about twice as many)
DETOUR_LEVEL = 12
DETOUR_SLACK = 6
#: what the guided searches' counts count (WholeRun.search_counts): guided and plain searches,
#: fields built, steps on kept paths, field repairs and the cells they changed, the cells the
#: guided searches reached, and the steps on kept paths blocked ahead (detour_step)
SEARCH_COUNTS = ("guided", "plain", "fields", "kept", "repairs", "repaired", "labelled",
                 "detoured")

class _FrameScratch:
    """The frame's own scratch segments (role ``frame``), beside the forms'.

    ``learned`` (``learned_count`` a run's agent): per agent, a log of the words (64 cells
    each) in which its map came to know cells, in order, since the launch began. A live map's
    unknown cells only ever shrink, so the log holds at most one entry per cell.
    ``pair_seen``: per ordered pair (a, b), the length of b's log when a last took b's cells;
    -1: never. After such a copy a knows every cell b knew, so the next copy only needs the
    words b has learned in since: an exchange or a merge costs what changed, not the grid.
    ``pushed``: per agent, the same for its pushes to the central map.
    ``region_fp``: per agent, its region's fingerprint (``set_region``): only regions with equal
    fingerprints are compared cell by cell when tie ranks are shared. ``region_bits``: per agent,
    its region as a bitset (64 cells a word), built at a launch's start and kept by
    ``set_region``: a partitioner's merge reads it instead of rebuilding it every round.
    ``region_class``: per agent, -1, or a class number that only agents holding the very same
    region share (``set_region`` resets it; after a merge its members join the lowest class one
    of them still holds, which every agent of that class shares, or a new one,
    ``k.new_region_class``): a merge whose members share one changes nothing and is skipped.
    ``region_classes``: the numbers given so far.
    ``plan_dist``: the agent steps' path-planning distances, -1 between searches (``plan`` resets
    what it reached).
    ``blocked``: per agent, a bitset of the cells its map holds as walls or stepped off more
    than the revisit limit (``block``; built at a whole run's start and after the counts are
    reset or the map is lost: ``blocked_build``): a whole run's plain searches and goal fields
    read it, with the mark bitset, instead of the map (a quarter of a megabyte an agent at
    512 x 512) and the counts (a megabyte).
    ``mark_cells`` (``mark_count`` of them, each flagged in ``mark_listed``): every cell where a
    live agent's map may hold an agent mark (each mark is written through ``mark``, or copied
    from a map whose marks are listed). Forgetting an agent's marks visits these cells, not its
    map's words; once every live agent has forgotten them the list starts again.
    ``own_marks`` (``own_mark_count`` a map): per map, the cells where it set an agent mark
    since it last forgot its marks (a cell may be there twice, or no longer marked); a count of
    -1 says the list is not complete (a launch's start, or more than ``own_mark_cap`` entries),
    and the map's marks are then looked for at every listed cell. A map holds a few marks (its
    agent's cell and those of the agents in range), so forgetting them or copying them costs
    that many cells, not one per agent.
    ``near`` (valid while ``near_ready`` is 1): per agent ``a``, a bitset row over the agents
    ``b`` with ``in_range(a, b)`` at their present cells. With a comm form whose ``in_range``
    depends on the two cells only (``positional``) and no ``link`` of its own, the exchange reads
    these rows, and an agent's move asks ``in_range`` again for its own pairs only: an exchange
    then costs the pairs that talk, not every pair.
    ``dist_cells`` (``dist_count``): the cells the last search into ``c.dist`` reached; the next
    one resets just these (-1: unknown, reset the whole grid), so a search costs what it
    explores. ``taken_cells`` (``taken_count``): the same for the distinct-goals rule's ``taken``.
    Guided path searches (whole goal-mode runs on grids of ``GUIDED_MIN_CELLS`` or more; empty
    segments elsewhere): ``goal_field`` per agent, the distances to the cell ``field_goal`` (-1:
    none) on its map where walls and cells stepped off more than the revisit limit block (agent
    marks do not). Those only grow while the field is kept (a reset of the counts, or a failure,
    drops it), so the field stays a consistent lower bound of a path's length to that cell, and
    the agent's searches towards it are guided by it (``plan_guided``: the same path as a plain
    search, reaching about the cells near shortest paths instead of every nearer cell). A cell
    that comes to block later (a wall learned, a count over the limit) is set to -1 in the field
    at once (``unfield``), so a guided search tests the agent marks alone (on the map's mark
    bitset), not the map and the counts; it is listed in ``field_pending``
    (``field_pending_count``; -1: more than its room), and when the agent's last guided search
    was costly (``field_slack``: it reached more than ``REPAIR_RATIO`` cells a step of its
    path), its next one first repairs the field to the distances on the map as it is
    (``field_repair``). ``field_cut``: a field built after a plain search that found its goal
    d cells away holds the distances up to d + ``FIELD_MARGIN`` only, and above that cut the
    least value of each cell's parity (its grid distance to the goal's), still a consistent
    lower bound whose open neighbours differ by one; such a field is built again whole where an
    exact one would be repaired, and ``field_cut`` holds its cut (-1: whole).
    ``field_bucket``: that search's two levels.
    Kept paths (with the goal fields): ``path_cells`` per agent, the path its last guided
    search traced (``path_len`` cells, from its first step to the goal; -1: none kept), from
    ``path_src``; ``path_at``: how many of them the agent has walked since. ``path_marks``
    (``path_mark_count``): the cells its map held agent marks at when the path was traced. An
    agent step takes the path's next cell without a search while that is what the search would
    trace (``kept_step``); when cells ahead block now, or marks have gone, it takes the first
    step a search to depth ``DETOUR_LEVEL`` proves to be the search's (``detour_step``).
    ``path_field_ok``: 1 once a walk along the kept path found every cell ahead open in the
    field; anything that sets a field cell to -1 (``unfield``, a repair) clears it, and until
    then what can block a cell ahead is an agent mark, found among the map's marks through
    ``path_pos`` (``next_mark_on_path``), not by a walk (the field, a megabyte an agent at
    512 x 512, is what such a walk waited on, and a path thousands of cells long what it cost).
    ``search_counts``: ``SEARCH_COUNTS`` (since the scratch was made;
    :meth:`WholeRun.search_counts`)."""

    @staticmethod
    def scratch(agents, h, w, guided=False):
        return {"goal_field": (np.int32, agents * h * w if guided else 0, -1),
                "field_goal": (np.int32, agents, -1), "field_cut": (np.int32, agents, -1),
                "field_bucket": (np.int32, 2 * h * w if guided else 0, 0),
                "path_cells": (np.int32, agents * h * w if guided else 0, 0),
                "path_len": (np.int32, agents, -1), "path_at": (np.int32, agents, 0),
                "path_src": (np.int32, agents, -1),
                "path_marks": (np.int32, agents * own_mark_cap(agents) if guided else 0, 0),
                "path_mark_count": (np.int32, agents, 0), "path_field_ok": (np.int32, agents, 0),
                "path_pos": (np.int32, agents * h * w if guided else 0, 0),
                "field_pending": (np.int32, agents * field_pending_cap(h * w) if guided else 0, 0),
                "field_pending_count": (np.int32, agents, 0), "field_slack": (np.int32, agents, 0),
                "search_counts": (np.int64, len(SEARCH_COUNTS), 0),
                "learned": (np.int32, agents * h * w, 0), "learned_count": (np.int32, agents, 0),
                "pushed": (np.int32, agents, -1), "pair_seen": (np.int64, agents * agents, -1),
                "region_fp": (np.int64, agents, 0), "plan_dist": (np.int32, h * w, -1),
                "blocked": (np.uint64, agents * ((h * w + 63) // 64), 0),
                "region_bits": (np.uint64, agents * ((h * w + 63) // 64), 0),
                "region_class": (np.int32, agents, -1), "region_classes": (np.int32, 1, 0),
                "mark_cells": (np.int32, h * w, 0), "mark_listed": (np.int8, h * w, 0),
                "mark_count": (np.int32, 1, 0),
                "own_marks": (np.int32, agents * own_mark_cap(agents), 0),
                "own_mark_count": (np.int32, agents, -1),
                "near": (np.uint64, agents * ((agents + 63) // 64), 0),
                "near_ready": (np.int32, 1, 0),
                "dist_cells": (np.int32, h * w, 0), "dist_count": (np.int32, 1, -1),
                "taken_cells": (np.int32, 2 * agents + 2, 0), "taken_count": (np.int32, 1, -1)}


#: field_pending_cap's terms: FIELD_PENDING_MIN entries, and one per FIELD_PENDING_CELLS cells
FIELD_PENDING_MIN = 64
FIELD_PENDING_CELLS = 16
#: own_mark_cap's terms: OWN_MARKS_PER_AGENT entries an agent, and OWN_MARKS_SPARE more
OWN_MARKS_PER_AGENT = 2
OWN_MARKS_SPARE = 8


def field_pending_cap(cells: int) -> int:
    """The entries of one agent's ``field_pending`` list (more come to block before a repair:
    the field is built again instead)."""
    return FIELD_PENDING_MIN + cells // FIELD_PENDING_CELLS


def own_mark_cap(agents: int) -> int:
    """The entries of one map's ``own_marks`` list: between two forgettings a map marks at
    most one cell per agent, and a cell twice only when a sensed cell overwrote its mark."""
    return OWN_MARKS_PER_AGENT * agents + OWN_MARKS_SPARE


def _with_frame(forms: dict) -> dict:
    return {"frame": _FrameScratch, **forms}


_POOLS = (("int8", np.int8), ("int32", np.int32), ("int64", np.int64), ("uint64", np.uint64),
          ("float64", np.float64))


class Context:
    """What every piece of a kernel sees: the launch's arrays by name, the grid and agent
    counts (``h``, ``w``, ``hw``, ``n_agents``), the frame's scalars as attributes, the named
    scalars (``int_at``/``float_at`` into ``ints``/``floats``) and scratch segments (``seg_at``
    into ``seg_layout``; the pools are ``p8``, ``p32``, ``p64``, ``pu64`` and ``pf64``: int8,
    int32, int64, uint64 and float64)."""

    def __init__(self, **values):
        self.__dict__.update(values)


def serial_mode() -> bool:
    """Whether kernels run their outer loop serially (one Taichi thread)."""
    return (configured_threads() or os.cpu_count() or 1) == 1


def n_threads() -> int:
    return 1 if serial_mode() else (configured_threads() or os.cpu_count() or 1)


# ---------------------------------------------------------------------------- layouts
class Layout:
    """The named scalars and scratch segments of one composition (fixed at compile time)."""

    def __init__(self, forms: dict[str, KernelForm], agents_h_w=(1, 1, 1)):
        self.forms = forms
        frame = {name: 0 for name in FRAME_INTS}
        self.int_at, self.float_at = pack_scalars(forms, frame)
        self.seg_names: list[str] = []
        for role, form in _with_frame(forms).items():
            for name in form.scratch(*agents_h_w):
                self.seg_names.append(f"{role}.{name}")
        self.seg_at = {name: i for i, name in enumerate(self.seg_names)}

    def scalars(self, frame: dict, forms: dict[str, KernelForm]) -> tuple[np.ndarray, np.ndarray]:
        """The ``ints`` and ``floats`` arrays of a launch: the frame's values (0 for those not
        given) and those of the launch's ``forms`` (of the same classes as the layout's)."""
        ints = np.zeros(max(len(self.int_at), 1), dtype=np.int32)
        floats = np.zeros(max(len(self.float_at), 1), dtype=np.float64)
        values = {f"frame.{k}": frame.get(k, 0) for k in FRAME_INTS}
        for role, form in forms.items():
            values.update({f"{role}.{k}": v for k, v in form.scalars().items()})
        for key, i in self.int_at.items():
            ints[i] = int(values[key])
        for key, i in self.float_at.items():
            floats[i] = float(values[key])
        return ints, floats


class Scratch:
    """The scratch pools of a composition for a batch: per segment ``B`` parts of its per-run
    length, one pool per dtype; ``layout`` holds (start, per-run length) per segment."""

    def __init__(self, forms: dict[str, KernelForm], batch: int, agents: int, h: int, w: int,
                 guided: bool = False):
        sizes = {name: 0 for name, _ in _POOLS}
        parts: list[tuple[str, int, int, object]] = []
        for role, form in _with_frame(forms).items():
            if role == "frame":
                segments = form.scratch(agents, h, w, guided=guided)
            else:
                segments = form.scratch(agents, h, w)
            for name, (dtype, per_run, fill) in segments.items():
                dname = np.dtype(dtype).name
                if dname not in sizes:
                    raise TypeError(f"{role} scratch '{name}': dtype {dname} is not one of "
                                    f"{', '.join(sizes)}")
                parts.append((dname, sizes[dname], int(per_run), fill))
                sizes[dname] += batch * int(per_run)
        # the pools start as zeros the system clears page by page when they are first written,
        # so a segment that starts at 0 is not written here: the parts of large per-agent
        # segments a run never reaches (most of path_cells and path_pos) cost no memory
        self.pools = {name: np.zeros(max(sizes[name], 1), dtype=dt) for name, dt in _POOLS}
        self.layout = np.zeros(max(2 * len(parts), 2), dtype=np.int64)
        for i, (dname, start, per_run, fill) in enumerate(parts):
            self.layout[2 * i] = start
            self.layout[2 * i + 1] = per_run
            if fill is not None and fill != 0:
                self.pools[dname][start:start + batch * per_run] = fill

    def args(self) -> tuple:
        return (self.layout,) + tuple(self.pools[name] for name, _ in _POOLS)


# ---------------------------------------------------------------------------- composition
def compose(selector: KernelForm | None = None, comm: KernelForm | None = None,
            partitioner: KernelForm | None = None, serial: bool | None = None,
            faults: KernelForm | None = None) -> SimpleNamespace:
    """The kernels of a combination of forms (built and cached once per process and thread
    mode; Taichi caches their compiled code on disk): ``goal_update``, ``steps``, ``run`` (what the
    forms allow), with their :class:`Layout`. ``serial``: the outer loop over runs on one thread
    (default: when Taichi has one). ``faults``: a fault model's form (whole runs only)."""
    forms = {role: f for role, f in (("selector", selector), ("comm", comm),
                                      ("partitioner", partitioner), ("faults", faults))
             if f is not None}
    serial = serial_mode() if serial is None else bool(serial)
    key = (tuple((role, f.cache_key()) for role, f in forms.items()), serial)
    with _COMPOSE_LOCK:
        got = _COMPOSED.get(key)
        if got is None:
            for role, f in forms.items():
                f.role = role
            got = _COMPOSED[key] = _build(forms, serial)
    return got


def _core() -> SimpleNamespace:
    """The frame's ``ti.func`` pieces that no plugin shapes (built once)."""
    if "core" in _BASE:
        return _BASE["core"]
    ti = ensure_init()
    k = primitives.get()
    bit, low_bit, set_region, set_cell = k.bit, k.low_bit, k.set_region, k.set_cell

    # ---------------------------------------------------------------- what each map learned
    @ti.func
    def log_word(c: ti.template(), n, a, q):
        # agent a's map came to know cells in word q (its bitsets' q-th word)
        count = k.seg(c, "frame.learned_count", n) + a
        m = c.p32[count]
        at = k.seg(c, "frame.learned", n) + a * c.hw
        if m < c.hw:  # each entry learns a cell, and a live map never forgets one
            c.p32[at + m] = q
            c.p32[count] = m + 1

    @ti.func
    def own_mark_room(c: ti.template()):
        # the entries of one map's own_marks list (own_mark_cap, from the agent count: no
        # division by it where every mark is set)
        return ti.static(OWN_MARKS_PER_AGENT) * c.n_agents + ti.static(OWN_MARKS_SPARE)

    @ti.func
    def own_mark(c: ti.template(), n, a, x):
        # agent a's map has just set an agent mark at cell x: its own_marks list notes it (or
        # stops being complete when it is full)
        count = k.seg(c, "frame.own_mark_count", n) + a
        m = c.p32[count]
        if m >= 0:
            cap = own_mark_room(c)
            if m < cap:
                c.p32[k.seg(c, "frame.own_marks", n) + a * cap + m] = x
                c.p32[count] = m + 1
            else:
                c.p32[count] = -1

    @ti.func
    def field_pending_room(c: ti.template()):
        # the entries of one agent's field_pending list (field_pending_cap, from the grid's
        # cells: no division by the agent count)
        return ti.static(FIELD_PENDING_MIN) + c.hw // ti.static(FIELD_PENDING_CELLS)

    @ti.func
    def on_path_ahead(c: ti.template(), n, a, x):
        # 1 when cell x is on agent a's kept path at or past the cells it has walked (path_pos
        # holds each cell's place on the path it was last on: valid when the path has it there)
        at = c.p32[k.seg(c, "frame.path_pos", n) + a * c.hw + x]
        ahead = 0
        if c.p32[k.seg(c, "frame.path_at", n) + a] <= at < c.p32[k.seg(c, "frame.path_len", n) + a]:
            if c.p32[k.seg(c, "frame.path_cells", n) + a * c.hw + at] == x:
                ahead = 1
        return ahead

    @ti.func
    def blocked_words(c: ti.template(), n, a):
        # where agent a of run n's blocked bitset starts in c.pu64
        return k.seg(c, "frame.blocked", n) + a * ((c.hw + 63) >> 6)

    @ti.func
    def blocked_build(c: ti.template(), n, a):
        # agent a's blocked bitset from its map and counts as they are now
        bb = blocked_words(c, n, a)
        ka = (n * c.n_agents + a) * c.hw
        for q in range((c.hw + 63) >> 6):
            c.pu64[bb + q] = ti.u64(0)
        for x in range(c.hw):
            if c.known[ka + x] == 1 or not k.within_limit(c.steps_off[ka + x], c.limit):
                c.pu64[bb + (x >> 6)] |= bit(x)

    @ti.func
    def unfield(c: ti.template(), n, a, x):
        # cell x has come to block on agent a's map (a wall, or over the revisit limit): set in
        # its blocked bitset; -1 in a's goal field when it has one, so a guided search tests
        # agent marks only; listed in field_pending for the field's repair (field_repair) when
        # it was open there (-1 in the count: more than the list's room)
        if ti.static(hasattr(c, "seg_at")):
            c.pu64[blocked_words(c, n, a) + (x >> 6)] |= bit(x)
            if c.p32[k.seg(c, "frame.field_goal", n) + a] >= 0:
                fx = k.seg(c, "frame.goal_field", n) + a * c.hw + x
                if c.p32[fx] >= 0:
                    c.p32[fx] = -1
                    if on_path_ahead(c, n, a, x) != 0:
                        c.p32[k.seg(c, "frame.path_field_ok", n) + a] = 0
                    count = k.seg(c, "frame.field_pending_count", n) + a
                    m = c.p32[count]
                    if 0 <= m < field_pending_room(c):
                        c.p32[k.seg(c, "frame.field_pending", n) + a * field_pending_room(c) + m] = x
                        c.p32[count] = m + 1
                    else:
                        c.p32[count] = -1

    @ti.func
    def drop_field(c: ti.template(), n, a):
        # agent a's goal field is dropped, and with it the path its guided search kept
        c.p32[k.seg(c, "frame.field_goal", n) + a] = -1
        c.p32[k.seg(c, "frame.path_len", n) + a] = -1
        c.p32[k.seg(c, "frame.field_pending_count", n) + a] = 0

    @ti.func
    def agent_words(c: ti.template(), n, a):
        # where agent a of run n's bitsets (unknown cells, agent marks) start: a's index among
        # all agents times the 64-cell words of a map
        return (n * c.n_agents + a) * ((c.hw + 63) >> 6)

    @ti.func
    def learn(c: ti.template(), n, a, x, v):
        # agent a's map takes value v (not -1) at cell x, logging the word if x was unknown
        ua = agent_words(c, n, a)
        if c.unk[ua + (x >> 6)] & bit(x) != 0:
            log_word(c, n, a, x >> 6)
        if v == 2:
            if c.twos[ua + (x >> 6)] & bit(x) == 0:
                own_mark(c, n, a, x)
        set_cell(c.known, c.unk, c.twos, (n * c.n_agents + a) * c.hw, ua, x, v)
        if v == 1:
            unfield(c, n, a, x)

    @ti.func
    def reset_logs(c: ti.template(), n):
        # a launch's start: no pair has copied, no agent pushed, nothing is logged
        for a in range(c.n_agents):
            c.p32[k.seg(c, "frame.learned_count", n) + a] = 0
            c.p32[k.seg(c, "frame.pushed", n) + a] = -1
        for ab in range(c.n_agents * c.n_agents):
            c.p64[k.seg(c, "frame.pair_seen", n) + ab] = -1

    @ti.func
    def take_word(c: ti.template(), n, a, b, q):
        # a takes b's values in word q's cells that a does not know and b does (agent marks
        # included); returns the cells it gained
        nw = (c.hw + 63) >> 6
        ua = (n * c.n_agents + a) * nw + q
        ub = (n * c.n_agents + b) * nw + q
        gain = c.unk[ua] & ~c.unk[ub]
        gained = 0
        if gain != 0:
            log_word(c, n, a, q)
            c.unk[ua] ^= gain
            marks = gain & c.twos[ub]
            c.twos[ua] |= marks
            while marks != 0:
                low, j = low_bit(marks)
                marks ^= low
                own_mark(c, n, a, q * 64 + j)
            gained = ti.cast(ti.math.popcnt(gain), ti.i32)
            ka = (n * c.n_agents + a) * c.hw + q * 64
            kb = (n * c.n_agents + b) * c.hw + q * 64
            while gain != 0:
                low, j = low_bit(gain)
                gain ^= low
                v = c.known[kb + j]
                c.known[ka + j] = v
                if v == 1:
                    unfield(c, n, a, q * 64 + j)
        return gained

    @ti.func
    def catch_up(c: ti.template(), n, a, b):
        # a takes b's values in every cell a does not know and b does (agent marks included):
        # only the words b has learned in since a last did (every word the first time);
        # returns the cells a gained
        seen = k.seg(c, "frame.pair_seen", n) + a * c.n_agents + b
        upto = c.p32[k.seg(c, "frame.learned_count", n) + b]
        gained = 0
        if c.p64[seen] < 0:
            for q in range((c.hw + 63) >> 6):
                gained += take_word(c, n, a, b, q)
        else:
            lb = k.seg(c, "frame.learned", n) + b * c.hw
            for t in range(ti.cast(c.p64[seen], ti.i32), upto):
                gained += take_word(c, n, a, b, c.p32[lb + t])
        c.p64[seen] = upto
        return gained

    # ---------------------------------------------------------------- agent marks
    @ti.func
    def list_mark(c: ti.template(), n, x):
        # cell x may hold an agent mark in some live agent's map
        flags = k.seg(c, "frame.mark_listed", n)
        if c.p8[flags + x] == 0:
            c.p8[flags + x] = ti.cast(1, ti.i8)
            count = k.seg(c, "frame.mark_count", n)
            c.p32[k.seg(c, "frame.mark_cells", n) + c.p32[count]] = x
            c.p32[count] += 1

    @ti.func
    def unlist_marks(c: ti.template(), n):
        # the list starts again: no live agent's map holds a mark
        count = k.seg(c, "frame.mark_count", n)
        cells = k.seg(c, "frame.mark_cells", n)
        flags = k.seg(c, "frame.mark_listed", n)
        for t in range(c.p32[count]):
            c.p8[flags + c.p32[cells + t]] = ti.cast(0, ti.i8)
        c.p32[count] = 0

    @ti.func
    def mark(c: ti.template(), n, a, x):
        # agent a's map marks an agent at cell x (a mark already there is listed, so nothing
        # changes)
        if c.twos[agent_words(c, n, a) + (x >> 6)] & bit(x) == 0:
            learn(c, n, a, x, 2)
            list_mark(c, n, x)

    @ti.func
    def mark_list(c: ti.template(), n, a):
        # where agent a's marks are to be looked for: (start, count) in c.p32, its own
        # list when complete, else every listed cell
        cap = own_mark_room(c)
        m = c.p32[k.seg(c, "frame.own_mark_count", n) + a]
        at = k.seg(c, "frame.own_marks", n) + a * cap
        if m < 0:
            m = c.p32[k.seg(c, "frame.mark_count", n)]
            at = k.seg(c, "frame.mark_cells", n)
        return at, m

    @ti.func
    def marks_of(c: ti.template(), n, a, b):
        # agent a's map, which knows every cell b's does, takes b's agent marks
        nw = (c.hw + 63) >> 6
        ub = (n * c.n_agents + b) * nw
        at, m = mark_list(c, n, b)
        for t in range(m):
            x = c.p32[at + t]
            if c.twos[ub + (x >> 6)] & bit(x) != 0:
                learn(c, n, a, x, 2)

    @ti.func
    def forget_marks(c: ti.template(), n, a):
        # the agent marks of agent a's map become free cells (they are all in its own list when
        # that is complete, and all at listed cells in any case); its own list starts again
        nw = (c.hw + 63) >> 6
        ka = (n * c.n_agents + a) * c.hw
        ua = (n * c.n_agents + a) * nw
        at, m = mark_list(c, n, a)
        for t in range(m):
            x = c.p32[at + t]
            q = ua + (x >> 6)
            b = bit(x)
            if c.twos[q] & b != 0:
                c.twos[q] ^= b
                c.known[ka + x] = ti.cast(0, ti.i8)
        c.p32[k.seg(c, "frame.own_mark_count", n) + a] = 0

    # ---------------------------------------------------------------- bitsets of the maps
    @ti.func
    def bits_run(c: ti.template(), n):
        # the bitsets of run n's maps, as they are now
        hw = c.hw
        nw = (hw + 63) >> 6
        nb = n * c.n_agents * hw
        ub = n * c.n_agents * nw
        cb = n * nw
        unlist_marks(c, n)
        reset_logs(c, n)
        c.p32[k.seg(c, "frame.dist_count", n)] = -1  # the arrays may have changed since
        c.p32[k.seg(c, "frame.taken_count", n)] = -1
        c.p32[k.seg(c, "frame.near_ready", n)] = 0  # the agents may have moved since
        for a in range(c.n_agents):
            c.p32[k.seg(c, "frame.own_mark_count", n) + a] = -1  # marks only listed
            for q in range(nw):
                c.unk[ub + a * nw + q] = ti.u64(0)
                c.twos[ub + a * nw + q] = ti.u64(0)
            for x in range(hw):
                v = c.known[nb + a * hw + x]
                if v == -1:
                    c.unk[ub + a * nw + (x >> 6)] |= bit(x)
                elif v == 2:
                    c.twos[ub + a * nw + (x >> 6)] |= bit(x)
                    list_mark(c, n, x)
        for q in range(nw):
            c.cunk[cb + q] = ti.u64(0)
        for x in range(hw):
            if c.central[n * hw + x] == -1:
                c.cunk[cb + (x >> 6)] |= bit(x)

    @ti.func
    def region_bits_run(c: ti.template(), n):
        # the bitsets and fingerprints of run n's regions, as they are now
        fb = k.seg(c, "frame.region_fp", n)
        nw = (c.hw + 63) >> 6
        rb = k.seg(c, "frame.region_bits", n)
        for a in range(c.n_agents):
            c.p32[k.seg(c, "frame.region_class", n) + a] = -1
            fp = ti.cast(0, ti.i64)
            for q in range(nw):
                c.pu64[rb + a * nw + q] = ti.u64(0)
            for x in range(c.hw):
                if c.region[(n * c.n_agents + a) * c.hw + x] != 0:
                    fp ^= k.region_key(x)
                    c.pu64[rb + a * nw + (x >> 6)] |= bit(x)
            c.p64[fb + a] = fp

    @ti.func
    def tbits_run(c: ti.template(), n):
        # the bitset of run n's target area
        hw = c.hw
        nw = (hw + 63) >> 6
        for q in range(nw):
            c.tbits[n * nw + q] = ti.u64(0)
        for x in range(hw):
            if c.target[n * hw + x] != 0:
                c.tbits[n * nw + (x >> 6)] |= bit(x)

    # ---------------------------------------------------------------- regions
    def with_bitsets(c) -> bool:
        # whether a kernel keeps the maps' and the target area's bitsets (the whole-run goal
        # kernel does, and the regions' bitsets too: region_bits_run, set_region; the frame-only
        # reassignment kernel and the move-mode run do not have all)
        return hasattr(c, "unk") and hasattr(c, "tbits") and hasattr(c, "cunk")

    @ti.func
    def region_is_done(c: ti.template(), n, i):
        # 1 when agent i's region holds no cell of the target area that i does not know
        hw = c.hw
        ka = (n * c.n_agents + i) * hw
        db = n * hw
        done = 1
        if ti.static(with_bitsets(c)):
            # a word at a time on the region's bitset
            nw = (hw + 63) >> 6
            ua = (n * c.n_agents + i) * nw
            rb = k.seg(c, "frame.region_bits", n) + i * nw
            for q in range(nw):
                if c.unk[ua + q] & c.tbits[n * nw + q] & c.pu64[rb + q] != 0:
                    done = 0
                    break
        else:
            for x in range(hw):
                if c.known[ka + x] == -1 and c.region[ka + x] != 0 and c.target[db + x] != 0:
                    done = 0
                    break
        return done

    @ti.func
    def region_labels(c: ti.template(), n):
        # each cell's label: the lowest agent whose region holds it, else its owner
        hw = c.hw
        n_agents = c.n_agents
        db = n * hw
        nb = n * n_agents * hw
        if ti.static(hasattr(c, "seg_at")):
            # on the region bitsets: each agent labels the cells no lower agent's region holds
            nw = (hw + 63) >> 6
            rb = k.seg(c, "frame.region_bits", n)
            for q in range(nw):
                covered = ti.u64(0)
                for a in range(n_agents):
                    word = c.pu64[rb + a * nw + q]
                    fresh = word & ~covered
                    covered |= word
                    while fresh != 0:
                        low, j = low_bit(fresh)
                        fresh ^= low
                        c.labels[db + q * 64 + j] = a
                for j in range(ti.min(64, hw - q * 64)):
                    if covered & bit(j) == 0:
                        c.labels[db + q * 64 + j] = ti.cast(c.owner[db + q * 64 + j], ti.i32)
        else:
            for x in range(hw):
                lab = ti.cast(c.owner[db + x], ti.i32)
                for a in range(n_agents):
                    if c.region[nb + (n_agents - 1 - a) * hw + x] != 0:
                        lab = n_agents - 1 - a  # the lowest index wins
                c.labels[db + x] = lab

    @ti.func
    def reassign_run(c: ti.template(), n):
        hw = c.hw
        n_agents = c.n_agents
        w = c.w
        nb = n * n_agents * hw
        db = n * hw
        qb = n * (hw + 1)
        for a in range(n_agents):
            c.changed[n * n_agents + a] = ti.cast(0, ti.i8)
        if c.active[n] != 0:
            have_labels = 0
            for i in range(n_agents):
                ka = nb + i * hw
                empty = region_is_done(c, n, i)
                if ti.static(c.faulty):
                    if c.p8[k.seg(c, "faults.alive", n) + i] == 0:
                        empty = 0  # a failed agent takes no region
                if empty != 0:
                    if have_labels == 0:
                        region_labels(c, n)
                        have_labels = 1
                    # BFS on the planning map up to the first level holding a cell unknown
                    # centrally and in the target area (the candidates: -1 on the central map,
                    # "region" and target the target area, nothing taken)
                    src = c.pos[(n * n_agents + i) * 2] * w + c.pos[(n * n_agents + i) * 2 + 1]
                    dmin, max_len, tail = k.dist_search(
                        c, n, ti.raw_div(src, w), src - ti.raw_div(src, w) * w, ka, 0, 1,
                        c.central, db, c.target, db, c.target, c.target, db, True)
                    best = hw
                    for q in range(tail):
                        x = c.queue[qb + q]
                        if c.dist[db + x] == dmin and c.central[db + x] == -1 and c.target[db + x] != 0:
                            best = ti.min(best, x)
                    if best < hw:
                        lab = c.labels[db + best]
                        for x in range(hw):
                            v = ti.cast(c.labels[db + x] == lab, ti.i8)
                            if c.union != 0:
                                v = v | c.region[ka + x]
                            if v != c.region[ka + x]:
                                set_region(c, n, i, x, v)
                                c.changed[n * n_agents + i] = ti.cast(1, ti.i8)
                    elif c.union == 0:
                        for x in range(hw):
                            if c.region[ka + x] != 0:
                                set_region(c, n, i, x, 0)
                                c.changed[n * n_agents + i] = ti.cast(1, ti.i8)
        # the central map's known cells of the target area (coverage, completion)
        count = ti.cast(0, ti.i64)
        if ti.static(with_bitsets(c)):
            nw = (hw + 63) >> 6
            for q in range(nw):
                count += ti.cast(ti.math.popcnt(c.tbits[n * nw + q] & ~c.cunk[n * nw + q]), ti.i64)
        else:
            for x in range(hw):
                if c.central[db + x] != -1 and c.target[db + x] != 0:
                    count += 1
        c.counts[n] = count

    @ti.func
    def ranks_update(c: ti.template(), n):
        # the ranks of every region the merge (dirty) or the reassignment (changed) touched;
        # a region equal to one whose ranks are up to date (an earlier agent's, or an unchanged
        # one: a group's members hold the same union) takes a copy of them
        hw = c.hw
        mb = n * c.n_agents
        for a in range(c.n_agents):
            if c.dirty[mb + a] != 0 or c.changed[mb + a] != 0:
                src = -1
                fb = k.seg(c, "frame.region_fp", n)
                for b in range(c.n_agents):
                    if src < 0 and b != a and (b < a or (c.dirty[mb + b] == 0 and c.changed[mb + b] == 0)) \
                            and c.p64[fb + a] == c.p64[fb + b]:
                        same = 1
                        for x in range(hw):
                            if c.region[(mb + a) * hw + x] != c.region[(mb + b) * hw + x]:
                                same = 0
                                break
                        if same != 0:
                            src = b
                if src >= 0:
                    for x in range(hw):
                        c.rank[(mb + a) * hw + x] = c.rank[(mb + src) * hw + x]
                else:
                    k.ranks_run(n, a, c.region, c.rank, c.tabs, c.set_table, c.n_agents, c.h, c.w)

    @ti.func
    def close_round(c: ti.template(), n):
        # the round's count, the coverage curve, and whether the run ends: complete, idle (at
        # idle_limit rounds without movement, or with stop_when_idle after one when the limit
        # is -1), at the round cap, or (stall_rounds > 0) stalled
        c.rounds[n] += 1
        if c.moved[n] == 0:
            c.idle[n] += 1
        c.curve[n * c.curve_cap + c.rounds[n] - 1] = ti.cast(c.counts[n], ti.i32)
        stop = 0
        if c.counts[n] == c.target_cells[n]:
            c.completed[n] = ti.cast(1, ti.i8)
            stop = 1
        if c.idle_limit >= 0:
            if c.idle[n] >= c.idle_limit:
                stop = 1
        elif c.stop_when_idle != 0 and c.moved[n] == 0:
            stop = 1
        if ti.static(c.faulty):
            left = 0
            for a in range(c.n_agents):
                left += ti.cast(c.p8[k.seg(c, "faults.alive", n) + a], ti.i32)
            if left == 0:
                stop = 1  # every agent has failed: incomplete
        if c.rounds[n] >= c.round_cap:
            stop = 1
        if c.stall_rounds > 0 and c.rounds[n] > c.stall_rounds:
            # the known count has not grown since stall_rounds rounds ago (the curve holds
            # every round: a whole-run launch begins at a run's start)
            if c.curve[n * c.curve_cap + c.rounds[n] - 1 - c.stall_rounds] == c.curve[
                    n * c.curve_cap + c.rounds[n] - 1]:
                stop = 1
        if stop != 0:
            c.active[n] = ti.cast(0, ti.i8)

    _BASE["core"] = got = SimpleNamespace(
        log_word=log_word, learn=learn, unfield=unfield, drop_field=drop_field,
        blocked_words=blocked_words, blocked_build=blocked_build,
        field_pending_room=field_pending_room,
        agent_words=agent_words, marks_of=marks_of, mark_list=mark_list,
        own_mark_room=own_mark_room,
        take_word=take_word, catch_up=catch_up,
        bits_run=bits_run, tbits_run=tbits_run, region_bits_run=region_bits_run,
        forget_marks=forget_marks, mark=mark, unlist_marks=unlist_marks, reassign_run=reassign_run, ranks_update=ranks_update,
        close_round=close_round)
    return got


def _build(forms: dict[str, KernelForm], serial: bool) -> SimpleNamespace:  # noqa: C901
    ti = ensure_init()
    from mazex.kernels.ops import _Launcher

    k = primitives.get()
    kk = SimpleNamespace(**vars(k), serial=serial, threads=n_threads())
    layout = Layout(forms)
    sel = forms.get("selector")
    comm = forms.get("comm")
    part = forms.get("partitioner")
    faulty = "faults" in forms  # a fault model's form: the frame keeps who is alive
    for role, f in forms.items():
        try:
            f.build(kk)
        except Exception as exc:
            raise KernelFormError(f"{role} '{_name(f)}' kernel form failed to build: "
                                  f"{type(exc).__name__}: {exc}") from exc
    goal_mode = sel is not None and sel.mode == "goal"
    move_mode = sel is not None and sel.mode == "move"
    big = k.big
    low_bit, set_cell = k.low_bit, k.set_cell
    core = _core()
    bits_run, tbits_run, region_bits_run = core.bits_run, core.tbits_run, core.region_bits_run
    learn, catch_up, marks_of = core.learn, core.catch_up, core.marks_of
    unfield, drop_field, agent_words = core.unfield, core.drop_field, core.agent_words
    mark_list, own_mark_room = core.mark_list, core.own_mark_room
    field_pending_room = core.field_pending_room
    blocked_words, blocked_build = core.blocked_words, core.blocked_build
    forget_marks, reassign_run, ranks_update = core.forget_marks, core.reassign_run, core.ranks_update
    mark, unlist_marks = core.mark, core.unlist_marks
    close_round = core.close_round
    int_at, float_at, seg_at = layout.int_at, layout.float_at, layout.seg_at

    i8 = ti.types.ndarray(dtype=ti.i8, ndim=1)
    i16 = ti.types.ndarray(dtype=ti.i16, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    i64 = ti.types.ndarray(dtype=ti.i64, ndim=1)
    u64 = ti.types.ndarray(dtype=ti.u64, ndim=1)
    f64 = ti.types.ndarray(dtype=ti.f64, ndim=1)

    def fi(name):
        return int_at[f"frame.{name}"]

    @ti.func
    def alive(c: ti.template(), n, a):
        # 1 while agent a of run n has not failed (only with a fault model's form)
        return ti.cast(c.p8[k.seg(c, "faults.alive", n) + a], ti.i32)

    @ti.func
    def talk(c: ti.template(), n, a, b):
        # 1 when neither agent has failed (always, without a fault model's form)
        ok = 1
        if ti.static(faulty):
            if alive(c, n, a) == 0 or alive(c, n, b) == 0:
                ok = 0
        return ok

    # ---------------------------------------------------------------- goal update
    if goal_mode:
        choose = sel.choose
        has_begin_update = bool(sel.has_begin_update)
        begin_update = sel.begin_update if has_begin_update else None

        @ti.func
        def take(c: ti.template(), n, x):
            # the distinct-goals rule: cell x is taken in this pass
            if c.taken[n * c.hw + x] == 0:
                c.taken[n * c.hw + x] = ti.cast(1, ti.i8)
                count = k.seg(c, "frame.taken_count", n)
                c.p32[k.seg(c, "frame.taken_cells", n) + c.p32[count]] = x
                c.p32[count] += 1

        @ti.func
        def untake_all(c: ti.template(), n):
            # no cell is taken: the cells take() marked, or the whole grid at a launch's start
            count = k.seg(c, "frame.taken_count", n)
            if c.p32[count] < 0:
                for x in range(c.hw):
                    c.taken[n * c.hw + x] = ti.cast(0, ti.i8)
            else:
                cells = k.seg(c, "frame.taken_cells", n)
                for t in range(c.p32[count]):
                    c.taken[n * c.hw + c.p32[cells + t]] = ti.cast(0, ti.i8)
            c.p32[count] = 0

        @ti.func
        def goal_run(c: ti.template(), n, start_quirk, always):
            # the maps' bitsets (unk, twos: bits_run) are kept equal to the maps; tbits holds
            # the target area's
            hw = c.hw
            nw = (hw + 63) >> 6
            n_agents = c.n_agents
            w = c.w
            if c.active[n] != 0:
                mb = n * n_agents
                nb = mb * hw
                db = n * hw
                for a in range(n_agents):
                    c.served[mb + a] = 0
                if ti.static(has_begin_update):
                    begin_update(c, n)
                for i in range(n_agents):
                    if ti.static(faulty):
                        if alive(c, n, i) == 0:
                            continue  # a failed agent forms no group
                    # -- the group of i: i and every agent in range of i (mult: i twice)
                    group_size = 1
                    for a in range(n_agents):
                        m = 0
                        if a == i:
                            m = 2
                        elif c.inr[(mb + i) * n_agents + a] != 0:
                            m = 1
                        c.memb[mb + a] = m
                        if a != i:
                            group_size += m
                    group_size += 1  # the multiplicities sum: the agent counts twice
                    # -- merge the group's maps into i's (members in index order fill i's
                    # unknown cells), agent marks of members only, then copy i's map to the
                    # members. A known cell holds the truth or an agent mark (2 on a free
                    # cell), so once i knows every cell a member knows, the member's map
                    # becomes i's by taking i's cells it does not know and i's marks.
                    ua = (mb + i) * nw
                    for a in range(n_agents):
                        if a != i and c.memb[mb + a] != 0:
                            catch_up(c, n, i, a)
                    forget_marks(c, n, i)
                    for a in range(n_agents):
                        if c.memb[mb + a] != 0:
                            mark(c, n, i, c.pos[(mb + a) * 2] * w + c.pos[(mb + a) * 2 + 1])
                    for a in range(n_agents):
                        if a != i and c.memb[mb + a] != 0:
                            catch_up(c, n, a, i)
                            forget_marks(c, n, a)
                            marks_of(c, n, a, i)
                    # -- the distinct-goals rule: goals held in the group are taken
                    use = 0
                    if c.distinct != 0:
                        # counted only as far as the group's size: the rule asks no more
                        unknown_count = 0
                        q = 0
                        while q < nw and unknown_count < group_size:
                            unknown_count += ti.cast(ti.math.popcnt(c.unk[ua + q] & c.tbits[n * nw + q]), ti.i32)
                            q += 1
                        if unknown_count >= group_size:
                            use = 1
                        untake_all(c, n)
                        if use != 0:
                            for a in range(n_agents):
                                if c.memb[mb + a] != 0 and (start_quirk == 0 or c.served[mb + a] != 0):
                                    take(c, n, c.goal[(mb + a) * 2] * w + c.goal[(mb + a) * 2 + 1])
                    if always == 0:
                        for a in range(n_agents):
                            g = c.goal[(mb + a) * 2] * w + c.goal[(mb + a) * 2 + 1]
                            if c.keep_central != 0:
                                c.goal_known[mb + a] = ti.cast(c.central[db + g] != -1, ti.i32)
                            else:
                                c.goal_known[mb + a] = ti.cast(c.known[nb + a * hw + g] != -1, ti.i32)
                    c.passno[n] += 1  # a new map: Unex entries of earlier passes are stale
                    stamp = c.passno[n]
                    first = 1
                    for s in range(n_agents + 1):
                        slot = i
                        if s > 0:
                            slot = s - 1
                        need = c.memb[mb + slot] != 0 and c.served[mb + slot] == 0
                        if always == 0:
                            need = need and c.goal_known[mb + slot] != 0
                        if s > 0 and slot == i and c.distinct == 0:
                            # i's second turn in its own pass: the same map, region and group
                            # as its first, so the same answer
                            need = False
                        if need:
                            best_cell = choose(c, n, slot, use, stamp, first)
                            first = 0
                            # no candidate: the agent's own cell (it waits)
                            gr = c.pos[(mb + slot) * 2]
                            gc = c.pos[(mb + slot) * 2 + 1]
                            if best_cell >= 0:
                                gr = ti.raw_div(best_cell, w)
                                gc = best_cell - gr * w
                            c.goal[(mb + slot) * 2] = gr
                            c.goal[(mb + slot) * 2 + 1] = gc
                            g = gr * w + gc
                            if always == 0:
                                if c.keep_central != 0:
                                    c.goal_known[mb + slot] = ti.cast(c.central[db + g] != -1, ti.i32)
                                else:
                                    c.goal_known[mb + slot] = ti.cast(c.known[nb + slot * hw + g] != -1, ti.i32)
                            if c.distinct != 0 and use != 0:
                                take(c, n, g)
                    c.served[mb + i] = 1

    # ---------------------------------------------------------------- agent steps
    if comm is not None:
        in_range = comm.in_range
        pair_bits = comm.pair_bits
        # who exchanges in an agent step's exchange: the form's own link, else in_range (kept
        # in the near rows between moves when the form's in_range is positional)
        own_link = getattr(comm, "link", None) is not None
        near_rows = not own_link and bool(getattr(comm, "positional", True))
        if own_link:
            link = comm.link
        else:
            @ti.func
            def link(c: ti.template(), n, a, b, step):
                return in_range(c, n, a, b)

        @ti.func
        def set_near(c: ti.template(), n, a, b, v):
            # near row a holds v at agent b
            q = k.seg(c, "frame.near", n) + a * ((c.n_agents + 63) >> 6) + (b >> 6)
            if v != 0:
                c.pu64[q] |= k.bit(b)
            else:
                c.pu64[q] &= ~k.bit(b)

        @ti.func
        def near_build(c: ti.template(), n):
            # every near row, from the agents' present cells
            for a in range(c.n_agents):
                for b in range(c.n_agents):
                    v = 0
                    if a != b:
                        v = in_range(c, n, a, b)
                    set_near(c, n, a, b, v)
            c.p32[k.seg(c, "frame.near_ready", n)] = 1

        @ti.func
        def near_moved(c: ti.template(), n, i):
            # agent i has moved: its pairs' answers again (both orders: in_range is asked as
            # the exchange asks it)
            if c.p32[k.seg(c, "frame.near_ready", n)] != 0:
                for b in range(c.n_agents):
                    if b != i:
                        set_near(c, n, i, b, in_range(c, n, i, b))
                        set_near(c, n, b, i, in_range(c, n, b, i))

        @ti.func
        def inrange_run(c: ti.template(), n):
            # who is in range of whom in run n (the diagonal true)
            mb = n * c.n_agents
            for a in range(c.n_agents):
                for b in range(c.n_agents):
                    v = 1
                    if a != b:
                        v = in_range(c, n, a, b)
                        if ti.static(faulty):
                            v = v * talk(c, n, a, b)
                    c.inr[(mb + a) * c.n_agents + b] = ti.cast(v, ti.i8)

        @ti.func
        def sense_agent(c: ti.template(), n, i):
            # agent i senses (SPEC 3): own cell free, 8 rays of view_range cells, a wall ends a ray
            h = c.h
            w = c.w
            db = n * c.hw
            pb = n * c.n_agents * 2
            r0 = c.pos[pb + 2 * i]
            c0 = c.pos[pb + 2 * i + 1]
            learn(c, n, i, r0 * w + c0, 0)
            for d in range(8):
                # a runtime loop over the rays (one copy of its body in the kernel)
                dr, dc = k.ray(d)
                for s in range(1, c.view_range + 1):
                    rr = r0 + s * dr
                    cc = c0 + s * dc
                    if not (0 <= rr < h and 0 <= cc < w):
                        break
                    v = ti.cast(c.truth[db + rr * w + cc], ti.i32)
                    learn(c, n, i, rr * w + cc, v)
                    if v == 1:
                        break

        @ti.func
        def exchange_pair(c: ti.template(), n, a, b):
            # a takes the cells b learned since a last took b's, then marks b (a's own mark,
            # set before the pairs, stays: a knows its cell, so no take changes it); returns
            # the comm model's bits for the pair, given the cells a copied
            cells = catch_up(c, n, a, b)
            pb = n * c.n_agents * 2
            mark(c, n, a, c.pos[pb + 2 * b] * c.w + c.pos[pb + 2 * b + 1])
            return pair_bits(c, n, a, b, cells)

        @ti.func
        def exchange_run(c: ti.template(), n, step):
            # the exchange (SPEC 4.5): marks forgotten, own cells marked, then every ordered
            # pair that links (in range, unless the form has its own link), a copying b's values
            # into its unknown cells; the comm model's bits, given the cells a copied. step: the
            # agent whose step the exchange follows (-1: the start's exchange)
            w = c.w
            n_agents = c.n_agents
            pb = n * n_agents * 2
            for a in range(n_agents):
                if talk(c, n, a, a) != 0:  # a failed agent's map changes no more
                    forget_marks(c, n, a)
            unlist_marks(c, n)  # every live map has forgotten every listed mark
            for a in range(n_agents):
                if talk(c, n, a, a) != 0:
                    mark(c, n, a, c.pos[pb + 2 * a] * w + c.pos[pb + 2 * a + 1])
            bits = ti.cast(0, ti.i64)
            if ti.static(near_rows):
                if c.p32[k.seg(c, "frame.near_ready", n)] == 0:
                    near_build(c, n)
                nwa = (n_agents + 63) >> 6
                for a in range(n_agents):
                    row = k.seg(c, "frame.near", n) + a * nwa
                    for q in range(nwa):
                        linked = c.pu64[row + q]  # the agents b in range of a, in index order
                        while linked != 0:
                            low, j = low_bit(linked)
                            linked ^= low
                            b = q * 64 + j
                            if talk(c, n, a, b) != 0:
                                bits += exchange_pair(c, n, a, b)
            else:
                for a in range(n_agents):
                    for b in range(n_agents):
                        if a != b and talk(c, n, a, b) != 0:
                            if link(c, n, a, b, step):
                                bits += exchange_pair(c, n, a, b)
            c.comm_bits[n] += bits

        @ti.func
        def push_agent(c: ti.template(), n, i):
            # the central map takes agent i's known values where it has none (marks as free):
            # only in the words i has learned in since its last push (every word the first
            # time); the central map's unknown cells only shrink while i's map is live
            hw = c.hw
            nw = (hw + 63) >> 6
            ka = (n * c.n_agents + i) * hw
            ua = (n * c.n_agents + i) * nw
            db = n * hw
            cb = n * nw
            pushed = k.seg(c, "frame.pushed", n) + i
            upto = c.p32[k.seg(c, "frame.learned_count", n) + i]
            first = 0
            words = upto - c.p32[pushed]
            if c.p32[pushed] < 0:
                first = 1
                words = nw
            lb = k.seg(c, "frame.learned", n) + i * hw
            for t in range(words):
                q = t
                if first == 0:
                    q = c.p32[lb + c.p32[pushed] + t]
                take = c.cunk[cb + q] & ~c.unk[ua + q]
                if take != 0:
                    c.cunk[cb + q] ^= take
                    while take != 0:
                        low, j = low_bit(take)
                        take ^= low
                        v = c.known[ka + q * 64 + j]
                        if v == 2:
                            v = ti.cast(0, ti.i8)
                        c.central[db + q * 64 + j] = v
            c.p32[pushed] = upto

        @ti.func
        def act_run(c: ti.template(), n, i, nr, nc):
            # the rest of agent i's step once its next cell (nr, nc) is chosen (SPEC 4): move,
            # sense, exchange, push; returns 1 when it moved. The bitsets (bits_run) are kept
            # equal to the maps.
            hw = c.hw
            w = c.w
            n_agents = c.n_agents
            pb = n * n_agents * 2
            ka = (n * n_agents + i) * hw
            sr = c.pos[pb + 2 * i]
            sc = c.pos[pb + 2 * i + 1]
            moved = 0
            if nr != sr or nc != sc:
                occupied = 0
                for j in range(n_agents):
                    if j != i and c.pos[pb + 2 * j] == nr and c.pos[pb + 2 * j + 1] == nc:
                        occupied = talk(c, n, j, j)  # a failed agent has left the maze
                if occupied == 0 and c.truth[n * hw + nr * w + nc] != 1:
                    c.steps_off[ka + sr * w + sc] += 1
                    if c.limit >= 0 and c.steps_off[ka + sr * w + sc] > c.limit:
                        unfield(c, n, i, sr * w + sc)
                    c.pos[pb + 2 * i] = nr
                    c.pos[pb + 2 * i + 1] = nc
                    c.moves[n * n_agents + i] += 1
                    moved = 1
                    if ti.static(near_rows):
                        near_moved(c, n, i)
            elif c.reset_stuck != 0:
                # "cannot move" (no step): the anti-revisit counts start again (and the goal
                # field, which took them as they were, is dropped)
                for x in range(hw):
                    c.steps_off[ka + x] = 0
                blocked_build(c, n, i)
                drop_field(c, n, i)
            sense_agent(c, n, i)
            exchange_run(c, n, i)
            push_agent(c, n, i)
            return moved

        @ti.func
        def field_opens(c: ti.template(), bb, x):
            # cell x is open to a goal field on the map whose blocked bitset is at c.pu64[bb:]:
            # not a wall, and within the revisit limit (agent marks do not block)
            return c.pu64[bb + (x >> 6)] & k.bit(x) == 0

        @ti.func
        def field_build(c: ti.template(), n, i, g, cut):
            # agent i's goal field: distances to cell g on its map where walls and cells stepped
            # off more than limit times block (agent marks do not), up to cut (negative: every
            # distance); a cell farther than cut from g, or out of its reach, then holds the
            # least value above cut with the parity of its grid distance to g (a lower bound of
            # its distance, one apart from each open neighbour's value, as plan_guided needs)
            hw = c.hw
            w = c.w
            bb = blocked_words(c, n, i)
            fb = k.seg(c, "frame.goal_field", n) + i * hw
            qb = n * (hw + 1)
            if cut < 0:
                for x in range(hw):
                    c.p32[fb + x] = -1
            else:
                gr = ti.raw_div(g, w)
                gc = g - gr * w
                for r in range(c.h):  # row by row: no division per cell
                    above = cut + 1 + ti.abs(r - gr)
                    for col in range(w):
                        x = r * w + col
                        # the least value above cut with the parity of x's grid distance to g
                        v = cut + 1 + ((above + ti.abs(col - gc)) & 1)
                        c.p32[fb + x] = ti.select(field_opens(c, bb, x), v, -1)
            c.p32[fb + g] = 0
            c.queue[qb] = g
            head = 0
            tail = 1
            while head < tail:
                cell = c.queue[qb + head]
                head += 1
                d1 = c.p32[fb + cell] + 1
                if cut < 0:
                    for kn in ti.static(range(4)):
                        j = k.neighbour(cell, w, kn)
                        if c.p32[fb + j] < 0 and field_opens(c, bb, j):
                            c.p32[fb + j] = d1
                            c.queue[qb + tail] = j
                            tail += 1
                elif d1 <= cut:
                    for kn in ti.static(range(4)):
                        j = k.neighbour(cell, w, kn)
                        if c.p32[fb + j] > cut:  # open, not reached yet
                            c.p32[fb + j] = d1
                            c.queue[qb + tail] = j
                            tail += 1
            c.p32[k.seg(c, "frame.field_goal", n) + i] = g
            c.p32[k.seg(c, "frame.field_cut", n) + i] = cut
            c.p32[k.seg(c, "frame.path_len", n) + i] = -1  # a path kept with the old field
            c.p32[k.seg(c, "frame.field_pending_count", n) + i] = 0
            c.p32[k.seg(c, "frame.field_slack", n) + i] = 0

        @ti.func
        def lost_support(c: ti.template(), fb, v, qb, count):
            # the repair's first pass at cell v of a goal field (at fb): when v (open, not the
            # goal) has no neighbour one nearer the goal left, its distance grows: v is marked
            # (-2 - its distance) and listed in c.queue[qb + count:]; returns the list's count
            dv = c.p32[fb + v]
            if dv > 0:
                held = 0
                for kn in ti.static(range(4)):
                    if c.p32[fb + k.neighbour(v, c.w, kn)] == dv - 1:
                        held = 1
                if held == 0:
                    c.p32[fb + v] = -2 - dv
                    c.queue[qb + count] = v
                    count += 1
            return count

        @ti.func
        def grown_cells(c: ti.template(), n, i, m, fb, qb):
            # the repair's first pass over agent i's goal field (at fb) after its m listed
            # cells came to block: the cells whose distance grows, those left with no neighbour
            # one nearer whose distance holds (lost_support), found from the blocked cells
            # outwards, each looked at again when a nearer neighbour is found to grow; they are
            # marked and listed in c.queue[qb:]; returns their count
            w = c.w
            pb = k.seg(c, "frame.field_pending", n) + i * field_pending_room(c)
            grown = 0
            for t in range(m):
                x = c.p32[pb + t]
                for kn in ti.static(range(4)):
                    grown = lost_support(c, fb, k.neighbour(x, w, kn), qb, grown)
            head = 0
            while head < grown:
                a = c.queue[qb + head]
                head += 1
                farther = -1 - c.p32[fb + a]  # a's old distance + 1
                for kn in ti.static(range(4)):
                    v = k.neighbour(a, w, kn)
                    if c.p32[fb + v] == farther:
                        grown = lost_support(c, fb, v, qb, grown)
            return grown

        @ti.func
        def regrow(c: ti.template(), n, fb, qb, grown):
            # the repair's second pass: the new distances of the grown cells listed in
            # c.queue[qb:] (marked in the field at fb), which exceed the old by an even excess
            # of at least 2 (the grid is bipartite): a search by excess from the grown cells
            # next to a cell that holds (excess 2), where a step to a neighbour one farther in
            # the old field keeps the excess and one nearer adds 2, so the search has two
            # levels, like plan_guided's (the excesses in plan_dist, -1 at entry and exit;
            # the levels in field_bucket); a cell it never reaches is out of the goal's reach
            hw = c.hw
            w = c.w
            db = k.seg(c, "frame.plan_dist", n)
            bb = k.seg(c, "frame.field_bucket", n)
            now = 0
            for t in range(grown):
                a = c.queue[qb + t]
                held = 0
                for kn in ti.static(range(4)):
                    if c.p32[fb + k.neighbour(a, w, kn)] >= 0:
                        held = 1
                if held != 0:
                    c.p32[db + a] = 2
                    c.p32[bb + now] = a
                    now += 1
            level = 2
            while now > 0:
                later = 0
                while now > 0:
                    now -= 1
                    a = c.p32[bb + now]
                    da = -2 - c.p32[fb + a]
                    ea = c.p32[db + a]
                    for kn in ti.static(range(4)):
                        j = k.neighbour(a, w, kn)
                        fj = c.p32[fb + j]
                        if fj <= -2:
                            ej = ea + 2
                            if -2 - fj == da + 1:
                                ej = ea
                            dj = c.p32[db + j]
                            if dj < 0 or ej < dj:
                                c.p32[db + j] = ej
                                if ej == level:
                                    c.p32[bb + now] = j
                                    now += 1
                                else:
                                    c.p32[bb + hw + later] = j
                                    later += 1
                level += 2
                for t in range(later):  # the next level: the cells not since lowered
                    j = c.p32[bb + hw + t]
                    if c.p32[db + j] == level:
                        c.p32[bb + now] = j
                        now += 1
            for t in range(grown):
                a = c.queue[qb + t]
                e = c.p32[db + a]
                c.p32[fb + a] = ti.select(e >= 0, -2 - c.p32[fb + a] + e, -1)
                c.p32[db + a] = -1

        @ti.func
        def field_repair(c: ti.template(), n, i):
            # after a costly guided search (field_slack), agent i's goal field made the
            # distances on its map as it is now, from the cells that have come to block since
            # it was built or last repaired (field_pending; else the field stays a lower
            # bound, exact but for those cells' effect, and waits for more): grown_cells, then
            # regrow. The field is built again when more cells came to block than the list
            # holds, and dropped when its goal has come to block
            count_at = k.seg(c, "frame.field_pending_count", n) + i
            m = c.p32[count_at]
            cut = c.p32[k.seg(c, "frame.field_cut", n) + i]
            if (m != 0 or cut >= 0) and (m < 0 or c.p32[k.seg(c, "frame.field_slack", n) + i] != 0):
                g = c.p32[k.seg(c, "frame.field_goal", n) + i]
                fb = k.seg(c, "frame.goal_field", n) + i * c.hw
                counts = k.seg(c, "frame.search_counts", n)
                if c.p32[fb + g] < 0:
                    drop_field(c, n, i)
                elif m < 0 or cut >= 0:
                    field_build(c, n, i, g, -1)
                    c.p64[counts + 2] += 1
                else:
                    qb = n * (c.hw + 1)
                    grown = grown_cells(c, n, i, m, fb, qb)
                    regrow(c, n, fb, qb, grown)
                    c.p32[k.seg(c, "frame.path_field_ok", n) + i] = 0  # cells may be -1 now
                    c.p32[count_at] = 0
                    c.p64[counts + 4] += 1
                    c.p64[counts + 5] += grown

        @ti.func
        def keep_path(c: ti.template(), n, i, s0, goal_dist):
            # agent i's guided search from cell s0 has just traced a path of goal_dist cells
            # into path_cells: keep it, with the cells its map holds agent marks at now (a
            # mark is all that may block now and not later); none kept when they are more
            # than the room for them
            ua = agent_words(c, n, i)
            cap = own_mark_room(c)
            mb = k.seg(c, "frame.path_marks", n) + i * cap
            at, m = mark_list(c, n, i)
            count = 0
            for t in range(m):
                x = c.p32[at + t]
                if c.twos[ua + (x >> 6)] & k.bit(x) != 0:
                    if count < cap:
                        c.p32[mb + count] = x
                    count += 1
            kept = -1
            if goal_dist > 0 and count <= cap:
                kept = goal_dist
                cells = k.seg(c, "frame.path_cells", n) + i * c.hw
                pos = k.seg(c, "frame.path_pos", n) + i * c.hw
                for d in range(goal_dist):
                    c.p32[pos + c.p32[cells + d]] = d
            c.p32[k.seg(c, "frame.path_len", n) + i] = kept
            c.p32[k.seg(c, "frame.path_at", n) + i] = 0
            c.p32[k.seg(c, "frame.path_src", n) + i] = s0
            c.p32[k.seg(c, "frame.path_mark_count", n) + i] = count
            c.p32[k.seg(c, "frame.path_field_ok", n) + i] = 0

        @ti.func
        def path_state(c: ti.template(), fb, ua, x, field_ok):
            # cell x of agent i's kept path to its guided search: 0 open, 1 an agent mark, 2 -1
            # in the field (not read with field_ok: path_field_ok)
            state = 0
            if field_ok == 0:
                if c.p32[fb + x] < 0:
                    state = 2
            if state == 0:
                if c.twos[ua + (x >> 6)] & k.bit(x) != 0:
                    state = 1
            return state

        @ti.func
        def open_search(c: ti.template(), n, i, source, depth, target, first: ti.template()):
            # a search from cell source to depth `depth` through the cells open to agent i's
            # guided search (path_state), stopped once it reaches cell target (-1: none), that
            # returns the count of cells it reached (listed in c.queue[qb:]; their distances
            # in plan_dist until forget_search) and target's distance (-1: not reached); with
            # first, field_bucket[cell] holds the first step of the path the trace-back takes
            # from each cell reached (from the cells one nearer, all reached before it:
            # trace_step)
            hw = c.hw
            w = c.w
            db = k.seg(c, "frame.plan_dist", n)
            qb = n * (hw + 1)
            fb = k.seg(c, "frame.goal_field", n) + i * hw
            ua = agent_words(c, n, i)
            c.p32[db + source] = 0
            c.queue[qb] = source
            head = 0
            tail = 1
            found = -1
            while head < tail and found < 0:
                x = c.queue[qb + head]
                head += 1
                dx = c.p32[db + x]
                if ti.static(first):
                    bb = k.seg(c, "frame.field_bucket", n)
                    if dx == 1:
                        c.p32[bb + x] = x
                    elif dx > 1:
                        xr = ti.raw_div(x, w)
                        pr, pc = k.trace_step(c.p32, db, c.order, c.prank, n * hw, c.use_prank,
                                              xr, x - xr * w, c.h, w)
                        c.p32[bb + x] = c.p32[bb + pr * w + pc]
                if dx < depth:
                    for kn in range(4):  # a runtime loop: one copy of its body
                        j = k.neighbour(x, w, kn)
                        if c.p32[db + j] < 0 and path_state(c, fb, ua, j, 0) == 0:
                            c.p32[db + j] = dx + 1
                            c.queue[qb + tail] = j
                            tail += 1
                            if j == target:
                                found = dx + 1
            return tail, found

        @ti.func
        def forget_search(c: ti.template(), n, reached):
            # plan_dist back to -1 at the reached cells an open_search listed
            db = k.seg(c, "frame.plan_dist", n)
            qb = n * (c.hw + 1)
            for t in range(reached):
                c.p32[db + c.queue[qb + t]] = -1

        @ti.func
        def next_mark_on_path(c: ti.template(), n, i, start, length):
            # the first index t >= start (below length) at which agent i's kept path holds a
            # cell its map marks now, else length: found among the map's marks (mark_list: a
            # few cells) through path_pos, not by walking the path's cells ahead (thousands on
            # large maps)
            hw = c.hw
            ua = agent_words(c, n, i)
            cells = k.seg(c, "frame.path_cells", n) + i * hw
            pos = k.seg(c, "frame.path_pos", n) + i * hw
            at, m = mark_list(c, n, i)
            first = length
            for u in range(m):
                x = c.p32[at + u]
                if c.twos[ua + (x >> 6)] & k.bit(x) != 0:
                    d = c.p32[pos + x]
                    if start <= d < first:
                        if c.p32[cells + d] == x:
                            first = d
            return first

        @ti.func
        def bridged_length(c: ti.template(), n, i, walked, blocked, length, field_ok):
            # the length of a way to the goal along agent i's kept path from its walked-th cell
            # on, each run of its cells that block now (its blocked-th cell the first, or
            # length: none) bridged (a search of at most DETOUR_SLACK steps more than the run);
            # -1 when a bridge is not found, or the goal blocks
            hw = c.hw
            cells = k.seg(c, "frame.path_cells", n) + i * hw
            fb = k.seg(c, "frame.goal_field", n) + i * hw
            ua = agent_words(c, n, i)
            total = length - walked
            t = blocked
            field_open = 1
            while total >= 0 and t < length:
                state = path_state(c, fb, ua, c.p32[cells + t], field_ok)
                if state == 2:
                    field_open = 0
                if state == 0:
                    t += 1
                    if field_ok != 0:
                        # every cell ahead is open in the field: the next that blocks holds
                        # a mark
                        t = next_mark_on_path(c, n, i, t, length)
                else:
                    z = t + 1  # the run's end: the next open cell (Taichi's "and" does not
                    scanning = 1  # short-circuit, so the bound is tested apart)
                    while scanning != 0:
                        if z >= length:
                            scanning = 0
                        else:
                            state = path_state(c, fb, ua, c.p32[cells + z], field_ok)
                            if state == 0:
                                scanning = 0
                            else:
                                if state == 2:
                                    field_open = 0
                                z += 1
                    if z >= length:
                        total = -1
                    else:
                        run = z - t + 1  # the steps along the path from cell t - 1 to cell z
                        reached, way = open_search(c, n, i, c.p32[cells + t - 1], run +
                                                   ti.static(DETOUR_SLACK), c.p32[cells + z],
                                                   False)
                        forget_search(c, n, reached)
                        if way < 0:
                            total = -1
                        else:
                            total += way - run
                        t = z + 1
            if total >= 0 and field_open != 0:
                # every cell ahead is open in the field (kept_step looked at those before the
                # blocked-th)
                c.p32[k.seg(c, "frame.path_field_ok", n) + i] = 1
            return total

        @ti.func
        def detour_step(c: ti.template(), n, i, here, walked, blocked, length):
            # the next cell of agent i's kept path when cells ahead block now (or marks have
            # gone), proved to be the search's first step, or -1. L is the count of the path's
            # cells open ahead (those before its blocked-th cell, at most detour_level, and
            # fewer than the rest, so the goal lies farther than L). Every way to the goal
            # passes a cell at distance exactly L, and the trace-back from the goal leaves such
            # a cell along the path a search to depth L traces from it (open_search with first
            # steps). The path's L-th cell ahead is at distance L (checked) and a way through it
            # is U long (the path, its blocked runs bridged: bridged_length). A cell at distance L whose first step differs lies on no
            # shortest way when L plus its field value (a lower bound of its distance to the
            # goal: the field ignores marks, and cells that came to block are -1 in it) is
            # more than U; when that holds for every such cell, it holds for the cell the
            # trace-back passes, and that cell's first step is the search's
            result = -1
            hw = c.hw
            cells = k.seg(c, "frame.path_cells", n) + i * hw
            fb = k.seg(c, "frame.goal_field", n) + i * hw
            # L: the open cells ahead, at most detour_level, and short of the goal
            level = ti.min(ti.min(c.detour_level, length - walked - 1), blocked - walked)
            if level > 0:
                bound = bridged_length(c, n, i, walked, blocked, length,
                                       c.p32[k.seg(c, "frame.path_field_ok", n) + i])
                if bound >= 0:
                    db = k.seg(c, "frame.plan_dist", n)
                    bb = k.seg(c, "frame.field_bucket", n)
                    qb = n * (hw + 1)
                    reached, _ = open_search(c, n, i, here, level, -1, True)
                    through = c.p32[cells + walked + level - 1]
                    g = c.p32[cells + length - 1]
                    if c.p32[db + through] == level and c.p32[db + g] < 0:
                        step = c.p32[bb + through]
                        rivals = 0  # the cells at depth L that might lead another way
                        for t in range(reached):
                            x = c.queue[qb + t]
                            if c.p32[db + x] == level and c.p32[bb + x] != step and \
                                    level + c.p32[fb + x] <= bound:
                                rivals += 1
                        if rivals == 0:
                            result = step
                    forget_search(c, n, reached)
            return result

        @ti.func
        def kept_step(c: ti.template(), n, i, here):
            # agent i's next cell on its kept path, or -1 (and the path dropped) when a search
            # might trace another. The search would trace the rest of the path when the agent
            # is on it (where it was, or one cell on), every cell still ahead is open (the
            # field, which walls and counts over the limit leave at -1, and the mark bitset;
            # the field is not read while path_field_ok says every cell ahead is open in it),
            # and no cell that held a mark when the path was traced, and holds none now, can
            # be on a path to the goal as short as the rest (its distance from here plus its
            # field value, a lower bound of its distance to the goal, is longer; the path's
            # source is exempt: a path through it is longer than the whole path): then every
            # path as short as the rest lay open when it was traced, the rest is one of the
            # shortest, and the trace-back, which took the first of the cells one nearer in
            # a set that can only have shrunk since, takes the same cells
            pl = k.seg(c, "frame.path_len", n) + i
            length = c.p32[pl]
            next_cell = -1
            if length > 0:
                hw = c.hw
                w = c.w
                cells = k.seg(c, "frame.path_cells", n) + i * hw
                walked = c.p32[k.seg(c, "frame.path_at", n) + i]
                src = c.p32[k.seg(c, "frame.path_src", n) + i]
                at_cell = src
                if walked > 0:
                    at_cell = c.p32[cells + walked - 1]
                if here != at_cell:  # the agent moved: to the path's next cell, or off it
                    if walked < length and c.p32[cells + walked] == here:
                        walked += 1
                    else:
                        walked = -1
                if 0 <= walked < length:
                    ua = agent_words(c, n, i)
                    fb = k.seg(c, "frame.goal_field", n) + i * hw
                    blocked = length  # the first cell ahead that blocks now (length: none)
                    field_ok = c.p32[k.seg(c, "frame.path_field_ok", n) + i]
                    if field_ok != 0:
                        # every cell ahead is open in the field: what blocks is a mark
                        blocked = next_mark_on_path(c, n, i, walked, length)
                    else:
                        t = walked
                        while t < blocked:
                            if path_state(c, fb, ua, c.p32[cells + t], field_ok) != 0:
                                blocked = t
                            else:
                                t += 1
                    ok = ti.select(blocked == length, 1, 0)
                    if ok != 0:
                        c.p32[k.seg(c, "frame.path_field_ok", n) + i] = 1
                    rest = length - walked
                    hr = ti.raw_div(here, w)
                    hc = here - hr * w
                    mb = k.seg(c, "frame.path_marks", n) + i * own_mark_room(c)
                    t = 0
                    m = c.p32[k.seg(c, "frame.path_mark_count", n) + i]
                    while ok != 0 and t < m:
                        u = c.p32[mb + t]
                        fu = c.p32[fb + u]
                        if u != src and fu >= 0 and c.twos[ua + (u >> 6)] & k.bit(u) == 0:
                            ur = ti.raw_div(u, w)
                            if ti.abs(ur - hr) + ti.abs(u - ur * w - hc) + fu <= rest:
                                ok = 0
                        t += 1
                    if ok == 0:
                        next_cell = detour_step(c, n, i, here, walked, blocked, length)
                        if next_cell >= 0:
                            c.p64[k.seg(c, "frame.search_counts", n) + 7] += 1
                    else:
                        next_cell = c.p32[cells + walked]
                    if next_cell >= 0:
                        c.p32[k.seg(c, "frame.path_at", n) + i] = walked
                if next_cell < 0:
                    c.p32[pl] = -1
            return next_cell

        @ti.func
        def plan_step(c: ti.template(), n, i, guided: ti.template()):
            # agent i's next cell towards its goal: a plain search, or with guided (a whole run)
            # and goal fields on, the next cell of the path its last guided search kept, when
            # a search would trace the same (kept_step), else a search guided by the goal's
            # field when it has one; a costly plain search towards a distant goal builds that
            # goal's field. c.guided (the grid is large enough) is read at run time, not
            # compiled in: one kernel serves every grid size, so a large grid compiles nothing
            # the study has not compiled
            hw = c.hw
            pb = n * c.n_agents * 2
            ka = (n * c.n_agents + i) * hw
            plan_db = k.seg(c, "frame.plan_dist", n)
            qb = n * (hw + 1)
            sr = c.pos[pb + 2 * i]
            sc = c.pos[pb + 2 * i + 1]
            gr = c.goal[pb + 2 * i]
            gc = c.goal[pb + 2 * i + 1]
            g = gr * c.w + gc
            nr = sr
            nc = sc
            with_field = 0
            if ti.static(guided):
                if c.guided != 0 and c.p32[k.seg(c, "frame.field_goal", n) + i] == g:
                    with_field = 1
                s0 = sr * c.w + sc
                kept = -1
                if with_field != 0 and g != s0:
                    kept = kept_step(c, n, i, s0)
                    if kept >= 0:
                        nr = ti.raw_div(kept, c.w)
                        nc = kept - nr * c.w
                        c.p64[k.seg(c, "frame.search_counts", n) + 3] += 1
                    else:
                        field_repair(c, n, i)
                        if c.p32[k.seg(c, "frame.field_goal", n) + i] != g:
                            with_field = 0  # its goal has come to block: a plain search
                if with_field != 0 and kept < 0:
                    ua = agent_words(c, n, i)
                    nr, nc, goal_dist, labelled = k.plan_guided(
                        c.twos, ua, c.p32, plan_db, c.queue, qb, c.p32,
                        k.seg(c, "frame.goal_field", n) + i * hw, c.p32,
                        k.seg(c, "frame.field_bucket", n), sr, sc, gr, gc, c.order, c.prank,
                        n * hw, c.use_prank, c.h, c.w, c.p32, k.seg(c, "frame.path_cells", n) + i * hw)
                    keep_path(c, n, i, s0, goal_dist)
                    c.p64[k.seg(c, "frame.search_counts", n)] += 1
                    c.p64[k.seg(c, "frame.search_counts", n) + 6] += labelled
                    c.p32[k.seg(c, "frame.field_slack", n) + i] = ti.select(
                        labelled > c.repair_ratio * (goal_dist + 1), 1, 0)
            if with_field == 0:
                reached = 0
                goal_dist = 0
                if ti.static(guided):  # a whole run keeps the blocked bitsets: read those
                    nr, nc, goal_dist, reached = k.plan_by_bits(
                        c.pu64, blocked_words(c, n, i), c.twos, agent_words(c, n, i), c.p32,
                        plan_db, c.queue, qb, sr, sc, gr, gc, c.order, c.prank, n * hw,
                        c.use_prank, c.h, c.w)
                else:
                    nr, nc, goal_dist, reached = k.plan(
                        c.known, ka, c.steps_off, c.limit, c.p32, plan_db, c.queue, qb, sr, sc,
                        gr, gc, c.order, c.prank, n * hw, c.use_prank, c.h, c.w)
                if ti.static(guided):
                    if c.guided != 0:
                        c.p64[k.seg(c, "frame.search_counts", n) + 1] += 1
                        if goal_dist > 0 and ti.cast(reached, ti.i64) * goal_dist >= \
                                ti.cast(c.field_payback, ti.i64) * hw:
                            field_build(c, n, i, g, ti.select(c.field_margin < 0, -1,
                                                              goal_dist + c.field_margin))
                            c.p64[k.seg(c, "frame.search_counts", n) + 2] += 1
            return nr, nc

        @ti.func
        def goal_steps_run(c: ti.template(), n, rebuild: ti.template()):
            # the A agent steps of a goal-mode round: plan towards the goal, then act_run; the
            # bitsets are built first with rebuild (a launch of its own), else they must be up
            # to date (a whole run, whose searches may be guided: plan_step)
            c.moved[n] = ti.cast(0, ti.i8)
            if c.active[n] != 0:
                if ti.static(rebuild):
                    bits_run(c, n)
                any_moved = 0
                for i in range(c.n_agents):
                    if ti.static(faulty):
                        if alive(c, n, i) == 0:
                            continue  # a failed agent takes no step
                    nr, nc = plan_step(c, n, i, not rebuild)
                    any_moved |= act_run(c, n, i, nr, nc)
                c.moved[n] = ti.cast(any_moved, ti.i8)

    fail_round = None  # a free name of the whole-run functions, built with a fault form only
    if faulty:
        fails = forms["faults"].fails

        @ti.func
        def fail_round(c: ti.template(), n):
            # the fault model's failures at the start of a round (Engine.apply_faults): a
            # failed agent's map is lost, and with it the central map's cells that no agent
            # still alive knows; its region is emptied (and, in goal mode, its goal dropped)
            hw = c.hw
            w = c.w
            nw = (hw + 63) >> 6
            na = c.n_agents
            mb = n * na
            ab = k.seg(c, "faults.alive", n)
            fb = k.seg(c, "faults.failing", n)
            any_failed = 0
            for a in range(na):
                f = 0
                if c.p8[ab + a] != 0:
                    f = fails(c, n, a)
                c.p8[fb + a] = ti.cast(f, ti.i8)
                any_failed |= f
            if any_failed != 0:
                for a in range(na):
                    if c.p8[fb + a] != 0:
                        c.p8[ab + a] = ti.cast(0, ti.i8)
                for q in range(nw):
                    held = ti.u64(0)
                    had = ti.u64(0)
                    for a in range(na):
                        if c.p8[ab + a] != 0:
                            held |= ~c.unk[(mb + a) * nw + q]
                        elif c.p8[fb + a] != 0:
                            had |= ~c.unk[(mb + a) * nw + q]
                    lost = had & ~held & ~c.cunk[n * nw + q]
                    while lost != 0:
                        low, j = low_bit(lost)
                        lost ^= low
                        x = q * 64 + j
                        r = ti.raw_div(x, w)
                        col = x - r * w
                        if x < hw and 0 < r < c.h - 1 and 0 < col < w - 1:
                            c.central[n * hw + x] = ti.cast(-1, ti.i8)
                            c.cunk[n * nw + q] |= low
                for a in range(na):
                    if c.p8[fb + a] != 0:
                        ka = (mb + a) * hw
                        for x in range(hw):
                            r = ti.raw_div(x, w)
                            col = x - r * w
                            v = 1
                            if 0 < r < c.h - 1 and 0 < col < w - 1:
                                v = -1
                            set_cell(c.known, c.unk, c.twos, ka, (mb + a) * nw, x, v)
                            k.set_region(c, n, a, x, 0)
                        blocked_build(c, n, a)
                        drop_field(c, n, a)  # its walls are lost
                        if ti.static(goal_mode):
                            c.goal[(mb + a) * 2] = c.pos[(mb + a) * 2]
                            c.goal[(mb + a) * 2 + 1] = c.pos[(mb + a) * 2 + 1]

    if comm is not None and part is not None:
        merges = bool(part.merges)
        merge = part.merge if merges else None
        repartitions = bool(getattr(part, "repartitions", False))
        repartition = part.repartition if repartitions else None

        @ti.func
        def regions_round(c: ti.template(), n, starting):
            # the end of a round before any goal update (Engine.end_of_round): who is in range,
            # the partitioner's merge, reassignment (and the central known count), the changed
            # regions' ranks. starting: the rest of Engine.start() instead (after every agent
            # sensed): the merge, one exchange, every agent's push, reassignment, every ranks.
            inrange_run(c, n)
            for a in range(c.n_agents):
                c.dirty[n * c.n_agents + a] = ti.cast(starting, ti.i8)
            if ti.static(merges):
                if c.active[n] != 0 and c.n_agents > 1:
                    merge(c, n)
            if ti.static(repartitions):
                if c.active[n] != 0 and starting == 0:
                    repartition(c, n)
            if starting != 0:
                exchange_run(c, n, -1)
                for i in range(c.n_agents):
                    push_agent(c, n, i)
            reassign_run(c, n)
            if c.use_rank != 0:
                ranks_update(c, n)

    def context(**values):
        # the kernel context: the launch's arrays and scalars by name (a plain object, made
        # while Taichi traces the kernel)
        return Context(int_at=int_at, float_at=float_at, seg_at=seg_at, faulty=faulty,
                       hw=values["h"] * values["w"], **values)

    out = SimpleNamespace(layout=layout, forms=forms, serial=serial)
    A8 = (np.dtype(np.int8), 1)
    A16 = (np.dtype(np.int16), 1)
    A32 = (np.dtype(np.int32), 1)
    A64 = (np.dtype(np.int64), 1)
    AU = (np.dtype(np.uint64), 1)
    AF = (np.dtype(np.float64), 1)
    TAIL = (A32, AF, A64, A8, A32, A64, AU, AF)  # ints, floats, seg_layout and the pools

    # Every kernel reads the frame's scalars into locals first (one load each), then builds the
    # context in its outer loop. They are spelled out: Taichi kernels take named arguments.
    if goal_mode:
        @ti.kernel
        def goal_update_k(known: i8, central: i8, region: i8, target: i8, pos: i32, goal: i32,
                          inr: i8, active: i8, rank: i32, dist: i32, queue: i32, taken: i8,
                          unex: i32, ustamp: i32, passno: i32, memb: i32, served: i32,
                          goal_known: i32, unk: u64, twos: u64, cunk: u64, tbits: u64,
                          seeds: i64, rounds: i32, ints: i32, floats: f64, seg_layout: i64,
                          p8: i8, p32: i32, p64: i64, pu64: u64, pf64: f64):
            n_runs = active.shape[0]
            ti.loop_config(serialize=serial)
            for n in range(n_runs):
                # the scalars read inside the loop: locals of the loop body, which the
                # compiler keeps in registers (one from outside is reloaded after every store)
                use_rank = ints[ti.static(fi("use_rank"))]
                view_range = ints[ti.static(fi("view_range"))]
                distinct = ints[ti.static(fi("distinct"))]
                always = ints[ti.static(fi("always"))]
                start_quirk = ints[ti.static(fi("start_quirk"))]
                keep_central = ints[ti.static(fi("keep_central"))]
                n_agents = ints[ti.static(fi("n_agents"))]
                h = ints[ti.static(fi("h"))]
                w = ints[ti.static(fi("w"))]
                if active[n] != 0:
                    bits_run(context(n_agents=n_agents, h=h, w=w, known=known, central=central,
                                     unk=unk, twos=twos, cunk=cunk, ints=ints, floats=floats,
                                     seg_layout=seg_layout, p8=p8, p32=p32, p64=p64, pu64=pu64,
                                     pf64=pf64), n)
                    tbits_run(context(n_agents=n_agents, h=h, w=w, target=target, tbits=tbits,
                                      ints=ints, floats=floats, seg_layout=seg_layout, p8=p8,
                                      p32=p32, p64=p64, pu64=pu64, pf64=pf64), n)
                goal_run(context(
                    use_rank=use_rank, view_range=view_range, distinct=distinct, always=always,
                    keep_central=keep_central, n_agents=n_agents, h=h, w=w, known=known,
                    central=central, region=region, target=target, pos=pos, goal=goal, inr=inr,
                    active=active, rank=rank, dist=dist, queue=queue, taken=taken, unex=unex,
                    ustamp=ustamp, passno=passno, memb=memb, served=served, goal_known=goal_known,
                    unk=unk, twos=twos, tbits=tbits, seeds=seeds, rounds=rounds, ints=ints,
                    floats=floats, seg_layout=seg_layout, p8=p8, p32=p32, p64=p64, pu64=pu64,
                    pf64=pf64), n, start_quirk, always)

        out.goal_update = _Launcher(goal_update_k, (
            A8, A8, A8, A8, A32, A32, A8, A8, A32, A32, A32, A8, A32, A32, A32, A32, A32, A32,
            AU, AU, AU, AU, A64, A32) + TAIL)

    if comm is not None:
        @ti.kernel
        def steps_k(known: i8, central: i8, truth: i8, pos: i32, goal: i32, steps_off: i32,
                    moves: i64, comm_bits: i64, moved: i8, active: i8, order: i32, prank: i32,
                    dist: i32, queue: i32, unk: u64, twos: u64, cunk: u64, seeds: i64,
                    rounds: i32, ints: i32, floats: f64, seg_layout: i64, p8: i8, p32: i32,
                    p64: i64, pu64: u64, pf64: f64):
            n_runs = active.shape[0]
            ti.loop_config(serialize=serial)
            for n in range(n_runs):
                # the scalars read inside the loop: locals of the loop body, which the
                # compiler keeps in registers (one from outside is reloaded after every store)
                view_range = ints[ti.static(fi("view_range"))]
                limit = ints[ti.static(fi("limit"))]
                reset_stuck = ints[ti.static(fi("reset_stuck"))]
                use_prank = ints[ti.static(fi("use_prank"))]
                n_agents = ints[ti.static(fi("n_agents"))]
                h = ints[ti.static(fi("h"))]
                w = ints[ti.static(fi("w"))]
                goal_steps_run(context(
                    view_range=view_range, limit=limit, reset_stuck=reset_stuck,
                    use_prank=use_prank, n_agents=n_agents, h=h, w=w, known=known,
                    central=central, truth=truth, pos=pos, goal=goal, steps_off=steps_off,
                    moves=moves, comm_bits=comm_bits, moved=moved, active=active, order=order,
                    prank=prank, dist=dist, queue=queue, unk=unk, twos=twos, cunk=cunk,
                    seeds=seeds, rounds=rounds, ints=ints, floats=floats, seg_layout=seg_layout,
                    p8=p8, p32=p32, p64=p64, pu64=pu64, pf64=pf64), n, True)

        out.steps = _Launcher(steps_k, (
            A8, A8, A8, A32, A32, A32, A64, A64, A8, A8, A32, A32, A32, A32, AU, AU, AU, A64,
            A32) + TAIL)

    if comm is not None and part is not None and goal_mode:
        @ti.func
        def whole_goal_run(c: ti.template(), n):
            # every round of run n: steps, then the end of the round (Engine.end_of_round). With
            # do_start the launch begins with Engine.start() instead of a round's steps, then
            # the first goal pick (its start_reselect rule)
            starting = 0
            if c.active[n] != 0:
                # the bitsets of the maps, kept up to date by every later write
                bits_run(c, n)
                tbits_run(c, n)
                region_bits_run(c, n)
                for a in range(c.n_agents):  # the maps may have changed since an earlier launch
                    drop_field(c, n, a)
                    blocked_build(c, n, a)
                starting = c.do_start
            while c.active[n] != 0:
                if starting != 0:
                    for i in range(c.n_agents):
                        sense_agent(c, n, i)
                else:
                    if ti.static(faulty):
                        fail_round(c, n)
                    goal_steps_run(c, n, False)
                regions_round(c, n, starting)
                goal_run(c, n, starting * c.start_reselect, c.always | (starting * c.start_reselect))
                if starting == 0:
                    close_round(c, n)
                starting = 0

        @ti.kernel
        def run_k(known: i8, central: i8, truth: i8, region: i8, owner: i16, target: i8, pos: i32,
                  goal: i32, steps_off: i32, moves: i64, comm_bits: i64, rounds: i32, idle: i32,
                  active: i8, completed: i8, curve: i32, target_cells: i64, rank: i32, order: i32,
                  prank: i32, moved: i8, inr: i8, dirty: i8, changed: i8, counts: i64,
                  labels: i32, tabs: i32, dist: i32, queue: i32, unk: u64, twos: u64, cunk: u64,
                  taken: i8, unex: i32, ustamp: i32, passno: i32, memb: i32, served: i32,
                  goal_known: i32, tbits: u64, seeds: i64, ints: i32, floats: f64,
                  seg_layout: i64, p8: i8, p32: i32, p64: i64, pu64: u64, pf64: f64):
            n_runs = active.shape[0]
            ti.loop_config(serialize=serial)
            for n in range(n_runs):
                # the scalars read inside the loop: locals of the loop body, which the
                # compiler keeps in registers (one from outside is reloaded after every store)
                use_rank = ints[ti.static(fi("use_rank"))]
                view_range = ints[ti.static(fi("view_range"))]
                distinct = ints[ti.static(fi("distinct"))]
                always = ints[ti.static(fi("always"))]
                keep_central = ints[ti.static(fi("keep_central"))]
                limit = ints[ti.static(fi("limit"))]
                reset_stuck = ints[ti.static(fi("reset_stuck"))]
                use_prank = ints[ti.static(fi("use_prank"))]
                union = ints[ti.static(fi("union"))]
                stop_when_idle = ints[ti.static(fi("stop_when_idle"))]
                round_cap = ints[ti.static(fi("round_cap"))]
                stall_rounds = ints[ti.static(fi("stall_rounds"))]
                curve_cap = ints[ti.static(fi("curve_cap"))]
                set_table = ints[ti.static(fi("set_table"))]
                idle_limit = ints[ti.static(fi("idle_limit"))]
                do_start = ints[ti.static(fi("do_start"))]
                start_reselect = ints[ti.static(fi("start_reselect"))]
                guided = ints[ti.static(fi("guided"))]
                field_payback = ints[ti.static(fi("field_payback"))]
                repair_ratio = ints[ti.static(fi("repair_ratio"))]
                detour_level = ints[ti.static(fi("detour_level"))]
                field_margin = ints[ti.static(fi("field_margin"))]
                n_agents = ints[ti.static(fi("n_agents"))]
                h = ints[ti.static(fi("h"))]
                w = ints[ti.static(fi("w"))]
                whole_goal_run(context(
                    guided=guided, field_payback=field_payback, repair_ratio=repair_ratio,
                    detour_level=detour_level, field_margin=field_margin,
                    use_rank=use_rank, view_range=view_range, distinct=distinct, always=always,
                    keep_central=keep_central, limit=limit, reset_stuck=reset_stuck,
                    use_prank=use_prank, union=union, stop_when_idle=stop_when_idle,
                    round_cap=round_cap, stall_rounds=stall_rounds, curve_cap=curve_cap,
                    set_table=set_table,
                    idle_limit=idle_limit, do_start=do_start, start_reselect=start_reselect,
                    n_agents=n_agents, h=h, w=w, known=known,
                    central=central, truth=truth, region=region, owner=owner, target=target,
                    pos=pos, goal=goal, steps_off=steps_off, moves=moves, comm_bits=comm_bits,
                    rounds=rounds, idle=idle, active=active, completed=completed, curve=curve,
                    target_cells=target_cells, rank=rank, order=order, prank=prank, moved=moved,
                    inr=inr, dirty=dirty, changed=changed, counts=counts, labels=labels, tabs=tabs,
                    dist=dist, queue=queue, unk=unk, twos=twos, cunk=cunk, taken=taken, unex=unex,
                    ustamp=ustamp, passno=passno, memb=memb, served=served, goal_known=goal_known,
                    tbits=tbits, seeds=seeds, ints=ints, floats=floats, seg_layout=seg_layout,
                    p8=p8, p32=p32, p64=p64, pu64=pu64, pf64=pf64), n)

        out.run = _Launcher(run_k, (
            A8, A8, A8, A8, A16, A8, A32, A32, A32, A64, A64, A32, A32, A8, A8, A32, A64, A32, A32,
            A32, A8, A8, A8, A8, A64, A32, A32, A32, A32, AU, AU, AU, A8, A32, A32, A32, A32, A32,
            A32, AU, A64) + TAIL)

    if comm is not None and part is not None and move_mode:
        next_cell = sel.next_cell
        begin_run = getattr(sel, "begin_run", None)
        end_run = getattr(sel, "end_run", None)
        has_begin_run, has_end_run = begin_run is not None, end_run is not None

        @ti.func
        def whole_move_run(c: ti.template(), n):
            # every round of run n of a move-mode selector: its agent steps, then the end of
            # the round; with do_start, Engine.start() first
            thr = big
            if c.limit >= 0:
                thr = c.limit
            if c.active[n] != 0:
                if ti.static(has_begin_run):
                    begin_run(c, n)
                # the bitsets of the maps, kept up to date by every later write
                bits_run(c, n)
                region_bits_run(c, n)
                starting = c.do_start
                while c.active[n] != 0:
                    if starting != 0:
                        for i in range(c.n_agents):
                            sense_agent(c, n, i)
                    else:
                        if ti.static(faulty):
                            fail_round(c, n)
                        c.moved[n] = ti.cast(0, ti.i8)
                        any_moved = 0
                        for i in range(c.n_agents):
                            if ti.static(faulty):
                                if alive(c, n, i) == 0:
                                    continue  # a failed agent takes no step
                            nr, nc = next_cell(c, n, i, thr)
                            any_moved |= act_run(c, n, i, nr, nc)
                        c.moved[n] = ti.cast(any_moved, ti.i8)
                    regions_round(c, n, starting)
                    if starting == 0:
                        close_round(c, n)
                    starting = 0
                if ti.static(has_end_run):
                    end_run(c, n)

        @ti.kernel
        def move_run_k(known: i8, central: i8, truth: i8, region: i8, owner: i16, target: i8,
                       pos: i32, steps_off: i32, moves: i64, comm_bits: i64, rounds: i32,
                       idle: i32, active: i8, completed: i8, curve: i32, target_cells: i64,
                       rank: i32, moved: i8, inr: i8, dirty: i8, changed: i8, counts: i64,
                       labels: i32, tabs: i32, dist: i32, queue: i32, unk: u64, twos: u64,
                       cunk: u64, seeds: i64, ints: i32, floats: f64, seg_layout: i64, p8: i8,
                       p32: i32, p64: i64, pu64: u64, pf64: f64):
            n_runs = active.shape[0]
            ti.loop_config(serialize=serial)
            for n in range(n_runs):
                # the scalars read inside the loop: locals of the loop body, which the
                # compiler keeps in registers (one from outside is reloaded after every store)
                use_rank = ints[ti.static(fi("use_rank"))]
                view_range = ints[ti.static(fi("view_range"))]
                limit = ints[ti.static(fi("limit"))]
                reset_stuck = ints[ti.static(fi("reset_stuck"))]
                union = ints[ti.static(fi("union"))]
                stop_when_idle = ints[ti.static(fi("stop_when_idle"))]
                round_cap = ints[ti.static(fi("round_cap"))]
                stall_rounds = ints[ti.static(fi("stall_rounds"))]
                curve_cap = ints[ti.static(fi("curve_cap"))]
                set_table = ints[ti.static(fi("set_table"))]
                idle_limit = ints[ti.static(fi("idle_limit"))]
                do_start = ints[ti.static(fi("do_start"))]
                start_reselect = ints[ti.static(fi("start_reselect"))]
                n_agents = ints[ti.static(fi("n_agents"))]
                h = ints[ti.static(fi("h"))]
                w = ints[ti.static(fi("w"))]
                whole_move_run(context(
                    use_rank=use_rank, view_range=view_range, limit=limit,
                    reset_stuck=reset_stuck, union=union, stop_when_idle=stop_when_idle,
                    round_cap=round_cap, stall_rounds=stall_rounds, curve_cap=curve_cap,
                    set_table=set_table,
                    idle_limit=idle_limit, do_start=do_start, start_reselect=start_reselect,
                    n_agents=n_agents, h=h, w=w, known=known,
                    central=central, truth=truth, region=region, owner=owner, target=target,
                    pos=pos, steps_off=steps_off, moves=moves, comm_bits=comm_bits, rounds=rounds,
                    idle=idle, active=active, completed=completed, curve=curve,
                    target_cells=target_cells, rank=rank, moved=moved, inr=inr, dirty=dirty,
                    changed=changed, counts=counts, labels=labels, tabs=tabs, dist=dist,
                    queue=queue, unk=unk, twos=twos, cunk=cunk, seeds=seeds, ints=ints,
                    floats=floats, seg_layout=seg_layout, p8=p8, p32=p32, p64=p64, pu64=pu64,
                    pf64=pf64), n)

        out.run = _Launcher(move_run_k, (
            A8, A8, A8, A8, A16, A8, A32, A32, A64, A64, A32, A32, A8, A8, A32, A64, A32, A8, A8,
            A8, A8, A64, A32, A32, A32, A32, AU, AU, AU, A64) + TAIL)
    return out


# ---------------------------------------------------------------------------- frame-only kernels


def _base() -> dict:
    """The kernels that belong to no plugin: region reassignment and set-order ranks."""
    serial = serial_mode()
    if serial in _BASE:
        return _BASE[serial]
    ti = ensure_init()
    from mazex.kernels.ops import _Launcher

    k = primitives.get()
    reassign_run = _core().reassign_run
    i8 = ti.types.ndarray(dtype=ti.i8, ndim=1)
    i16 = ti.types.ndarray(dtype=ti.i16, ndim=1)
    i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    i64 = ti.types.ndarray(dtype=ti.i64, ndim=1)

    @ti.kernel
    def reassign_k(known: i8, central: i8, region: i8, owner: i16, target: i8, pos: i32,
                   active: i8, union: ti.i32, changed: i8, counts: i64, labels: i32, dist: i32,
                   queue: i32, n_agents: ti.i32, h: ti.i32, w: ti.i32):
        n_runs = counts.shape[0]
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            reassign_run(Context(known=known, central=central, region=region, owner=owner,
                                 target=target, pos=pos, active=active, union=union,
                                 changed=changed, counts=counts, labels=labels, dist=dist,
                                 queue=queue, n_agents=n_agents, h=h, w=w, hw=h * w,
                                 faulty=False), n)

    @ti.kernel
    def ranks_k(region: i8, rank: i32, todo: i8, tabs: i32, ts: ti.i32, n_agents: ti.i32,
                h: ti.i32, w: ti.i32):
        n_runs = todo.shape[0] // n_agents
        ti.loop_config(serialize=serial)
        for n in range(n_runs):
            for a in range(n_agents):
                if todo[n * n_agents + a] != 0:
                    k.ranks_run(n, a, region, rank, tabs, ts, n_agents, h, w)

    A8 = (np.dtype(np.int8), 1)
    A16 = (np.dtype(np.int16), 1)
    A32 = (np.dtype(np.int32), 1)
    A64 = (np.dtype(np.int64), 1)
    got = {
        "reassign": _Launcher(reassign_k, (A8, A8, A8, A16, A8, A32, A8, int, A8, A64, A32, A32,
                                           A32, int, int, int)),
        "ranks": _Launcher(ranks_k, (A8, A32, A8, A32, int, int, int, int)),
    }
    _BASE[serial] = got
    return got


# ---------------------------------------------------------------------------- launchers
def _flat(x, dtype) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=dtype).reshape(-1)


def _inplace(**arrays) -> None:
    for name, (arr, dtype) in arrays.items():
        if arr.dtype != dtype or not arr.flags.c_contiguous:
            raise TypeError(f"{name} must be a C-contiguous {np.dtype(dtype).name} array (updated in place)")


def set_table_size(cells: int) -> int:
    """The largest table CPython's ``set`` reaches holding ``cells`` entries: the smallest power of
    two above ``4 * cells`` (at least 8); the size of the set-order ranks' scratch tables."""
    size = 8
    while size <= 4 * cells:
        size <<= 1
    return size


#: seconds a first launch may take before the note says it is compiling: loading a cached
#: whole-run kernel took up to 5.5 s on a slow day (Taichi traces the Python again, then turns the
#: cached LLVM IR into machine code), compiling one 15 s or more
COMPILE_NOTE_SECONDS = 12.0


def _first_launch(launcher, args, what: str, forms: dict) -> None:
    """Launch ``launcher`` for the first time in this process; if it is still busy after
    :data:`COMPILE_NOTE_SECONDS` (longer than loading it from Taichi's cache takes), say on
    stderr that it is compiling, unless ``MAZEX_QUIET=1`` (``explore --quiet``)."""
    if launcher.fast is not None:
        launcher(*args)
        return
    names = ", ".join(f"{role} '{_name(f)}'" for role, f in forms.items())
    timer = threading.Timer(COMPILE_NOTE_SECONDS, lambda: print(
        f"note: compiling the {what} kernel for {names} (once; Taichi caches it for later runs)",
        file=sys.stderr, flush=True))
    timer.daemon = True
    if os.environ.get("MAZEX_QUIET") != "1":
        timer.start()
    try:
        launcher(*args)
    except Exception as exc:  # Taichi's errors name the failing line last
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        raise KernelFormError(f"the {what} kernel for {names} failed to compile: "
                              f"{type(exc).__name__}: {lines[-1] if lines else ''}") from exc
    finally:
        timer.cancel()


def _name(form) -> str:
    return getattr(form.plugin, "name", type(form).__name__)


class _Part:
    """A launcher's composition, its scalars and scratch for a batch."""

    def __init__(self, forms: dict, batch: int, agents: int, shape: tuple[int, int],
                 guided: bool = False):
        h, w = shape
        self.shape = (batch, agents, h, w)
        self.guided = bool(guided)
        # a batch of one run gains nothing from threads: the one-thread variant (the one `make`
        # compiles, shared with the study's workers)
        self.kernels = compose(forms.get("selector"), forms.get("comm"), forms.get("partitioner"),
                               serial=serial_mode() or batch == 1, faults=forms.get("faults"))
        self.forms = {role: f for role, f in forms.items() if f is not None}
        self.scratch = Scratch(self.forms, batch, agents, h, w, guided=self.guided)

    def tail(self, frame: dict) -> tuple:
        b, a, h, w = self.shape
        ints, floats = self.kernels.layout.scalars(
            {**frame, "n_agents": a, "h": h, "w": w, "guided": int(self.guided),
             "field_payback": FIELD_PAYBACK, "repair_ratio": REPAIR_RATIO,
             "detour_level": DETOUR_LEVEL, "field_margin": FIELD_MARGIN}, self.forms)
        return (ints, floats) + self.scratch.args()


class GoalUpdate(_Part):
    """Reusable scratch space and one call per round: :meth:`__call__` runs the goal update of every
    active run of the batch in place on ``known`` (group merges) and ``goal``, with the selector
    form's choices.

    :param form: the selector's :class:`~mazex.kernels.protocol.SelectorKernel`.
    :param batch: ``B``; ``agents``: ``A``; ``shape``: ``(H, W)``.
    :param view_range: the sensor range ``R`` (the ``Unex`` rays).
    """

    def __init__(self, form, batch: int, agents: int, shape: tuple[int, int], view_range: int = 2):
        super().__init__({"selector": form}, batch, agents, shape)
        b, a = batch, agents
        h, w = shape
        hw = h * w
        nw = (hw + 63) // 64
        self.view_range = int(view_range)
        self.dist = np.empty(b * hw, dtype=np.int32)
        self.queue = np.empty(b * (hw + 1), dtype=np.int32)
        self.taken = np.zeros(b * hw, dtype=np.int8)
        self.unex = np.empty(b * hw, dtype=np.int32)
        # Unex cache stamps: an entry is valid in the pass whose number it holds (kept across calls)
        self.ustamp = np.full(b * hw, -1, dtype=np.int32)
        self.passno = np.zeros(b, dtype=np.int32)
        self.memb = np.empty(b * a, dtype=np.int32)
        self.served = np.empty(b * a, dtype=np.int32)
        self.goal_known = np.empty(b * a, dtype=np.int32)
        # the maps' bitsets (unknown cells, agent marks), the central map's unknown cells and
        # the target area's, built at each call (WholeRun keeps its own up to date)
        self.unk = np.empty(b * a * nw, dtype=np.uint64)
        self.twos = np.empty(b * a * nw, dtype=np.uint64)
        self.cunk = np.empty(b * nw, dtype=np.uint64)
        self.tbits = np.empty(b * nw, dtype=np.uint64)
        self._none = np.zeros(1, dtype=np.int32)

    def __call__(self, known, central, region, target, pos, goal, in_range, active, rank=None, *,
                 distinct: bool, always: bool, start_quirk: bool, keep_central: bool, seeds,
                 rounds) -> None:
        """Run the update. ``known`` ``(B, A, H, W)`` int8 and ``goal`` ``(B, A, 2)`` int32 must be
        C-contiguous (updated in place); ``region`` ``(B, A, H, W)`` bool, ``target`` and
        ``central`` ``(B, H, W)``, ``in_range`` ``(B, A, A)``, ``active`` ``(B,)``; ``rank``
        ``(B, A, H, W)`` int32 tie ranks (lowest wins), or ``None`` for row-major ties;
        ``seeds`` and ``rounds`` ``(B,)`` key the runs' random streams."""
        _inplace(known=(known, np.int8), goal=(goal, np.int32))
        rk = self._none if rank is None else _flat(rank, np.int32)
        tail = self.tail(dict(use_rank=int(rank is not None), view_range=self.view_range,
                              distinct=int(distinct), always=int(always),
                              start_quirk=int(start_quirk), keep_central=int(keep_central)))
        args = (known.reshape(-1), _flat(central, np.int8), _flat(region, np.int8),
                _flat(target, np.int8), _flat(pos, np.int32), goal.reshape(-1),
                _flat(in_range, np.int8), _flat(active, np.int8), rk, self.dist, self.queue,
                self.taken, self.unex, self.ustamp, self.passno, self.memb, self.served,
                self.goal_known, self.unk, self.twos, self.cunk, self.tbits,
                _flat(seeds, np.int64), _flat(rounds, np.int32)) + tail
        _first_launch(self.kernels.goal_update, args, "goal update", self.forms)


class AgentSteps(_Part):
    """Scratch space and one call per round: :meth:`__call__` runs agent steps ``0 .. A-1`` of every
    active run in place on the state arrays (goal-mode selectors: plan towards the goal) and
    returns ``(B,)`` bool, whether any agent moved.

    :param form: the comm model's :class:`~mazex.kernels.protocol.CommKernel`.
    :param batch: ``B``; ``agents``: ``A``; ``shape``: ``(H, W)``.
    :param view_range: the sensor range ``R``.
    """

    def __init__(self, form, batch: int, agents: int, shape: tuple[int, int], view_range: int):
        super().__init__({"comm": form}, batch, agents, shape)
        h, w = shape
        hw = h * w
        nw = (hw + 63) // 64
        self.view_range = int(view_range)
        self.dist = np.empty(batch * hw, dtype=np.int32)
        self.queue = np.empty(batch * (hw + 1), dtype=np.int32)
        self.unk = np.empty(batch * agents * nw, dtype=np.uint64)
        self.twos = np.empty(batch * agents * nw, dtype=np.uint64)
        self.cunk = np.empty(batch * nw, dtype=np.uint64)
        self.moved = np.empty(batch, dtype=np.int8)
        self._none = np.zeros(1, dtype=np.int32)

    def __call__(self, known, central, truth, pos, goal, steps_off, moves, comm_bits, active, *,
                 limit: int | None, reset_stuck: bool, order: np.ndarray, seeds, rounds,
                 rank=None) -> np.ndarray:
        """``known`` ``(B, A, H, W)`` int8, ``central`` ``(B, H, W)`` int8, ``pos`` ``(B, A, 2)``
        int32, ``steps_off`` ``(B, A, H, W)`` int32, ``moves`` ``(B, A)`` int64 and ``comm_bits``
        ``(B,)`` int64 are updated in place (C-contiguous); ``order`` is the flat trace order of
        :func:`mazex.kernels.ops._order`, ``rank`` ``(B, H, W)`` per-run path priorities or
        ``None``; ``seeds`` and ``rounds`` ``(B,)`` key the runs' random streams."""
        _inplace(known=(known, np.int8), central=(central, np.int8), pos=(pos, np.int32),
                 steps_off=(steps_off, np.int32), moves=(moves, np.int64),
                 comm_bits=(comm_bits, np.int64))
        tail = self.tail(dict(view_range=self.view_range, limit=-1 if limit is None else int(limit),
                              reset_stuck=int(reset_stuck), use_prank=int(rank is not None)))
        args = (known.reshape(-1), central.reshape(-1), _flat(truth, np.int8), pos.reshape(-1),
                _flat(goal, np.int32), steps_off.reshape(-1), moves.reshape(-1), comm_bits,
                self.moved, _flat(active, np.int8), order,
                self._none if rank is None else _flat(rank, np.int32), self.dist, self.queue,
                self.unk, self.twos, self.cunk, _flat(seeds, np.int64), _flat(rounds, np.int32)) + tail
        _first_launch(self.kernels.steps, args, "agent steps", self.forms)
        return self.moved.astype(bool)


class Reassign:
    """Scratch space and the call: :meth:`__call__` reassigns regions in place (``region`` a
    C-contiguous ``(B, A, H, W)`` bool array) and returns ``(B,)`` int64, each run's central known
    cells in the target area. (Which regions changed, ``changed``, is for :class:`WholeRun`.)"""

    def __init__(self, batch: int, agents: int, shape: tuple[int, int]):
        h, w = shape
        self.shape = (batch, agents, h, w)
        self.labels = np.empty(batch * h * w, dtype=np.int32)
        self.dist = np.empty(batch * h * w, dtype=np.int32)
        self.queue = np.empty(batch * (h * w + 1), dtype=np.int32)
        self.changed = np.empty(batch * agents, dtype=np.int8)
        self.counts = np.empty(batch, dtype=np.int64)

    def __call__(self, known, central, region, owner, target, pos, active, *, union: bool):
        k = _base()
        b, a, h, w = self.shape
        _inplace(region=(region, np.bool_))
        k["reassign"](_flat(known, np.int8), _flat(central, np.int8), region.reshape(-1).view(np.int8),
                      _flat(owner, np.int16), _flat(target, np.int8), _flat(pos, np.int32),
                      _flat(active, np.int8), int(union), self.changed, self.counts, self.labels,
                      self.dist, self.queue, a, h, w)
        return self.counts.copy()


class SetRanks:
    """CPython set-order tie ranks of regions in one launch (``ranks_run``)."""

    def __init__(self, batch: int, agents: int, shape: tuple[int, int]):
        h, w = shape
        self.shape = (batch, agents, h, w)
        self.table = set_table_size(h * w)
        self.tabs = np.empty(batch * 2 * self.table, dtype=np.int32)

    def __call__(self, region: np.ndarray, rank: np.ndarray, todo: np.ndarray) -> None:
        """Set ``rank`` ``(B, A, H, W)`` int32 (in place) for the ``(B, A)`` agents in ``todo``."""
        k = _base()
        b, a, h, w = self.shape
        _inplace(rank=(rank, np.int32))
        k["ranks"](_flat(region, np.int8), rank.reshape(-1), _flat(todo, np.int8), self.tabs,
                   self.table, a, h, w)


def set_ranks(region: np.ndarray) -> np.ndarray:
    """``(N, H, W)`` int32 set-order ranks of each ``(N, H, W)`` region (see :class:`SetRanks`);
    equal to :func:`mazex.core.api.set_order_rank` of each."""
    n, h, w = region.shape
    rank = np.empty((n, 1, h, w), dtype=np.int32)
    SetRanks(n, 1, (h, w))(region.reshape(n, 1, h, w), rank, np.ones((n, 1), dtype=bool))
    return rank.reshape(n, h, w)


class WholeRun(_Part):
    """Every remaining round of every active run in one launch, composed from the selector's,
    the comm model's and the partitioner's kernel forms: :meth:`__call__` advances the state
    arrays in place to the end of every run and returns ``(B, cap)`` int32, the central map's
    known target cells after each round.

    It uses the scratch of the per-round parts it is given (``goal`` for goal-mode selectors:
    the goal update's, ``steps``: the agent steps', ``reassign``, ``ranks``).

    :param cap: the round cap (the longest run).
    """

    def __init__(self, selector, comm, partitioner, steps: AgentSteps, reassign: Reassign,
                 ranks: SetRanks, cap: int, goal: GoalUpdate | None = None, faults=None):
        batch, agents, h, w = steps.shape
        super().__init__({"selector": selector, "comm": comm, "partitioner": partitioner,
                          "faults": faults}, batch, agents, (h, w),
                         guided=selector.mode == "goal" and h * w >= GUIDED_MIN_CELLS)
        self.mode = selector.mode
        self.exclusive = bool(getattr(selector, "exclusive", False))
        self.goal, self.steps, self.reassign, self.ranks = goal, steps, reassign, ranks
        self.cap = int(cap)
        self.curve = np.zeros(batch * self.cap, dtype=np.int32)
        self.inr = np.empty(batch * agents * agents, dtype=np.int8)
        self.dirty = np.zeros(batch * agents, dtype=np.int8)

    @staticmethod
    def fits(selector, shape: tuple[int, int]) -> bool:
        """Whether the selector's form takes a grid of ``shape`` (move-mode forms may not)."""
        fits = getattr(selector, "fits", None)
        return True if fits is None else bool(fits(*shape))

    @staticmethod
    def _check_state(s) -> None:
        """The engine state's arrays the launch updates in place must be C-contiguous, of the
        kernels' dtypes."""
        _inplace(known=(s.known, np.int8), central=(s.central, np.int8), pos=(s.pos, np.int32),
                 goal=(s.goal, np.int32), steps_off=(s.steps_off, np.int32), moves=(s.moves, np.int64),
                 comm_bits=(s.comm_bits, np.int64), rounds=(s.rounds, np.int32),
                 idle_rounds=(s.idle_rounds, np.int32), region=(s.region, np.bool_),
                 active=(s.active, np.bool_), completed=(s.completed, np.bool_))

    def __call__(self, s, target: np.ndarray, target_cells: np.ndarray, rank, *, limit,
                 reset_stuck, order, prank, union: bool, stop_when_idle: bool, round_cap: int,
                 seeds, stall_rounds: int | None = None,
                 idle_limit=None, distinct: bool = False, always: bool = False,
                 keep_central: bool = False, start: bool = False,
                 start_reselect: bool = False) -> np.ndarray:
        """``s`` is the engine's :class:`~mazex.core.engine.State` (updated in place); ``rank``
        ``(B, A, H, W)`` int32 set-order ranks of the current regions (kept up to date) or
        ``None`` for row-major ties; ``prank`` ``(B, H, W)`` per-run path priorities or ``None``;
        ``seeds`` ``(B,)`` the run seeds (their random streams); ``idle_limit``: end a run at
        that many rounds without movement (``None``: the
        ``stop_when_idle`` rule); ``stall_rounds``: end a run once its known count is that of
        ``stall_rounds`` rounds before (``None``: never). With ``start``, the runs begin from
        the engine's initial state: the launch does :meth:`~mazex.core.engine.Engine.start` first (and the first
        goal pick, with ``start_reselect``), and fills ``rank``."""
        b, a, h, w = self.shape
        self._check_state(s)
        st, ra = self.steps, self.reassign
        seeds = _flat(seeds, np.int64)
        none = st._none
        self.curve[:] = 0
        tail = self.tail(dict(
            use_rank=int(rank is not None), view_range=st.view_range, distinct=int(distinct),
            always=int(always), keep_central=int(keep_central),
            limit=-1 if limit is None else int(limit), reset_stuck=int(reset_stuck),
            use_prank=int(prank is not None), union=int(union), stop_when_idle=int(stop_when_idle),
            round_cap=int(round_cap), stall_rounds=int(stall_rounds or 0), curve_cap=self.cap,
            set_table=self.ranks.table,
            idle_limit=-1 if idle_limit is None else int(idle_limit), do_start=int(start),
            start_reselect=int(start_reselect)))
        state = (s.known.reshape(-1), s.central.reshape(-1), _flat(s.truth, np.int8),
                 s.region.reshape(-1).view(np.int8), _flat(s.owner, np.int16), _flat(target, np.int8),
                 s.pos.reshape(-1))
        if self.mode == "goal":
            g = self.goal
            args = state + (
                s.goal.reshape(-1), s.steps_off.reshape(-1), s.moves.reshape(-1), s.comm_bits,
                s.rounds, s.idle_rounds, s.active.view(np.int8), s.completed.view(np.int8),
                self.curve, _flat(target_cells, np.int64), none if rank is None else rank.reshape(-1),
                order, none if prank is None else _flat(prank, np.int32), st.moved, self.inr,
                self.dirty, ra.changed, ra.counts, ra.labels, self.ranks.tabs, st.dist, st.queue,
                st.unk, st.twos, st.cunk, g.taken, g.unex, g.ustamp, g.passno, g.memb, g.served,
                g.goal_known, g.tbits, seeds) + tail
        else:
            args = state + (
                s.steps_off.reshape(-1), s.moves.reshape(-1), s.comm_bits, s.rounds,
                s.idle_rounds, s.active.view(np.int8), s.completed.view(np.int8), self.curve,
                _flat(target_cells, np.int64), none if rank is None else rank.reshape(-1),
                st.moved, self.inr, self.dirty, ra.changed, ra.counts, ra.labels, self.ranks.tabs,
                st.dist, st.queue, st.unk, st.twos, st.cunk, seeds) + tail
        alive = self._alive()
        if alive is not None:  # who is alive: the engine's state, kept in the frame's scratch
            alive[:] = s.alive.reshape(-1)
        if self.exclusive:
            with _EXCLUSIVE_LOCK:
                _first_launch(self.kernels.run, args, "whole-run", self.forms)
        else:
            _first_launch(self.kernels.run, args, "whole-run", self.forms)
        if alive is not None:
            s.alive[...] = alive.reshape(b, a) != 0
        return self.curve.reshape(b, self.cap)

    def search_counts(self) -> dict[str, int]:
        """The agent steps' path searches over the batch since this launcher was made: ``guided``
        (by a goal field), ``plain``, the goal ``fields`` built, the steps ``kept`` on a path,
        the fields' ``repairs``, the cells they ``repaired`` and the cells the guided searches
        ``labelled`` (all 0 unless guided)."""
        counts = self.segment("frame.search_counts", "int64").sum(axis=0)
        return dict(zip(SEARCH_COUNTS, (int(v) for v in counts)))

    def segment(self, name: str, pool: str = "int32") -> np.ndarray:
        """Scratch segment ``name`` ("role.name", in pool ``pool``) as ``(B, length)``: each
        run's part (a view, for tests and diagnostics)."""
        at = self.kernels.layout.seg_at[name]
        start, length = int(self.scratch.layout[2 * at]), int(self.scratch.layout[2 * at + 1])
        return self.scratch.pools[pool][start:start + length * self.shape[0]].reshape(self.shape[0], -1)

    def _alive(self) -> np.ndarray | None:
        """The scratch segment ``faults.alive`` (``B * A`` int8), or ``None`` without a fault
        model's form."""
        at = self.kernels.layout.seg_at.get("faults.alive")
        if at is None:
            return None
        b, a = self.shape[:2]
        start = int(self.scratch.layout[2 * at])
        return self.scratch.pools["int8"][start:start + b * a]
