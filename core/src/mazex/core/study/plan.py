"""What a sweep runs: selector variants, cells, common-random-number seeds and chunks.

A *variant* is a selector with one fixed set of resolved parameters. A *cell* is one variant at one
(agents, size, obstacle_prob). Repetition ``r`` of a cell uses the seed :func:`rep_seed` derives
from the sweep seed, size, obstacle probability, agent count and ``r`` -- never from the selector --
so every method is run on the same mazes and starts (common random numbers).

The maze generators (``SweepSpec(maze=...)``, ``--maze``) are an axis like the partitioners and
comm models: each method runs on every listed generator, at the same seeds. A generator that does
not read the obstacle probability (all but ``paper``) runs at the first one only.

A sweep on a map (``SweepSpec(map=PATH)``) runs every cell on that map, with ``map_factory``'s
random starts per seed. Its cells have one size, the map's ``max(rows, cols)``, and one obstacle
probability (meaningless on a map; kept for the seed and the tables), so :func:`rep_seed` gets that
size and probability and rep ``r`` of a cell still has the same seed, hence the same starts, for
every selector.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from mazex.core.engine import ModelOptions
from mazex.core.errors import ExploreError
from mazex.core.experiment import ExperimentConfig, validate
from mazex.core.limits import REPS_MAX, check_range, check_seed
from mazex.core.params import route
from mazex.core.plugins import Registry, default_registry

#: The paper's methods in the order of its figures (SPEC section 8).
PAPER_SELECTORS = ("nf", "cu-mnm", "cu-jgr", "cu-bso", "hedac", "cu-lvp")
PAPER_AGENTS = (1, 2, 4, 6, 8, 10, 15, 20)
PAPER_OBSTACLE_PROBS = (0.85, 0.15)

#: The five metrics of the composite index and the Copeland comparison, and their direction.
METRICS = ("exploration_time", "rounds", "exploration_cost", "exploration_efficiency",
           "comm_cost_bits")
HIGHER_IS_BETTER = frozenset({"exploration_efficiency"})
#: The default metrics of the rankings (composite index, Copeland): the paper's five but the
#: wall-clock ``exploration_time``, whose differences between candidates are mostly timing noise
#: (runs take milliseconds; the machine's load decides them).
RANKING_METRICS = ("rounds", "exploration_cost", "exploration_efficiency", "comm_cost_bits")


def prob_key(obstacle_prob: float) -> int:
    """The obstacle probability as an integer for seeding: ``round(p * 1e6)``."""
    return int(round(float(obstacle_prob) * 1e6))


def rep_seed(seed: int, size: int, obstacle_prob: float, agents: int, rep: int) -> int:
    """The seed of repetition ``rep`` of every cell at (size, obstacle_prob, agents).

    A stable hash (``numpy.random.SeedSequence``) of the five integers, as a 32-bit number, so it can
    be passed to ``explore run --seed`` to replay one run.
    """
    words = [int(seed), int(size), prob_key(obstacle_prob), int(agents), int(rep)]
    if min(words) < 0:
        raise ExploreError(f"seed, size, obstacle probability, agents and rep must be >= 0, got {words}")
    return int(np.random.SeedSequence(words).generate_state(1, dtype=np.uint32)[0])


def params_json(params: dict) -> str:
    """Canonical JSON of resolved parameters (sorted keys): the ``params`` column."""
    return json.dumps(params, sort_keys=True)


def _nondefault(registry: Registry, kind: str, name: str, resolved: dict) -> dict:
    """The resolved parameters of a plugin that differ from its defaults."""
    defaults = {p.name: p.default for p in registry.get(kind, name).cls.params_spec}
    return {k: v for k, v in resolved.items() if k not in defaults or defaults[k] != v}


@dataclass(frozen=True)
class Variant:
    """A method: a selector (canonical name) with one set of resolved parameters, on one
    partitioner and one comm model with theirs.

    ``changed`` holds the partitioner's and the comm model's parameters that differ from their
    defaults, as ``(("comm_params", json), ...)``: they name the cell (:meth:`Cell.key`), so a
    sweep at the defaults keeps the keys of the datasets written before comm models and
    partitioners had parameters in sweeps."""

    selector: str
    params: tuple[tuple[str, Any], ...] = ()
    partitioner: str = "voronoi"
    partitioner_params: tuple[tuple[str, Any], ...] = ()
    comm: str = "broadcast"
    comm_params: tuple[tuple[str, Any], ...] = ()
    changed: tuple[tuple[str, str], ...] = ()
    #: the maze generator and its parameters (``None``: a map sweep's runs use the map)
    maze: str | None = "paper"
    maze_params: tuple[tuple[str, Any], ...] = ()
    faults: str = "none"
    faults_params: tuple[tuple[str, Any], ...] = ()

    @property
    def params_dict(self) -> dict:
        return dict(self.params)

    @property
    def params_json(self) -> str:
        return params_json(self.params_dict)

    @property
    def partitioner_params_json(self) -> str:
        return params_json(dict(self.partitioner_params))

    @property
    def comm_params_json(self) -> str:
        return params_json(dict(self.comm_params))

    @property
    def maze_params_json(self) -> str | None:
        return None if self.maze is None else params_json(dict(self.maze_params))

    @property
    def faults_params_json(self) -> str:
        return params_json(dict(self.faults_params))

    def ident(self) -> tuple:
        """What tells this method's runs apart in a dataset (the columns of :func:`run_key`)."""
        return (self.selector, self.params_json, self.partitioner, self.partitioner_params_json,
                self.comm, self.comm_params_json, self.maze, self.maze_params_json, self.faults,
                self.faults_params_json)


