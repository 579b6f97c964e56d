"""Figures of a study (matplotlib's Agg canvas, no pyplot state, no display needed)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mazex.core.study.plan import METRICS
from mazex.core.study.stats import METRIC_LABELS

DPI = 90


def _colors(methods: list[str]) -> dict[str, tuple]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"] if len(methods) <= 10 else colormaps["tab20"]
    return {m: cmap(i % cmap.N) for i, m in enumerate(methods)}


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fig.savefig(path, dpi=DPI)
    return path


def _where(size: int, p: float, map_name: str | None) -> str:
    return f"map {map_name}" if map_name else f"size {size}, obstacle_prob {p:g}"


def metrics_figure(summary: pd.DataFrame, methods: list[str], size: int, path: Path,
                   map_name: str | None = None) -> Path:
    """The paper's figure: rows exploration time (log axis), rounds, cost, efficiency,
    communication; a column per obstacle probability; x = agents; a line per method with std error
    bars."""
    s = summary[summary["size"] == size]
    probs = sorted(s["obstacle_prob"].unique(), reverse=True)
    colors = _colors(methods)
    fig = Figure(figsize=(4.4 * len(probs), 2.1 * len(METRICS) + 0.7), layout="constrained")
    axes = fig.subplots(len(METRICS), len(probs), squeeze=False, sharex=True)
    for j, p in enumerate(probs):
        for i, m in enumerate(METRICS):
            ax = axes[i][j]
            for method in methods:
                g = s[(s["obstacle_prob"] == p) & (s["metric"] == m) & (s["selector"] == method)]
                if g.empty:
                    continue
                g = g.sort_values("agents")
                ax.errorbar(g["agents"], g["mean"], yerr=g["std"].fillna(0), marker="o",
                            markersize=3, capsize=2, linewidth=1.2, color=colors[method],
                            label=method)
            if m == "exploration_time":
                ax.set_yscale("log")
            ax.set_xticks(sorted(s["agents"].unique()))
            if i == 0:
                ax.set_title(_where(size, p, map_name), fontsize=10)
            if j == 0:
                ax.set_ylabel(METRIC_LABELS[m], fontsize=9)
            if i == len(METRICS) - 1:
                ax.set_xlabel("agents", fontsize=9)
            ax.tick_params(labelsize=8)
            ax.grid(True, alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncol=min(len(labels), 6), fontsize=8,
               frameon=False)
    return _save(fig, path)


def composite_figure(composite: pd.DataFrame, methods: list[str], size: int, path: Path,
                     map_name: str | None = None) -> Path:
    """Composite index (higher is better) against agents, a panel per obstacle probability."""
    c = composite[composite["size"] == size]
    probs = sorted(c["obstacle_prob"].unique(), reverse=True)
    colors = _colors(methods)
    fig = Figure(figsize=(4.4 * len(probs), 3.3), layout="constrained")
    axes = fig.subplots(1, len(probs), squeeze=False)[0]
    for ax, p in zip(axes, probs):
        for method in methods:
            g = c[(c["obstacle_prob"] == p) & (c["selector"] == method)].sort_values("agents")
            if not g.empty:
                ax.plot(g["agents"], g["score"], marker="o", markersize=3, color=colors[method],
                        label=method)
        ax.set_title(_where(size, p, map_name), fontsize=10)
        ax.set_xticks(sorted(c["agents"].unique()))
        ax.set_xlabel("agents", fontsize=9)
        ax.set_ylabel("composite index (higher is better)", fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncol=min(len(labels), 6), fontsize=8,
               frameon=False)
    return _save(fig, path)


def copeland_figure(table: pd.DataFrame, path: Path, title: str = "Copeland score") -> Path:
    """Copeland totals per candidate, in the candidates' order."""
    fig = Figure(figsize=(max(4.0, 0.9 * len(table) + 2), 3.2), layout="constrained")
    ax = fig.subplots()
    colors = ["tab:green" if s > 0 else "tab:red" if s < 0 else "tab:gray" for s in table["score"]]
    ax.bar(range(len(table)), table["score"], color=colors)
    ax.set_xticks(range(len(table)), table["selector"], rotation=30, ha="right", fontsize=8)
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_ylabel("wins - losses", fontsize=9)
    ax.set_title(title, fontsize=10)
    ax.grid(True, axis="y", alpha=0.3)
    return _save(fig, path)
