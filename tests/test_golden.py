"""GOLDEN RUNS: every built-in selector's result rows, pinned per seed.

``tests/golden/runs.json`` holds the rows (timings left out, the coverage curve as a digest) of
30 configurations x 3 seeds, computed before the kernel code moved into the plugin packages.
A refactor or a speed change must leave every row identical; a change meant to change results
regenerates the file (``tests/golden/make_golden.py``) and says so in its commit."""

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "golden"))

from make_golden import compute  # noqa: E402


def test_golden_rows_are_unchanged():
    pinned = json.loads((HERE / "golden" / "runs.json").read_text())
    now = compute()
    assert len(now) == len(pinned) == 90
    for got, want in zip(now, pinned):
        assert got == want, (want["selector"], want["size"], want["agents"], want["seed"])
