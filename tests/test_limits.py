"""Range checks of every input (issue 13, item 1): seeds, sizes and agent counts against the
memory estimate, --workers/--chunk/--reps, and the dimensions inside map files. Each bad value is
one line on stderr and exit code 2, before anything is allocated."""

import pytest
from typer.testing import CliRunner

from mazex.cli.app import app
from mazex.core import ExperimentConfig, ExploreError, run_batch
from mazex.core import limits

runner = CliRunner()


def one_line_exit_2(args, needle):
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    assert "Traceback" not in r.output and r.stdout == ""
    return lines[0]


@pytest.mark.parametrize("seed", ["-1", "99999999999999999999", str(2**63)])
def test_run_refuses_seeds_outside_the_int64_range(seed):
    one_line_exit_2(["run", "--seed", seed], "seed must be in [0, 9223372036854775807]")


def test_the_largest_seed_runs():
    r = runner.invoke(app, ["run", "--seed", str(2**63 - 1), "--size", "9", "--agents", "2", "--json"])
    assert r.exit_code == 0, r.output


def test_seed_plus_batch_stays_in_range():
    one_line_exit_2(["run", "--seed", str(2**63 - 1), "--batch", "2", "--profile"], "--seed + --batch - 1")


def test_run_batch_refuses_a_negative_seed():
    with pytest.raises(ExploreError, match=r"seed must be in \[0, "):
        run_batch(ExperimentConfig(size=9, agents=2), [3, -1])


@pytest.mark.parametrize("args", [["--size", "20000", "--agents", "4"], ["--size", "2000", "--agents", "3000"]])
def test_a_run_larger_than_memory_is_refused_with_estimate_and_limit(args, monkeypatch):
    monkeypatch.setenv("MAZEX_MEMORY_LIMIT", "8G")
    line = one_line_exit_2(["run", *args], "needs about")
    assert "more than the limit of 8 GiB" in line


def test_the_estimate_is_per_run_times_the_batch(monkeypatch):
    per_run = limits.run_bytes(31, 31, 4)
    assert per_run == 31 * 31 * (limits.BYTES_PER_AGENT_CELL * 4 + limits.BYTES_PER_GRID_CELL)
    monkeypatch.setenv("MAZEX_MEMORY_LIMIT", str(per_run * 10))
    run_batch(ExperimentConfig(selector="nf", size=30, agents=4), range(10))  # fits exactly
    with pytest.raises(ExploreError, match="a batch of 11 runs on a 31x31 grid with 4 agents"):
        run_batch(ExperimentConfig(selector="nf", size=30, agents=4), range(11))


def test_memory_limit_parses_suffixes(monkeypatch):
    for text, value in (("1024", 1024), ("2K", 2048), ("1.5G", 3 * 2**29), ("3GiB", 3 * 2**30)):
        monkeypatch.setenv("MAZEX_MEMORY_LIMIT", text)
        assert limits.memory_limit() == value
    monkeypatch.setenv("MAZEX_MEMORY_LIMIT", "lots")
    with pytest.raises(ExploreError, match="MAZEX_MEMORY_LIMIT"):
        limits.memory_limit()


@pytest.mark.parametrize("args,needle", [
    (["--workers", "-1"], "workers must be in [0, 256]"),
    (["--workers", "100000"], "workers must be in [0, 256]"),
    (["--chunk", "-3"], "chunk must be in [0, 100000]"),
    (["--reps", "0"], "reps must be in [1, 1000000]"),
    (["--reps", "10000000"], "reps must be in [1, 1000000]"),
    (["--seed", "-5"], "seed must be in [0, "),
    (["--size", "20000", "--agents", "4"], "needs about"),
])
def test_sweep_counts_are_range_checked(args, needle, tmp_path):
    one_line_exit_2(["sweep", "--selector", "nf", "--agents", "2", "--size", "9", "--reps", "2",
                     *args, "--out", str(tmp_path / "out")], needle)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args,needle", [
    (["--round-cap", str(2**31)], "round cap must be in [1, 2147483647]"),
    (["--revisit-limit", str(2**31)], "revisit limit must be in [0, 2147483647]"),
    (["--view-range", str(2**31)], "view range must be in [1, 2147483647]"),
])
def test_model_options_are_range_checked(args, needle):
    one_line_exit_2(["run", *args], needle)


