"""The batched exploration engine (SPEC sections 4-7).

Runs that share a configuration advance together: every array in :class:`State` has a leading run
axis ``B``, each agent step is a handful of numpy operations and kernel launches over the whole
batch, and a single run is a batch of one. No operation mixes runs, so a run's result does not
depend on the batch it ran in.
"""

from __future__ import annotations

import contextlib
import time
from collections import defaultdict
from dataclasses import dataclass, field, replace

import numpy as np

from mazex.core import checks
from mazex.core import regions as reg_mod
from mazex.core.api import (
    _shift,
    AGENT,
    FREE,
    UNKNOWN,
    WALL,
    CommModel,
    FaultContext,
    FaultModel,
    GoalContext,
    GoalSelector,
    Kernels,
    MoveContext,
    Partitioner,
    first_rowmajor,
)
from mazex.core.errors import ExploreError, PluginError
from mazex.core.maze import outer_ring_is_wall
from mazex.core.streams import World
from mazex.kernels import group_merge, plan, sense
from mazex.kernels.frame import AgentSteps, GoalUpdate, Reassign, SetRanks, WholeRun
from mazex.kernels.protocol import KernelFormError
from mazex.kernels.ops import _order

_BIG = np.iinfo(np.int32).max


@contextlib.contextmanager
def _kernel_errors():
    """A plugin's kernel form that fails to build or compile is that plugin's error."""
    try:
        yield
    except KernelFormError as exc:
        raise PluginError(str(exc)) from exc
_NEIGH = ((1, 0), (-1, 0), (0, 1), (0, -1))


@dataclass(frozen=True)
class ModelOptions:
    """Named quirks of the reference model; defaults are the SPEC's values.

    :param view_range: sensor range ``R`` (SPEC 3).
    :param revisit_limit: anti-revisit threshold (SPEC 4.1); ``None`` switches the rule off.
    :param round_cap: rounds before a run is stopped as incomplete; ``None`` is ``10*rows*cols``.
    :param stop_when_idle: end frontier runs after a round in which no agent moved (SPEC 4).
    :param stall_rounds: end a run, as incomplete, at the end of a round after which the central
        map has known no more of the target area than it did ``stall_rounds`` rounds before (so
        not before round ``stall_rounds + 1``); ``None``: never, the paper's rule (a run ends
        complete, idle, or at the round cap). Not in the paper: agents can stop finding anything
        for good and yet keep moving (a selector that sees nothing beyond a fixed reach), and
        such a run otherwise goes on to the round cap.
    :param start_reselect: in the first goal pick every group member not yet served re-selects,
        even if it already holds an unknown goal, and only served members' goals are withheld by the
        distinct-goals rule (the reference's behaviour; with distinct goals an agent thus ends its
        own pass on its second-best cell).
    :param fused: run the plugins' kernel forms inside Taichi (:mod:`mazex.kernels.frame`,
        :meth:`GoalSelector.kernel_form` and its twins): whole runs, start included, in one launch
        when the selector, the comm model and the partitioner all have one (a move-mode form
        within its grid limit); otherwise whatever has one, one launch a round (the goal update
        of a goal-mode selector's form, the agent steps of a comm model's form, region
        reassignment), and the rest calls the plugins. The results are those of the step-by-step
        path (``False``) exactly (tested for every built-in), so this only switches the
        implementation.
    """

    view_range: int = 2
    revisit_limit: int | None = 4
    round_cap: int | None = None
    stop_when_idle: bool = True
    stall_rounds: int | None = None
    start_reselect: bool = True
    fused: bool = True


