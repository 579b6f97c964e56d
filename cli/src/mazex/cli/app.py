"""``explore``: thin typer commands over the mazex library.

Every command validates its input, delegates to one library call and prints the result. Bad input
is one line on stderr and exit code 2; a plugin that raises is one line and exit code 1.
"""

from __future__ import annotations

import json
from dataclasses import replace
import math
import os
import sys
from pathlib import Path
import time
from typing import Annotated, Optional

import typer
from typer.core import TyperGroup

from mazex.core import ExperimentConfig, ExploreError, ModelOptions, PluginError
from mazex.core.experiment import (QUICK_RUN_CELLS, default_selector, load_kernels, run_batch,
                                   single_run_is_fused)
from mazex.core.maze import grid_shape
from mazex.core.maps import load_map, map_config, map_factory, parse_starts
from mazex.core.plugins import default_registry


def _fail(message: str, code: int) -> None:
    one_line = " ".join(str(message).split())
    typer.echo(f"error: {one_line}", err=True)
    sys.exit(code)


class OneLineErrors(TyperGroup):
    """Report usage errors as one line (``error: ...``) with exit code 2, never a traceback."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            rv = super().main(args=args, prog_name=prog_name, complete_var=complete_var,
                              standalone_mode=False, **extra)
        except typer.Exit as exc:
            sys.exit(exc.exit_code)
        except typer.Abort:
            _fail("aborted", 1)
        except typer.TyperException as exc:  # usage errors, bad option values
            message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
            _fail(message, getattr(exc, "exit_code", 2) or 2)
        except PluginError as exc:
            _fail(str(exc), 1)
        except ExploreError as exc:  # bad input: 2; an interrupted sweep: 128 + the signal
            _fail(str(exc), getattr(exc, "exit_code", 2))
        if rv == 130:  # typer turns Ctrl-C into exit code 130, returned (not raised) here
            _fail("interrupted", 130)
        if isinstance(rv, int) and rv:
            sys.exit(rv)
        return rv


app = typer.Typer(cls=OneLineErrors, add_completion=False,
                  pretty_exceptions_enable=False, rich_markup_mode=None,
                  context_settings={"help_option_names": ["-h", "--help"]},
                  help="Distributed multi-agent maze exploration: run one exploration (run), list the "
                       "plugins (plugins), kernel throughput (bench), and studies: many runs into a "
                       "dataset (sweep), its statistics, figures and index.html (report), and "
                       "parameter tuning (tune); a generated maze written as a MovingAI or ROS "
                       "map file (map). `explore COMMAND -h` describes each.")

#: how much goes to stderr: 0 ``--quiet`` (errors only), 1 normal, 2 ``--verbose``
OUTPUT = {"level": 1}


def set_output(quiet: bool = False, verbose: bool = False) -> None:
    """Apply ``--quiet``/``--verbose`` (of ``explore`` or of a command). ``--verbose`` also shows
    Taichi's banner, in worker processes too (``MAZEX_VERBOSE=1`` is inherited)."""
    if quiet and verbose:
        raise ExploreError("--quiet and --verbose exclude each other")
    # the kernels' compile note comes from below the CLI, in worker processes too
    os.environ.pop("MAZEX_QUIET", None)
    if quiet:
        OUTPUT["level"] = 0
        os.environ["MAZEX_QUIET"] = "1"
    elif verbose:
        OUTPUT["level"] = 2
        os.environ["MAZEX_VERBOSE"] = "1"


def quiet() -> bool:
    return OUTPUT["level"] == 0


def verbose() -> bool:
    return OUTPUT["level"] == 2


def note(text: str) -> None:
    """A note on stderr, unless ``--quiet``."""
    if not quiet():
        typer.echo(text, err=True)


#: ``--stall-rounds``, of run, sweep and tune
STALL_HELP = ("end a run, as incomplete, once its known area has not grown for this many rounds "
              "(not the paper's rule; 0: never, the default)")


def check_stall_rounds(stall_rounds: int) -> None:
    """``--stall-rounds`` is 0 (off) or a round count."""
    from mazex.core.limits import INT32_MAX

    if not 0 <= stall_rounds <= INT32_MAX:
        raise ExploreError(f"stall rounds must be in [0, {INT32_MAX}] (0: off), got {stall_rounds}")


QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="nothing on stderr but errors (no progress, no notes)")]
VerboseOpt = Annotated[bool, typer.Option("--verbose", "-v", help="more on stderr: Taichi's banner, kernel loading times")]


def _versions() -> str:
    from importlib import metadata

    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    return (f"explore (mazex-cli {version('mazex-cli')}; mazex-core {version('mazex-core')}, "
            f"mazex-kernels {version('mazex-kernels')})")


def _print_version(value: bool) -> None:
    if value:
        typer.echo(_versions())
        raise typer.Exit(0)


@app.callback()
def _options(
    version: Annotated[bool, typer.Option("--version", is_eager=True, callback=_print_version,
                                          help="print the versions and exit")] = False,
    quiet_: QuietOpt = False,
    verbose_: VerboseOpt = False,
) -> None:
    """Distributed multi-agent maze exploration."""
    set_output(quiet_, verbose_)


def _plugin_name(kind: str):
    def check(value: Optional[str]) -> Optional[str]:
        if value is None:
            return value
        registry = default_registry()
        try:
            registry.get(kind, value)
        except ExploreError as exc:
            raise typer.BadParameter(str(exc)) from None
        return value

    return check


def parse_params(items: list[str] | None) -> dict[str, str]:
    """``["lambda=0.3", ...]`` -> ``{"lambda": "0.3"}``; a malformed item is an error."""
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ExploreError(f"--param needs NAME=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def format_starts(starts) -> str:
    """Agent cells as ``--starts`` takes them: ``"r,c;r,c"``."""
    return ";".join(f"{int(r)},{int(c)}" for r, c in starts)


def profile_table(phases: dict, runs: int) -> dict:
    """Seconds per phase for the batch, and the batch size: what ``--profile`` reports."""
    return {"runs": runs, "seconds": {k: round(v, 6) for k, v in sorted(phases.items())}}


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


SUMMARY_KEYS = (
    "rounds", "exploration_cost", "exploration_efficiency", "map_quality", "comm_cost_bits",
    "compute_seconds", "exploration_time", "completed", "rounds_to_90", "rounds_to_99",
    "agent_distance", "overlap", "failed_agents",
)


def summary(row: dict) -> str:
    """The readable summary ``explore run`` prints."""
    params = ", ".join(f"{k}={_fmt(v)}" for k, v in row["params"].items())

    def with_params(kind: str) -> str:
        given = row.get(f"{kind}_params") or {}
        inner = ", ".join(f"{k}={_fmt(v)}" for k, v in given.items())
        return f"{row[kind]}{' (' + inner + ')' if inner else ''}"

    where = (f"map {row['map']} ({row['rows']}x{row['cols']})" if row.get("map") else
             f"{row['rows']}x{row['cols']} maze, obstacle_prob {row['obstacle_prob']}"
             if row.get("maze", "paper") == "paper" else
             f"{row['rows']}x{row['cols']} maze {with_params('maze')}")
    head = (f"{row['selector']}{' (' + params + ')' if params else ''} | partitioner {with_params('partitioner')}"
            f" | comm {with_params('comm')}"
            + (f" | faults {with_params('faults')}" if row.get("faults", "none") != "none" else "")
            + f" | {row['agents']} agents | {where} | seed {row['seed']}"
            + (f" | starts {row['starts']}" if row.get("starts") else ""))
    lines = [head]
    width = max(len(k) for k in SUMMARY_KEYS)
    for key in SUMMARY_KEYS:
        lines.append(f"  {key:<{width}}  {_fmt(row[key])}")
    return "\n".join(lines)


METRICS_HELP = """Metrics (README "Metrics"; lower is better unless marked):

\b
  rounds                  rounds until the run ended
  exploration_cost        moves of all agents together
  exploration_efficiency  known cells per move (higher is better)
  map_quality             correctly known share of the cells, 0-1 (higher is better)
  comm_cost_bits          bits exchanged: 2*rows*cols per ordered pair in range
  exploration_time        seconds: mean agent-step time x rounds (the paper's)
  compute_seconds         seconds: the run's whole computation
  coverage                known share at the end (higher is better)
  rounds_to_90/_99        first round at 90%/99% coverage
  distance_balance        fewest / most moves of an agent (higher is better)
  overlap                 sum of per-agent known cells / known cells - 1
  failed_agents           agents that failed during the run (0 without --faults)
"""


@app.command(epilog=METRICS_HELP)
def run(
    selector: Annotated[Optional[str], typer.Option(help="goal selector (default: cu-lvp, or nf without it)",
                                                    callback=_plugin_name("selector"))] = None,
    partitioner: Annotated[str, typer.Option(help="partitioner", callback=_plugin_name("partitioner"))] = "voronoi",
    comm: Annotated[str, typer.Option(help="communication model", callback=_plugin_name("comm"))] = "broadcast",
    faults: Annotated[str, typer.Option(help="fault model: robot failures (none, dropout)",
                                        callback=_plugin_name("faults"))] = "none",
    agents: Annotated[int, typer.Option(help="number of agents")] = 4,
    size: Annotated[int, typer.Option(help="maze size N: a square grid of 2*(N//2)+1 cells a side, "
                                           "outer wall ring included (30: 31x31)")] = 30,
    obstacle_prob: Annotated[float, typer.Option(help="obstacle probability in [0, 1]")] = 0.85,
    seed: Annotated[int, typer.Option(help="seed of the maze and starts")] = 0,
    view_range: Annotated[int, typer.Option(help="sensor range R")] = 2,
    param: Annotated[Optional[list[str]], typer.Option(
        help="plugin parameter: NAME=VALUE for the selector, PLUGIN.NAME=VALUE for any plugin "
             "(broadcast.range=3), KIND.NAME=VALUE for the run's plugin of that kind (repeatable)")] = None,
    revisit_limit: Annotated[int, typer.Option(help="anti-revisit threshold; -1 switches it off")] = 4,
    round_cap: Annotated[int, typer.Option(help="round cap; 0 means 10*rows*cols")] = 0,
    stall_rounds: Annotated[int, typer.Option(help=STALL_HELP)] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="print exactly one JSON object")] = False,
    map_path: Annotated[Optional[str], typer.Option(
        "--map", help="run on a map file (.map MovingAI, .yaml ROS, .txt, .png) instead of a generated maze")] = None,
    starts: Annotated[Optional[str], typer.Option(
        help="fixed starts 'r,c;r,c' on the --map grid as run (default: random per seed)")] = None,
    maze: Annotated[Optional[str], typer.Option(
        help="maze generator (default: paper): paper, corridors, rooms, random or a plugin's; "
             "its parameters as --param NAME.PARAM=VALUE (corridors.width=2)",
        callback=_plugin_name("maze"))] = None,
    animate: Annotated[Optional[str], typer.Option(help="also write an animated GIF of the run (a .gif file)")] = None,
    profile: Annotated[bool, typer.Option(help="also report the seconds spent in each phase")] = False,
    batch: Annotated[int, typer.Option(help="run seeds seed..seed+N-1 as one batch (with --profile)")] = 1,
    fused: Annotated[Optional[bool], typer.Option(
        help="run the plugins' kernel forms (whole runs in one kernel launch); --no-fused: the "
             "step-by-step numpy path, every plugin method called (the same results). Default: "
             "a single run on at most 32 x 32 cells takes the step path (its result comes sooner: "
             "no whole-run kernel to load), anything larger the fused path",
        show_default=False)] = None,
    run_timeout: Annotated[float, typer.Option(
        help="stop the run after this many seconds, one line and exit code 1 (0: no limit)")] = 0.0,
    quiet_: QuietOpt = False,
    verbose_: VerboseOpt = False,
) -> None:
    """Run one exploration and print its metrics."""
    set_output(quiet_, verbose_)
    from mazex.core.limits import SEED_MAX, check_seed

    if animate is not None:
        from mazex.core.animate import check_gif_path

        check_gif_path(animate)
    if batch < 1:
        raise ExploreError(f"batch must be at least 1, got {batch}")
    check_seed(seed)
    if seed + batch - 1 > SEED_MAX:
        raise ExploreError(f"--seed + --batch - 1 must be at most {SEED_MAX}, got {seed + batch - 1}")
    if batch > 1 and not profile:
        raise ExploreError("--batch is for --profile (use `explore sweep` for many runs)")
    if batch > 1 and animate is not None:
        raise ExploreError("--animate shows one run; drop --batch")
    if agents < 1:
        raise ExploreError(f"agents must be at least 1, got {agents}")
    if size < 5 and map_path is None:
        raise ExploreError(f"size must be at least 5, got {size}")
    if not (0.0 <= obstacle_prob <= 1.0) or math.isnan(obstacle_prob):
        raise ExploreError(f"obstacle probability must be in [0, 1], got {obstacle_prob}")
    if view_range < 1:
        raise ExploreError(f"view range must be at least 1, got {view_range}")
    if round_cap < 0:
        raise ExploreError(f"round cap must be at least 0, got {round_cap}")
    check_stall_rounds(stall_rounds)
    from mazex.core.params import split_run_params

    registry = default_registry()
    selector = selector or default_selector()
    chosen = {"selector": registry.get("selector", selector).name,
              "partitioner": registry.get("partitioner", partitioner).name,
              "comm": registry.get("comm", comm).name,
              "faults": registry.get("faults", faults).name,
              "maze": registry.get("maze", maze or "paper").name}
    if map_path is not None and maze is not None:
        raise ExploreError("--maze and --map exclude each other (a map is the run's grid)")
    given = split_run_params(parse_params(param), chosen, registry)
    config = ExperimentConfig(
        selector=selector, partitioner=partitioner, comm=comm, agents=agents,
        size=size, obstacle_prob=obstacle_prob, selector_params=given["selector"],
        partitioner_params=given["partitioner"], comm_params=given["comm"],
        maze_generator=chosen["maze"], maze_params=given["maze"],
        faults=faults, faults_params=given["faults"],
        options=ModelOptions(view_range=view_range,
                             revisit_limit=None if revisit_limit < 0 else revisit_limit,
                             round_cap=round_cap or None, stall_rounds=stall_rounds or None,
                             fused=fused is not False),
    )
    factory, spec = None, None
    if map_path is not None:
        spec = load_map(map_path)
        fixed = parse_starts(starts) if starts is not None else None
        factory = map_factory(spec, agents, fixed)
        config = map_config(config, spec)
        for text in spec.notes:
            note(f"note: map {spec.name}: {text}")
    elif starts is not None:
        raise ExploreError("--starts needs --map (generated mazes draw their starts from the seed)")
    if fused is None and batch == 1:
        rows, cols = spec.grid.shape if spec is not None else grid_shape(config.size)
        if not single_run_is_fused(rows, cols):
            config = replace(config, options=replace(config.options, fused=False))
            if verbose():
                typer.echo(f"step-by-step path: one run on {rows} x {cols} cells (at most "
                           f"{QUICK_RUN_CELLS}; --fused for the whole-run kernel)", err=True)
    if not 0 <= run_timeout < math.inf:
        raise ExploreError(f"run timeout must be 0 (none) or a positive number of seconds, got {run_timeout}")
    from mazex.core.study.timeouts import RunTimeout, load_limit, time_limit, timeout_text

    limit = run_timeout or None
    frames = None
    phases: dict | None = {} if profile else None
    if batch == 1:
        # one run gains nothing from threads, and Taichi keys its cache by the thread count:
        # one thread finds the kernels `make` compiled (else each would compile again, 15-40 s)
        os.environ.setdefault("MAZEX_THREADS", "1")
    try:
        # kernels compiled or loaded first (run_batch would too), to report the seconds it took
        with time_limit(load_limit(limit)):
            warm_seconds = load_kernels(config, seed, maze_factory=factory, on_round=animate is not None)
        if verbose():
            typer.echo(f"kernels compiled or loaded in {warm_seconds:.2f} s", err=True)
        with time_limit(limit):
            if animate is not None:
                from mazex.core.animate import run_animated

                row, frames = run_animated(config, seed, animate, maze_factory=factory)
                rows = [row]
            else:
                rows = run_batch(config, list(range(seed, seed + batch)), maze_factory=factory,
                                 profile=phases)
                row = rows[0]
    except RunTimeout:
        raise PluginError(f"the run {timeout_text(limit)} (--run-timeout)") from None
    if spec is not None:
        for r in rows:
            r["map"] = spec.name
            r["starts"] = format_starts(factory(r["seed"])[1])  # replay: --starts "r,c;r,c"
    if profile and phases is not None:
        row["profile"] = profile_table(phases, len(rows))
    if as_json:
        typer.echo(json.dumps(row))
    else:
        typer.echo(summary(row))
        if frames is not None:
            typer.echo(f"  animation {animate} ({frames} frames)")
        if profile and phases is not None:
            total = sum(phases.values())
            typer.echo(f"profile ({len(rows)} run{'s' if len(rows) > 1 else ''} in one batch, "
                       f"{total:.3f} s in phases; kernels compiled or loaded beforehand in "
                       f"{warm_seconds:.1f} s):")
            if "whole rounds (fused)" in phases:
                typer.echo("  (fused: every round of the batch ran in one kernel launch, so its "
                           "phases are not timed apart; --no-fused times each phase)")
            elif fused and "group maps" not in phases and "selection" in phases:
                typer.echo("  (fused goal update: selection includes the group maps and distance "
                           "fields; --no-fused times them apart)")
            for name, sec in sorted(phases.items(), key=lambda kv: -kv[1]):
                typer.echo(f"  {name:<16} {sec:9.4f} s  {100 * sec / max(total, 1e-12):5.1f}%")


