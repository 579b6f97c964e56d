"""Output control, figures and the smaller promises of the README (issue 15)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mazex.cli.app import OUTPUT, app

EXPLORE = str(Path(sys.executable).with_name("explore"))
OFFICE = Path(__file__).resolve().parents[1] / "examples" / "maps" / "office.yaml"
runner = CliRunner()


@pytest.fixture(autouse=True)
def _normal_output(monkeypatch):
    monkeypatch.setitem(OUTPUT, "level", 1)
    monkeypatch.delenv("MAZEX_VERBOSE", raising=False)


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


# --------------------------------------------------------------------------- options
def test_help_lists_every_command_and_takes_h():
    r = invoke("-h")
    assert r.exit_code == 0
    commands = {c.name for c in __import__("typer").main.get_command(app).commands.values()}
    assert commands == {"run", "plugins", "sweep", "report", "tune", "bench", "map"}
    head = r.stdout.split("Options:")[0]
    for name in commands:
        assert f"({name})" in head, name  # the description names each one
    assert invoke("run", "-h").exit_code == 0 and "--quiet" in invoke("sweep", "-h").stdout


def test_version():
    r = invoke("--version")
    assert r.exit_code == 0 and r.stdout.startswith("explore (mazex-cli 0.1.0; mazex-core 0.1.0")


def test_taichi_banner_only_with_verbose():
    plain = subprocess.run([EXPLORE, "run", "--size", "9"], capture_output=True, text=True)
    loud = subprocess.run([EXPLORE, "-v", "run", "--size", "9"], capture_output=True, text=True)
    assert plain.returncode == 0 and loud.returncode == 0
    assert "[Taichi]" not in plain.stderr + plain.stdout
    assert "[Taichi] Starting on arch=x64" in loud.stderr and "[Taichi]" not in loud.stdout
    assert "kernels compiled or loaded in" in loud.stderr


def test_quiet_silences_progress_and_notes(tmp_path):
    args = ["sweep", "--selector", "nf", "--size", "9", "--agents", "1", "--obstacle-prob", "0.85",
            "--reps", "2", "--workers", "1"]
    loud = subprocess.run([EXPLORE, *args, "--out", tmp_path / "a"], capture_output=True, text=True)
    quiet = subprocess.run([EXPLORE, *args, "-q", "--out", tmp_path / "b"], capture_output=True, text=True)
    assert loud.returncode == quiet.returncode == 0
    assert "sweep: 2/2 runs" in loud.stderr and quiet.stderr == ""
    assert quiet.stdout == loud.stdout.replace(str(tmp_path / "a"), str(tmp_path / "b"))
    assert invoke("run", "-q", "-v").exit_code == 2


@pytest.mark.parametrize("name", ["x.mp4", "x.png", "x"])
def test_animate_refuses_what_it_does_not_write(tmp_path, name):
    r = invoke("run", "--size", "9", "--animate", tmp_path / name)
    assert r.exit_code == 2 and "only GIF is written" in r.stderr
    assert not (tmp_path / name).exists()


def test_profile_without_fused_has_no_fused_note():
    for selector in ("hedac", "nf"):
        r = invoke("run", "--profile", "--no-fused", "--size", "9", "--selector", selector)
        assert r.exit_code == 0 and "fused" not in r.stdout, r.stdout
    r = invoke("run", "--profile", "--fused", "--size", "9", "--selector", "nf")
    assert "fused" in r.stdout  # the note stays where it is true


def test_map_runs_report_their_starts_and_replay_with_them():
    r = invoke("run", "--map", OFFICE, "--agents", "3", "--seed", "5", "--json")
    row = json.loads(r.stdout)
    starts = row["starts"]
    assert len(starts.split(";")) == 3
    again = json.loads(invoke("run", "--map", OFFICE, "--agents", "3", "--seed", "9", "--starts",
                              starts, "--json").stdout)
    keep = ("rounds", "exploration_cost", "comm_cost_bits", "coverage_curve")
    assert {k: again[k] for k in keep} == {k: row[k] for k in keep}
    assert f"starts {starts}" in invoke("run", "--map", OFFICE, "--agents", "3", "--seed", "5").stdout


def test_experiment_config_default_is_the_cli_default():
    from mazex.core import ExperimentConfig, default_selector

    assert ExperimentConfig().selector == default_selector() == "cu-lvp"


def test_sweep_takes_the_model_quirk_options(tmp_path):
    out = tmp_path / "s"
    r = invoke("sweep", "--selector", "nf", "--size", "15", "--agents", "2", "--obstacle-prob", "0.85",
               "--reps", "2", "--workers", "1", "--round-cap", "3", "--revisit-limit", "-1", "--out", out)
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(out)
    assert (df["rounds"] == 3).all() and not df["completed"].any()  # the cap took effect
    base = json.loads((out / "_sweep.json").read_text())["base"]
    assert base["round_cap"] == 3 and base["revisit_limit"] is None
    # a directory keeps its model options
    r = invoke("sweep", "--selector", "nf", "--size", "15", "--agents", "2", "--obstacle-prob", "0.85",
               "--reps", "2", "--workers", "1", "--out", out)
    assert r.exit_code == 2 and "round_cap" in r.stderr


# --------------------------------------------------------------------------- figures
def _summary(labels):
    rows = []
    for k, label in enumerate(labels):
        for p in (0.85, 0.15):
            for a in (1, 2, 4):
                for m in ("exploration_time", "rounds", "exploration_cost", "exploration_efficiency",
                          "comm_cost_bits"):
                    mean = 1.0 + k + a
                    rows.append({"selector": label, "size": 15, "obstacle_prob": p, "agents": a,
                                 "metric": m, "n": 7, "mean": mean, "std": 0.1, "sem": 0.04,
                                 "ci_low": mean - 0.1, "ci_high": mean + 0.1})
    return pd.DataFrame(rows)


LONG = ["nf", "cu-lvp[lambda=0.3,distinct_goals=false]", "cu-lvp[lambda=0.8,distinct_goals=true]",
        "cu-jgr[lambda=0.8,tie_order=row-major]", "hedac[alpha=10,iterations=100]", "cu-bso", "cu-mnm"]


def _legend_and_figure(path):
    from matplotlib.figure import Figure

    captured = {}
    orig = Figure.savefig

    def spy(self, *a, **kw):
        captured["fig"] = self
        return orig(self, *a, **kw)

    return captured, spy


def test_metrics_figure_legend_fits_and_says_what_the_bars_are(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from mazex.core.study import figures

    captured, spy = _legend_and_figure(tmp_path)
    monkeypatch.setattr(Figure, "savefig", spy)
    figures.metrics_figure(_summary(LONG), LONG, 15, tmp_path / "m.png", formats=("png", "pdf", "svg"))
    fig = captured["fig"]
    renderer = fig.canvas.get_renderer()
    legend = fig.legends[0]
    box = legend.get_window_extent(renderer)
    width, height = fig.get_size_inches() * fig.dpi
    assert box.x0 >= 0 and box.x1 <= width + 1 and box.y1 <= height + 1  # never clipped
    texts = [t.get_text() for t in legend.get_texts()]
    assert all(len(line) <= figures.LEGEND_WRAP for t in texts for line in t.split("\n"))
    assert "".join(texts).replace("\n", "") == "".join(LONG)  # wrapped, nothing cut
    foot = fig._supxlabel.get_text()
    assert "n = 7" in foot and "standard deviation" in foot
    for suffix in ("png", "pdf", "svg"):
        assert (tmp_path / f"m.{suffix}").stat().st_size > 0


def test_palette_is_okabe_ito_and_styles_stay_distinct():
    from mazex.core.study import figures

    s = figures.styles([f"m{i}" for i in range(12)])
    assert s["m0"]["color"] == "#0072B2" and s["m1"]["color"] == "#E69F00"
    keys = {(v["color"], v["marker"], v["linestyle"]) for v in s.values()}
    assert len(keys) == 12


def test_report_formats(tmp_path):
    from mazex.core import ExploreError
    from mazex.core.study.plan import SweepSpec
    from mazex.core.study.report import make_report
    from mazex.core.study.sweep import run_sweep

    data = tmp_path / "s"
    run_sweep(SweepSpec(selectors=("nf", "cu-lvp"), agents=(1, 2), sizes=(9,), obstacle_probs=(0.85,),
                        reps=2, params=(("cu-lvp.lambda", ("0.3",)),)), data, workers=1, progress=False)
    res = make_report(data, tmp_path / "r", animate=False, formats=("svg", "pdf"))
    names = {p.name for p in res.files}
    assert {"metrics.svg", "metrics.pdf", "composite.svg", "composite.pdf"} <= names
    assert "metrics.png" not in names
    page = (tmp_path / "r" / "index.html").read_text()
    assert '<img src="metrics.svg"' in page and 'href="metrics.pdf"' in page
    assert "cu-lvp[lambda=0.3]" in (tmp_path / "r" / "summary.md").read_text()  # one --param shows
    with pytest.raises(ExploreError, match="unknown figure format 'jpg'"):
        make_report(data, tmp_path / "r2", animate=False, formats=("jpg",))
    r = invoke("report", data, "--out", tmp_path / "r3", "--no-animate", "--format", "png,tiff")
    assert r.exit_code == 2 and r.stderr.startswith("error: unknown figure format 'tiff'")


# --------------------------------------------------------------------------- animations
def test_report_gifs_stay_under_their_size_with_a_frame_stride(tmp_path):
    from mazex.core import ExperimentConfig
    from mazex.core.animate import animate_run

    config = ExperimentConfig(selector="nf", agents=1, size=21, obstacle_prob=0.85)
    full = animate_run(config, 3, tmp_path / "full.gif")
    size = (tmp_path / "full.gif").stat().st_size
    limit = size // 3
    kept = animate_run(config, 3, tmp_path / "small.gif", max_bytes=limit)
    assert (tmp_path / "small.gif").stat().st_size <= limit < size
    assert 2 <= kept < full / 2
    from PIL import Image

    with Image.open(tmp_path / "small.gif") as im:
        assert im.n_frames == kept


def test_animation_colours_keep_known_and_unknown_apart():
    from mazex.core import animate

    def luminance(c):
        return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]

    for col in animate.agent_colours(8):
        known = animate.tinted(animate.KNOWN_FREE, col, animate.REGION_ALPHA)
        unknown = animate.tinted(animate.TRUTH_FREE, col, animate.UNKNOWN_ALPHA)
        assert luminance(known) - luminance(unknown) > 30, col  # under every agent's tint
    assert len(animate.frame_colours(animate.agent_colours(20))) <= 256


def test_legend_swatches_are_the_agents_region_tints(tmp_path):
    from mazex.core import ExperimentConfig
    from mazex.core.animate import REGION_ALPHA, KNOWN_FREE, FrameRenderer, agent_colours, tinted
    from mazex.core.experiment import run_batch

    held = {}

    def on_round(engine):
        held.setdefault("r", FrameRenderer(engine))

    run_batch(ExperimentConfig(selector="nf", agents=3, size=9), [0], on_round=on_round)
    legend = np.asarray(held["r"].legend.convert("RGB")).reshape(-1, 3)
    colours = {tuple(c) for c in legend}
    for col in agent_colours(3):
        assert tinted(KNOWN_FREE, col, REGION_ALPHA) in colours and tuple(col) in colours


def test_run_help_defines_the_readme_metrics():
    import re

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme.split("## Metrics", 1)[1].split("\n## ", 1)[0]
    names = re.findall(r"^\| `([a-z_0-9]+)`", section, flags=re.M)
    assert {"exploration_time", "compute_seconds", "exploration_efficiency", "overlap",
            "distance_balance"} <= set(names)
    text = invoke("run", "-h").stdout
    for name in names:
        if name not in ("agent_distance", "completed"):
            assert name in text, name
    assert "31x31" in text  # --size 30 is a 31x31 grid


def test_ctrl_c_in_a_run_is_one_line_and_exit_130(monkeypatch):
    import mazex.cli.app as cli

    def interrupted(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "run_batch", interrupted)
    r = invoke("run", "--size", "9", "--selector", "nf")
    assert r.exit_code == 130 and r.stderr.strip().splitlines()[-1] == "error: interrupted"


def test_quiet_silences_the_compile_note(monkeypatch):
    # the note comes from a timer below the CLI, when a first launch takes over 12 seconds
    # (compiling, or a loaded machine); --quiet must silence it in this process and its workers
    from mazex.cli.app import set_output
    from mazex.kernels import frame

    started = []

    class Timer:
        def __init__(self, *args, **kwargs):
            self.daemon = False

        def start(self):
            started.append(True)

        def cancel(self):
            pass

    launched = []

    class Launcher:
        fast = None  # not one of the small kernels' Python twins

        def __call__(self, *args):
            launched.append(args)

    monkeypatch.setattr(frame.threading, "Timer", Timer)
    monkeypatch.delenv("MAZEX_QUIET", raising=False)
    try:
        set_output(quiet=True)
        assert os.environ["MAZEX_QUIET"] == "1"
        frame._first_launch(Launcher(), (1,), "whole-run", {})
        assert launched == [(1,)] and started == []
        set_output()
        assert "MAZEX_QUIET" not in os.environ
        frame._first_launch(Launcher(), (2,), "whole-run", {})
        assert launched == [(1,), (2,)] and started == [True]
    finally:
        set_output()
