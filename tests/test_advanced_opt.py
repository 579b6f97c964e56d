"""The kernels ``make`` compiles give the runs the suite checks.

The suite runs with Taichi's plain optimisation (``MAZEX_ADVANCED_OPT=0``, set in conftest.py): its
kernels compile about twice as fast. ``make run`` and every user's run take the kernels that
``python -m mazex.core.warm`` compiled with the advanced optimisation, Taichi's default. With
fast_math off, the two must compute the same runs bit for bit. This checks it on the runs ``warm``
itself makes (each paper selector, fused and step by step), over many seeds, in a process that
uses those kernels: after ``make`` it loads them from Taichi's cache and compiles nothing (run
without ``make`` first, it compiles them: a minute or two)."""

import json
import os
import subprocess
import sys
from pathlib import Path

from mazex.core import ExperimentConfig, ModelOptions, run_batch
from mazex.core.warm import SELECTORS

HERE = Path(__file__).resolve().parent
SEEDS = tuple(range(40))


def warm_rows(selector: str, fused: bool) -> list[dict]:
    """The rows of the run ``warm`` makes for ``selector`` over :data:`SEEDS`, without their
    timings, as JSON gives them back."""
    rows = run_batch(ExperimentConfig(selector=selector, agents=2, size=7, obstacle_prob=0.5,
                                      options=ModelOptions(fused=fused)), SEEDS)
    strip = [{k: v for k, v in r.items() if "seconds" not in k and k != "exploration_time"}
             for r in rows]
    return json.loads(json.dumps(strip, default=lambda v: v.tolist()))


_SCRIPT = r"""
import json, sys
sys.path.insert(0, HERE)
from test_advanced_opt import SELECTORS, warm_rows
from mazex.kernels import runtime
runtime.ensure_init()
from taichi.lang import impl
assert impl.current_cfg().advanced_optimization
assert not impl.current_cfg().cfg_optimization  # as make compiles them (runtime.py)
print(json.dumps({f"{selector} {fused}": warm_rows(selector, fused)
                  for selector in SELECTORS for fused in (True, False)}))
"""


def test_the_kernels_make_compiles_give_the_same_runs():
    env = {**os.environ, "MAZEX_ADVANCED_OPT": "1"}
    out = subprocess.run([sys.executable, "-c", _SCRIPT.replace("HERE", repr(str(HERE)))],
                         capture_output=True, text=True, env=env, timeout=1800)
    assert out.returncode == 0, out.stderr[-2000:]
    advanced = json.loads(out.stdout.strip().splitlines()[-1])
    assert len(advanced) == 2 * len(SELECTORS)
    for selector in SELECTORS:
        for fused in (True, False):
            want = warm_rows(selector, fused)
            got = advanced[f"{selector} {fused}"]
            assert len(got) == len(want) == len(SEEDS)
            for g, w in zip(got, want):
                assert g == w, (selector, fused, w["seed"])
