"""The CLI contract, through typer's CliRunner and one real subprocess."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from mazex.cli.app import app

runner = CliRunner()
REQUIRED = {"selector", "partitioner", "comm", "size", "rows", "cols", "obstacle_prob", "agents",
            "seed", "rounds", "exploration_cost", "exploration_efficiency", "map_quality",
            "comm_cost_bits", "compute_seconds", "exploration_time", "completed"}


def invoke(*args):
    return runner.invoke(app, list(args))


def test_run_json_has_the_contract_keys():
    r = invoke("run", "--selector", "nf", "--partitioner", "voronoi", "--comm", "broadcast",
               "--agents", "3", "--size", "15", "--obstacle-prob", "0.85", "--seed", "1",
               "--view-range", "3", "--json")
    assert r.exit_code == 0, r.output
    row = json.loads(r.stdout)
    assert REQUIRED <= set(row)
    assert row["agents"] == 3 and row["rows"] == 15 and row["seed"] == 1 and row["selector"] == "nf"
    assert row["completed"] is True and row["map_quality"] == 1.0
    # --view-range reaches the engine: the same run with the default range 2 is another run
    assert row["view_range"] == 3
    default = json.loads(invoke("run", "--selector", "nf", "--agents", "3", "--size", "15", "--seed", "1",
                                "--json").stdout)
    assert default["view_range"] == 2
    assert row["coverage_curve"][0] > default["coverage_curve"][0]  # sees further after round 1


def test_run_summary_is_readable():
    r = invoke("run", "--selector", "nearest-frontier", "--size", "11", "--agents", "2")
    assert r.exit_code == 0
    assert "rounds" in r.stdout and "exploration_cost" in r.stdout and "11x11" in r.stdout


def test_defaults(registry):
    r = invoke("run", "--json", "--size", "9")
    row = json.loads(r.stdout)
    expected = "cu-lvp" if "cu-lvp" in registry.entries["selector"] else "nf"
    assert (row["selector"], row["partitioner"], row["comm"], row["agents"], row["obstacle_prob"],
            row["seed"]) == (expected, "voronoi", "broadcast", 4, 0.85, 0)


@pytest.mark.parametrize("args,needle", [
    (["--selector", "nope"], "valid: "),
    (["--partitioner", "nope"], "voronoi"),
    (["--comm", "nope"], "broadcast"),
    (["--agents", "0"], "agents"),
    (["--agents", "500", "--size", "9"], "agents"),
    (["--size", "4"], "size"),
    (["--obstacle-prob", "1.5"], "obstacle"),
    (["--obstacle-prob", "-0.1"], "obstacle"),
    (["--view-range", "0"], "view range"),
    (["--agents", "x"], "--agents"),
    (["--param", "lambda"], "NAME=VALUE"),
])
def test_bad_input_is_one_line_exit_2(args, needle):
    r = invoke("run", *args)
    assert r.exit_code == 2, r.output
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0]
    assert "Traceback" not in r.output


def test_unknown_selector_lists_valid_names(registry):
    r = invoke("run", "--selector", "nope")
    for name in registry.names("selector"):
        assert name in r.stderr


def test_plugins_lists_kind_name_distribution_version(registry):
    r = invoke("plugins")
    assert r.exit_code == 0
    for kind in ("partitioner", "selector", "comm"):
        for name in registry.names(kind):
            entry = registry.get(kind, name)
            line = next(l for l in r.stdout.splitlines() if l.startswith(kind) and f" {name}" in l)
            assert entry.distribution in line and entry.version in line
    rows = json.loads(invoke("plugins", "--json").stdout)
    assert {(x["kind"], x["name"]) for x in rows} >= {("selector", "nf"), ("partitioner", "voronoi"),
                                                       ("partitioner", "none"), ("comm", "broadcast")}


def test_console_script_stdout_is_pure_json():
    exe = Path(sys.executable).with_name("explore")
    out = subprocess.run([str(exe), "run", "--json", "--size", "9", "--agents", "2"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    json.loads(out.stdout)  # exactly one JSON object, no Taichi banner
    bad = subprocess.run([str(exe), "run", "--selector", "nope"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr


def _after_a_run(probe: str, env: dict | None = None) -> str:
    """The last line ``probe`` (Python) prints in a fresh process, after an in-process
    ``explore run --size 9``."""
    code = ("import sys; from mazex.cli.app import app; sys.argv = ['explore', 'run', '--size', '9'];"
            "\ntry: app()\nexcept SystemExit: pass\n" + probe)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env=env)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def test_a_default_run_loads_no_analysis_libraries():
    """First result fast (issue 11): a run imports only what it uses. scipy (a plugin's optional
    dependency), pandas and matplotlib (sweeps and reports) cost 0.3-0.9 s of start-up each."""
    probe = "print(sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'pandas', 'matplotlib'}))"
    assert _after_a_run(probe) == "[]"


def test_a_single_run_uses_the_one_thread_kernels_make_compiled():
    """Taichi keys its kernel cache by the thread count: a single ``explore run`` starts Taichi
    with one thread, the variant ``make`` compiles, instead of compiling its own (15-40 s)."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "MAZEX_THREADS"}
    probe = "from mazex.kernels import runtime; print(runtime.configured_threads())"
    assert _after_a_run(probe, env) == "1"


