"""Studies: sweeps (common random numbers, resume after SIGKILL, local and Dask executors, failing
plugins), the report, tune, the composite index and Copeland scores worked out by hand."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mazex.cli.app import app
from mazex.core import ExperimentConfig, run_batch
from mazex.core.study import (SweepSpec, TIMING_COLUMNS, composite_index, copeland, make_report,
                              rep_seed, run_sweep)
from mazex.core.study.stats import cell_means, with_methods

EXPLORE = str(Path(sys.executable).with_name("explore"))
KEYS = ["selector", "params", "size", "obstacle_prob", "agents", "rep"]
SMALL = ["--selector", "nf,cu-lvp", "--agents", "1,2", "--size", "9", "--obstacle-prob", "0.85,0.15",
         "--reps", "3"]
runner = CliRunner()


def env1(**extra):
    return dict(os.environ, MAZEX_THREADS="1", **extra)


def explore(*args, env=None, timeout=180):
    return subprocess.run([EXPLORE, *args], capture_output=True, text=True, env=env or env1(),
                          timeout=timeout)


def canonical(df: pd.DataFrame) -> pd.DataFrame:
    """Without the timing columns, in a fixed order, lists as tuples."""
    df = df.drop(columns=list(TIMING_COLUMNS)).sort_values(KEYS).reset_index(drop=True)
    for col in ("agent_distance", "coverage_curve"):
        df[col] = df[col].map(lambda v: tuple(v) if v is not None else None)
    return df


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """2 selectors x 2 agent counts x 2 obstacle probabilities x 3 reps on 2 spawned workers."""
    out = tmp_path_factory.mktemp("study") / "local"
    r = explore("sweep", *SMALL, "--workers", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "24 runs" in r.stdout
    # off a terminal: plain progress lines (here only the final one), never a redrawn bar
    assert "sweep: 24/24 runs" in r.stderr and "\r" not in r.stderr
    return out


def test_dataset_reads_with_pandas_and_has_the_run_keys(local_sweep):
    df = pd.read_parquet(local_sweep)
    assert len(df) == 24 and not df.duplicated(KEYS).any()
    one = explore("run", "--selector", "nf", "--size", "9", "--agents", "2", "--json")
    expected = set(json.loads(one.stdout)) | {"rep", "error", "param_lambda", "param_tie_order"}
    assert expected <= set(df.columns)
    assert df["error"].isna().all() and df["completed"].all()
    assert set(df.loc[df["selector"] == "cu-lvp", "param_lambda"]) == {0.2}
    assert df.loc[df["selector"] == "nf", "param_lambda"].isna().all()
    assert isinstance(df["coverage_curve"].iloc[0][-1], float)


def test_reps_share_seeds_across_selectors(local_sweep):
    df = pd.read_parquet(local_sweep)
    per_rep = df.groupby(["size", "obstacle_prob", "agents", "rep"])["seed"]
    assert (per_rep.nunique() == 1).all() and (per_rep.size() == 2).all()
    for (size, p, a, rep), seed in per_rep.first().items():
        assert seed == rep_seed(0, size, p, a, rep)
    assert df.groupby(["size", "obstacle_prob", "agents"])["seed"].nunique().eq(3).all()
    assert len({rep_seed(s, 9, 0.85, 2, 0) for s in range(5)}) == 5
    assert rep_seed(0, 9, 0.85, 2, 0) != rep_seed(0, 9, 0.15, 2, 0) != rep_seed(0, 11, 0.15, 2, 0)
    # a row is exactly the run of its seed
    row = df[(df["selector"] == "cu-lvp") & (df["agents"] == 2) & (df["rep"] == 1)].iloc[0]
    again = run_batch(ExperimentConfig(selector="cu-lvp", agents=2, size=9,
                                       obstacle_prob=float(row["obstacle_prob"])), [int(row["seed"])])[0]
    for key in ("rounds", "exploration_cost", "comm_cost_bits", "map_quality", "agent_distance"):
        assert np.array_equal(np.asarray(row[key]), np.asarray(again[key])), key


def test_same_command_again_skips_every_finished_run(local_sweep):
    before = sorted(p.name for p in local_sweep.iterdir())
    r = explore("sweep", *SMALL, "--workers", "1", "--out", str(local_sweep))
    assert r.returncode == 0 and "24 already done, 0 run now" in r.stdout
    assert sorted(p.name for p in local_sweep.iterdir()) == before


def test_dask_executor_matches_the_local_one(local_sweep, tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        r = explore("sweep", *SMALL, "--executor", "dask", "--scheduler", address, "--out", str(out))
    assert r.returncode == 0, r.stderr
    pd.testing.assert_frame_equal(canonical(pd.read_parquet(out)),
                                  canonical(pd.read_parquet(local_sweep)))


def test_sigkill_midway_then_resume_equals_an_uninterrupted_sweep(tmp_path):
    args = ["sweep", "--selector", "nf,cu-lvp,cu-mnm", "--agents", "1,2", "--size", "9",
            "--obstacle-prob", "0.85,0.15", "--reps", "6", "--workers", "1"]
    killed = tmp_path / "killed"
    proc = subprocess.Popen([EXPLORE, *args, "--chunk", "1", "--out", str(killed)], env=env1(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not (killed.is_dir() and any(p.name.startswith("part-") for p in killed.iterdir())):
            assert proc.poll() is None, "the sweep ended before writing its first chunk"
            assert time.monotonic() < deadline
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    partial = pd.read_parquet(killed)  # whatever is visible is whole
    assert 1 <= len(partial) < 72 and not partial.duplicated(KEYS).any()
    r = explore(*args, "--out", str(killed))
    assert r.returncode == 0, r.stderr
    assert f"{len(partial)} already done, {72 - len(partial)} run now" in r.stdout
    whole = tmp_path / "whole"
    assert explore(*args, "--chunk", "4", "--out", str(whole)).returncode == 0
    resumed = pd.read_parquet(killed)
    assert len(resumed) == 72 and not resumed.duplicated(KEYS).any()
    pd.testing.assert_frame_equal(canonical(resumed), canonical(pd.read_parquet(whole)))
    assert not [p for p in killed.iterdir() if p.name.startswith(".tmp-")]


# --------------------------------------------------------------------------- failing plugins
BOOM = textwrap.dedent('''
    import numpy as np
    from mazex.core import hookimpl
    from mazex.plugins.nf import NearestFrontier


    def refuses(start):
        """The runs this selector fails on: agent 0 starts on a cell with (31 r + c) % 3 == 0."""
        return (start[..., 0] * 31 + start[..., 1]) % 3 == 0


    class Boom(NearestFrontier):
        name = "boom"
        aliases = ()
        summary = "nf that raises on some mazes (a test plugin)"

        def __init__(self, **params):
            super().__init__(**params)
            self.first = True

        def select(self, ctx):
            if self.first:  # every agent is still on its start
                self.first = False
                if refuses(np.asarray(ctx.pos)[:, 0, :]).any():
                    raise RuntimeError("boom: this selector refuses the start")
            return super().select(ctx)


    @hookimpl
    def register_goal_selectors(register):
        register(Boom)
''')


def expected_failures(size, probs, agents, reps):
    from mazex.core import make_run

    ns = {}
    exec(BOOM, ns)
    return sum(bool(ns["refuses"](make_run(rep_seed(0, size, p, a, r), size, p, a)[1][0]))
               for p in probs for a in agents for r in range(reps))


def test_a_raising_plugin_is_recorded_not_fatal(tmp_path):
    site = tmp_path / "site"
    (site / "mazex_boom-0.1.dist-info").mkdir(parents=True)
    (site / "mazex_boom.py").write_text(BOOM)
    (site / "mazex_boom-0.1.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: mazex-boom\nVersion: 0.1\n")
    (site / "mazex_boom-0.1.dist-info" / "entry_points.txt").write_text("[mazex]\nboom = mazex_boom\n")
    out = tmp_path / "boom"
    r = explore("sweep", "--selector", "nf,boom", "--agents", "1,2", "--size", "9",
                "--obstacle-prob", "0.85", "--reps", "6", "--workers", "1", "--out", str(out),
                env=env1(PYTHONPATH=str(site)))
    n_failed = expected_failures(9, [0.85], [1, 2], 6)
    assert 0 < n_failed < 12
    assert r.returncode == 1
    errors = [line for line in r.stderr.splitlines() if line.startswith("error:")]  # (Taichi's banner)
    assert len(errors) == 1 and errors[0].startswith(f"error: {n_failed} of 24 runs failed"), r.stderr
    assert "Traceback" not in r.stderr
    df = pd.read_parquet(out)
    assert len(df) == 24
    bad = df[df["error"].notna()]
    assert len(bad) == n_failed and set(bad["selector"]) == {"boom"}
    assert (~bad["completed"]).all() and bad["error"].str.contains("boom: this selector refuses").all()
    assert bad["rounds"].isna().all()
    good = df[(df["selector"] == "boom") & df["error"].isna()]
    assert good["completed"].all() and len(good) == 12 - n_failed
    # the report leaves the failed runs out of its statistics and says how many there were
    report = tmp_path / "report"
    res = make_report(out, report, baseline="nf", animate=False)
    assert res.failed == n_failed
    summary = pd.read_csv(report / "summary.csv")
    n = summary[(summary["selector"] == "boom") & (summary["metric"] == "rounds")]["n"].sum()
    assert n == 12 - n_failed


def test_runtime_registered_selector_in_process(tmp_path, registry):
    from mazex.core.plugins import Entry, build_registry

    ns = {}
    exec(BOOM, ns)
    reg = build_registry()
    reg.entries["selector"]["boom"] = Entry("selector", "boom", ns["Boom"], "test", "0")
    reg.primary["selector"].append("boom")
    spec = SweepSpec(selectors=("boom",), agents=(2,), sizes=(9,), obstacle_probs=(0.15,), reps=6)
    result = run_sweep(spec, tmp_path / "rt", workers=1, registry=reg, progress=False)
    assert result.failed == expected_failures(9, [0.15], [2], 6) and result.ran == 6


def test_a_sweep_grows_with_new_reps_and_selectors(tmp_path):
    from mazex.core import ExploreError

    out = tmp_path / "grow"
    small = SweepSpec(selectors=("nf",), agents=(1,), sizes=(9,), obstacle_probs=(0.85,), reps=2)
    assert run_sweep(small, out, workers=1, progress=False).ran == 2
    first = pd.read_parquet(out)
    assert "param_lambda" not in first.columns
    bigger = SweepSpec(selectors=("nf", "cu-lvp"), agents=(1,), sizes=(9,), obstacle_probs=(0.85,),
                       reps=3, params=(("lambda", ("0.5",)),))
    result = run_sweep(bigger, out, workers=1, progress=False)
    assert (result.total, result.skipped, result.ran) == (6, 2, 4)
    df = pd.read_parquet(out)  # the old files got the new parameter column
    assert len(df) == 6 and set(df.loc[df["selector"] == "cu-lvp", "param_lambda"]) == {0.5}
    pd.testing.assert_frame_equal(canonical(df[df["selector"] == "nf"].head(2)[first.columns]),
                                  canonical(first))
    with pytest.raises(ExploreError, match="seed 0"):
        run_sweep(SweepSpec(selectors=("nf",), agents=(1,), sizes=(9,), obstacle_probs=(0.85,),
                            reps=1, seed=1), out, workers=1)
    with pytest.raises(ExploreError, match="inside the dataset"):
        make_report(out, out / "report")


def test_progress_bar_shows_runs_rate_and_eta():
    import io

    from mazex.core.study.progress import Progress

    off = io.StringIO()
    bar = Progress(10, stream=off, enabled=False)
    bar.update(5)
    bar.close()
    assert off.getvalue() == ""
    log = io.StringIO()  # not a terminal: a plain line every line_every seconds and at the end
    bar = Progress(10, stream=log, line_every=0.0)
    bar.update(5)
    bar.update(5)
    bar.close()
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("sweep: 5/10 runs") and "(50%," in lines[0]
    assert lines[-1].startswith("sweep: 10/10 runs") and "\r" not in log.getvalue()
    log = io.StringIO()
    bar = Progress(10, stream=log)  # default: no line before 10 s have passed, then the last one
    bar.update(5)
    assert log.getvalue() == ""
    tty = io.StringIO()
    bar = Progress(10, stream=tty, enabled=True)
    bar.update(10)
    bar.close()
    assert "10/10 runs" in tty.getvalue() and "runs/s" in tty.getvalue() and "ETA" in tty.getvalue()


# --------------------------------------------------------------------------- report and tune
def test_report_files_and_tables_agree_with_the_dataset(local_sweep, tmp_path, monkeypatch):
    import types

    from PIL import Image

    def animate_run(config, seed, path, max_bytes=None):
        assert max_bytes is not None and max_bytes <= 1_000_000  # report GIFs stay small
        Image.new("RGB", (8, 8), (seed % 255, 0, 0)).save(path, save_all=True, append_images=[
            Image.new("RGB", (8, 8), (0, 255, 0))])
        calls.append((config.selector, config.agents, config.size, seed))
        return 2

    calls = []
    monkeypatch.setitem(sys.modules, "mazex.core.animate", types.SimpleNamespace(animate_run=animate_run))
    out = tmp_path / "report"
    r = runner.invoke(app, ["report", str(local_sweep), "--out", str(out), "--baseline", "nf"])
    assert r.exit_code == 0, r.output
    for name in ("summary.csv", "summary.md", "metrics.png", "composite.csv", "composite.md",
                 "composite.png", "paired.csv", "paired.md", "index.html", "anim-nf.gif",
                 "anim-cu-lvp.gif"):
        assert (out / name).stat().st_size > 0, name
    df = pd.read_parquet(local_sweep)
    # summary: means, stds and the 95% interval (Student t) per cell, worked out from the runs
    from scipy import stats as st

    summary = pd.read_csv(out / "summary.csv")
    for metric in ("rounds", "exploration_cost", "comm_cost_bits", "exploration_efficiency"):
        mine = df.groupby(["selector", "size", "obstacle_prob", "agents"])[metric].agg(["mean", "std", "count"])
        theirs = summary[summary["metric"] == metric].set_index(["selector", "size", "obstacle_prob", "agents"])
        assert np.allclose(theirs.loc[mine.index, "mean"], mine["mean"])
        assert np.allclose(theirs.loc[mine.index, "std"], mine["std"])
        half = st.t.ppf(0.975, mine["count"] - 1) * mine["std"] / np.sqrt(mine["count"])
        assert np.allclose(theirs.loc[mine.index, "ci_high"] - theirs.loc[mine.index, "mean"], half)
        assert np.allclose(theirs.loc[mine.index, "mean"] - theirs.loc[mine.index, "ci_low"], half)
    # composite (default: time left out): per cell and metric the lower mean (higher for
    # efficiency) gets 2 points, the other 1, equal means 1.5 each; the score is their sum
    comp = pd.read_csv(out / "composite.csv")
    assert list(comp.columns[:5]) == ["size", "obstacle_prob", "agents", "selector", "score"]
    assert len(comp) == 8 and "rank_exploration_time" not in comp
    means = df.groupby(["obstacle_prob", "agents", "selector"])[
        ["rounds", "exploration_cost", "exploration_efficiency", "comm_cost_bits", "exploration_time"]].mean()

    def points(metrics):
        out = {}
        for (p, a), g in means.groupby(level=[0, 1]):
            for sel in ("nf", "cu-lvp"):
                other = "cu-lvp" if sel == "nf" else "nf"
                total = 0.0
                for m in metrics:
                    mine_v, their_v = g.loc[(p, a, sel), m], g.loc[(p, a, other), m]
                    better = mine_v > their_v if m == "exploration_efficiency" else mine_v < their_v
                    total += 1.5 if mine_v == their_v else (2 if better else 1)
                out[(p, a, sel)] = total
        return out

    default = points(["rounds", "exploration_cost", "exploration_efficiency", "comm_cost_bits"])
    assert comp.set_index(["obstacle_prob", "agents", "selector"])["score"].to_dict() == default
    paper = pd.read_csv(out / "composite-paper.csv")  # the paper's strict definition, time included
    assert paper.set_index(["obstacle_prob", "agents", "selector"])["score"].to_dict() == points(
        ["exploration_time", "rounds", "exploration_cost", "exploration_efficiency", "comm_cost_bits"])
    page = (out / "index.html").read_text()
    assert "This is the default" in page and "composite-paper.csv" in page
    # paired: differences on the same rep, and the Wilcoxon p-value of those differences
    paired = pd.read_csv(out / "paired.csv")
    a = df[(df["agents"] == 2) & (df["obstacle_prob"] == 0.15)].pivot(index="rep", columns="selector",
                                                                       values="exploration_cost")
    cell = paired[(paired["agents"] == 2) & (paired["obstacle_prob"] == 0.15) &
                  (paired["metric"] == "exploration_cost")]
    d = (a["cu-lvp"] - a["nf"]).to_numpy()
    assert cell["mean_diff"].item() == pytest.approx(d.mean())
    expected_p = 1.0 if not d.any() else st.wilcoxon(d, zero_method="wilcox").pvalue
    assert cell["p_wilcoxon"].item() == pytest.approx(expected_p)
    # the page: local files only, the animations on one maze, side by side
    page = (out / "index.html").read_text()
    assert "http://" not in page and "https://" not in page and "<script" not in page
    import re
    for ref in re.findall(r'(?:src|href)="([^"]+)"', page):
        assert (out / ref).is_file(), ref
    assert 'class="anims"' in page and "anim-nf.gif" in page and "anim-cu-lvp.gif" in page
    assert 'href="composite.md"' in page and 'href="summary.md"' in page
    assert len({c[1:] for c in calls}) == 1 and {c[0] for c in calls} == {"nf", "cu-lvp"}


def test_report_without_the_animation_module_says_so(local_sweep, monkeypatch):
    from mazex.core.study.report import animations

    monkeypatch.setitem(sys.modules, "mazex.core.animate", None)
    df = with_methods(pd.read_parquet(local_sweep))
    made, note = animations(df, ["nf"], Path("/nonexistent"))
    assert made == [] and "not installed" in note


TUNE = ["tune", "--selector", "cu-lvp", "--param", "lambda=0,0.8", "--size", "9", "--agents", "1,2",
        "--obstacle-prob", "0.85", "--reps", "2", "--workers", "1"]


def copeland_by_hand(df, metrics):
    """lambda=0's Copeland score against lambda=0.8: +1 per (agents, metric) with a better mean."""
    means = df.groupby(["agents", "param_lambda"])[metrics].mean()
    score = 0
    for a in sorted(df["agents"].unique()):
        for m in metrics:
            x, y = means.loc[(a, 0.0), m], means.loc[(a, 0.8), m]
            if x != y:
                score += 1 if ((x > y) == (m == "exploration_efficiency")) else -1
    return score


