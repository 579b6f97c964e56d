"""Tests that can fail (issue 13, item 7): a calibration smoke test, a pinned rep_seed, hand-worked
metrics, the fused path against the step path over the model options at 15-20 agents, and the
store's refusals."""

import csv
import fcntl
import json
import math
import os
from importlib import resources

import numpy as np
import pytest

from mazex.core import ExperimentConfig, ExploreError, ModelOptions, run_batch
from mazex.core.engine import State
from mazex.core.metrics import run_metrics
from mazex.core.study import SweepSpec, rep_seed, run_sweep

from test_fused import _pair


# --------------------------------------------------------------------------- calibration
def reference_rows():
    text = resources.files("mazex.core").joinpath("data/reference-15.csv").read_text()
    return list(csv.DictReader(text.splitlines()))


CALIBRATION_RUNS = 50
CALIBRATED = ("rounds", "exploration_cost", "comm_cost_bits")


@pytest.mark.parametrize("selector", ["nf", "cu-mnm", "cu-jgr", "cu-bso", "hedac", "cu-lvp"])
def test_calibration_smoke_within_three_standard_errors(selector):
    """50 seeded runs a row of the reference's published 15x15 table (500 runs a row there; the
    packaged copy ``mazex/core/data/reference-15.csv``): every mean within 3 standard errors of
    the difference under the reference's spread, ``sd_ref * sqrt(1 / 500 + 1 / 50)`` (50 runs of
    a zero-inflated metric such as 2 agents' communication estimate their own spread poorly)."""
    rows = [r for r in reference_rows() if r["selector"] == selector]
    assert len(rows) == 12
    for k, row in enumerate(rows):
        cfg = ExperimentConfig(selector=selector, agents=int(row["agents"]), size=int(row["size"]),
                               obstacle_prob=float(row["obstacle_prob"]))
        res = run_batch(cfg, [1000 * k + r for r in range(CALIBRATION_RUNS)])
        for m in CALIBRATED:
            ours = np.array([r[m] for r in res], dtype=float)
            ref_mean, ref_sd = float(row[f"{m}_mean"]), float(row[f"{m}_std"])
            se = ref_sd * math.sqrt(1 / int(row["reps"]) + 1 / len(ours))
            diff = ours.mean() - ref_mean
            assert abs(diff) <= 3 * se or (se == 0 and diff == 0), (selector, row["agents"],
                                                                   row["obstacle_prob"], m, diff, se)


def test_the_packaged_reference_is_the_published_table():
    rows = reference_rows()
    assert len(rows) == 72 and {r["reps"] for r in rows} == {"500"}
    first = rows[0]
    assert (first["selector"], first["agents"], first["rounds_mean"]) == ("cu-bso", "1", "57.696")


# --------------------------------------------------------------------------- pinned values
def test_rep_seed_is_pinned():
    # a SeedSequence over (seed, size, round(p * 1e6), agents, rep): changing it changes every study
    assert rep_seed(0, 30, 0.85, 4, 0) == 635923408
    assert rep_seed(7, 15, 0.15, 2, 499) == 1271473669