def test_profile_reports_every_phase_for_a_batch():
    r = invoke("run", "--selector", "nf", "--size", "11", "--agents", "2", "--profile", "--batch", "3", "--json",
               "--no-fused")
    assert r.exit_code == 0, r.output
    prof = json.loads(r.stdout)["profile"]
    assert prof["runs"] == 3
    assert {"sensing", "communication", "regions", "distance fields", "selection", "planning"} <= set(prof["seconds"])
    r = invoke("run", "--selector", "nf", "--size", "11", "--agents", "2", "--profile", "--batch", "3")
    assert r.exit_code == 0, r.output
    assert "every round of the batch ran in one kernel launch" in r.stdout
    assert "whole rounds (fused)" in r.stdout
    fused = invoke("run", "--selector", "nf", "--size", "11", "--agents", "2", "--json")
    plain = invoke("run", "--selector", "nf", "--size", "11", "--agents", "2", "--json", "--no-fused")
    strip = lambda out: {k: v for k, v in json.loads(out).items() if k not in ("compute_seconds", "exploration_time")}  # noqa: E731
    assert strip(fused.stdout) == strip(plain.stdout)
    r = invoke("run", "--selector", "hedac", "--size", "11", "--agents", "2", "--profile", "--no-fused")
    assert r.exit_code == 0 and "heat field" in r.stdout
    r = invoke("run", "--selector", "hedac", "--size", "11", "--agents", "2", "--profile", "--fused")
    assert r.exit_code == 0 and "whole rounds (fused)" in r.stdout
    assert invoke("run", "--batch", "2").exit_code == 2


def test_a_single_small_run_takes_the_step_path_unless_asked():
    """First result fast (issue 11): with no path asked for, one run on at most 32 x 32 cells
    takes the step path (no whole-run kernel to load, about 0.7 s a process), a larger run or a
    batch the fused path; ``--fused``/``--no-fused`` choose. The results are the same."""
    from mazex.core.experiment import QUICK_RUN_CELLS, single_run_is_fused

    assert QUICK_RUN_CELLS == 1024
    assert not single_run_is_fused(31, 31) and not single_run_is_fused(32, 32) and single_run_is_fused(33, 33)
    small = ("run", "--selector", "nf", "--size", "11", "--agents", "2", "--profile", "--json")
    phases = lambda r: set(json.loads(r.stdout)["profile"]["seconds"])  # noqa: E731
    auto, fused = invoke(*small), invoke(*small, "--fused")
    assert auto.exit_code == 0 and fused.exit_code == 0, auto.output + fused.output
    assert "whole rounds (fused)" not in phases(auto) and "sensing" in phases(auto)
    assert "whole rounds (fused)" in phases(fused)
    batch = invoke(*small, "--batch", "2")
    assert "whole rounds (fused)" in phases(batch)
    large = invoke("run", "--selector", "nf", "--size", "33", "--agents", "2", "--profile", "--json")
    assert large.exit_code == 0, large.output
    assert "whole rounds (fused)" in phases(large)
    timing = ("compute_seconds", "exploration_time", "profile")
    strip = lambda r: {k: v for k, v in json.loads(r.stdout).items() if k not in timing}  # noqa: E731
    assert strip(auto) == strip(fused)


def test_bench_prints_a_throughput_table():
    r = invoke("bench", "--batches", "1,2", "--size", "9", "--repeats", "1")
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0].split()[:2] == ["kernel", "batch"]
    assert sum(1 for l in lines if l.startswith(("bfs", "heat"))) == 4
    assert invoke("bench", "--batches", "x").exit_code == 2