FOUR = ["rounds", "exploration_cost", "exploration_efficiency", "comm_cost_bits"]


def test_tune_sweeps_values_and_ranks_them_by_copeland(tmp_path):
    out = tmp_path / "tune"
    r = runner.invoke(app, [*TUNE, "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "the paper's strict definition" in r.stdout
    df = pd.read_parquet(out)  # the _tune folder is not part of the dataset
    assert len(df) == 8 and set(df["param_lambda"]) == {0.0, 0.8}
    table = pd.read_csv(out / "_tune" / "copeland.csv").set_index("selector")
    assert set(table.index) == {"cu-lvp[lambda=0]", "cu-lvp[lambda=0.8]"}
    # the default: the four metrics without the wall-clock time, the better mean scores
    score = copeland_by_hand(df, FOUR)
    assert table.loc["cu-lvp[lambda=0]", "score"] == score
    assert table.loc["cu-lvp[lambda=0.8]", "score"] == -score
    assert (table["wins"] + table["losses"] + table["ties"] == 2 * 4).all()
    # the paper's strict definition: all five metrics, time included
    paper = pd.read_csv(out / "_tune" / "copeland-paper.csv").set_index("selector")
    assert paper.loc["cu-lvp[lambda=0]", "score"] == copeland_by_hand(df, ["exploration_time", *FOUR])
    assert (out / "_tune" / "copeland.png").stat().st_size > 0
    md = (out / "_tune" / "copeland.md").read_text()
    assert "Default (noise-aware; this is copeland.csv)" in md and "strict definition" in md


def test_tune_with_a_significance_level(tmp_path):
    out = tmp_path / "tune"
    r = runner.invoke(app, [*TUNE, "--alpha", "0.05", "--out", str(out)])
    assert r.exit_code == 0, r.output
    table = pd.read_csv(out / "_tune" / "copeland.csv").set_index("selector")
    # 2 runs a side can never differ at 5% (Mann-Whitney's smallest two-sided p is 1/3): all ties
    assert table["ties"].to_dict() == {"cu-lvp[lambda=0]": 8, "cu-lvp[lambda=0.8]": 8}
    assert "Mann-Whitney U" in (out / "_tune" / "copeland.md").read_text()
    bad = runner.invoke(app, [*TUNE, "--alpha", "1.5", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 2 and "--alpha must be in (0, 1)" in bad.stderr


def test_two_sweeps_of_identical_runs_rank_alike_by_default(tmp_path):
    """Two sweeps of the same runs differ only in their timing columns: the default ranking does not
    change, the paper's strict one (which counts any time difference) does."""
    from mazex.core.study.tune import copeland_of

    out, again = tmp_path / "tune", tmp_path / "again"
    for where in (out, again):  # two real sweeps of the same runs
        assert runner.invoke(app, [*TUNE[:-4], "--reps", "8", "--workers", "1", "--out", str(where)]).exit_code == 0
    pd.testing.assert_frame_equal(pd.read_csv(out / "_tune" / "copeland.csv"),
                                  pd.read_csv(again / "_tune" / "copeland.csv"))
    # and any timing at all: here lambda=0 is twice as fast in one sweep and twice as slow in another
    first = pd.read_parquet(out)
    second = first.copy()
    fast = first["param_lambda"] == 0.0  # another sweep's timing: lambda=0 now looks slower
    second["exploration_time"] = np.where(fast, 2.0, 1.0) * first["exploration_time"].max()
    first = first.assign(exploration_time=np.where(fast, 1.0, 2.0) * first["exploration_time"].max())
    t1, _, _ = copeland_of(first, tmp_path / "a")
    t2, _, _ = copeland_of(second, tmp_path / "b")
    pd.testing.assert_frame_equal(t1, t2)
    p1 = pd.read_csv(tmp_path / "a" / "copeland-paper.csv")
    p2 = pd.read_csv(tmp_path / "b" / "copeland-paper.csv")
    assert not p1.equals(p2)


def test_metrics_choose_the_ranking_metrics(tmp_path, local_sweep):
    out = tmp_path / "tune"
    r = runner.invoke(app, [*TUNE, "--metrics", "rounds,exploration_time", "--out", str(out)])
    assert r.exit_code == 0, r.output
    table = pd.read_csv(out / "_tune" / "copeland.csv")
    assert (table["wins"] + table["losses"] + table["ties"] == 4).all()  # 2 cells x 2 metrics
    rep = tmp_path / "report"
    r = runner.invoke(app, ["report", str(local_sweep), "--out", str(rep), "--no-animate",
                            "--metrics", "rounds"])
    assert r.exit_code == 0, r.output
    comp = pd.read_csv(rep / "composite.csv")
    assert comp["score"].isin([1.0, 1.5, 2.0]).all() and "rank_exploration_cost" not in comp
    bad = runner.invoke(app, [*TUNE, "--metrics", "speed", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 2 and "--metrics takes one or more of exploration_time" in bad.stderr
    assert not (tmp_path / "bad").exists()


# --------------------------------------------------------------------------- by hand
def means_table():
    """One cell, three methods (time, rounds, cost lower better; efficiency higher; comm all 0)."""
    return pd.DataFrame({
        "size": 9, "obstacle_prob": 0.85, "agents": 2, "selector": ["A", "B", "C"],
        "exploration_time": [1.0, 2.0, 3.0], "rounds": [10.0, 10.0, 20.0],
        "exploration_cost": [5.0, 4.0, 6.0], "exploration_efficiency": [0.5, 0.7, 0.6],
        "comm_cost_bits": [0.0, 0.0, 0.0]})


def test_composite_index_by_hand():
    # best gets n = 3 points per metric, ties share the mean of their places:
    # time A3 B2 C1; rounds A2.5 B2.5 C1; cost B3 A2 C1; efficiency B3 C2 A1; comm all 2
    comp = composite_index(means_table()).set_index("selector")
    assert comp["score"].to_dict() == {"A": 10.5, "B": 12.5, "C": 7.0}
    assert list(comp.index) == ["B", "A", "C"]  # best first
    assert comp.loc["A", "rank_rounds"] == 2.5 and comp.loc["C", "rank_comm_cost_bits"] == 2
    assert comp.loc["B", "scaled_exploration_time"] == 0.5
    # two cells are scored separately
    two = pd.concat([means_table(), means_table().assign(agents=4, exploration_time=[3.0, 2.0, 1.0])])
    comp2 = composite_index(two).set_index(["agents", "selector"])["score"]
    assert comp2[(2, "A")] == 10.5 and comp2[(4, "A")] == 8.5 and comp2[(4, "C")] == 9.0


def test_copeland_by_hand():
    # A-B: time A, rounds tie, cost B, eff B, comm tie  -> A -1, B +1
    # A-C: time A, rounds A, cost A, eff C, comm tie    -> A +2, C -2
    # B-C: time B, rounds B, cost B, eff B, comm tie    -> B +4, C -4
    table, pairs = copeland(means_table())
    t = table.set_index("selector")
    assert t["score"].to_dict() == {"A": 1, "B": 5, "C": -6}
    assert t["rank"].to_dict() == {"B": 1, "A": 2, "C": 3}
    assert t.loc["A", "wins"] == 4 and t.loc["A", "losses"] == 3 and t.loc["A", "ties"] == 3
    assert pairs.loc["B", "C"] == 4 and pairs.loc["C", "B"] == -4 and pairs.loc["A", "B"] == -1
    # a second cell where C wins everything adds +2 for C against each
    second = means_table().assign(size=15, exploration_time=[3.0, 2.0, 1.0], rounds=[3.0, 2.0, 1.0],
                                  exploration_cost=[3.0, 2.0, 1.0], exploration_efficiency=[1.0, 2.0, 3.0],
                                  comm_cost_bits=[3.0, 2.0, 1.0])
    t2 = copeland(pd.concat([means_table(), second]))[0].set_index("selector")["score"].to_dict()
    assert t2 == {"A": 1 - 10, "B": 5 + 0, "C": -6 + 10}


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("args,needle", [
    (["sweep", "--selector", "nf,nope"], "unknown selector 'nope'"),
    (["sweep", "--selector", ""], "--selector needs at least one value"),
    (["sweep", "--selector", " , "], "--selector needs at least one value"),
    (["sweep", "--agents", ""], "--agents needs at least one value"),
    (["sweep", "--agents", "1,x"], "--agents"),
    (["sweep", "--reps", "0"], "reps must be in [1, 1000000]"),
    (["sweep", "--obstacle-prob", "1.5"], "obstacle probability"),
    (["sweep", "--selector", "nf", "--param", "lambda=0.3"], "takes parameter 'lambda'"),
    (["sweep", "--executor", "dask"], "--scheduler"),
    (["sweep", "--executor", "slurm"], "unknown executor"),
    (["tune", "--selector", "cu-lvp"], "--param"),
    (["tune", "--selector", "cu-lvp", "--param", "lambda=0.3"], "two candidate values"),
    (["report", "/nonexistent/sweep"], "does not exist"),
])
def test_bad_input_is_one_line_exit_2(args, needle, tmp_path):
    if "--out" not in args:
        args = args + ["--out", str(tmp_path / "out")]
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    assert "Traceback" not in r.output
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_out_that_is_a_file_is_one_line_exit_2(tmp_path):
    file = tmp_path / "file"
    file.write_text("x")
    for args in (["sweep", "--out", str(file)], ["tune", "--param", "lambda=0,1", "--out", str(file)],
                 ["report", str(tmp_path), "--out", str(file)]):
        r = runner.invoke(app, args)
        assert r.exit_code == 2 and r.stderr.count("\n") == 1 and "is a file" in r.stderr, r.output


# --------------------------------------------------------------------------- sweeps on a map
WAREHOUSE = Path(__file__).resolve().parents[1] / "examples" / "maps" / "warehouse.map"
ON_MAP = ["--selector", "nf,cu-lvp", "--agents", "2", "--reps", "2", "--workers", "1",
          "--map", str(WAREHOUSE)]


@pytest.fixture(scope="module")
def map_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "map"
    r = runner.invoke(app, ["sweep", *ON_MAP, "--out", str(out)], env={"MAZEX_THREADS": "1"})
    assert r.exit_code == 0, r.output
    assert "4 runs" in r.stdout
    return out


def test_map_sweep_runs_on_the_map_with_shared_seeds(map_sweep, local_sweep):
    df = pd.read_parquet(map_sweep)
    assert len(df) == 4 and set(df["selector"]) == {"nf", "cu-lvp"}
    assert (df["map"] == "warehouse.map").all()
    assert (df["rows"] == 24).all() and (df["cols"] == 32).all() and (df["size"] == 32).all()
    assert df["obstacle_prob"].nunique() == 1 and df["completed"].all() and df["error"].isna().all()
    seeds = df.pivot(index="rep", columns="selector", values="seed")
    assert (seeds["nf"] == seeds["cu-lvp"]).all() and seeds["nf"].nunique() == 2
    assert pd.read_parquet(local_sweep)["map"].isna().all()  # sweeps without a map: null
    manifest = json.loads((map_sweep / "_sweep.json").read_text())
    assert manifest["base"]["map"] == "warehouse.map" and manifest["map_path"] == str(WAREHOUSE)
    # a run replays from its seed, as with `explore run --map`
    r = df[(df["selector"] == "nf") & (df["rep"] == 0)].iloc[0]
    one = runner.invoke(app, ["run", "--selector", "nf", "--agents", "2", "--map", str(WAREHOUSE),
                              "--seed", str(int(r["seed"])), "--json"])
    assert json.loads(one.stdout)["rounds"] == r["rounds"]


def test_map_sweep_keeps_its_map_and_checks_obstacle_prob(map_sweep, tmp_path):
    other = tmp_path / "other.txt"
    other.write_text("#####\n#...#\n#...#\n#####\n")
    for args, needle in ((["--map", str(other)], "map 'warehouse.map' (now 'other.txt')"),
                         (["--size", "9"], "map 'warehouse.map' (now None)")):
        r = runner.invoke(app, ["sweep", "--selector", "nf", "--agents", "2", "--reps", "1",
                                "--workers", "1", *args, "--out", str(map_sweep)])
        assert r.exit_code == 2 and r.stderr.count("\n") == 1 and needle in r.stderr, r.output
    r = runner.invoke(app, ["sweep", *ON_MAP, "--obstacle-prob", "0.1,0.2", "--out", str(tmp_path / "p")])
    assert r.exit_code == 2 and "--obstacle-prob is not used with --map" in r.stderr, r.output


def test_malformed_map_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.map"
    bad.write_text("type octile\nheight 3\nwidth 3\nmap\n@@@\n@.\n")
    for command in (["sweep"], ["tune", "--param", "lambda=0,1"]):
        r = runner.invoke(app, [*command, "--agents", "1", "--reps", "1", "--map", str(bad),
                                "--out", str(tmp_path / "out")])
        assert r.exit_code == 2, r.output
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"error: map {bad}: "), r.stderr
        assert not (tmp_path / "out").exists()


def test_report_of_a_map_sweep(map_sweep, tmp_path):
    result = make_report(map_sweep, tmp_path / "rep", animate=False)
    page = (tmp_path / "rep" / "index.html").read_text()
    assert result.runs == 4 and (tmp_path / "rep" / "metrics.png").exists()
    assert "on map warehouse.map" in page and (tmp_path / "rep" / "paired.csv").exists()


def test_report_animates_on_the_map(tmp_path):
    small = tmp_path / "room.txt"
    small.write_text("#######\n#.....#\n#.#.#.#\n#.....#\n#######\n")
    r = runner.invoke(app, ["sweep", "--selector", "nf,cu-lvp", "--agents", "1", "--reps", "1",
                            "--workers", "1", "--map", str(small), "--out", str(tmp_path / "s")])
    assert r.exit_code == 0, r.output
    result = make_report(tmp_path / "s", tmp_path / "rep")
    assert "map room.txt (5x7)" in result.animation_note, result.animation_note
    assert {"anim-nf.gif", "anim-cu-lvp.gif"} <= {p.name for p in (tmp_path / "rep").iterdir()}


def test_tune_on_a_map(tmp_path):
    out = tmp_path / "tune"
    r = runner.invoke(app, ["tune", "--selector", "cu-lvp", "--param", "lambda=0,0.5", "--agents", "2",
                            "--reps", "2", "--workers", "1", "--map", str(WAREHOUSE), "--out", str(out)])
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(out)
    assert len(df) == 4 and (df["map"] == "warehouse.map").all() and (df["size"] == 32).all()
    assert set(df["param_lambda"]) == {0.0, 0.5}
    table = pd.read_csv(out / "_tune" / "copeland.csv")
    assert len(table) == 2


def test_noise_aware_copeland_by_hand():
    """A better mean wins only when Mann-Whitney U finds the runs different at 5%: A's six runs
    (1..6) against B's (11..16) give p = 0.0022 (B loses on rounds); C's runs are A's reordered
    with one changed (1..5, 7): C's mean is worse but p = 0.94, a tie."""
    from scipy.stats import mannwhitneyu

    runs = pd.DataFrame({
        "method": ["A"] * 6 + ["B"] * 6 + ["C"] * 6, "size": 9, "obstacle_prob": 0.85, "agents": 2,
        "rounds": [1, 2, 3, 4, 5, 6] + [11, 12, 13, 14, 15, 16] + [5, 4, 3, 2, 1, 7],
    })
    assert mannwhitneyu([1, 2, 3, 4, 5, 6], [11, 12, 13, 14, 15, 16]).pvalue == pytest.approx(0.0022, abs=1e-4)
    means = cell_means(runs, ["rounds"])
    noisy, _ = copeland(means, ["rounds"], runs=runs, alpha=0.05)
    t = noisy.set_index("selector")
    # A-B: A wins; A-C: tie; B-C: C wins (p = 0.0022 likewise)
    assert t["score"].to_dict() == {"A": 1, "B": -2, "C": 1}
    assert t["ties"].to_dict() == {"A": 1, "B": 0, "C": 1}
    strict, _ = copeland(means, ["rounds"])
    assert strict.set_index("selector")["score"].to_dict() == {"A": 2, "B": -2, "C": 0}
