"""Figures of a study (matplotlib's Agg canvas, no pyplot state, no display needed).

Every figure is written in each of ``formats`` (``png``, ``pdf``, ``svg``) next to ``path``. Methods
get colours from the Okabe-Ito palette (safe for the common colour-vision deficiencies) and a marker
each, so lines stay apart in greyscale too; the legend sits above the axes, its labels wrapped and
its columns chosen so that it fits the figure's width; the figure's foot says what the points and
error bars are and over how many runs.
"""

from __future__ import annotations

import textwrap
import warnings
from pathlib import Path

import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mazex.core.errors import ExploreError
from mazex.core.study.plan import METRICS
from mazex.core.study.stats import METRIC_LABELS

DPI = 90
FORMATS = ("png", "pdf", "svg")
#: Okabe & Ito's colour-blind-safe palette (yellow last: weak on white)
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#000000", "#F0E442")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
LINESTYLES = ("-", "--", ":", "-.")
LEGEND_WRAP = 26  # characters per legend line
LEGEND_FONT = 8


def check_formats(formats) -> tuple[str, ...]:
    """The figure formats asked for, checked: a subset of png, pdf, svg.

    :raises ExploreError: an unknown format, or none.
    """
    out = tuple(dict.fromkeys(str(f).strip().lower().lstrip(".") for f in formats))
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise ExploreError(f"unknown figure format {bad[0] if bad else '(none)'!r} "
                           f"(valid: {', '.join(FORMATS)})")
    return out