# --------------------------------------------------------------------------- metrics by hand
def hand_state():
    """One run, 2 agents, a 1x8 corridor: interior cells (1, 1)..(1, 8); the truth has a wall at
    (1, 8). The central map knows cells 1-6 (cell 5 wrongly as a wall), agent 0 knows 1-4, agent 1
    knows 3-6; moves 3 and 6; coverage after each round 0.5, 0.625, 0.75, 0.75."""
    H, W = 3, 10
    truth = np.ones((1, H, W), dtype=np.int8)
    truth[0, 1, 1:8] = 0
    known = np.full((1, 2, H, W), -1, dtype=np.int8)
    known[0, 0, 1, 1:5] = 0
    known[0, 1, 1, 3:7] = 0
    central = np.full((1, H, W), -1, dtype=np.int8)
    central[0, 1, 1:7] = 0
    central[0, 1, 5] = 1  # an error: free in the truth
    central[0, 1, 2] = 2  # an agent mark counts as free
    target = np.zeros((1, H, W), dtype=bool)
    target[0, 1, 1:9] = True
    zeros = np.zeros(1)
    return State(truth=truth, known=known, central=central, pos=np.zeros((1, 2, 2), np.int32),
                 goal=np.zeros((1, 2, 2), np.int32), region=np.zeros((1, 2, H, W), bool),
                 owner=np.zeros((1, H, W), np.int16), steps_off=np.zeros((1, 2, H, W), np.int32),
                 moves=np.array([[3, 6]]), comm_bits=np.array([40]), rounds=np.array([4]),
                 idle_rounds=np.zeros(1, np.int32), active=np.zeros(1, bool),
                 completed=np.zeros(1, bool), coverage=[np.array([c]) for c in (0.5, 0.625, 0.75, 0.75)],
                 target=target, step_seconds=np.array([0.8]), total_seconds=np.array([1.0]))


def test_metrics_worked_out_by_hand():
    m = run_metrics(hand_state(), 0, 2)
    # known 6 of 8 target cells; cost 9
    assert m["exploration_cost"] == 9 and m["exploration_efficiency"] == pytest.approx(6 / 9)
    # overlap: (4 + 4) cells known by the agents over 6 known centrally, minus 1
    assert m["overlap"] == pytest.approx(8 / 6 - 1)
    # distance balance: fewest over most moves
    assert m["distance_balance"] == pytest.approx(3 / 6)
    # never 90%: None; 99%: None; 75% reached at round 3
    assert m["rounds_to_90"] is None and m["rounds_to_99"] is None
    # map quality, SPEC 7: (known - errors) / cells; errors: cell 5 (a wall, free in truth), and
    # the unknown cells 7 (free: unknown counts as wall, an error) and 8 (a wall: no error)
    assert m["map_quality"] == pytest.approx((6 - 2) / 8)
    assert m["exploration_time"] == pytest.approx(0.8 / (4 * 2) * 4)


def test_rounds_to_90_and_99_by_hand():
    s = hand_state()
    s.coverage = [np.array([c]) for c in (0.5, 0.9, 0.95, 0.99)]
    m = run_metrics(s, 0, 2)
    assert (m["rounds_to_90"], m["rounds_to_99"]) == (2, 4)


def test_map_quality_is_negative_when_many_free_cells_stay_unknown():
    """Faithful to SPEC 7 and the paper's (M - A(mapError)) / P with unknown read as wall: every
    unknown free cell is an error while adding nothing to M, so a run stopped early can score
    below 0. Here 2 cells known, 6 unknown of which 5 are free: (2 - 5) / 8."""
    s = hand_state()
    s.central[0, 1, 3:7] = -1  # the central map knows only cells 1 and 2
    m = run_metrics(s, 0, 2)
    assert m["map_quality"] == pytest.approx((2 - 5) / 8) and m["map_quality"] < 0
    stopped = run_batch(ExperimentConfig(selector="nf", agents=1, size=15,
                                         options=ModelOptions(round_cap=1)), [0])[0]
    assert stopped["map_quality"] < 0 and not stopped["completed"]


# --------------------------------------------------------------------------- fused = step
OPTION_CASES = [
    ("nf", 15, {}, dict(view_range=1)),
    ("cu-lvp", 20, {}, dict(view_range=3)),
    ("cu-jgr", 15, {}, dict(revisit_limit=None)),
    ("cu-bso", 15, {}, dict(revisit_limit=1)),
    ("nf", 20, {}, dict(round_cap=25)),
    ("cu-lvp", 15, {}, dict(stop_when_idle=False, round_cap=80)),
    ("hedac", 15, {}, dict(view_range=3, revisit_limit=2)),
    ("cu-mnm", 15, {"path_order": "durl"}, {}),
    ("cu-mnm", 20, {"path_order": "random"}, dict(view_range=1)),
    ("nf", 15, {}, dict(comm_range=3)),
    ("hedac", 20, {}, dict(comm_range=40)),
]