@app.command()
def plugins(as_json: Annotated[bool, typer.Option("--json", help="print JSON")] = False) -> None:
    """List every discovered plugin with its kind, name, distribution, version and parameters."""
    registry = default_registry()
    rows = []
    for kind in ("partitioner", "selector", "comm", "maze", "faults"):
        for name in registry.names(kind):
            entry = registry.get(kind, name)
            rows.append({
                "kind": kind, "name": name, "aliases": list(entry.cls.aliases),
                "distribution": entry.distribution, "version": entry.version,
                "params": {p.name: p.default for p in entry.cls.params_spec},
                "summary": entry.cls.summary,
            })
    if as_json:
        typer.echo(json.dumps(rows))
        return
    for r in rows:
        alias = f" (alias {', '.join(r['aliases'])})" if r["aliases"] else ""
        params = " ".join(f"{k}={_fmt(v)}" for k, v in r["params"].items())
        typer.echo(f"{r['kind']:<12} {r['name']}{alias}  [{r['distribution']} {r['version']}]"
                   f"{'  params: ' + params if params else ''}")
        if r["summary"]:
            typer.echo(f"{'':<12} {r['summary']}")


from mazex.cli import study as _study  # noqa: E402,F401  (registers sweep, report, tune)
from mazex.cli import mapcmd as _mapcmd  # noqa: E402,F401  (registers map export)