def styles(methods: list[str]) -> dict[str, dict]:
    """Line style per method: colour and marker in turn, then a new line style per round of the
    palette."""
    out = {}
    for i, m in enumerate(methods):
        out[m] = {"color": PALETTE[i % len(PALETTE)], "marker": MARKERS[i % len(MARKERS)],
                  "linestyle": LINESTYLES[(i // len(PALETTE)) % len(LINESTYLES)]}
    return out


def wrap_label(label: str, width: int = LEGEND_WRAP) -> str:
    """A legend label on lines of at most ``width`` characters, broken after commas when it can
    (``cu-lvp[lambda=0.3,distinct_goals=false]``)."""
    if len(label) <= width:
        return label
    return "\n".join(textwrap.wrap(label.replace(",", ", "), width, break_on_hyphens=False)).replace(", ", ",")


def legend_columns(labels: list[str], fig_width_in: float, fontsize: float = LEGEND_FONT) -> int:
    """How many legend columns fit ``fig_width_in`` inches, given the widest wrapped label."""
    widest = max((max(len(line) for line in lab.split("\n")) for lab in labels), default=1)
    entry_in = (widest * 0.6 * fontsize + 3.5 * fontsize) / 72  # text plus handle and gaps
    return max(1, min(len(labels), int(fig_width_in * 0.95 // entry_in)))


def _legend(fig: Figure, axes_list) -> None:
    handles, labels = [], []
    for ax in axes_list:  # every method that appears in some panel, in order
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if not labels:
        return
    wrapped = [wrap_label(lab) for lab in labels]
    fig.legend(handles, wrapped, loc="outside upper center",
               ncol=legend_columns(wrapped, fig.get_figwidth()), fontsize=LEGEND_FONT,
               frameon=False)


def _n_text(ns) -> str:
    ns = sorted({int(n) for n in ns if n == n})
    if not ns:
        return "n = 0"
    return f"n = {ns[0]}" if len(ns) == 1 else f"n = {ns[0]}-{ns[-1]}"


def _save(fig: Figure, path: Path, formats=("png",)) -> Path:
    """Write ``fig`` as ``path`` with each format's suffix; returns the first file written."""
    FigureCanvasAgg(fig)
    written = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for fmt in check_formats(formats):
            target = Path(path).with_suffix(f".{fmt}")
            fig.savefig(target, dpi=DPI, format=fmt)
            written.append(target)
    return written[0]


def _where(size: int, p: float, map_name: str | None) -> str:
    return f"map {map_name}" if map_name else f"size {size}, obstacle_prob {p:g}"


def metrics_figure(summary: pd.DataFrame, methods: list[str], size: int, path: Path,
                   map_name: str | None = None, formats=("png",)) -> Path:
    """The paper's figure: rows exploration time (log axis), rounds, cost, efficiency,
    communication; a column per obstacle probability; x = agents; a line per method with std error
    bars."""
    s = summary[summary["size"] == size]
    probs = sorted(s["obstacle_prob"].unique(), reverse=True)
    style = styles(methods)
    fig = Figure(figsize=(max(6.0, 4.4 * len(probs)), 2.1 * len(METRICS) + 1.2), layout="constrained")
    axes = fig.subplots(len(METRICS), len(probs), squeeze=False, sharex=True)
    for j, p in enumerate(probs):
        for i, m in enumerate(METRICS):
            ax = axes[i][j]
            for method in methods:
                g = s[(s["obstacle_prob"] == p) & (s["metric"] == m) & (s["selector"] == method)]
                if g.empty:
                    continue
                g = g.sort_values("agents")
                ax.errorbar(g["agents"], g["mean"], yerr=g["std"].fillna(0), markersize=3.5,
                            capsize=2, linewidth=1.2, label=method, **style[method])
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
    _legend(fig, axes.ravel())
    fig.supxlabel(f"points: mean of {_n_text(s['n'])} runs each; error bars: ±1 standard deviation; "
                  "exploration time on a log axis; higher is better only for efficiency",
                  fontsize=7.5)
    return _save(fig, path, formats)


def composite_figure(composite: pd.DataFrame, methods: list[str], size: int, path: Path,
                     map_name: str | None = None, formats=("png",), n_runs=None) -> Path:
    """Composite index (higher is better) against agents, a panel per obstacle probability.

    :param n_runs: the runs per cell mean (for the figure's foot), when known.
    """
    c = composite[composite["size"] == size]
    probs = sorted(c["obstacle_prob"].unique(), reverse=True)
    style = styles(methods)
    fig = Figure(figsize=(max(6.0, 4.4 * len(probs)), 3.6), layout="constrained")
    axes = fig.subplots(1, len(probs), squeeze=False)[0]
    for ax, p in zip(axes, probs):
        for method in methods:
            g = c[(c["obstacle_prob"] == p) & (c["selector"] == method)].sort_values("agents")
            if not g.empty:
                ax.plot(g["agents"], g["score"], markersize=3.5, label=method, **style[method])
        ax.set_title(_where(size, p, map_name), fontsize=10)
        ax.set_xticks(sorted(c["agents"].unique()))
        ax.set_xlabel("agents", fontsize=9)
        ax.set_ylabel("composite index (higher is better)", fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(True, alpha=0.3)
    _legend(fig, axes)
    n = f" of {_n_text(n_runs)} runs" if n_runs is not None else ""
    fig.supxlabel(f"sum of five per-metric ranks of cell means{n} (no error bars: one score per cell)",
                  fontsize=7.5)
    return _save(fig, path, formats)


def copeland_figure(table: pd.DataFrame, path: Path, title: str = "Copeland score",
                    formats=("png",)) -> Path:
    """Copeland totals per candidate, in the candidates' order."""
    fig = Figure(figsize=(max(4.0, 0.9 * len(table) + 2), 3.4), layout="constrained")
    ax = fig.subplots()
    # blue above zero, vermillion below, grey at zero (Okabe-Ito), hatched below for greyscale
    colours = [PALETTE[0] if s > 0 else PALETTE[3] if s < 0 else "#999999" for s in table["score"]]
    bars = ax.bar(range(len(table)), table["score"], color=colours)
    for bar, s in zip(bars, table["score"]):
        if s < 0:
            bar.set_hatch("//")
    ax.set_xticks(range(len(table)), [wrap_label(t) for t in table["selector"]], rotation=30,
                  ha="right", fontsize=8)
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_ylabel("wins - losses", fontsize=9)
    ax.set_title("\n".join(textwrap.wrap(title, 60)), fontsize=10)
    ax.grid(True, axis="y", alpha=0.3)
    return _save(fig, path, formats)