@pytest.mark.parametrize("selector,agents,params,options", OPTION_CASES,
                         ids=[f"{c[0]}-{c[1]}-{'-'.join(f'{k}={v}' for k, v in {**c[2], **c[3]}.items())}"
                              for c in OPTION_CASES])
def test_fused_equals_step_over_the_model_options(selector, agents, params, options):
    options = dict(options)
    comm = {"range": options.pop("comm_range")} if "comm_range" in options else {}
    config = ExperimentConfig(selector=selector, agents=agents, size=30, obstacle_prob=0.85,
                              selector_params=params, comm_params=comm, options=ModelOptions(**options))
    fused, plain = _pair(config, [5, 6])
    assert fused == plain
    if "round_cap" in options:
        assert all(r["rounds"] <= options["round_cap"] for r in fused)


# --------------------------------------------------------------------------- the store refuses
SPEC = SweepSpec(selectors=("nf",), agents=(1,), sizes=(9,), obstacle_probs=(0.85,), reps=2)


def test_a_locked_directory_is_refused(tmp_path):
    out = tmp_path / "s"
    run_sweep(SPEC, out, workers=1)
    fd = os.open(out / ".lock", os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another sweep holds it
        with pytest.raises(ExploreError, match=f"another sweep is writing to {out}"):
            run_sweep(SPEC, out, workers=1)
    finally:
        os.close(fd)
    assert run_sweep(SPEC, out, workers=1).skipped == 2  # released: fine again


@pytest.mark.parametrize("change,needle", [
    (dict(view_range=3), "view_range 2 (now 3)"),
    (dict(seed=4), "seed 0 (now 4)"),
])
def test_a_directory_of_another_sweep_is_refused(tmp_path, change, needle):
    out = tmp_path / "s"
    run_sweep(SPEC, out, workers=1)
    from dataclasses import replace

    with pytest.raises(ExploreError, match="holds a sweep with") as err:
        run_sweep(replace(SPEC, **change), out, workers=1)
    assert needle in str(err.value) and "use another --out" in str(err.value)


def test_another_comm_or_partitioner_grows_the_directory(tmp_path, registry):
    """Partitioners and comm models are axes of a sweep (issue 12): a directory takes more of
    them, the old runs kept, the new ones on the same seeds."""
    from mazex.core.plugins import Entry

    out = tmp_path / "s"
    first = run_sweep(SPEC, out, workers=1)
    base = registry.get("comm", "broadcast").cls
    registry.entries["comm"]["radio"] = Entry("comm", "radio", type("Radio", (base,), {"name": "radio"}),
                                              "test", "0")
    try:
        from dataclasses import replace

        more = run_sweep(replace(SPEC, comm="broadcast,radio"), out, workers=1, registry=registry)
        assert (more.skipped, more.ran) == (first.total, first.total)
        part = run_sweep(replace(SPEC, partitioner="none"), out, workers=1)
        assert (part.skipped, part.ran) == (0, first.total)
    finally:
        del registry.entries["comm"]["radio"]
    import pandas as pd

    df = pd.read_parquet(out)
    assert set(zip(df["partitioner"], df["comm"])) == {("voronoi", "broadcast"), ("voronoi", "radio"),
                                                       ("none", "broadcast")}
    assert (df.groupby("rep")["seed"].nunique() == 1).all()


def test_a_corrupt_manifest_is_refused(tmp_path):
    out = tmp_path / "s"
    run_sweep(SPEC, out, workers=1)
    (out / "_sweep.json").write_text('{"format": 1, "base": ')
    with pytest.raises(ExploreError, match="_sweep.json is not a sweep manifest"):
        run_sweep(SPEC, out, workers=1)
