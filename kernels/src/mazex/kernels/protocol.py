"""The kernel protocol: how a plugin gives the whole-run frame its rule as Taichi code.

A plugin's *kernel form* is a small object next to its numpy methods. The frame
(:mod:`mazex.kernels.frame`) composes one whole-run kernel from the forms of the chosen selector,
communication model and partitioner: agent steps, regions, reassignment, goal passes and the end
of every round run inside it, and it calls the forms' ``ti.func`` pieces where a rule is the
plugin's own. Built-in plugins and third-party plugins use exactly this protocol.

A form:

- is made by the plugin's ``kernel_form()`` (which returns ``None`` when the plugin has none, or
  when a subclass overrides the numpy method the form mirrors);
- declares, by name, the **scalars** it reads (:meth:`KernelForm.scalars`: a parameter's value,
  or a value derived from it) and the per-run **scratch** it needs (:meth:`KernelForm.scratch`);
- builds its ``ti.func`` pieces in :meth:`KernelForm.build`, which gets the shared primitives
  (:mod:`mazex.kernels.primitives`) and is only called once Taichi is running, so a plugin's module
  never imports Taichi at import time.

Inside a piece, ``c`` is the kernel context (see :class:`mazex.kernels.frame.Context`): the batch's
arrays by name (flat, C order), ``c.h``, ``c.w``, ``c.hw``, ``c.n_agents``, and
``k.scalar(c, "role.name")`` / ``k.seg(c, "role.name", n)`` for the declared scalars and the start
of run ``n``'s part of a scratch segment (in its dtype's pool: ``c.p8``, ``c.p32``, ``c.p64``,
``c.pu64``, ``c.pf64``). Run ``n``'s agent
``a`` has its grids (known map, region, tie ranks, anti-revisit counts) at
``(n * c.n_agents + a) * c.hw``, its cell at ``pos[(n * c.n_agents + a) * 2]`` and ``+ 1``; the run's
own grids (central map, truth, target area, BFS distances) start at ``n * c.hw`` and its BFS queue
at ``n * (c.hw + 1)``. ``k.uniform(c, n, agent, salt)`` draws from run ``n``'s random stream
(the twin of :func:`mazex.core.streams.uniform`: reproducible by seed, whatever the batch).

A form's compile-time identity is :meth:`KernelForm.cache_key` (its class and its
:meth:`KernelForm.static_options`): one compiled kernel per combination of keys, cached on disk by
Taichi, so a new scalar value never recompiles.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class KernelFormError(RuntimeError):
    """A plugin's kernel form failed to build or to compile (the engine reports it as the plugin's
    error, in one line)."""


class KernelForm:
    """What every kernel form shares. ``plugin`` is the plugin instance it belongs to; ``role``
    (``"selector"``, ``"comm"``, ``"partitioner"`` or ``"faults"``) is set by the frame."""

    role = ""

    def __init__(self, plugin: Any) -> None:
        self.plugin = plugin

    def scalars(self) -> dict[str, int | float | bool]:
        """The scalars the pieces read, by name (ints and bools as int32, floats as float64);
        the values come from the plugin instance at every launch. The names, not the values,
        are part of the compiled kernel."""
        return {}

    def scratch(self, agents: int, h: int, w: int) -> dict[str, tuple[Any, int, Any]]:
        """Per-run scratch: ``name -> (numpy dtype, entries per run, fill)``; ``fill`` is the
        value the segment starts with when allocated (``None``: left as it is). One of int8,
        int32, int64, uint64, float64."""
        return {}

    def static_options(self) -> tuple:
        """Compile-time choices of this form (hashable); part of :meth:`cache_key`."""
        return ()

    def cache_key(self) -> tuple:
        return (type(self).__module__, type(self).__qualname__, self.static_options())

    def build(self, k) -> None:
        """Define the form's ``ti.func`` pieces (as attributes of ``self``), with ``k`` the
        primitives namespace (:func:`mazex.kernels.primitives.get`)."""
        raise NotImplementedError


class _SelectorForm(KernelForm):
    def tie_order(self) -> str:
        """``"set"`` (CPython set order of the region, kept in ``c.rank``) or ``"row-major"``:
        the plugin's ``tie_order`` parameter, row-major without one."""
        return getattr(self.plugin, "params", {}).get("tie_order", "row-major")


class SelectorKernel(_SelectorForm):
    """The kernel form of a goal-mode selector (``mode = "goal"``).

    The frame runs the goal update of SPEC 5 (per agent ``i``: merge ``i``'s group's maps, then
    every member that needs a goal chooses one, the distinct-goals rule, goal keeping) and asks
    ``self.choose(c, n, slot, use, stamp, first)`` for member ``slot`` of run ``n``: the chosen
    cell as ``row * W + col``, or ``-1`` for none (the agent then waits on its cell). ``use`` is
    1 when the distinct-goals rule holds in this pass (cells with ``c.taken[n * c.hw + x] != 0``
    are then not candidates; :func:`primitives` ``is_cand`` applies it), ``stamp`` numbers the
    pass (for the ``Unex`` cache), and ``first`` is 1 for the pass's first choice (per-pass
    set-up, such as a rank ``P`` of every cell among the group's members). The slot's map is the group's merged map. Optional:
    ``self.begin_update(c, n)`` runs once at the start of each goal update of run ``n``
    (set ``has_begin_update = True``).

    The helpers a choice usually needs are primitives: ``k.slot_bfs`` (the BFS on the slot's
    planning map, noting its candidates), ``k.member_bfs`` (another member's BFS on that map, into
    the form's scratch: the pass's members share one merged map, so per-member path lengths can be
    computed once per pass, when ``first`` is 1), ``k.nearest_first`` (the nearest candidates: how many,
    and the first by tie order), ``k.slot_cand``, ``k.tie_rank``, ``k.unex_at``, ``k.trace_unex``
    and ``k.manhattan``.
    """

    mode = "goal"
    has_begin_update = False