@dataclass
class State:
    """The batch's changing state. ``B`` runs, ``A`` agents, ``H`` x ``W`` grid."""

    truth: np.ndarray        # (B, H, W) int8   0 free, 1 wall
    known: np.ndarray        # (B, A, H, W) int8 -1 unknown, 0 free, 1 wall, 2 agent
    central: np.ndarray      # (B, H, W) int8   union of everything pushed
    pos: np.ndarray          # (B, A, 2) int32
    goal: np.ndarray         # (B, A, 2) int32
    region: np.ndarray       # (B, A, H, W) bool
    owner: np.ndarray        # (B, H, W) int16 starting owner (-1 none)
    steps_off: np.ndarray    # (B, A, H, W) int32 times the agent stepped off each cell
    moves: np.ndarray        # (B, A) int64 moves per agent
    comm_bits: np.ndarray    # (B,) int64
    rounds: np.ndarray       # (B,) int32
    idle_rounds: np.ndarray  # (B,) int32 rounds in which no agent moved
    active: np.ndarray       # (B,) bool still running
    completed: np.ndarray    # (B,) bool central map fully known
    alive: np.ndarray | None = None  # (B, A) bool agents that have not failed (fault models)
    coverage: list = field(default_factory=list)  # per round: (B,) float (nan once finished)
    target: np.ndarray | None = None  # (B, H, W) bool interior cells that can ever be seen
    step_seconds: np.ndarray | None = None  # (B,) time attributed to agent steps
    total_seconds: np.ndarray | None = None  # (B,) time attributed to the run


