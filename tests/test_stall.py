"""The stall rule (``ModelOptions.stall_rounds``, ``--stall-rounds``): a run ends, incomplete, at
the end of the first round after which the central map knows no more of the target area than it
did ``stall_rounds`` rounds before. Off by default (the paper's rule)."""

import json

import pytest
from typer.testing import CliRunner

from mazex.cli.app import app
from mazex.core import ExperimentConfig, ExploreError, ModelOptions, run_batch
from test_fused import _pair

SEEDS = [1, 2, 5, 9]


def _config(selector, agents, prob, **options):
    return ExperimentConfig(selector=selector, agents=agents, size=15, obstacle_prob=prob,
                            options=ModelOptions(**options))


def _stall_round(curve, k):
    """By hand from a run's coverage curve (one share per round, round 1 first): the round at
    whose end the stall rule ends it, or ``None`` when the run ends first."""
    for r in range(k + 1, len(curve) + 1):
        if curve[r - 1] == curve[r - 1 - k]:
            return r
    return None


@pytest.mark.parametrize("selector,agents,prob", [("nf", 3, 0.85), ("cu-lvp", 4, 0.15),
                                                  ("cu-bso", 2, 0.85), ("hedac", 3, 0.15)])
@pytest.mark.parametrize("k", [1, 3])
def test_a_run_stops_at_the_first_round_its_known_area_is_that_of_k_rounds_before(selector, agents,
                                                                                   prob, k):
    free = run_batch(_config(selector, agents, prob), SEEDS)
    for fused in (True, False):
        stalled = run_batch(_config(selector, agents, prob, stall_rounds=k, fused=fused), SEEDS)
        for a, b in zip(free, stalled):
            stop = _stall_round(a["coverage_curve"], k)
            if stop is None or stop == a["rounds"]:
                # the run ended first (or in the same round, complete or idle): the same run
                assert b["rounds"] == a["rounds"] and b["completed"] == a["completed"]
                continue
            assert b["rounds"] == stop and not b["completed"], (selector, k, fused, a["seed"])
            assert b["coverage_curve"] == a["coverage_curve"][:stop]
            assert b["exploration_cost"] <= a["exploration_cost"]


def test_some_runs_stall_and_both_paths_agree_on_them():
    # the test above checks something: these runs do stall, and the fused kernels and the step
    # path give the same rows
    fused, plain = _pair(_config("cu-lvp", 4, 0.15, stall_rounds=1), SEEDS)
    assert any(not r["completed"] for r in fused)
    assert fused == plain


def test_the_stall_rule_is_off_by_default():
    assert ModelOptions().stall_rounds is None
    base = run_batch(_config("cu-lvp", 4, 0.15), SEEDS)
    assert all(r["completed"] for r in base)


def test_impossible_stall_counts_are_refused():
    with pytest.raises(ExploreError, match="stall rounds"):
        run_batch(_config("nf", 2, 0.85, stall_rounds=0), [0])
    r = CliRunner().invoke(app, ["run", "--stall-rounds", "-1"])
    assert r.exit_code == 2 and "stall rounds must be in [0, 2147483647] (0: off)" in r.output
    assert "Traceback" not in r.output
    r = CliRunner().invoke(app, ["sweep", "--out", "never-made", "--stall-rounds", "3000000000"])
    assert r.exit_code == 2 and "stall rounds must be in" in r.output


def test_the_cli_takes_the_stall_rule():
    args = ["run", "--selector", "cu-lvp", "--agents", "4", "--size", "15", "--obstacle-prob",
            "0.15", "--seed", "1", "--json"]
    free = json.loads(CliRunner().invoke(app, args).stdout)
    stalled = json.loads(CliRunner().invoke(app, args + ["--stall-rounds", "1"]).stdout)
    stop = _stall_round(free["coverage_curve"], 1)
    assert stop is not None and stop < free["rounds"]  # this run stalls before its end
    assert stalled["rounds"] == stop and not stalled["completed"]


def test_a_sweep_records_its_stall_rule_and_keeps_it(tmp_path):
    import pandas as pd

    out = tmp_path / "s"
    args = ["sweep", "--selector", "cu-lvp", "--size", "15", "--agents", "4", "--obstacle-prob",
            "0.15", "--reps", "4", "--workers", "1", "--out", str(out)]
    r = CliRunner().invoke(app, args + ["--stall-rounds", "1"])
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(out).sort_values("rep")
    base = json.loads((out / "_sweep.json").read_text())["base"]
    assert base["stall_rounds"] == 1
    again = run_batch(_config("cu-lvp", 4, 0.15, stall_rounds=1), [int(s) for s in df["seed"]])
    assert list(df["rounds"]) == [r["rounds"] for r in again]
    assert not df["completed"].all()
    # the directory keeps its model options: the same sweep without the rule is refused
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 2 and "stall_rounds" in r.output
