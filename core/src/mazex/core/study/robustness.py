"""The robustness part of a report: each metric against an axis that degrades the robots' world.

An *axis* is the comm model (where a dataset holds several), a comm model's parameter
(``param_comm_<name>``, e.g. ``lossy``'s ``loss``), the fault model or a fault model's parameter
(``faults``, ``param_faults_<name>``), wherever the dataset has more than one level of it. For
each axis, per *selector* (the selector and its varying parameters, the method label before
``" | "``) and level: the mean of each metric over the runs at that level (all sizes, agent counts
and obstacle probabilities of the dataset pooled: the same mazes at every level, by common random
numbers) with its 95% confidence interval (Student t), and the composite index of the selectors per
level (per cell as :func:`composite_index` scores it, then summed over the cells of that level).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from mazex.core.study.plan import RANKING_METRICS
from mazex.core.study.stats import CELL, ENV_SEP, METRIC_LABELS, _t975, composite_index, method_order, ok_runs

#: the metrics drawn against each axis
AXIS_METRICS = ("rounds", "exploration_cost", "exploration_efficiency", "comm_cost_bits", "coverage",
                "map_quality")


def axes_of(df: pd.DataFrame) -> list[str]:
    """The dataset's robustness axes: ``comm``, ``faults`` and every ``param_comm_*`` /
    ``param_faults_*`` column with more than one level."""
    out = []
    for column in ("comm", "faults"):
        if column in df and df[column].dropna().nunique() > 1:
            out.append(column)
    for column in sorted(df.columns):
        if column.startswith(("param_comm_", "param_faults_")) and df[column].dropna().nunique() > 1:
            out.append(column)
    return out


def axis_label(axis: str) -> str:
    """``param_comm_loss`` -> ``comm loss``."""
    if axis.startswith("param_"):
        kind, _, name = axis[len("param_"):].partition("_")
        return f"{kind} {name}"
    return axis


def _level_key(v):
    try:
        return (0, float(v), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(v))


def axis_table(df: pd.DataFrame, axis: str, metrics=AXIS_METRICS) -> pd.DataFrame:
    """Per (selector, level, metric): n, mean, the 95% interval. ``df`` needs a ``method``
    column; rows without a level (a comm model without that parameter) are left out."""
    df = ok_runs(df)
    df = df[df[axis].notna()].copy()
    df["sel"] = df["method"].str.partition(ENV_SEP)[0]
    rows = []
    for (sel, level), g in df.groupby(["sel", axis], sort=False):
        for m in metrics:
            if m not in g:
                continue
            x = pd.to_numeric(g[m], errors="coerce").dropna().to_numpy(dtype=float)
            n = len(x)
            mean = float(x.mean()) if n else math.nan
            half = _t975(n) * float(x.std(ddof=1)) / math.sqrt(n) if n >= 2 else math.nan
            rows.append({"selector": sel, "level": level, "metric": m, "n": n, "mean": mean,
                         "ci_low": mean - half, "ci_high": mean + half})
    out = pd.DataFrame(rows, columns=["selector", "level", "metric", "n", "mean", "ci_low", "ci_high"])
    if len(out):
        out["_k"] = out["level"].map(_level_key)
        out = out.sort_values(["selector", "_k", "metric"]).drop(columns="_k").reset_index(drop=True)
    return out


def axis_composite(df: pd.DataFrame, axis: str, metrics=RANKING_METRICS) -> pd.DataFrame:
    """Per level, the selectors' composite index summed over the level's cells (a wide table:
    ``level`` then one column per selector, higher is better)."""
    df = ok_runs(df)
    df = df[df[axis].notna()].copy()
    df["sel"] = df["method"].str.partition(ENV_SEP)[0]
    parts = []
    for level, g in df.groupby(axis, sort=False):
        means = g.groupby(["sel", *CELL])[list(metrics)].mean().reset_index()
        comp = composite_index(means.rename(columns={"sel": "selector"}), metrics)
        score = comp.groupby("selector")["score"].sum()
        parts.append({"level": level, **score.to_dict()})
    table = pd.DataFrame(parts)
    if len(table):
        table["_k"] = table["level"].map(_level_key)
        table = table.sort_values("_k").drop(columns="_k").reset_index(drop=True)
        order = method_order([c for c in table.columns if c != "level"])
        table = table[["level", *order]]
    return table


def axis_figure(table: pd.DataFrame, composite: pd.DataFrame, axis: str, path: Path,
                formats=("png",)) -> Path:
    """One panel per metric (mean and 95% interval against the axis, a line per selector) and a
    last panel with the composite index per level."""
    from matplotlib.figure import Figure

    from mazex.core.study.figures import _legend, _n_text, _save, styles

    selectors = method_order(table["selector"].unique())
    style = styles(selectors)
    metrics = [m for m in AXIS_METRICS if m in set(table["metric"])]
    levels = sorted(table["level"].unique(), key=_level_key)
    numeric = all(_level_key(v)[0] == 0 for v in levels)
    xs = {v: (float(v) if numeric else i) for i, v in enumerate(levels)}
    panels = len(metrics) + 1
    cols = 3
    rows = math.ceil(panels / cols)
    fig = Figure(figsize=(4.2 * cols, 2.6 * rows + 1.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, m in zip(axes, metrics):
        for sel in selectors:
            g = table[(table["selector"] == sel) & (table["metric"] == m)]
            if g.empty:
                continue
            g = g.assign(_x=g["level"].map(xs)).sort_values("_x")
            err = np.vstack([(g["mean"] - g["ci_low"]).fillna(0), (g["ci_high"] - g["mean"]).fillna(0)])
            ax.errorbar(g["_x"], g["mean"], yerr=err, markersize=3.5, capsize=2, linewidth=1.2,
                        label=sel, **style[sel])
        ax.set_title(METRIC_LABELS.get(m, m), fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(True, alpha=0.3)
    ax = axes[len(metrics)]
    for sel in selectors:
        if sel in composite:
            ax.plot([xs[v] for v in composite["level"]], composite[sel], label=sel, markersize=3.5,
                    linewidth=1.2, **style[sel])
    ax.set_title("composite index (sum over cells; higher is better)", fontsize=9)
    ax.tick_params(labelsize=8)
    ax.grid(True, alpha=0.3)
    for a in axes[: len(metrics) + 1]:
        a.set_xlabel(axis_label(axis), fontsize=8)
        if not numeric:
            a.set_xticks(range(len(levels)), [str(v) for v in levels], fontsize=7)
    for a in axes[len(metrics) + 1:]:
        a.set_visible(False)
    _legend(fig, axes[: len(metrics)])
    fig.supxlabel(f"points: mean over every cell's runs at the level ({_n_text(table['n'])} runs); "
                  "error bars: 95% confidence interval of the mean; higher is better for "
                  "efficiency, coverage, map quality and the index", fontsize=7.5)
    return _save(fig, path, formats)


def write_robustness(df: pd.DataFrame, out: Path, formats=("png",)) -> list[tuple[str, Path, Path, Path]]:
    """Every axis's ``robustness-<axis>.csv``, ``robustness-<axis>-composite.csv`` and figure
    into ``out``; returns ``(axis, table csv, composite csv, first figure)`` per axis."""
    made = []
    for axis in axes_of(df):
        stem = "robustness-" + axis.replace("param_", "").replace("_", "-")
        table = axis_table(df, axis)
        comp = axis_composite(df, axis)
        table.to_csv(out / f"{stem}.csv", index=False)
        comp.to_csv(out / f"{stem}-composite.csv", index=False)
        fig = axis_figure(table, comp, axis, out / f"{stem}.png", formats)
        made.append((axis, out / f"{stem}.csv", out / f"{stem}-composite.csv", fig))
    return made
