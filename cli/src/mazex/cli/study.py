"""``explore sweep``, ``explore report``, ``explore tune``: thin commands over :mod:`mazex.core.study`.

List options take comma-separated values. The library is imported inside the commands so that
``explore run`` does not pay for pandas, pyarrow and matplotlib.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from mazex.cli.app import (STALL_HELP, QuietOpt, VerboseOpt, app, check_stall_rounds, quiet,
                           set_output)
from mazex.core import ExploreError, PluginError

PAPER_SELECTORS = "nf,cu-mnm,cu-jgr,cu-bso,hedac,cu-lvp"
PAPER_AGENTS = "1,2,4,6,8,10,15,20"


def split_list(option: str, text: str, kind=str) -> tuple:
    """``"1,2,4"`` -> ``(1, 2, 4)``; an empty list or a value of the wrong type is an error."""
    items = [t.strip() for t in str(text).split(",")]
    items = [t for t in items if t]
    if not items:
        raise ExploreError(f"{option} needs at least one value")
    try:
        return tuple(kind(t) for t in items)
    except ValueError:
        what = "integers" if kind is int else "numbers"
        raise ExploreError(f"{option} needs comma-separated {what}, got {text!r}") from None


def split_params(items: list[str] | None) -> tuple:
    """``["lambda=0,0.2", "cu-lvp.x=1"]`` -> ``(("lambda", ("0", "0.2")), ("cu-lvp.x", ("1",)))``."""
    out = []
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ExploreError(f"--param needs NAME=VALUE[,VALUE...], got {item!r}")
        out.append((key.strip(), split_list(f"--param {key.strip()}", value)))
    return tuple(out)


def _installed_paper_selectors() -> str:
    from mazex.core import default_registry

    selectors = default_registry().entries["selector"]
    return ",".join(s for s in PAPER_SELECTORS.split(",") if s in selectors) or "nf"


def _spec(selector, partitioner, comm, agents, size, obstacle_prob, reps, seed, view_range, param,
          map_path=None, revisit_limit=4, round_cap=0, maze="paper", faults="none", stall_rounds=0):
    """The :class:`SweepSpec`; with ``map_path`` the map is loaded (and checked) now, before any
    work, and ``--size`` is not used."""
    from mazex.core.study.plan import SweepSpec

    from mazex.core.limits import REPS_MAX, check_range

    check_range("reps", reps, 1, REPS_MAX)
    check_stall_rounds(stall_rounds)
    if map_path is not None:
        from mazex.core.maps import load_map

        load_map(map_path)  # "map FILE: problem" before anything else
        sizes = (30,)  # not used on a map
    else:
        sizes = split_list("--size", size, int)
    return SweepSpec(
        selectors=split_list("--selector", selector if selector is not None else _installed_paper_selectors()),
        agents=split_list("--agents", agents, int), sizes=sizes,
        obstacle_probs=split_list("--obstacle-prob", obstacle_prob, float), reps=reps, seed=seed,
        partitioner=partitioner, comm=comm, faults=faults, view_range=view_range,
        params=split_params(param),
        map=map_path, revisit_limit=None if revisit_limit < 0 else revisit_limit,
        round_cap=round_cap or None, stall_rounds=stall_rounds or None, maze=maze)


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ExploreError(f"--out {out} is a file, not a directory")


SelectorOpt = Annotated[Optional[str], typer.Option(
    help="selectors, comma-separated (default: the paper's six that are installed)")]
PartitionerOpt = Annotated[str, typer.Option(help="partitioners, comma-separated (an axis of the sweep)")]
CommOpt = Annotated[str, typer.Option(help="communication models, comma-separated (an axis of the sweep)")]
MazeOpt = Annotated[str, typer.Option(
    help="maze generators, comma-separated (an axis of the sweep): paper, corridors, rooms, random; "
         "parameters as --param corridors.width=2")]
FaultsOpt = Annotated[str, typer.Option(help="fault models (robot failures), comma-separated (an axis of the sweep)")]
SeedOpt = Annotated[int, typer.Option(help="sweep seed; rep r of every cell gets a seed derived from it")]
ViewOpt = Annotated[int, typer.Option(help="sensor range R")]
ParamOpt = Annotated[Optional[list[str]], typer.Option(
    help="plugin parameter: NAME=V1[,V2...] for the selectors that take it, PLUGIN.NAME=... for one "
         "plugin of any kind (cu-lvp.lambda, lossy.loss), KIND.NAME=... for every listed plugin of "
         "that kind (comm.range); several values make variants (repeatable)")]
OutOpt = Annotated[Path, typer.Option(help="dataset directory (created; an existing sweep resumes)")]
ExecutorOpt = Annotated[str, typer.Option(help="local (worker processes) or dask")]
SchedulerOpt = Annotated[Optional[str], typer.Option(help="Dask scheduler address, e.g. tcp://host:8786")]
WorkersOpt = Annotated[int, typer.Option(help="local worker processes (0: one per core; 1: in this process)")]
ChunkOpt = Annotated[int, typer.Option(help="reps per chunk (0: automatic); results do not depend on it")]
RevisitOpt = Annotated[int, typer.Option(help="anti-revisit threshold; -1 switches it off")]
RoundCapOpt = Annotated[int, typer.Option(help="round cap; 0 means 10*rows*cols")]
StallOpt = Annotated[int, typer.Option(help=STALL_HELP)]
SizesOpt = Annotated[str, typer.Option(
    help="maze sizes N, comma-separated; N gives a 2*(N//2)+1 square grid (30: 31x31)")]
MetricsOpt = Annotated[str, typer.Option(
    help="metrics of the rankings, comma-separated, of exploration_time, rounds, exploration_cost, "
         "exploration_efficiency, comm_cost_bits (default: all but exploration_time)")]
TimeoutOpt = Annotated[Optional[float], typer.Option(
    help="seconds a run may take before it is stopped and recorded as failed (default: 60 + "
         "0.002 x agents x round cap; 0: no limit)")]
MapOpt = Annotated[Optional[str], typer.Option(
    "--map", help="run every cell on this map file (.map, .yaml, .txt, .png) with random starts "
                  "per seed; --size is not used, --obstacle-prob takes at most one value")]


def _progress() -> dict:
    """``run_sweep``'s output arguments under ``--quiet``."""
    return {"progress": False, "quiet": True} if quiet() else {}