def _pgm(path, w, h, data=b"\0" * 100):
    path.write_bytes(f"P5\n{w} {h}\n255\n".encode() + data)
    return path


def _text(path, text):
    path.write_text(text)
    return path


def _ros(t, w, h):
    _pgm(t / "big.pgm", w, h)
    return _text(t / "big.yaml", "image: big.pgm\n")


@pytest.mark.parametrize("make,needle", [
    (lambda t: _text(t / "big.map", "type octile\nheight 99999\nwidth 99999\nmap\n....\n"),
     "the header's map is 99999x99999, larger than the limit (20000 a side and 4,000,000 cells)"),
    (lambda t: _text(t / "wide.map", "type octile\nheight 1\nwidth 30000\nmap\n" + "." * 30000 + "\n"),
     "the header's map is 1x30000, larger than the limit"),
    (lambda t: _pgm(t / "big.pgm", 99999, 99999), "cannot read image big.pgm"),
    (lambda t: _pgm(t / "mid.pgm", 2001, 2001), "image mid.pgm is 2001x2001, larger than the limit"),
    (lambda t: _ros(t, 99999, 99999), "cannot read image big.pgm"),
    (lambda t: _ros(t, 2001, 2001), "image big.pgm is 2001x2001, larger than the limit"),
    (lambda t: _text(t / "long.txt", ("#" * 2001 + "\n") * 2001), "the map is 2001x2001, larger than the limit"),
])
def test_map_dimensions_are_limited(tmp_path, make, needle):
    path = make(tmp_path)
    line = one_line_exit_2(["run", "--map", str(path)], needle)
    assert line.startswith(f"error: map {path}: ")


def test_map_files_over_the_byte_limit_are_refused(tmp_path, monkeypatch):
    from mazex.core import maps

    monkeypatch.setattr(maps, "MAP_BYTES_MAX", 100)
    path = tmp_path / "m.txt"
    path.write_text("#####\n#...#\n" * 20 + "#####\n")
    with pytest.raises(ExploreError, match="larger than the limit"):
        maps.load_map(path)


def test_a_chunk_too_large_for_memory_is_refused_before_anything_is_written(tmp_path, monkeypatch):
    per_run = limits.run_bytes(31, 31, 4)
    monkeypatch.setenv("MAZEX_MEMORY_LIMIT", str(per_run * 10))
    line = one_line_exit_2(["sweep", "--selector", "nf", "--agents", "4", "--size", "30", "--reps", "20",
                            "--obstacle-prob", "0.85", "--chunk", "6", "--workers", "2",
                            "--out", str(tmp_path / "out")], "--chunk 6 on 2 workers (12 runs at once)")
    assert "needs about" in line and not (tmp_path / "out").exists()


def test_automatic_chunks_shrink_to_fit_in_memory(tmp_path, monkeypatch):
    from mazex.core.study import SweepSpec, run_sweep

    per_run = limits.run_bytes(31, 31, 4)
    monkeypatch.setenv("MAZEX_MEMORY_LIMIT", str(per_run * 3))
    spec = SweepSpec(selectors=("nf",), agents=(4,), sizes=(30,), obstacle_probs=(0.85,), reps=40)
    run_sweep(spec, tmp_path / "s", workers=1)  # the automatic chunk would be 5 runs
    spans = sorted((int(a), int(b.split(".")[0])) for a, b in
                   (p.name.rsplit("-", 2)[1:] for p in (tmp_path / "s").glob("part-*")))
    assert spans[0] == (0, 3) and all(b - a == 3 for a, b in spans[:-1]) and spans[-1] == (39, 40)
