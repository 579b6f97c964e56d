"""Every plugin's parameters from the command line and in studies (issue 12, item 5):
``--param PLUGIN.NAME=VALUE`` and ``KIND.NAME=VALUE`` for any kind, ``--partitioner`` and ``--comm``
as sweep axes, a dataset column per parameter, the same mazes and starts across them, datasets
written before all this still readable and resumable."""

import json

import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from mazex.cli.app import app
from mazex.core import ExperimentConfig, run_batch
from mazex.core.study import SweepSpec, rep_seed, run_sweep
from mazex.core.study.plan import resolve
from mazex.core.study.stats import with_methods
from mazex.core.study.sweep import load_runs

runner = CliRunner()


def run_json(*args):
    r = runner.invoke(app, ["run", "--json", "--size", "15", "--seed", "3", *args])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_comm_parameter_reaches_the_run_and_the_json():
    row = run_json("--selector", "nf", "--comm", "broadcast", "--param", "broadcast.range=1")
    assert row["comm_params"] == {"range": 1} and row["partitioner_params"] == {}
    assert row["params"] == {"tie_order": "set", "path_order": "ulrd"}
    want = run_batch(ExperimentConfig(selector="nf", size=15, comm_params={"range": 1}), [3])[0]
    default = run_batch(ExperimentConfig(selector="nf", size=15), [3])[0]
    for key in ("rounds", "exploration_cost", "comm_cost_bits", "coverage_curve"):
        assert row[key] == want[key]
    # range 1 against the default 15 // 4 = 3: fewer pairs in range, fewer bits
    assert row["comm_cost_bits"] < default["comm_cost_bits"]
    assert default["comm_params"] == {"range": 0}
    # KIND.NAME names the run's plugin of that kind; NAME alone stays the selector's
    assert run_json("--selector", "nf", "--param", "comm.range=1")["comm_cost_bits"] == row["comm_cost_bits"]
    assert run_json("--selector", "nf", "--param", "tie_order=row-major")["params"]["tie_order"] == "row-major"
    assert run_json("--selector", "nf", "--param", "nf.tie_order=row-major")["params"]["tie_order"] == "row-major"


def test_summary_names_the_comm_parameters():
    r = runner.invoke(app, ["run", "--selector", "nf", "--size", "9", "--param", "broadcast.range=2"])
    assert r.exit_code == 0 and "comm broadcast (range=2)" in r.stdout


@pytest.mark.parametrize("param,needle", [
    ("range=3", "selector 'nf' has no parameter 'range' (valid: tie_order, path_order); comm "
                "'broadcast' does: --param broadcast.range=VALUE"),
    ("broadcast.rnage=3", "comm 'broadcast' has no parameter 'rnage' (valid: range)"),
    ("broadcast.range=-1", "parameter 'range' must be at least 0"),
    ("nope.x=1", "'nope' is neither an installed plugin"),
    ("cu-lvp.lambda=0.3", "selector 'cu-lvp' is not the run's --selector (nf)"),
    ("comm.nothing=1", "comm 'broadcast' has no parameter 'nothing'"),
    (".x=1", "--param needs NAME=VALUE or PLUGIN.NAME=VALUE"),
])
def test_bad_plugin_parameters_are_one_line_exit_2(param, needle):
    r = runner.invoke(app, ["run", "--selector", "nf", "--size", "9", "--param", param])
    assert r.exit_code == 2
    assert "Traceback" not in r.output and len(r.stderr.strip().splitlines()) == 1
    assert needle in r.stderr, r.stderr


SPEC = dict(selectors=("nf", "cu-lvp"), agents=(2,), sizes=(9,), obstacle_probs=(0.85,), reps=2)