def _report_failures(result) -> None:
    typer.echo(result.summary())
    if result.failed:
        raise PluginError(f"{result.failed} of {result.total} runs failed (recorded with "
                          f"completed=false and their error in {result.out})")


@app.command()
def sweep(
    out: OutOpt,
    selector: SelectorOpt = None,
    partitioner: PartitionerOpt = "voronoi",
    comm: CommOpt = "broadcast",
    maze: MazeOpt = "paper",
    faults: FaultsOpt = "none",
    agents: Annotated[str, typer.Option(help="agent counts, comma-separated")] = PAPER_AGENTS,
    size: SizesOpt = "30",
    obstacle_prob: Annotated[str, typer.Option(help="obstacle probabilities, comma-separated")] = "0.85,0.15",
    reps: Annotated[int, typer.Option(help="repetitions per cell")] = 500,
    seed: SeedOpt = 0,
    view_range: ViewOpt = 2,
    param: ParamOpt = None,
    revisit_limit: RevisitOpt = 4,
    round_cap: RoundCapOpt = 0,
    stall_rounds: StallOpt = 0,
    executor: ExecutorOpt = "local",
    scheduler: SchedulerOpt = None,
    workers: WorkersOpt = 0,
    chunk: ChunkOpt = 0,
    map_path: MapOpt = None,
    run_timeout: TimeoutOpt = None,
    quiet_: QuietOpt = False,
    verbose_: VerboseOpt = False,
) -> None:
    """Run every selector x agents x size x obstacle_prob x rep into a Parquet dataset (resumable).

    Ctrl-C or SIGTERM stops it (exit 130 or 143); the same command resumes."""
    set_output(quiet_, verbose_)
    from mazex.core.study.sweep import run_sweep

    _check_out(out)
    spec = _spec(selector, partitioner, comm, agents, size, obstacle_prob, reps, seed, view_range, param,
                 map_path, revisit_limit, round_cap, maze, faults, stall_rounds)
    _report_failures(run_sweep(spec, out, executor=executor, workers=workers, scheduler=scheduler,
                               chunk=chunk, run_timeout=run_timeout, **_progress()))


