"""Studies over many runs: resumable sweeps on local processes or Dask, reports, tuning.

- :func:`run_sweep` (``explore sweep``): every selector variant x agents x size x obstacle_prob x
  rep, with common random numbers (:func:`rep_seed`), into a Parquet dataset directory.
- :func:`make_report` (``explore report``): per-cell statistics, the paper's figure, the composite
  index, paired comparisons against a baseline, ``index.html``.
- :func:`run_tune` (``explore tune``): a sweep over parameter values and the Copeland comparison.

Names are imported on first use, so that worker processes (which only need
:mod:`mazex.core.study.executors`) do not load pandas and matplotlib.
"""

import importlib

_WHERE = {
    "ChunkTask": "executors", "SweepError": "executors", "run_chunk": "executors",
    "HIGHER_IS_BETTER": "plan", "METRICS": "plan", "RANKING_METRICS": "plan", "PAPER_AGENTS": "plan",
    "PAPER_OBSTACLE_PROBS": "plan", "PAPER_SELECTORS": "plan", "SweepSpec": "plan",
    "rep_seed": "plan", "resolve": "plan",
    "make_report": "report",
    "composite_index": "stats", "copeland": "stats", "check_metrics": "stats", "method_labels": "stats", "paired": "stats",
    "summarize": "stats",
    "TIMING_COLUMNS": "store",
    "SweepResult": "sweep", "load_runs": "sweep", "run_sweep": "sweep",
    "TuneResult": "tune", "run_tune": "tune",
}

__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        return getattr(importlib.import_module(f"mazex.core.study.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'mazex.core.study' has no attribute {name!r}")
