"""The robustness part of ``explore report`` (issue 12, item 6): each metric against a comm
model's parameter per selector, with 95% intervals, and the composite index per level."""

import math

import pandas as pd
import pytest

from mazex.core.study.robustness import axes_of, axis_composite, axis_table
from mazex.core.study.stats import with_methods


def table(rows):
    base = {"partitioner": "voronoi", "partitioner_params": "{}", "size": 15, "obstacle_prob": 0.85,
            "error": None, "exploration_efficiency": 1.0, "comm_cost_bits": 0, "coverage": 1.0,
            "map_quality": 1.0}
    return with_methods(pd.DataFrame([{**base, **r} for r in rows]))


def test_axis_table_and_composite_by_hand():
    rows = []
    # nf: rounds 10, 12 at loss 0 and 20, 24 at loss 0.5; cu-lvp: 8, 8 and 30, 30 (agents 2 and 4)
    for sel, values in (("nf", {0.0: (10, 12), 0.5: (20, 24)}), ("cu-lvp", {0.0: (8, 8), 0.5: (30, 30)})):
        for loss, (r2, r4) in values.items():
            for agents, rounds in ((2, r2), (4, r4)):
                rows.append({"selector": sel, "params": "{}", "comm": "lossy",
                             "comm_params": f'{{"loss": {loss}, "range": 0}}', "param_comm_loss": loss,
                             "param_comm_range": 0, "agents": agents, "rounds": rounds,
                             "exploration_cost": rounds * 2})
    df = table(rows)
    assert axes_of(df) == ["param_comm_loss"]
    t = axis_table(df, "param_comm_loss")
    nf0 = t[(t["selector"] == "nf") & (t["level"] == 0.0) & (t["metric"] == "rounds")].iloc[0]
    # mean 11 of (10, 12); sd sqrt(2); half-width t(0.975, 1) * sqrt(2) / sqrt(2) = 12.706
    assert nf0["n"] == 2 and nf0["mean"] == 11
    assert math.isclose(nf0["ci_high"] - nf0["mean"], 12.7062047, rel_tol=1e-6)
    lvp = t[(t["selector"] == "cu-lvp") & (t["level"] == 0.0) & (t["metric"] == "rounds")].iloc[0]
    assert lvp["ci_low"] == lvp["ci_high"] == 8  # no spread
    comp = axis_composite(df, "param_comm_loss")
    # per cell, 2 selectors, four metrics: rounds, cost, efficiency (tied), bits (tied).
    # loss 0: cu-lvp better on rounds and cost in both cells: 2+2+1.5+1.5 = 7 per cell -> 14;
    # nf 1+1+1.5+1.5 = 5 -> 10. loss 0.5: the other way round.
    assert comp["level"].tolist() == [0.0, 0.5]
    assert comp.set_index("level").to_dict("index") == {0.0: {"nf": 10.0, "cu-lvp": 14.0},
                                                        0.5: {"nf": 14.0, "cu-lvp": 10.0}}


def test_no_axis_without_a_varying_comm_or_fault():
    df = table([{"selector": "nf", "params": "{}", "comm": "broadcast", "comm_params": '{"range": 0}',
                 "param_comm_range": 0, "agents": 2, "rounds": 3, "exploration_cost": 3}])
    assert axes_of(df) == []


def test_report_draws_the_loss_axis(tmp_path):
    pytest.importorskip("matplotlib")
    from mazex.core.study import SweepSpec, make_report, run_sweep

    spec = SweepSpec(selectors=("nf", "cu-lvp"), agents=(3,), sizes=(15,), obstacle_probs=(0.85,),
                     reps=3, comm="lossy", params=(("lossy.loss", ("0", "0.5")),))
    run_sweep(spec, tmp_path / "d", workers=1, progress=False)
    make_report(tmp_path / "d", tmp_path / "r", animate=False)
    out = tmp_path / "r"
    assert (out / "robustness-comm-loss.png").exists()
    t = pd.read_csv(out / "robustness-comm-loss.csv")
    bits = t[t["metric"] == "comm_cost_bits"].set_index(["selector", "level"])["mean"]
    assert bits[("nf", 0.5)] < bits[("nf", 0.0)] and bits[("cu-lvp", 0.5)] < bits[("cu-lvp", 0.0)]
    assert set(pd.read_csv(out / "robustness-comm-loss-composite.csv")["level"]) == {0.0, 0.5}
    assert "Robustness" in (out / "index.html").read_text()