@app.command()
def report(
    dataset: Annotated[Path, typer.Argument(help="a sweep's dataset directory")],
    out: Annotated[Path, typer.Option(help="report directory (created)")],
    baseline: Annotated[Optional[str], typer.Option(
        help="method of the paired comparisons (default: nf when present)")] = None,
    animate: Annotated[bool, typer.Option(help="animate every method on one maze (needs mazex.core.animate)")] = True,
    formats: Annotated[str, typer.Option(
        "--format", help="figure formats, comma-separated: png, pdf, svg (index.html shows png or svg)")] = "png",
    metrics: MetricsOpt = "rounds,exploration_cost,exploration_efficiency,comm_cost_bits",
    quiet_: QuietOpt = False,
    verbose_: VerboseOpt = False,
) -> None:
    """Statistics, the paper's figure, the composite index, paired comparisons and index.html.

    Metrics: exploration_time (s, the paper's mean agent-step time x rounds), rounds, exploration
    cost (moves), efficiency (known cells per move; higher is better) and communication (bits);
    lower is better for all but efficiency. README "Metrics" defines each."""
    set_output(quiet_, verbose_)
    from mazex.core.study.report import make_report

    _check_out(out)
    result = make_report(dataset, out, baseline=baseline, animate=animate,
                         formats=split_list("--format", formats), metrics=metrics)
    typer.echo(f"report: {result.runs} runs ({result.failed} failed) -> {out / 'index.html'}")


@app.command()
def tune(
    out: OutOpt,
    param: ParamOpt = None,
    selector: Annotated[str, typer.Option(help="selector(s) to tune, comma-separated")] = "cu-lvp",
    partitioner: PartitionerOpt = "voronoi",
    comm: CommOpt = "broadcast",
    maze: MazeOpt = "paper",
    faults: FaultsOpt = "none",
    agents: Annotated[str, typer.Option(help="agent counts, comma-separated")] = PAPER_AGENTS,
    size: SizesOpt = "15,30,50",
    obstacle_prob: Annotated[str, typer.Option(help="obstacle probabilities, comma-separated")] = "0.85,0.15",
    reps: Annotated[int, typer.Option(help="repetitions per cell")] = 100,
    seed: SeedOpt = 0,
    view_range: ViewOpt = 2,
    revisit_limit: RevisitOpt = 4,
    round_cap: RoundCapOpt = 0,
    stall_rounds: StallOpt = 0,
    executor: ExecutorOpt = "local",
    scheduler: SchedulerOpt = None,
    workers: WorkersOpt = 0,
    chunk: ChunkOpt = 0,
    map_path: MapOpt = None,
    run_timeout: TimeoutOpt = None,
    metrics: MetricsOpt = "rounds,exploration_cost,exploration_efficiency,comm_cost_bits",
    alpha: Annotated[float, typer.Option(
        help="also require a significant difference for a win: two-sided Mann-Whitney U at this "
             "level, e.g. 0.05 (0: means decide, the default)")] = 0.0,
    quiet_: QuietOpt = False,
    verbose_: VerboseOpt = False,
) -> None:
    """Sweep a selector's parameter values and rank them by the Copeland method (in DIR/_tune/).

    Every (size, agents, obstacle_prob) cell and metric (exploration_time, rounds, cost,
    efficiency, communication) is one vote per pair of candidates."""
    set_output(quiet_, verbose_)
    from mazex.core.study.tune import run_tune

    _check_out(out)
    if not param:
        raise ExploreError("tune needs --param NAME=V1,V2,... (the candidate values)")
    spec = _spec(selector, partitioner, comm, agents, size, obstacle_prob, reps, seed, view_range, param,
                 map_path, revisit_limit, round_cap, maze, faults, stall_rounds)
    from mazex.core.study.stats import check_metrics

    result = run_tune(spec, out, executor=executor, workers=workers, scheduler=scheduler, chunk=chunk,
                      run_timeout=run_timeout, metrics=check_metrics(metrics), alpha=alpha or None,
                      **_progress())
    best, strict = result.table.iloc[0], result.paper.iloc[0]
    rule = f"; significant at {alpha:g} only" if alpha else ""
    typer.echo(f"copeland: best {best['selector']} (score {best['score']}; {metrics}{rule}) -> "
               f"{out / '_tune' / 'copeland.csv'}")
    typer.echo(f"copeland (the paper's strict definition, all five metrics): best {strict['selector']} "
               f"(score {strict['score']}) -> {out / '_tune' / 'copeland-paper.csv'}")
    _report_failures(result.sweep)