#: the dataset columns of :func:`run_key`, in order
RUN_KEY_COLUMNS = ("selector", "params", "partitioner", "partitioner_params", "comm", "comm_params",
                   "maze", "maze_params", "faults", "faults_params")


def run_key(row) -> tuple:
    """A dataset row's :meth:`Variant.ident` (rows written before the ``partitioner_params``,
    ``comm_params``, ``maze``, ``maze_params`` and ``faults`` columns read as their defaults:
    ``fill_plugin_params``)."""
    return tuple(row[c] for c in RUN_KEY_COLUMNS)


@dataclass(frozen=True)
class Cell:
    """One variant at one (agents, size, obstacle_prob); its repetitions are the runs."""

    variant: Variant
    agents: int
    size: int
    obstacle_prob: float

    def key(self, base: "Base") -> str:
        """16 hex digits naming the cell's files; a hash of everything that determines its runs."""
        ident = {"selector": self.variant.selector, "params": self.variant.params_dict,
                 "agents": self.agents, "size": self.size, "p": prob_key(self.obstacle_prob),
                 **base.as_dict(), "partitioner": self.variant.partitioner,
                 "comm": self.variant.comm, **dict(self.variant.changed)}
        if self.variant.faults != "none":  # absent without faults: older keys stay the same
            ident["faults"] = self.variant.faults
        return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:16]

    def config(self, base: "Base") -> ExperimentConfig:
        return ExperimentConfig(selector=self.variant.selector, partitioner=self.variant.partitioner,
                                comm=self.variant.comm, agents=self.agents, size=self.size,
                                obstacle_prob=self.obstacle_prob,
                                selector_params=self.variant.params_dict,
                                partitioner_params=dict(self.variant.partitioner_params),
                                comm_params=dict(self.variant.comm_params),
                                maze_generator=self.variant.maze or "paper",
                                maze_params=dict(self.variant.maze_params),
                                faults=self.variant.faults,
                                faults_params=dict(self.variant.faults_params),
                                options=base.options())


#: the model options a sweep may set besides its view range, each a field of :class:`Base` and
#: of :class:`SweepSpec` with the name of its :class:`mazex.core.ModelOptions` field
MODEL_QUIRKS = ("revisit_limit", "round_cap", "stall_rounds")


