"""``explore tune``: a sweep over a selector's parameter values, then the Copeland comparison.

Each parameter value (each combination, for several parameters) is its own selector variant; the
sweep is :func:`mazex.core.study.sweep.run_sweep` (resumable, any executor). The comparison is
written to ``DIR/_tune/`` (a ``_`` folder, which ``pandas.read_parquet(DIR)`` ignores):
``copeland.csv`` (candidate, wins, losses, ties, score, rank), ``copeland_pairs.csv`` (net score of
each candidate against each other), ``copeland.md`` and ``copeland.png``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd

from mazex.core.errors import ExploreError
from mazex.core.plugins import Registry, default_registry
from mazex.core.study.plan import SweepSpec, resolve
from mazex.core.study.report import to_markdown
from mazex.core.study.stats import cell_means, copeland, with_methods
from mazex.core.study.sweep import SweepResult, load_runs, run_sweep

TUNE_DIR = "_tune"


@dataclass
class TuneResult:
    sweep: SweepResult
    table: pd.DataFrame
    pairs: pd.DataFrame
    files: list[Path]


def copeland_of(df: pd.DataFrame, out: Path, title: str = "Copeland score",
                variants=None) -> tuple[pd.DataFrame, pd.DataFrame, list[Path]]:
    """The Copeland table of the runs ``df`` (every variant a candidate), written to ``out``;
    ``variants`` (:class:`Variant` list) gives the candidates' order (the plot's too)."""
    from mazex.core.study import figures

    df = with_methods(df, always_params=True)
    order = None
    if variants is not None:
        label = dict(zip(zip(df["selector"], df["params"]), df["method"]))
        order = [label[k] for k in ((v.selector, v.params_json) for v in variants) if k in label]
    table, pairs = copeland(cell_means(df), order=order)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "copeland.csv", out / "copeland_pairs.csv", out / "copeland.md", out / "copeland.png"]
    table.to_csv(files[0], index=False)
    pairs.to_csv(files[1])
    headers = ["rank", "candidate", "score", "wins", "losses", "ties"]
    rows = [[str(r["rank"]), r["selector"], str(r["score"]), str(r["wins"]), str(r["losses"]),
             str(r["ties"])] for _, r in table.iterrows()]
    cells = df.groupby(["size", "obstacle_prob", "agents"]).ngroups
    files[2].write_text(f"# {title}\n\n{cells} cells x 5 metrics, every pair of candidates; "
                        "a better mean scores +1, a worse one -1.\n\n" + to_markdown(headers, rows))
    in_order = table.set_index("selector").loc[list(pairs.index)].reset_index()
    figures.copeland_figure(in_order, files[3], title)
    return table, pairs, files


def run_tune(spec: SweepSpec, out: Path | str, registry: Registry | None = None, **sweep_kwargs) -> TuneResult:
    """Sweep ``spec`` (every parameter value a variant) into ``out``, then compare the candidates.

    :raises ExploreError: fewer than two candidates, or any bad input :func:`run_sweep` rejects.
    """
    from mazex.core.extras import require

    require("plots", "explore tune")  # before the sweep, not after it
    registry = registry or default_registry()
    spec = replace(spec, label_params=True)
    if not spec.params:
        raise ExploreError("tune needs --param NAME=V1,V2,... (the candidate values)")
    plan = resolve(spec, registry)
    if len(plan.variants) < 2:
        raise ExploreError("tune needs at least two candidate values to compare")
    result = run_sweep(spec, out, registry=registry, **sweep_kwargs)
    df = load_runs(out, result.plan)
    title = "Copeland: " + ", ".join(f"{n}={','.join(v)}" for n, v in spec.params)
    table, pairs, files = copeland_of(df, Path(out) / TUNE_DIR, title, result.plan.variants)
    return TuneResult(result, table, pairs, files)