@app.command()
def bench(
    batches: Annotated[str, typer.Option(help="comma-separated batch sizes")] = "1,16,256,4096",
    size: Annotated[int, typer.Option(help="grid side")] = 31,
    repeats: Annotated[int, typer.Option(help="timed repeats per point (median reported)")] = 5,
) -> None:
    """Kernel throughput (grids/s): the batched wavefront and the 100-sweep heat field against
    their numpy references; compilation timed apart."""
    try:
        sizes = tuple(int(b) for b in batches.split(","))
    except ValueError:
        raise ExploreError(f"--batches needs comma-separated integers, got {batches!r}") from None
    if not sizes or min(sizes) < 1 or size < 3 or repeats < 1:
        raise ExploreError("batch sizes and repeats must be at least 1 and the grid side at least 3")
    from mazex.core.limits import check_range, memory_limit

    check_range("--size", size, 3, 2001)
    check_range("--repeats", repeats, 1, 1000)
    need = max(sizes) * size * size * 64  # the distance and heat grids of the largest batch
    if need > memory_limit():
        raise ExploreError(f"a batch of {max(sizes)} grids of {size}x{size} needs about "
                           f"{need / 2**30:.3g} GiB, more than the limit of {memory_limit() / 2**30:.3g} GiB")
    from mazex.kernels.bench import format_table, kernel_throughput

    typer.echo(format_table(kernel_throughput(sizes, size, repeats=repeats)))


def main() -> None:
    """Console-script entry point."""
    from mazex.kernels.runtime import quick_exit

    try:
        app()
    finally:
        quick_exit()


if __name__ == "__main__":
    main()
