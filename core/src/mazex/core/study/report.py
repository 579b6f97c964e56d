"""``explore report``: tables, figures and a self-contained ``index.html`` from a sweep's dataset.

Files written to the report directory:

- ``summary.csv`` / ``summary.md``: per (selector, size, obstacle_prob, agents, metric) n, mean,
  std, sem and the 95% confidence interval of the mean.
- ``metrics.png`` (``metrics-size<N>.png`` per size when there are several): the paper's figure;
  with ``formats``, also (or instead) ``.pdf`` / ``.svg``.
- ``composite.csv`` / ``composite.md`` / ``composite.png`` (``composite-size<N>.png`` per size):
  the composite index (SPEC section 8), by default without the wall-clock exploration time
  (``metrics``); ``composite-paper.csv`` / ``.md``: the paper's strict definition over all five
  metrics.
- ``paired.csv`` / ``paired.md``: every method against the baseline on the identical mazes.
- ``robustness-<axis>.csv`` / ``-composite.csv`` / ``.png``: where the dataset varies a comm
  model, a fault model or one of their parameters, each metric against it per selector (means
  with 95% intervals) and the composite index per level (:mod:`mazex.core.study.robustness`).
- ``anim-<selector>.gif``: one animation per method on the same maze, when ``mazex.core.animate``
  is installed.
- ``index.html``: all of the above, with relative links only (opens from disk, no network).
"""

from __future__ import annotations

import html
import importlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from mazex.core.engine import ModelOptions
from mazex.core.errors import ExploreError
from mazex.core.experiment import ExperimentConfig
from mazex.core.study.plan import METRICS, MODEL_QUIRKS, RANKING_METRICS
from mazex.core.study.stats import (cell_means, check_metrics, composite_index, method_order, ok_runs,
                                    paired, summarize, with_methods)
from mazex.core.study.store import check_out_dir
from mazex.core.study.sweep import load_runs

GIF_MAX_BYTES = 1_000_000  # each report animation keeps every k-th round to stay under this

SHORT = {"exploration_time": "time (s)", "rounds": "rounds", "exploration_cost": "cost",
         "exploration_efficiency": "efficiency", "comm_cost_bits": "comm (bits)"}


# --------------------------------------------------------------------------- small table renderer
def _num(v, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and v != v):
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def to_markdown(headers: list[str], rows: list[list[str]]) -> str:
    def esc(s):
        return str(s).replace("|", "\\|")
    out = ["| " + " | ".join(esc(h) for h in headers) + " |",
           "| " + " | ".join("---" for _ in headers) + " |"]
    out += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def to_html(headers: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "\n".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
                     for r in rows)
    return f"<table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table>\n"


def summary_table(summary: pd.DataFrame, methods: list[str]) -> tuple[list[str], list[list[str]]]:
    """Wide: a row per (selector, cell), ``mean ± half-width of the 95% CI`` per main metric."""
    headers = ["selector", "size", "obstacle_prob", "agents", "n"] + [SHORT[m] for m in METRICS]
    s = summary[summary["metric"].isin(METRICS)]
    rows = []
    order = {m: i for i, m in enumerate(methods)}
    keyed = s.assign(_o=s["selector"].map(order)).sort_values(["size", "obstacle_prob", "agents", "_o"],
                                                              ascending=[True, False, True, True])
    for (size, p, a, _o, sel), g in keyed.groupby(["size", "obstacle_prob", "agents", "_o", "selector"],
                                                  sort=False):
        by = g.set_index("metric")
        cells = []
        for m in METRICS:
            mean, hi = by.loc[m, "mean"], by.loc[m, "ci_high"]
            half = hi - mean
            cells.append(_num(mean) + ("" if half != half else f" ± {_num(half, 2)}"))
        rows.append([sel, str(size), f"{p:g}", str(a), str(int(by["n"].max()))] + cells)
    return headers, rows