def test_partitioner_and_comm_parameters_are_sweep_axes(tmp_path):
    spec = SweepSpec(**SPEC, partitioner="voronoi,none", params=(("broadcast.range", ("1", "4")),))
    result = run_sweep(spec, tmp_path / "s", workers=1, progress=False)
    assert result.total == 2 * 2 * 2 * 2 and result.failed == 0
    df = pd.read_parquet(tmp_path / "s")
    assert set(zip(df["partitioner"], df["param_comm_range"])) == {
        ("voronoi", 1), ("voronoi", 4), ("none", 1), ("none", 4)}
    assert set(df["comm_params"]) == {'{"range": 1}', '{"range": 4}'}
    assert set(df["partitioner_params"]) == {"{}"}
    # common random numbers: rep r has one seed whatever the selector, partitioner or range
    per_rep = df.groupby("rep")["seed"]
    assert (per_rep.nunique() == 1).all()
    assert set(df["seed"]) == {rep_seed(0, 9, 0.85, 2, r) for r in range(2)}
    # every row is the run the API gives for its configuration and seed
    for _, r in df.iterrows():
        config = ExperimentConfig(selector=r["selector"], partitioner=r["partitioner"],
                                  comm=r["comm"], agents=2, size=9,
                                  selector_params=json.loads(r["params"]),
                                  comm_params=json.loads(r["comm_params"]))
        want = run_batch(config, [int(r["seed"])])[0]
        assert (want["rounds"], want["comm_cost_bits"]) == (r["rounds"], r["comm_cost_bits"])
    # the range changes the bits somewhere (it is not ignored)
    bits = df.groupby("param_comm_range")["comm_cost_bits"].sum()
    assert bits[1] < bits[4]
    methods = set(with_methods(df)["method"])
    assert "cu-lvp | none | broadcast[range=1]" in methods and len(methods) == 8


def test_sweep_command_takes_comma_lists_of_comm_and_partitioner(tmp_path):
    out = tmp_path / "c"
    r = runner.invoke(app, ["-q", "sweep", "--selector", "nf", "--partitioner", "voronoi,none",
                            "--comm", "broadcast", "--param", "comm.range=2,3", "--agents", "2",
                            "--size", "9", "--obstacle-prob", "0.85", "--reps", "1", "--workers", "1",
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "4 runs" in r.stdout
    bad = runner.invoke(app, ["sweep", "--selector", "nf", "--param", "range=2", "--agents", "2",
                              "--size", "9", "--reps", "1", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 2
    assert "no selector in --selector takes parameter 'range'; comm 'broadcast' does" in bad.stderr
    bad = runner.invoke(app, ["sweep", "--selector", "nf", "--comm", "broadcast,nope", "--agents", "2",
                              "--size", "9", "--reps", "1", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 2 and "unknown comm 'nope'" in bad.stderr


def test_cell_keys_of_default_sweeps_are_unchanged():
    """Pinned from the code before comm models and partitioners were axes: a dataset written then
    resumes without running anything again."""
    plan = resolve(SweepSpec(**SPEC, partitioner="none"))
    assert [c.key(plan.base) for c in plan.cells] == ["2ec4fa2c079a2e96", "365b8a1d68aeca8b"]
    plan = resolve(SweepSpec(selectors=("nf",), agents=(2,), sizes=(9,), obstacle_probs=(0.85,),
                             reps=2, round_cap=50))
    assert [c.key(plan.base) for c in plan.cells] == ["9e86ce6ad82992c1"]
    # the default parameter value named explicitly is the same cell
    explicit = resolve(SweepSpec(**SPEC, partitioner="none", params=(("broadcast.range", ("0",)),)))
    assert [c.key(explicit.base) for c in explicit.cells] == ["2ec4fa2c079a2e96", "365b8a1d68aeca8b"]


def test_an_old_dataset_reads_and_resumes(tmp_path):
    out = tmp_path / "old"
    spec = SweepSpec(**SPEC)
    run_sweep(spec, out, workers=1, progress=False)
    # make it look as the code before wrote it: no *_params columns, partitioner and comm in
    # the manifest's base
    for part in out.glob("part-*.parquet"):
        table = pq.read_table(part)
        pq.write_table(table.drop(["partitioner_params", "comm_params"]), part)
    manifest = json.loads((out / "_sweep.json").read_text())
    manifest["base"].update(partitioner="voronoi", comm="broadcast")
    (out / "_sweep.json").write_text(json.dumps(manifest))
    old = pd.read_parquet(out)
    assert "comm_params" not in old
    runs = load_runs(out, resolve(spec))
    assert len(runs) == 4 and set(runs["comm_params"]) == {'{"range": 0}'}
    again = run_sweep(spec, out, workers=1, progress=False)
    assert (again.skipped, again.ran) == (4, 0)
    assert set(pd.read_parquet(out)["comm_params"].isna()) == {True}  # migrated as nulls
    # and it grows by a comm parameter axis
    more = run_sweep(SweepSpec(**SPEC, params=(("broadcast.range", ("0", "2")),)), out, workers=1,
                     progress=False)
    assert (more.skipped, more.ran) == (4, 4)