@dataclass(frozen=True)
class Base:
    """What every cell of one dataset directory shares (the partitioners and comm models are
    the variants': a directory may hold several).

    :param map: the map's file name (``None``: generated mazes); ``map_digest`` identifies its grid.
    """

    seed: int = 0
    view_range: int = 2
    map: str | None = None
    map_digest: str | None = None
    revisit_limit: int | None = 4
    round_cap: int | None = None
    stall_rounds: int | None = None

    def as_dict(self) -> dict:
        out = {"seed": self.seed, "view_range": self.view_range}
        if self.map is not None:  # absent for maze sweeps, so their cell keys are unchanged
            out.update(map=self.map, map_digest=self.map_digest)
        # the model quirks only when they differ from the defaults (older keys stay the same)
        if self.revisit_limit != 4:
            out["revisit_limit"] = self.revisit_limit
        if self.round_cap is not None:
            out["round_cap"] = self.round_cap
        if self.stall_rounds is not None:
            out["stall_rounds"] = self.stall_rounds
        return out

    def options(self) -> ModelOptions:
        """The runs' model options."""
        return ModelOptions(view_range=self.view_range,
                            **{name: getattr(self, name) for name in MODEL_QUIRKS})


def grid_digest(grid) -> str:
    """16 hex digits identifying a map's grid (shape and cells)."""
    g = np.ascontiguousarray(grid, dtype=np.int8)
    return hashlib.sha256(repr(g.shape).encode() + g.tobytes()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: every selector variant x agents x size x obstacle_prob, ``reps`` repetitions each.

    :param selectors: selector names (aliases allowed).
    :param partitioner: partitioner names, a tuple or a comma-separated string: an axis.
    :param comm: comm model names, likewise.
    :param maze: maze generator names, likewise (``paper`` by default; not with ``map``).
    :param faults: fault model names, likewise (``none``: no robot fails).
    :param params: ``(name, values)`` pairs; ``name`` is a parameter name (it applies to every listed
        selector that declares it), ``PLUGIN.name`` (only that plugin, of any kind:
        ``cu-lvp.lambda``, ``lossy.loss``) or ``KIND.name`` (every listed plugin of that kind that
        declares it: ``comm.range``); :func:`mazex.core.params.route`. Several values make
        several variants; several parameters make their product.
    :param label_params: name every variant by its parameters (``cu-lvp[lambda=0.3]``) even when a
        selector has only one variant (used by ``tune``).
    :param revisit_limit: the anti-revisit threshold (``None``: off); :param round_cap: the round
        cap (``None``: ``10 * rows * cols``); :param stall_rounds: end a run once its known area
        has not grown for that many rounds (``None``: never); all as in
        :class:`mazex.core.ModelOptions`.
    :param map: a map file (see :func:`mazex.core.maps.load_map`) that every run uses instead of a
        generated maze. ``sizes`` is then not used (the cells' size is the map's
        ``max(rows, cols)``) and ``obstacle_probs`` must be the default or one value (the default
        becomes its first value, 0.85): there is a single cell per variant x agents.
    """

    selectors: tuple[str, ...] = PAPER_SELECTORS
    agents: tuple[int, ...] = PAPER_AGENTS
    sizes: tuple[int, ...] = (30,)
    obstacle_probs: tuple[float, ...] = PAPER_OBSTACLE_PROBS
    reps: int = 500
    seed: int = 0
    partitioner: str | tuple[str, ...] = "voronoi"
    comm: str | tuple[str, ...] = "broadcast"
    maze: str | tuple[str, ...] = "paper"
    faults: str | tuple[str, ...] = "none"
    view_range: int = 2
    params: tuple[tuple[str, tuple[str, ...]], ...] = ()
    label_params: bool = False
    map: str | None = None
    revisit_limit: int | None = 4
    round_cap: int | None = None
    stall_rounds: int | None = None

    @property
    def base(self) -> Base:
        """The shared settings without the map's identity (see :attr:`Plan.base`)."""
        return Base(self.seed, self.view_range,
                    **{name: getattr(self, name) for name in MODEL_QUIRKS})


@dataclass
class Plan:
    """A resolved, validated sweep."""

    spec: SweepSpec
    base: Base
    variants: list[Variant]
    cells: list[Cell]
    param_types: dict[str, type] = field(default_factory=dict)
    map_spec: Any = None  # the loaded MapSpec of a map sweep, else None

    @property
    def map_path(self) -> str | None:
        """The map file as an absolute path (what workers load), or ``None``."""
        if self.map_spec is None:
            return None
        return str(Path(self.map_spec.path).resolve())

    @property
    def total_runs(self) -> int:
        return len(self.cells) * self.spec.reps


def _dedupe(values: Sequence) -> list:
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def _require(name: str, values: Sequence) -> None:
    if not values:
        raise ExploreError(f"{name} needs at least one value")


def resolve(spec: SweepSpec, registry: Registry | None = None) -> Plan:
    """Check a sweep and expand it into variants and cells.

    :raises ExploreError: one line naming the bad input (unknown selector, empty list, bad count,
        parameter no listed selector takes, a cell that :func:`mazex.core.validate` rejects).
    """
    registry = registry or default_registry()
    map_spec = None
    if spec.map is not None:
        from mazex.core.maps import load_map

        map_spec = load_map(spec.map)  # ExploreError "map FILE: problem"
    _require("--selector", spec.selectors)
    _require("--agents", spec.agents)
    if map_spec is None:
        _require("--size", spec.sizes)
    _require("--obstacle-prob", spec.obstacle_probs)
    check_range("reps", spec.reps, 1, REPS_MAX)
    check_seed(spec.seed)
    for p in spec.obstacle_probs:
        if not (0.0 <= p <= 1.0) or math.isnan(p):
            raise ExploreError(f"obstacle probability must be in [0, 1], got {p}")
    quirks = {name: getattr(spec, name) for name in MODEL_QUIRKS}
    if map_spec is None:
        base = Base(spec.seed, spec.view_range, **quirks)
    else:
        base = Base(spec.seed, spec.view_range, map_spec.name, grid_digest(map_spec.grid), **quirks)
    chosen = {"selector": _dedupe([registry.get("selector", s.strip()).name for s in spec.selectors]),
              "partitioner": _dedupe([registry.get("partitioner", s).name
                                      for s in names_of("--partitioner", spec.partitioner)]),
              "comm": _dedupe([registry.get("comm", s).name for s in names_of("--comm", spec.comm)]),
              "faults": _dedupe([registry.get("faults", s).name
                                 for s in names_of("--faults", spec.faults)])}
    mazes = _dedupe([registry.get("maze", s).name for s in names_of("--maze", spec.maze)])
    if map_spec is not None and mazes != ["paper"]:
        raise ExploreError("--maze and --map exclude each other (a map is every run's grid)")
    if map_spec is None:
        chosen["maze"] = mazes

    # which parameter values apply to which plugin
    per_plugin: dict[tuple[str, str], dict[str, tuple[str, ...]]] = {
        (k, n): {} for k, names in chosen.items() for n in names}
    for name, values in spec.params:
        if not values:
            raise ExploreError(f"--param {name} needs at least one value")
        for kind, plugin, pname in route(name, chosen, registry):
            per_plugin[(kind, plugin)][pname] = tuple(values)

    def versions(kind: str, plugin: str) -> list[dict]:
        """Every resolved parameter set of one plugin (the product of its values)."""
        given = per_plugin[(kind, plugin)]
        names = list(given)
        out: list[dict] = []
        for combo in itertools.product(*(given[n] for n in names)):
            resolved = registry.create(kind, plugin, dict(zip(names, combo))).params
            if resolved not in out:
                out.append(resolved)
        return out

    param_types: dict[str, type] = {}
    for kind, names in chosen.items():
        for plugin in names:
            for p in registry.get(kind, plugin).cls.params_spec:
                column = p.name if kind == "selector" else f"{kind}_{p.name}"
                old = param_types.get(column)
                if old is None or old is p.type:
                    param_types[column] = p.type
                elif {old, p.type} <= {int, float}:
                    param_types[column] = float
                else:
                    param_types[column] = str
    environments = []  # (partitioner, its params, comm, its params, changed, faults, its params)
    for part in chosen["partitioner"]:
        for pp in versions("partitioner", part):
            for comm in chosen["comm"]:
                for cp in versions("comm", comm):
                    for fault in chosen["faults"]:
                        for fp in versions("faults", fault):
                            changed = []
                            if _nondefault(registry, "partitioner", part, pp):
                                changed.append(("partitioner_params", params_json(pp)))
                            if _nondefault(registry, "comm", comm, cp):
                                changed.append(("comm_params", params_json(cp)))
                            if _nondefault(registry, "faults", fault, fp):
                                changed.append(("faults_params", params_json(fp)))
                            environments.append((part, tuple(sorted(pp.items())), comm,
                                                 tuple(sorted(cp.items())), tuple(changed), fault,
                                                 tuple(sorted(fp.items()))))
    grids = [(None, (), ())]  # (maze, its params, changed): a map sweep's runs use the map
    if map_spec is None:
        grids = [(maze, tuple(sorted(mp.items())), _maze_changed(registry, maze, mp))
                 for maze in chosen["maze"] for mp in versions("maze", maze)]
    variants: list[Variant] = []
    for sel in chosen["selector"]:
        for resolved in versions("selector", sel):
            for part, pp, comm, cp, changed, fault, fp in environments:
                for maze, mp, maze_changed in grids:
                    v = Variant(sel, tuple(sorted(resolved.items())), part, pp, comm, cp,
                                changed + maze_changed, maze, mp, fault, fp)
                    if v not in variants:
                        variants.append(v)

    agents = _dedupe([int(a) for a in spec.agents])
    sizes = _dedupe([int(s) for s in spec.sizes])
    probs = _dedupe([float(p) for p in spec.obstacle_probs])
    if map_spec is not None:
        from mazex.core.maps import map_factory

        if len(probs) > 1:
            if tuple(float(p) for p in spec.obstacle_probs) != PAPER_OBSTACLE_PROBS:
                raise ExploreError(f"--obstacle-prob is not used with --map; give at most one value, "
                                   f"got {len(probs)}")
            probs = probs[:1]
        sizes = [map_spec.size]
        for a in agents:
            if a < 1:
                raise ExploreError(f"agents must be at least 1, got {a}")
            map_factory(map_spec, a)  # too many agents for the map: an error now
    if map_spec is None and not any(_reads_obstacle_prob(registry, m) for m in chosen["maze"]):
        if len(probs) > 1 and tuple(float(p) for p in spec.obstacle_probs) != PAPER_OBSTACLE_PROBS:
            raise ExploreError(f"--obstacle-prob is not used by --maze {','.join(chosen['maze'])}; "
                               f"give at most one value, got {len(probs)}")
    cells = []
    for v in variants:
        for size in sizes:
            for p in (probs if v.maze is None or _reads_obstacle_prob(registry, v.maze) else probs[:1]):
                for a in agents:
                    cell = Cell(v, a, size, p)
                    validate(cell.config(base), registry)
                    cells.append(cell)
    return Plan(spec, base, variants, cells, param_types, map_spec)


def _maze_changed(registry: Registry, maze: str, resolved: dict) -> tuple[tuple[str, str], ...]:
    """What a maze generator adds to :meth:`Cell.key`: nothing for ``paper`` at its defaults
    (the keys of the datasets written before mazes were an axis), else its name and any
    parameters that differ from their defaults."""
    changed = [] if maze == "paper" else [("maze", maze)]
    if _nondefault(registry, "maze", maze, resolved):
        changed.append(("maze_params", params_json(resolved)))
    return tuple(changed)


def _reads_obstacle_prob(registry: Registry, maze: str) -> bool:
    return bool(registry.get("maze", maze).cls.uses_obstacle_prob)


def names_of(option: str, value) -> tuple[str, ...]:
    """Plugin names from a tuple or a comma-separated string; at least one."""
    items = value.split(",") if isinstance(value, str) else list(value)
    items = tuple(str(i).strip() for i in items if str(i).strip())
    if not items:
        raise ExploreError(f"{option} needs at least one value")
    return items


def chunk_ranges(missing: Sequence[int], chunk: int) -> list[tuple[int, int]]:
    """Split sorted missing reps into ``[start, stop)`` ranges of consecutive reps, at most ``chunk``
    long."""
    out: list[tuple[int, int]] = []
    start = prev = None
    for r in missing:
        if start is None:
            start = prev = r
        elif r == prev + 1 and r - start < chunk:
            prev = r
        else:
            out.append((start, prev + 1))
            start = prev = r
    if start is not None:
        out.append((start, prev + 1))
    return out


def auto_chunk(runs_to_do: int, slots: int, cap: int = 50) -> int:
    """Reps per chunk: about eight chunks per worker slot, at most ``cap`` (a batch is faster per run
    than single runs, smaller chunks balance the load and lose less on a kill)."""
    return max(1, min(cap, math.ceil(runs_to_do / max(1, slots * 8))))