def composite_table(comp: pd.DataFrame, metrics=METRICS) -> tuple[list[str], list[list[str]]]:
    headers = ["size", "obstacle_prob", "agents", "selector", "score"] + \
        [f"rank {SHORT[m]}" for m in metrics]
    rows = [[str(r["size"]), f"{r['obstacle_prob']:g}", str(r["agents"]), r["selector"],
             _num(float(r["score"]))] + [_num(float(r[f"rank_{m}"])) for m in metrics]
            for _, r in comp.iterrows()]
    return headers, rows


def paired_table(pair: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    headers = ["selector", "baseline", "size", "obstacle_prob", "agents", "metric", "n",
               "mean diff", "95% CI", "Wilcoxon p"]
    rows = [[r["selector"], r["baseline"], str(r["size"]), f"{r['obstacle_prob']:g}",
             str(r["agents"]), SHORT.get(r["metric"], r["metric"]), str(r["n"]),
             _num(r["mean_diff"]), f"[{_num(r['ci_low'])}, {_num(r['ci_high'])}]",
             _num(r["p_wilcoxon"], 3)] for _, r in pair.iterrows()]
    return headers, rows


# --------------------------------------------------------------------------- animations
def _slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9.=-]+", "_", label).strip("_")


def _animation_cell(df: pd.DataFrame) -> tuple[int, float, int]:
    size = int(sorted(df["size"].unique())[0])
    probs = sorted(df[df["size"] == size]["obstacle_prob"].unique(), reverse=True)
    agents = sorted(df[(df["size"] == size) & (df["obstacle_prob"] == probs[0])]["agents"].unique())
    return size, float(probs[0]), int(agents[(len(agents) - 1) // 2])


def _sweep_map(df: pd.DataFrame, dataset: Path | None):
    """``(MapSpec or None, problem or None)`` of a map sweep's dataset; ``(None, None)`` for mazes.
    The map is found through ``map_path`` in the dataset's ``_sweep.json``."""
    names = df["map"].dropna().unique() if "map" in df.columns else []
    if len(names) == 0:
        return None, None
    from mazex.core.maps import load_map
    from mazex.core.study.plan import grid_digest
    from mazex.core.study.store import read_manifest

    manifest = read_manifest(dataset) if dataset is not None else {}
    path = manifest.get("map_path")
    if not path:
        return None, f"the dataset does not record where map {names[0]} is"
    try:
        spec = load_map(path)
    except ExploreError as exc:
        return None, str(exc)
    if grid_digest(spec.grid) != manifest.get("base", {}).get("map_digest"):
        return None, f"map {path} changed since the sweep"
    return spec, None


def _maze_of(row) -> dict:
    """A run row's maze generator as ``ExperimentConfig`` fields (a map's rows have none: their
    grid comes from the map)."""
    maze, params = row.get("maze"), row.get("maze_params")
    if not isinstance(maze, str):
        return {}
    return {"maze_generator": maze, "maze_params": json.loads(params) if isinstance(params, str) else {}}


def _quirks(dataset: Path | None) -> dict:
    """The sweep's non-default model options (``MODEL_QUIRKS``) from its ``_sweep.json``, for
    re-running a run of it."""
    from mazex.core.study.store import read_manifest

    base = read_manifest(dataset).get("base", {}) if dataset is not None else {}
    return {k: base[k] for k in MODEL_QUIRKS if k in base}


def animations(df: pd.DataFrame, methods: list[str], out: Path,
               dataset: Path | None = None) -> tuple[list[tuple[str, str, int]], str]:
    """One GIF per method on the same maze (the first rep of one cell), if ``mazex.core.animate``
    exists; for a map sweep on its map (from ``dataset``'s ``_sweep.json``), with the same starts
    as the runs. Returns ``([(method, file, frames)], note)``."""
    try:
        animate = importlib.import_module("mazex.core.animate")
    except ModuleNotFoundError as exc:
        if exc.name in ("mazex.core.animate",):
            return [], "Animations skipped: the module mazex.core.animate is not installed yet."
        return [], f"Animations skipped: mazex.core.animate failed to import ({exc})."
    animate_run = getattr(animate, "animate_run", None)
    if animate_run is None:
        return [], "Animations skipped: mazex.core.animate has no animate_run."
    map_spec, problem = _sweep_map(df, dataset)
    if problem is not None:
        return [], f"Animations skipped: {problem}."
    size, p, agents = _animation_cell(df)
    factory = None
    if map_spec is not None:
        from mazex.core.maps import map_factory

        factory = map_factory(map_spec, agents)
    cell = df[(df["size"] == size) & (df["obstacle_prob"] == p) & (df["agents"] == agents)]
    rep0 = int(cell["rep"].min())
    seed = None
    made, problems = [], []
    for method in methods:
        rows = cell[(cell["method"] == method) & (cell["rep"] == rep0)]
        if rows.empty:
            continue
        r = rows.iloc[0]
        seed = int(r["seed"])
        config = ExperimentConfig(selector=r["selector"], partitioner=r["partitioner"], comm=r["comm"],
                                  agents=int(r["agents"]), size=int(r["size"]),
                                  obstacle_prob=float(r["obstacle_prob"]),
                                  selector_params=json.loads(r["params"]),
                                  partitioner_params=json.loads(r.get("partitioner_params") or "{}"),
                                  comm_params=json.loads(r.get("comm_params") or "{}"),
                                  **_maze_of(r),
                                  faults=r.get("faults") or "none",
                                  faults_params=json.loads(r.get("faults_params") or "{}"),
                                  options=ModelOptions(view_range=int(r["view_range"]),
                                                       **_quirks(dataset)))
        name = f"anim-{_slug(method)}.gif"
        try:
            extra = {"max_bytes": GIF_MAX_BYTES}
            if factory is not None:
                extra["maze_factory"] = factory
            frames = int(animate_run(config, seed, out / name, **extra))
        except Exception as exc:  # an animation is a bonus: never fail the report over it
            problems.append(f"{method}: {type(exc).__name__}: {exc}")
            continue
        made.append((method, name, frames))
    where = (f"map {map_spec.name} ({map_spec.rows}x{map_spec.cols})" if map_spec is not None
             else f"size {size}, obstacle_prob {p:g}")
    note = f"Every method on the same maze: {where}, {agents} agents, seed {seed} (rep {rep0})."
    if problems:
        note += " Not animated: " + "; ".join(problems)
    return made, note


# --------------------------------------------------------------------------- the report
def _figure_html(first: Path, alt: str, formats) -> str:
    """A figure in index.html: the PNG (else the SVG) shown, every format linked."""
    shown = next((f for f in ("png", "svg") if f in formats), None)
    links = ", ".join(f"<a href=\"{html.escape(first.with_suffix('.' + f).name)}\">{f.upper()}</a>"
                      for f in formats)
    img = (f"<img src=\"{html.escape(first.with_suffix('.' + shown).name)}\" alt=\"{alt}\"><br>"
           if shown else "")
    return f"<p>{img}{alt}: {links}</p>"


@dataclass
class ReportResult:
    out: Path
    files: list[Path] = field(default_factory=list)
    runs: int = 0
    failed: int = 0
    animation_note: str = ""


CSS = """body{font-family:sans-serif;margin:2em;max-width:80em}
table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0 1.5em}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}
td:first-child,th:first-child{text-align:left}
img{max-width:100%}
.anims{display:flex;flex-wrap:wrap;gap:1em}
.anims figure{margin:0;text-align:center}
details{margin-bottom:1em}"""


def make_report(dataset: Path | str, out: Path | str, baseline: str | None = None,
                animate: bool = True, formats=("png",), metrics=RANKING_METRICS) -> ReportResult:
    """Write the report of the sweep dataset ``dataset`` into the directory ``out``.

    :param baseline: the method of the paired comparisons (default: ``nf`` when present, else the
        paired comparisons are skipped).
    :param animate: make the animations when ``mazex.core.animate`` exists.
    :param formats: figure formats (``png``, ``pdf``, ``svg``); every figure is written in each.
    :param metrics: the metrics of the composite index (default: the paper's five but the
        wall-clock exploration time, :data:`RANKING_METRICS`); the paper's strict index over all
        five is written beside it as ``composite-paper.csv`` / ``.md``.
    :raises ExploreError: no dataset, ``out`` is a file, ``baseline`` not in the dataset.
    """
    from mazex.core.extras import require

    require("plots", "explore report")
    from mazex.core.study import figures

    out = Path(out)
    check_out_dir(out)
    formats = figures.check_formats(formats)
    where, data = out.resolve(), Path(dataset).resolve()
    inside = where.relative_to(data).parts if where.is_relative_to(data) else None
    if inside is not None and not (inside and inside[0].startswith(("_", "."))):
        raise ExploreError(f"--out {out} is inside the dataset {dataset}, where it would be read as "
                           "data; use another directory (or a '_'-prefixed one inside it)")
    metrics = check_metrics(metrics)
    runs = load_runs(dataset)
    df = with_methods(runs)
    methods = method_order(df["method"])
    if baseline is not None and baseline not in methods:
        raise ExploreError(f"baseline '{baseline}' is not in the dataset (methods: {', '.join(methods)})")
    out.mkdir(parents=True, exist_ok=True)
    result = ReportResult(out, runs=len(df), failed=len(df) - len(ok_runs(df)))
    files = result.files

    def write(name: str, text: str) -> Path:
        path = out / name
        path.write_text(text)
        files.append(path)
        return path

    summary = summarize(df)
    summary.to_csv(out / "summary.csv", index=False)
    files.append(out / "summary.csv")
    s_head, s_rows = summary_table(summary, methods)
    write("summary.md", "# Per-cell statistics (mean ± half-width of the 95% CI)\n\n"
          + to_markdown(s_head, s_rows))

    sizes = sorted(int(s) for s in df["size"].unique())
    maps = sorted(df["map"].dropna().unique()) if "map" in df.columns else []
    map_name = maps[0] if len(maps) == 1 else None  # a directory keeps one map

    def per_size(stem: str, size: int) -> str:
        return f"{stem}.png" if len(sizes) == 1 else f"{stem}-size{size}.png"

    def every_format(first: Path) -> list[Path]:
        return [first.with_suffix(f".{fmt}") for fmt in formats]

    metric_pngs = []
    for size in sizes:
        metric_pngs.append(figures.metrics_figure(summary, methods, size, out / per_size("metrics", size),
                                                  map_name, formats))
    files += [f for first in metric_pngs for f in every_format(first)]

    means = cell_means(df)
    comp = composite_index(means, metrics)
    comp.to_csv(out / "composite.csv", index=False)
    files.append(out / "composite.csv")
    c_head, c_rows = composite_table(comp, metrics)
    write("composite.md", f"# Composite index (higher is better; the default: {', '.join(metrics)})\n\n"
          + to_markdown(c_head, c_rows))
    paper = composite_index(means, METRICS)  # the paper's strict definition, beside it
    paper.to_csv(out / "composite-paper.csv", index=False)
    files.append(out / "composite-paper.csv")
    write("composite-paper.md", "# Composite index, the paper's definition (all five metrics)\n\n"
          + to_markdown(*composite_table(paper, METRICS)))
    runs_per_cell = summary[summary["metric"] == METRICS[0]]
    comp_pngs = [figures.composite_figure(comp, methods, size, out / per_size("composite", size),
                                          map_name, formats,
                                          runs_per_cell[runs_per_cell["size"] == size]["n"])
                 for size in sizes]
    files += [f for first in comp_pngs for f in every_format(first)]

    if baseline is None and "nf" in methods and len(methods) > 1:
        baseline = "nf"
    pair_html = "<p>No paired comparisons: no baseline (pass --baseline NAME).</p>"
    if baseline is not None:
        pair = paired(df, baseline)
        pair.to_csv(out / "paired.csv", index=False)
        files.append(out / "paired.csv")
        p_head, p_rows = paired_table(pair)
        write("paired.md", f"# Paired comparisons against {baseline} (method - baseline, same mazes)\n\n"
              + to_markdown(p_head, p_rows))
        pair_html = (f"<p>Each method minus <b>{html.escape(baseline)}</b> on the identical mazes "
                     "(pairs by size, obstacle_prob, agents, rep): mean difference, its 95% interval "
                     "and the two-sided Wilcoxon signed-rank p-value (1 when every difference is 0). "
                     "<a href=\"paired.csv\">paired.csv</a>, <a href=\"paired.md\">paired.md</a></p>"
                     + to_html(p_head, p_rows))

    from mazex.core.study.robustness import axis_label, write_robustness

    robust = write_robustness(df, out, formats)
    for _, table_csv, comp_csv, first in robust:
        files += [table_csv, comp_csv] + every_format(first)

    anims, note = ([], "Animations not requested.")
    if animate:
        anims, note = animations(df, methods, out, Path(dataset))
    files += [out / name for _, name, _ in anims]
    result.animation_note = note

    parts = [f"<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<title>mazex study report</title><style>{CSS}</style></head><body>",
             "<h1>mazex study report</h1>",
             f"<p>{result.runs} runs of {len(methods)} methods "
             f"({html.escape(', '.join(methods))}); "
             + (f"on map {html.escape(', '.join(maps))} (obstacle_prob not used); " if maps else
                f"sizes {', '.join(map(str, sizes))}; ")
             + f"{result.failed} failed runs (left out of every statistic).</p>",
             "<h2>Metrics</h2><p>Mean with standard-deviation error bars; exploration time on a log "
             "axis. <a href=\"summary.csv\">summary.csv</a>, <a href=\"summary.md\">summary.md</a></p>"]
    parts += [_figure_html(p, "metrics", formats) for p in metric_pngs]
    parts += ["<h2>Composite index</h2><p>Per (size, obstacle_prob, agents): min-max scaled means, "
              "ranked per metric with the best method getting n points; the score is the sum over "
              f"{html.escape(', '.join(metrics))} (higher is better). This is the default; the "
              "wall-clock exploration time is left out unless --metrics names it, as its "
              "differences between methods are mostly timing noise. The paper's strict definition "
              "(all five metrics, time included) is beside it: <a href=\"composite-paper.csv\">"
              "composite-paper.csv</a>, <a href=\"composite-paper.md\">composite-paper.md</a>. "
              "<a href=\"composite.csv\">composite.csv</a>, <a href=\"composite.md\">composite.md</a></p>"]
    parts += [_figure_html(p, "composite index", formats) for p in comp_pngs]
    if robust:
        parts.append("<h2>Robustness</h2><p>Each metric against what degrades the robots' world "
                     "(a comm model, a fault model or one of their parameters), per selector: the "
                     "mean over every cell's runs at that level, with its 95% confidence interval, "
                     "and the composite index per level (summed over the cells).</p>")
        for axis, table_csv, comp_csv, first in robust:
            parts.append(f"<h3>{html.escape(axis_label(axis))}</h3><p><a href=\"{table_csv.name}\">"
                         f"{table_csv.name}</a>, <a href=\"{comp_csv.name}\">{comp_csv.name}</a></p>")
            parts.append(_figure_html(first, f"robustness: {axis_label(axis)}", formats))
    parts += ["<details open><summary>table</summary>", to_html(c_head, c_rows), "</details>",
              "<h2>Paired comparisons</h2>", pair_html,
              "<h2>Per-cell statistics</h2><p>mean ± half-width of the 95% confidence interval.</p>",
              to_html(s_head, s_rows), "<h2>Animations</h2>", f"<p>{html.escape(note)}</p>"]
    if anims:
        parts.append("<div class=\"anims\">" + "".join(
            f"<figure><img src=\"{html.escape(name)}\" alt=\"{html.escape(m)}\">"
            f"<figcaption>{html.escape(m)} ({frames} frames)</figcaption></figure>"
            for m, name, frames in anims) + "</div>")
    parts.append("</body></html>\n")
    write("index.html", "\n".join(parts))
    return result