class Engine:
    """One batch of runs with one configuration; call :meth:`run`."""

    def __init__(self, truth: np.ndarray, starts: np.ndarray, selector: GoalSelector,
                 partitioner: Partitioner, comm: CommModel, options: ModelOptions = ModelOptions(),
                 profile: bool = False, seeds=None, faults: FaultModel | None = None):
        truth = np.ascontiguousarray(truth, dtype=np.int8)
        starts = np.ascontiguousarray(starts, dtype=np.int32)
        self.B, self.H, self.W = truth.shape
        self.A = starts.shape[1]
        if not outer_ring_is_wall(truth):
            raise ExploreError("a maze's outer ring of cells must be all wall (1)")
        self.selector, self.partitioner, self.comm = selector, partitioner, comm
        self.faults = faults
        # a fault model that can fail agents: whole runs with its kernel form, else the
        # step-by-step path
        self._faulty = faults is not None and not faults.never_fails
        self.options = options
        self.R = options.view_range
        self.round_cap = options.round_cap or 10 * self.H * self.W
        self.profile = defaultdict(float) if profile else None
        self.kernels = Kernels(self.profile)
        self._inner_seen = 0.0
        self.interior = np.zeros((self.H, self.W), dtype=bool)
        self.interior[1:-1, 1:-1] = True
        B, A, H, W = self.B, self.A, self.H, self.W
        # per-run seeds: they key the per-run path priorities of selectors with path_order
        # "random" and the plugins' random streams (mazex.core.streams)
        self.seeds = np.arange(B) if seeds is None else np.asarray(seeds, dtype=np.int64)
        rounds = np.zeros(B, dtype=np.int32)
        # what comm models and partitioners may see of the world, before their first call
        self.world = World(truth=truth, seeds=self.seeds, rounds=rounds)
        self.comm.world = self.partitioner.world = self.world
        self.comm.setup(self.H, self.W)
        known = np.full((B, A, H, W), UNKNOWN, dtype=np.int8)
        known[:, :, ~self.interior] = WALL
        central = np.full((B, H, W), UNKNOWN, dtype=np.int8)
        central[:, ~self.interior] = WALL
        owner = self._call(self.partitioner.initial, self.interior, starts.copy())
        owner = checks.owners(self.partitioner, owner, B, (H, W), A)
        region = self._call(self.partitioner.initial_regions, owner, A)
        region = checks.regions(self.partitioner, region, B, A, (H, W))
        self.s = State(
            truth=truth, known=known, central=central, pos=starts.copy(), goal=starts.copy(),
            region=region, owner=owner,
            steps_off=np.zeros((B, A, H, W), dtype=np.int32),
            moves=np.zeros((B, A), dtype=np.int64), comm_bits=np.zeros(B, dtype=np.int64),
            rounds=rounds, idle_rounds=np.zeros(B, dtype=np.int32),
            active=np.ones(B, dtype=bool), completed=np.zeros(B, dtype=bool),
            alive=np.ones((B, A), dtype=bool),
            step_seconds=np.zeros(B), total_seconds=np.zeros(B),
        )
        if self._faulty:
            self.world.alive = self.s.alive  # comm models keep failed agents silent
        self._rows = np.arange(B)
        self._repartitions = type(partitioner).repartition is not Partitioner.repartition
        self._ranks = None
        self.target = self.s.target = self._target_area()
        self.target_cells = self.target.reshape(B, -1).sum(axis=1)
        with _kernel_errors():
            fform = faults.kernel_form() if self._faulty and options.fused else None
            if self._faulty and fform is None:
                options = replace(options, fused=False)
            self._set_up_kernels(selector, partitioner, comm, options, fform)
        if self._faulty:  # the per-round kernels know nothing of failures: numpy between launches
            self._fused = self._steps = self._reassign_k = None

    def _set_up_kernels(self, selector, partitioner, comm, options, fform=None) -> None:
        """The kernels the plugins' kernel forms allow (see :class:`ModelOptions`); ``fform``:
        the fault model's form, for the whole-run kernel."""
        B, A, H, W = self.B, self.A, self.H, self.W
        # the plugins' kernel forms (mazex.kernels.protocol) put their rules inside the kernels
        sform = selector.kernel_form() if options.fused else None
        if sform is not None and selector.mode == "move":
            sform = sform.for_grid(H, W)  # a form sized for this grid (its scratch)
        cform = comm.kernel_form() if options.fused else None
        pform = partitioner.kernel_form() if options.fused else None
        self._fused = None
        if sform is not None and selector.mode == "goal":
            self._fused = GoalUpdate(sform, B, A, (H, W), self.R)
            self._tie_ranks(sform.tie_order())
        # region reassignment and the central known count in one launch
        self._reassign_k = Reassign(B, A, (H, W)) if options.fused else None
        # the agent steps of a round in one launch: goal-mode selectors, a comm model's form
        self._steps = None
        if cform is not None:
            self._steps = AgentSteps(cform, B, A, (H, W), self.R)
        # whole runs in one launch: all three forms (goal mode: ended by the idle rule)
        self._loop = None
        whole = sform is not None and cform is not None and pform is not None
        if whole and selector.mode == "goal" and selector.idle_round_limit is None:
            self._loop = WholeRun(sform, cform, pform, self._steps, self._reassign_k,
                                  self._set_ranks_k, self.round_cap, goal=self._fused,
                                  faults=fform)
        elif whole and selector.mode == "move" and WholeRun.fits(sform, (H, W)):
            self._tie_ranks(sform.tie_order())
            self._loop = WholeRun(sform, cform, pform, self._steps, self._reassign_k,
                                  self._set_ranks_k, self.round_cap, faults=fform)
        if selector.mode != "goal":
            self._steps = None  # move-mode steps run only inside the whole-run kernel

    def _tie_ranks(self, tie_order: str) -> None:
        """Set up the fused kernels' tie ranks: CPython set order of the regions (``set``, kept
        by :class:`SetRanks`) or row-major."""
        B, A, H, W = self.B, self.A, self.H, self.W
        self._fused_set_order = tie_order == "set"
        self._rank = np.zeros((B, A, H, W), dtype=np.int32)
        self._rank_region = None
        self._set_ranks_k = SetRanks(B, A, (H, W))

    def _target_area(self) -> np.ndarray:
        """``(B, H, W)`` the interior cells a run must know to complete: the free cells reachable
        from some start and their 4-neighbours (cells an agent standing next to them always sees,
        and the only unknown cells a goal can lead to). On generated mazes, where every free cell
        is reachable and every cell has a free 4-neighbour, this is the whole interior; on real
        maps it leaves out sealed pockets and cells only ever visible diagonally, which would
        otherwise keep a run from completing."""
        s = self.s
        free = s.truth == FREE
        reach = np.zeros_like(free)
        runs = np.arange(self.B)
        for i in range(self.A):
            # a start already reached lies in a component already found, which its own search
            # would find again: searched only where some run's start i is not reached yet
            if i == 0 or not reach[runs, s.pos[:, i, 0], s.pos[:, i, 1]].all():
                reach |= self.kernels.bfs(free, s.pos[:, i]) >= 0
        target = reach.copy()
        for dr, dc in _NEIGH:
            target |= _shift(reach, dr, dc, False)
        return target & self.interior[None]

    # ------------------------------------------------------------------ helpers
    def _call(self, fn, *args):
        try:
            return fn(*args)
        except Exception as exc:
            owner = getattr(fn, "__self__", None)
            label = f"{owner.kind} '{owner.name}'" if owner is not None else fn.__name__
            raise PluginError(f"{label} raised {type(exc).__name__}: {exc}") from exc

    def _tick(self, phase: str, t0: float) -> float:
        """Add the time since ``t0`` to ``phase`` (less any heat-field kernel time spent inside,
        which the kernels record as their own phase) and return the new start."""
        t1 = time.perf_counter()
        if self.profile is not None:
            inner = self.profile.get("heat field", 0.0)
            self.profile[phase] += (t1 - t0) - (inner - self._inner_seen)
            self._inner_seen = inner
        return t1

    def _push(self, i: int, active: np.ndarray) -> None:
        s = self.s
        k = s.known[:, i]
        take = (s.central == UNKNOWN) & (k != UNKNOWN) & active[:, None, None]
        s.central[take] = np.where(k[take] == AGENT, FREE, k[take])

    def _exchange(self, active: np.ndarray) -> None:
        s = self.s
        failed = ~s.alive if self._faulty else None
        if failed is not None and failed.any():
            kept = s.known[failed]  # a failed agent's map changes no more (no marks either)
        bits = checks.bits(self.comm, self._call(self.comm.exchange, s.known, s.pos, active), self.B)
        if failed is not None and failed.any():
            s.known[failed] = kept
        s.comm_bits += np.where(active, bits, 0)

    def _in_range(self) -> np.ndarray:
        """``(B, A, A)`` the comm model's range matrix, checked; with failed agents, their rows
        and columns cleared but the diagonal (they join no group and merge no region)."""
        s = self.s
        inr = checks.in_range(self.comm, self._call(self.comm.in_range, s.pos), self.B, self.A)
        if self._faulty:
            inr = inr & s.alive[:, :, None] & s.alive[:, None, :]
            inr[:, np.arange(self.A), np.arange(self.A)] = True
        return inr

    def apply_faults(self) -> None:
        """The fault model's failures at the start of a round, before any agent steps. A failed
        agent is out for good: its goal is dropped, its region emptied (so its cells fall to
        their other holders or, by SPEC 6's reassignment, to an agent whose region runs dry) and
        its map lost, and with it, on the central map, every cell that no agent still alive
        knows (what it had not shared)."""
        s = self.s
        ctx = FaultContext(seeds=self.seeds, rounds=s.rounds + 1, alive=s.alive.copy(),
                           active=s.active.copy())
        fail = checks.failures(self.faults, self._call(self.faults.fail, ctx), self.B, self.A)
        fail &= s.alive & s.active[:, None]
        if not fail.any():
            return
        s.alive &= ~fail
        known_by = s.known != UNKNOWN  # (B, A, H, W)
        held = (known_by & s.alive[:, :, None, None]).any(axis=1)
        lost = (known_by & fail[:, :, None, None]).any(axis=1) & ~held & self.interior[None]
        s.central[lost] = UNKNOWN
        s.known[fail] = np.where(self.interior, UNKNOWN, WALL).astype(np.int8)
        s.region[fail] = False
        s.goal[fail] = s.pos[fail]

    def _dist_from(self, i: int, rows: np.ndarray) -> np.ndarray:
        """BFS from agent ``i`` on its known map for the runs in ``rows`` (others all -1)."""
        s = self.s
        passable = self.kernels.planning_passable(s.known[:, i])
        src = np.where(rows[:, None], s.pos[:, i], -1)
        return self.kernels.bfs(passable, src)

    def _coverage(self) -> np.ndarray:
        """``(B,)`` share of the target area known in the central map."""
        known = (self.s.central != UNKNOWN) & self.target
        return known.reshape(self.B, -1).sum(axis=1) / np.maximum(self.target_cells, 1)

    # ------------------------------------------------------------------ phases
    def start(self) -> None:
        """First sensing, region merging and communication, region reassignment, then every agent
        picks a goal once (SPEC 5; the reference's order)."""
        s = self.s
        t = time.perf_counter()
        for i in range(self.A):
            sense(s.known, s.truth, s.pos, i, self.R, s.active)
        t = self._tick("sensing", t)
        inr = self._in_range()
        checks.merged(self.partitioner, self._call(self.partitioner.merge, s.region, inr, s.active))
        t = self._tick("regions", t)
        self.world.step = -1
        self._exchange(s.active)
        for i in range(self.A):
            self._push(i, s.active)
        t = self._tick("communication", t)
        self._reassign(s.active)
        t = self._tick("regions", t)
        if self.selector.mode == "goal":
            self._goal_update(s.active, initial=True)  # times its own phases

    def agent_step(self, i: int) -> np.ndarray:
        """Agent ``i``'s step in every active run; returns ``(B,)`` bool moved."""
        s = self.s
        act = s.active & s.alive[:, i]  # a failed agent neither moves nor senses nor talks
        t = time.perf_counter()
        limit = self.options.revisit_limit if self.A > 1 else None
        here = s.pos[:, i].copy()
        if self.selector.mode == "goal":
            # BFS to the goal and trace-back in one kernel launch over the batch
            if self.selector.path_order == "random":
                nxt = plan(s.known, s.steps_off, s.pos, s.goal, i, limit, act, rank=self._path_ranks())
            else:
                nxt = plan(s.known, s.steps_off, s.pos, s.goal, i, limit, act, self.selector.path_order)
            t = self._tick("planning", t)
        else:
            if limit is not None:
                blocked = s.steps_off[:, i] > limit
            else:
                blocked = np.zeros((self.B, self.H, self.W), dtype=bool)
            ctx = MoveContext(agent=i, need=act.copy(), known=s.known[:, i], region=s.region[:, i],
                              pos=s.pos, blocked=blocked, view_range=self.R, kernels=self.kernels,
                              seeds=self.seeds, rounds=s.rounds.copy())
            nxt = checks.next_cells(self.selector, self._call(self.selector.next_cells, ctx), here, act,
                                    (self.H, self.W))
            nxt = np.where(act[:, None], nxt, here)
            t = self._tick("selection", t)
        wants_move = act & np.any(nxt != here, axis=1)
        same = (s.pos == nxt[:, None, :]).all(axis=2)  # (B, A): agent j stands on the next cell
        same[:, i] = False
        same &= s.alive  # a failed agent has left the maze
        occupied = same.any(axis=1)
        ok = wants_move & ~occupied & (s.truth[self._rows, nxt[:, 0], nxt[:, 1]] != WALL)
        rows = np.nonzero(ok)[0]
        s.steps_off[rows, i, here[rows, 0], here[rows, 1]] += 1
        s.pos[rows, i] = nxt[rows]
        s.moves[rows, i] += 1
        if self.options.revisit_limit is not None and self.A > 1:
            # "cannot move": the plan gives no step (no path, or the goal is the agent's own cell)
            stuck = act & ~np.any(nxt != here, axis=1)
            s.steps_off[stuck, i] = 0
        t = self._tick("moves", t)
        sense(s.known, s.truth, s.pos, i, self.R, act)
        t = self._tick("sensing", t)
        self.world.step = i
        self._exchange(act)
        self._push(i, act)
        self._tick("communication", t)
        return ok

    def _move_rules(self) -> dict:
        """The planning and anti-revisit settings of the fused agent steps: the revisit limit
        (``None`` with one agent), whether "cannot move" resets the counts, and the trace order
        (the flat order, or per-run ranks for ``path_order == "random"``)."""
        random = self.selector.path_order == "random"
        return dict(limit=self.options.revisit_limit if self.A > 1 else None,
                    reset_stuck=self.options.revisit_limit is not None and self.A > 1,
                    order=_order("durl" if random else self.selector.path_order),
                    rank=self._path_ranks() if random else None)

    def fused_steps(self) -> np.ndarray:
        """Agent steps ``0 .. A-1`` of every active run in one kernel launch (see
        :mod:`mazex.kernels.frame`); returns ``(B,)`` bool, whether any agent moved."""
        s = self.s
        t = time.perf_counter()
        with _kernel_errors():
            moved = self._steps(s.known, s.central, s.truth, s.pos, s.goal, s.steps_off, s.moves,
                                s.comm_bits, s.active, seeds=self.seeds, rounds=s.rounds,
                                **self._move_rules())
        self._tick("agent steps", t)
        return moved

    def run_fused(self, start: bool = False) -> None:
        """Every remaining round of every run in one kernel launch (:class:`WholeRun`), with
        ``start`` from the initial state (:meth:`start` inside the launch); the run's time is
        split over its rounds, all counted as agent-step time."""
        s = self.s
        t0 = time.perf_counter()
        act = s.active.copy()
        start_rounds = s.rounds.copy()  # 0: the loop starts right after start()
        rules = self._move_rules()
        if start:
            ranks = self._rank if self._fused_set_order else None  # the launch fills them
        else:
            ranks = self._set_ranks() if self._fused_set_order else None
        with _kernel_errors():
            curve = self._whole_run(s, ranks, rules, start)
        self._rank_region = None  # the kernel kept the ranks; recompute if asked again
        elapsed = time.perf_counter() - t0
        if self.profile is not None:
            self.profile["whole rounds (fused)"] += elapsed
        done = s.rounds - start_rounds
        share = np.where(act, done / max(int(done[act].sum()), 1), 0.0) * elapsed
        s.step_seconds += share
        s.total_seconds += share
        # the coverage curve: per round, every run's share of the target area known (nan once
        # it has ended), as the step-by-step loop appends it
        first, last = len(s.coverage), int(s.rounds.max()) if self.B else 0
        if last > first:
            cov = curve[:, first:last] / np.maximum(self.target_cells, 1)[:, None]
            ended = np.arange(first, last)[None, :] >= s.rounds[:, None]
            s.coverage.extend(np.ascontiguousarray(np.where(ended, np.nan, cov).T))

    def _whole_run(self, s, ranks, rules, start: bool) -> np.ndarray:
        """The whole-run launch (:class:`WholeRun`); returns its coverage curve."""
        return self._loop(s, self.target, self.target_cells, ranks, limit=rules["limit"],
                          reset_stuck=rules["reset_stuck"], order=rules["order"],
                          prank=rules["rank"], union=bool(self.selector.region_union),
                          stop_when_idle=self.options.stop_when_idle, round_cap=self.round_cap,
                          stall_rounds=self.options.stall_rounds,
                          seeds=self.seeds, idle_limit=self.selector.idle_round_limit,
                          distinct=bool(self.selector.distinct_goals),
                          always=bool(self.selector.reselect_every_round),
                          keep_central=self.selector.keep_goal_map == "central",
                          start=start, start_reselect=self.options.start_reselect)

    def _reassign(self, active: np.ndarray) -> np.ndarray | None:
        """Region reassignment (SPEC 6); with the fused kernel it also returns ``(B,)`` the
        central map's known cells of the target area (else ``None``)."""
        s = self.s
        if self._reassign_k is not None:
            return self._reassign_k(s.known, s.central, s.region, s.owner, self.target, s.pos,
                                    active, union=bool(self.selector.region_union))
        labels = None  # the label map of the regions as they were before any reassignment
        central_unknown = (s.central == UNKNOWN) & self.target
        for i in range(self.A):
            open_cells = (s.known[:, i] == UNKNOWN) & s.region[:, i] & self.target
            empty = active & s.alive[:, i] & ~open_cells.reshape(self.B, -1).any(axis=1)
            if not empty.any():
                continue
            if labels is None:
                labels = reg_mod.label_map(s.region, s.owner)
            dist = self._dist_from(i, empty)
            d = np.where(central_unknown & (dist >= 0), dist, _BIG)
            dmin = d.reshape(self.B, -1).min(axis=1)
            cell = first_rowmajor((d == dmin[:, None, None]) & (d < _BIG))
            found = empty & (cell[:, 0] >= 0)
            lost = empty & ~found
            if found.any():
                lab = labels[self._rows, np.maximum(cell[:, 0], 0), np.maximum(cell[:, 1], 0)]
                new = labels == lab[:, None, None]
                if self.selector.region_union:
                    new |= s.region[:, i]
                s.region[found, i] = new[found]
            if lost.any() and not self.selector.region_union:
                s.region[lost, i] = False

    def _set_ranks(self) -> np.ndarray:
        """``(B, A, H, W)`` every agent's set-order tie ranks of its region (recomputed only for
        the regions that changed since the last call)."""
        s = self.s
        if self._rank_region is None:
            changed = np.ones((self.B, self.A), dtype=bool)
        else:
            changed = (s.region != self._rank_region).reshape(self.B, self.A, -1).any(axis=2)
        if changed.any():
            self._set_ranks_k(s.region, self._rank, changed)
        self._rank_region = s.region.copy()
        return self._rank

    def _fused_goal_update(self, active: np.ndarray, initial: bool) -> None:
        """The goal update of a built-in selector in one kernel launch (see :class:`ModelOptions`)."""
        s = self.s
        t = time.perf_counter()
        inr = self._in_range()
        start_quirk = initial and self.options.start_reselect
        with _kernel_errors():
            self._fused(s.known, s.central, s.region, self.target, s.pos, s.goal, inr, active,
                        self._set_ranks() if self._fused_set_order else None,
                        distinct=bool(self.selector.distinct_goals),
                        always=bool(self.selector.reselect_every_round or start_quirk),
                        start_quirk=start_quirk,
                        keep_central=self.selector.keep_goal_map == "central",
                        seeds=self.seeds, rounds=s.rounds)
        self._tick("selection", t)

    def _goal_update(self, active: np.ndarray, initial: bool = False) -> None:
        if self._fused is not None:
            self._fused_goal_update(active, initial)
            return
        s = self.s
        B, A = self.B, self.A
        inr = self._in_range()
        served = np.zeros((B, A), dtype=bool)
        distinct = bool(self.selector.distinct_goals)
        start_quirk = initial and self.options.start_reselect
        for i in range(A):
            t = time.perf_counter()
            here = active & s.alive[:, i]  # a failed agent forms no group
            memb = inr[:, i, :] & here[:, None]
            memb[:, i] = here
            mult = memb.astype(np.int64)
            mult[:, i] += here
            # merge the group's maps into every member's (agent marks: members only), one launch
            group_merge(s.known, memb, s.pos, i)
            merged = s.known[:, i]
            self._tick("group maps", t)
            if distinct:
                # unknown cells of the target area (the whole interior on generated mazes)
                unknown_count = ((merged == UNKNOWN) & self.target).reshape(B, -1).sum(axis=1)
                use = active & (unknown_count >= mult.sum(axis=1))
                taken = np.zeros((B, self.H, self.W), dtype=bool)
                for k in range(A):
                    holds = use & memb[:, k]
                    if start_quirk:  # at the start only served members' goals are held
                        holds &= served[:, k]
                    rows = np.nonzero(holds)[0]
                    taken[rows, s.goal[rows, k, 0], s.goal[rows, k, 1]] = True
            always = self.selector.reselect_every_round or start_quirk
            eligible = memb & ~served  # served only changes after the pass
            if not always:
                goal_known = self._goals_known()
            for slot in [i] + list(range(A)):
                need = eligible[:, slot] if always else eligible[:, slot] & goal_known[:, slot]
                if not need.any():
                    continue
                self._select(slot, need, mult, taken if distinct else None,
                             use if distinct else None)
                if not always:  # the new goals: maps do not change within the pass
                    goal_known[:, slot] = self._goals_known(slot)
                if distinct:
                    rows = np.nonzero(need & use)[0]
                    taken[rows, s.goal[rows, slot, 0], s.goal[rows, slot, 1]] = True
            served[:, i] |= here

    def _path_ranks(self) -> np.ndarray:
        """``(B, H, W)`` a fixed pseudo-random priority of each cell per run, from the run's seed:
        with ``path_order == "random"`` the trace-back steps to the nearer neighbour of lowest
        priority. It stands in for an A* whose ties fall in a fixed but arbitrary per-process order
        (the reference's, whose order came from Python's string hashing)."""
        if self._ranks is None:
            self._ranks = np.stack([
                np.random.default_rng([int(seed), 0xA57A]).permutation(self.H * self.W)
                .reshape(self.H, self.W) for seed in self.seeds
            ]).astype(np.int32)
        return self._ranks

    def _goals_known(self, slot: int | None = None) -> np.ndarray:
        """Whether each agent's goal is no longer unknown: ``(B, A)``, or ``(B,)`` for one slot;
        in the agent's own map, or in the central map for selectors with
        ``keep_goal_map == "central"``."""
        s = self.s
        agents = np.arange(self.A) if slot is None else slot
        g = s.goal[:, agents]
        rows = self._rows[:, None] if slot is None else self._rows
        if self.selector.keep_goal_map == "central":
            return s.central[rows, g[..., 0], g[..., 1]] != UNKNOWN
        return s.known[rows, agents, g[..., 0], g[..., 1]] != UNKNOWN

    def _select(self, k: int, need: np.ndarray, mult: np.ndarray, taken, use) -> None:
        """Ask the selector for agent ``k``'s goals in the runs where ``need`` is set.

        The selector sees only those runs (the context's leading axis is theirs, ``ctx.runs``
        their indices in the batch), so its numpy work and kernels scale with the runs that
        actually choose, not with the batch."""
        s = self.s
        t = time.perf_counter()
        runs = np.nonzero(need)[0]
        n = len(runs)
        known = s.known[runs, k]
        region = s.region[runs, k]
        dist = self.kernels.bfs(self.kernels.planning_passable(known), s.pos[runs, k])
        t = self._tick("distance fields", t)
        # candidates stay inside the target area: on generated mazes that is the whole interior;
        # on real maps it keeps agents from holding goals that no one can ever see
        cand = (known == UNKNOWN) & region & self.target[runs] & (dist >= 0)
        if taken is not None:
            cand &= ~(taken[runs] & use[runs, None, None])
        ctx = GoalContext(agent=k, need=np.ones(n, dtype=bool), known=known, region=region,
                          pos=s.pos[runs], group=mult[runs], dist=dist, candidates=cand,
                          view_range=self.R, kernels=self.kernels, runs=runs,
                          seeds=self.seeds[runs], rounds=s.rounds[runs])
        goals = checks.goals(self.selector, self._call(self.selector.select, ctx), n, known)
        s.goal[runs, k] = goals
        self._tick("selection", t)

    def end_of_round(self, moved: np.ndarray) -> None:
        s = self.s
        act = s.active.copy()
        t = time.perf_counter()
        inr = self._in_range()
        checks.merged(self.partitioner, self._call(self.partitioner.merge, s.region, inr, act))
        if self._repartitions:
            checks.merged(self.partitioner,
                          self._call(self.partitioner.repartition, s.region, s.known, s.pos, act))
            if self._faulty:
                s.region[~s.alive] = False
        counts = self._reassign(act)
        t = self._tick("regions", t)
        if self.selector.mode == "goal":
            self._goal_update(act)  # times its own phases
        s.rounds[act] += 1
        s.idle_rounds[act & ~moved] += 1
        if counts is None:
            cov = self._coverage()
            full = act & ~((s.central == UNKNOWN) & self.target).reshape(self.B, -1).any(axis=1)
        else:  # the goal update does not touch the central map: the counts still hold
            cov = counts / np.maximum(self.target_cells, 1)
            full = act & (counts == self.target_cells)
        s.coverage.append(np.where(act, cov, np.nan))
        s.completed |= full
        stop = full.copy()
        stall = self.options.stall_rounds
        if stall is not None and len(s.coverage) > stall:
            # every active run has run len(s.coverage) rounds; equal shares, equal counts
            stop |= act & (s.coverage[-1] == s.coverage[-1 - stall])
        limit = self.selector.idle_round_limit
        if limit is None:
            if self.options.stop_when_idle:
                stop |= act & ~moved
        else:
            stop |= act & (s.idle_rounds >= limit)
        stop |= act & (s.rounds >= self.round_cap)
        stop |= act & ~s.alive.any(axis=1)  # every agent has failed: incomplete
        s.active &= ~stop

    def run(self, on_step=None, on_round=None) -> State:
        """Run every run of the batch to its end and return the final state.

        :param on_step: optional ``f(engine, agent_index, moved)`` called after every agent step.
        :param on_round: optional ``f(engine)`` called after the start and after every round.
        """
        s = self.s
        if self._loop is not None and on_step is None and on_round is None and s.active.any():
            self.run_fused(start=True)  # the start too, inside the launch
            return s
        t0 = time.perf_counter()
        self.start()
        s.total_seconds += (time.perf_counter() - t0) / self.B
        if on_round is not None:
            on_round(self)
        while s.active.any():
            act = s.active.copy()
            n_act = act.sum()
            t_round = time.perf_counter()
            if self._faulty:
                self.apply_faults()
            if self._steps is not None and on_step is None:
                moved = self.fused_steps()
            else:
                moved = np.zeros(self.B, dtype=bool)
                for i in range(self.A):
                    ok = self.agent_step(i)
                    moved |= ok
                    if on_step is not None:
                        on_step(self, i, ok)
            t_steps = time.perf_counter()
            self.end_of_round(moved)
            t_end = time.perf_counter()
            s.step_seconds[act] += (t_steps - t_round) / n_act
            s.total_seconds[act] += (t_end - t_round) / n_act
            if on_round is not None:
                on_round(self)
        return s