class MoveKernel(_SelectorForm):
    """The kernel form of a move-mode selector (``mode = "move"``: it picks the next cell itself).

    The frame asks ``self.next_cell(c, n, i, thr)`` for agent ``i`` of run ``n``: the cell
    ``(row, col)`` it steps to (its own cell: stay). ``thr`` is the anti-revisit threshold
    (cells with ``c.steps_off[...] > thr`` are walls to the agent). ``self.begin_run(c, n)`` and
    ``self.end_run(c, n)``, when defined, run before the first and after the last round of run
    ``n``.
    ``exclusive``: launches must not overlap (shared scratch fields), so the frame serialises
    them. :meth:`fits` says whether a grid is within the form's limits; :meth:`for_grid` gives
    the form to use on a grid (one sized for it: its compile-time scratch, say), which the engine
    asks before :meth:`fits`.
    """

    mode = "move"
    exclusive = False

    def fits(self, h: int, w: int) -> bool:
        return True

    def for_grid(self, h: int, w: int) -> "MoveKernel":
        return self


class CommKernel(KernelForm):
    """The kernel form of a communication model.

    ``self.in_range(c, n, a, b)``: 1 when agents ``a`` and ``b`` of run ``n`` can talk (groups,
    merges, and the exchange unless there is a ``link``); the frame calls it for ordered pairs
    ``a != b`` and in the reference's loops, so it must be symmetric. It may read ``c.truth`` (the
    radio is part of the world).
    ``self.link(c, n, a, b, step)`` (optional; ``None``: ``in_range``): 1 when ordered pair
    ``(a, b)`` exchanges in this exchange. There is one exchange after every agent step (``step``
    is that agent's index) and one at the start (``step`` -1); the numpy path's ``exchange`` sees
    the same as ``self.world.step`` and ``self.world.rounds``, so a link that draws from
    ``k.uniform(c, n, a, salt)`` with a salt made of ``b`` and ``step`` draws exactly as the numpy
    form does. It need not be symmetric.
    ``self.pair_bits(c, n, a, b, cells)``: the bits the exchange of ordered pair ``(a, b)`` costs
    (int64), with ``cells`` the cells ``a`` copied from ``b`` (those ``a`` did not know).
    The exchange itself is the frame's: agent marks are forgotten, every agent marks its own
    cell, then each ordered pair that links copies ``b``'s values into ``a``'s unknown cells and
    marks both cells.
    ``positional`` (default True): ``in_range`` depends on the two agents' cells and on what
    stays fixed during a run (``c.truth``, the form's scalars) only. The frame then keeps its
    answers in a bitset per agent and asks again only for the pairs of an agent that moved, so
    an exchange costs the pairs that talk. A form whose range changes otherwise (with the round,
    say) sets it False.
    """

    link = None
    positional = True


class PartitionKernel(KernelForm):
    """The kernel form of a partitioner: ``self.merge(c, n)`` after each round's steps and at the
    start (with ``c.inr`` the in-range matrix of run ``n``; it marks the regions it changes in
    ``c.dirty``), or none (``merges = False``); with ``repartitions = True``,
    ``self.repartition(c, n)`` after each round's merge (the twin of the numpy
    ``Partitioner.repartition``: regions redrawn from the agents' known maps; mark changed
    regions in ``c.dirty``). The initial regions come from the plugin's numpy ``initial``;
    reassignment (SPEC 6) is the frame's."""

    merges = False
    repartitions = False


class FaultKernel(KernelForm):
    """The kernel form of a fault model: ``self.fails(c, n, a)`` is 1 when agent ``a`` of run
    ``n``, still alive, fails at the start of the round about to run (round ``c.rounds[n] + 1``,
    counted from 1 as the numpy ``FaultContext.rounds``). The frame calls it for every agent
    still alive before the round's first step and does the rest as the engine does (the agent
    stops, its map and its unshared cells of the central map are lost, its region is emptied).
    The frame keeps who is alive in the scratch segment ``alive`` (int8, one per agent; 1 alive)
    and who fails now in ``failing``, both declared by this base class: a subclass that adds
    scratch keeps them."""

    def scratch(self, agents: int, h: int, w: int) -> dict[str, tuple[Any, int, Any]]:
        return {"alive": (np.int8, agents, 1), "failing": (np.int8, agents, 0)}


def pack_scalars(forms: dict[str, KernelForm], frame: dict[str, int | float]) -> tuple[dict, dict]:
    """The scalar layout of a composition: ``(int offsets, float offsets)`` by qualified name
    (``"role.name"``, the frame's own as ``"frame.name"``), in a fixed order."""
    ints: dict[str, int] = {}
    floats: dict[str, int] = {}
    named = [("frame", frame)] + [(role, f.scalars()) for role, f in forms.items()]
    for role, values in named:
        for name, value in values.items():
            key = f"{role}.{name}"
            if isinstance(value, (bool, int, np.integer)):
                ints[key] = len(ints)
            else:
                floats[key] = len(floats)
    return ints, floats


def form_if_unchanged(plugin: Any, cls: type, methods: tuple[str, ...], form: type) -> KernelForm | None:
    """A built-in plugin's ``kernel_form()``: ``form(plugin)``, or ``None`` when the plugin's class
    overrides one of ``cls``'s ``methods`` (the numpy rule the form mirrors), so that a subclass
    with its own rule runs that rule."""
    if any(getattr(type(plugin), m) is not getattr(cls, m) for m in methods):
        return None
    return form(plugin)
