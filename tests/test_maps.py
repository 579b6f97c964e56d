"""Real maps (``mazex.core.maps``, ``explore run --map``) and animations (``--animate``)."""

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from mazex.cli.app import app
from mazex.core import ExperimentConfig, ExploreError, ModelOptions
from mazex.core.animate import animate_run
from mazex.core.maps import (
    largest_component,
    load_map,
    map_factory,
    parse_starts,
    run_map,
)

from conftest import grid_from

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "maps"


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def movingai(rows: list[str], kind="octile") -> str:
    return f"type {kind}\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n" + "\n".join(rows) + "\n"


def write_image(path: Path, values, mode="L") -> Path:
    Image.fromarray(np.asarray(values, dtype=np.uint8), mode).save(path)
    return path


def ros_yaml(path: Path, image: str, **keys) -> Path:
    lines = [f"image: {image}", "resolution: 0.05", "origin: [0.0, 0.0, 0.0]"]
    lines += [f"{k}: {v}" for k, v in keys.items()]
    return write(path, "\n".join(lines) + "\n")


# --------------------------------------------------------------------------- formats


def test_movingai_every_character_class(tmp_path):
    rows = ["@@@@@@@@",
            "@..G...@",
            "@.O.T..@",
            "@.S.W.G@",
            "@@@@@@@@"]
    spec = load_map(write(tmp_path / "all.map", movingai(rows)))
    expected = np.array([[0 if ch in ".G" else 1 for ch in row] for row in rows], dtype=np.int8)
    assert spec.format == "movingai" and spec.name == "all.map" and not spec.padded
    np.testing.assert_array_equal(spec.grid, expected)
    assert spec.grid.dtype == np.int8 and (spec.rows, spec.cols, spec.size) == (5, 8, 8)
    for ch in "@OTSW":  # each blocked class on its own
        g = load_map(write(tmp_path / f"b{ch}.map", movingai([ch * 3, f"{ch}.{ch}", ch * 3]))).grid
        assert g.tolist() == [[1, 1, 1], [1, 0, 1], [1, 1, 1]]
    for ch in ".G":  # free classes at the edge: the map is padded with a wall ring
        spec = load_map(write(tmp_path / "f.map", movingai([ch * 2])))
        assert spec.padded and spec.grid.tolist() == [[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 1, 1]]


def test_plain_text_map_and_padding(tmp_path):
    spec = load_map(write(tmp_path / "m.txt", "\n..#\n#..  \n\n"))
    assert spec.padded and spec.format == "text"
    np.testing.assert_array_equal(spec.grid, grid_from("#####\n#..##\n##..#\n#####"))
    walled = load_map(write(tmp_path / "w.txt", "####\n#..#\n####\n"))
    assert not walled.padded and walled.grid.shape == (3, 4)


def test_ros_thresholds_and_negate(tmp_path):
    # occupancy p = (255 - v) / 255: v=0 -> 1.0, v=100 -> 0.61, v=205 -> 0.196, v=254 -> 0.004
    values = [[0, 0, 0, 0, 0],
              [0, 254, 100, 205, 0],
              [0, 255, 180, 60, 0],
              [0, 0, 0, 0, 0]]
    write_image(tmp_path / "m.pgm", values)
    spec = load_map(ros_yaml(tmp_path / "m.yaml", "m.pgm", negate=0, occupied_thresh=0.65,
                             free_thresh=0.196))
    assert spec.format == "ros" and spec.resolution == 0.05 and spec.origin == (0.0, 0.0, 0.0)
    # 100 (p=0.61) and 205 (p=0.196, not below free_thresh) are unknown -> blocked; 180 (p=0.29) too
    assert spec.grid[1:3, 1:4].tolist() == [[0, 1, 1], [0, 1, 1]]
    looser = load_map(ros_yaml(tmp_path / "l.yaml", "m.pgm", negate=0, occupied_thresh=0.9,
                               free_thresh=0.5))
    assert looser.grid[1:3, 1:4].tolist() == [[0, 1, 0], [0, 0, 1]]
    # negated: p = v / 255, so dark pixels are free and light ones occupied
    neg_values = [[255] * 4, [255, 0, 30, 255], [255, 200, 255, 255], [255] * 4]
    write_image(tmp_path / "n.png", neg_values)
    neg = load_map(ros_yaml(tmp_path / "n.yaml", "n.png", negate=1, occupied_thresh=0.65,
                            free_thresh=0.196))
    assert neg.grid[1:3, 1:3].tolist() == [[0, 0], [1, 1]] and not neg.padded
    # an image in a sub-folder, defaults for the optional keys, scale mode read as trinary
    (tmp_path / "img").mkdir()
    write_image(tmp_path / "img" / "s.pgm", values)
    scale = load_map(write(tmp_path / "s.yml", "image: img/s.pgm\nmode: scale\n"))
    assert scale.grid[1:3, 1:4].tolist() == [[0, 1, 1], [0, 1, 1]]
    assert any("trinary" in note for note in scale.notes)


def test_black_and_white_png(tmp_path):
    grey = [[0, 255, 127], [128, 200, 10]]
    spec = load_map(write_image(tmp_path / "g.png", grey))
    assert spec.padded and spec.grid[1:3, 1:4].tolist() == [[1, 0, 1], [0, 0, 1]]
    bits = Image.fromarray(np.array([[0, 1, 1], [1, 1, 0]], dtype=bool))
    bits.save(tmp_path / "b.png")
    assert load_map(tmp_path / "b.png").grid[1:3, 1:4].tolist() == [[1, 0, 0], [0, 0, 1]]
    rgb = np.stack([np.array(grey, dtype=np.uint8)] * 3, axis=-1)  # grey stored as RGB is fine
    write_image(tmp_path / "rgb.png", rgb, "RGB")
    np.testing.assert_array_equal(load_map(tmp_path / "rgb.png").grid, spec.grid)


# --------------------------------------------------------------------------- starts and runs

POCKET = """
##########
#....#...#
#.##.#.#.#
#....#...#
######.###
#....#...#
#.##.###.#
#....#...#
##########
"""


def test_sealed_pocket_completes_without_the_cap(tmp_path):
    # the top-left room (rows 1-3, cols 1-4) is sealed; agents start in the rest
    grid = grid_from(POCKET)
    reach = largest_component(grid)
    assert not reach[1:4, 1:5].any() and reach[1, 6]
    spec = load_map(write(tmp_path / "pocket.txt", POCKET))
    cap = 300
    config = ExperimentConfig(selector="nf", agents=2,
                              options=ModelOptions(round_cap=cap, stop_when_idle=False))
    rows = run_map(config, spec, seeds=[0, 1])
    for row in rows:
        assert row["completed"] is True and row["map_quality"] == 1.0
        assert row["rounds"] < cap
        assert row["map"] == "pocket.txt" and row["size"] == 10 and (row["rows"], row["cols"]) == (9, 10)


def test_random_starts_are_distinct_free_and_seeded():
    grid = grid_from(POCKET)
    factory = map_factory(grid, 4)
    reach = largest_component(grid)
    for seed in range(5):
        g, st = factory(seed)
        assert st.dtype == np.int32 and st.shape == (4, 2)
        assert len({tuple(c) for c in st.tolist()}) == 4
        assert all(reach[r, c] for r, c in st)
        np.testing.assert_array_equal(factory(seed)[1], st)
        np.testing.assert_array_equal(g, grid)
    assert not np.array_equal(factory(0)[1], factory(1)[1])
    fixed = map_factory(grid, 2, parse_starts("1,6; 7,1"))
    assert fixed(3)[1].tolist() == [[1, 6], [7, 1]]
    with pytest.raises(ExploreError, match="fit"):
        map_factory(grid_from("#####\n#..##\n#####"), 3)


@pytest.mark.parametrize("starts,needle", [
    ("1,6", "gives 1 cell but --agents is 2"),
    ("1,6;1,6", "given twice"),
    ("1,6;0,0", "0,0 is a wall"),
    ("1,6;4,1", "4,1 is a wall"),
    ("1,6;9,3", "outside the 9x10 grid"),
    ("1,6;-1,3", "outside"),
    ("1;6", "row,col"),
    ("a,b;1,2", "row,col"),
    ("", "row,col"),
])
def test_starts_validation(tmp_path, starts, needle):
    path = write(tmp_path / "pocket.txt", POCKET)
    r = invoke("run", "--map", path, "--agents", "2", "--starts", starts)
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    assert r.stdout == ""


def test_starts_need_a_map():
    r = invoke("run", "--size", "9", "--starts", "1,1")
    assert r.exit_code == 2 and "--starts needs --map" in r.stderr


# --------------------------------------------------------------------------- end to end


@pytest.mark.parametrize("name,rows,cols", [("warehouse.map", 24, 32), ("office.yaml", 28, 38)])
def test_explore_run_on_example_maps(name, rows, cols):
    r = invoke("run", "--map", EXAMPLES / name, "--selector", "nf", "--agents", "3", "--seed", "2",
               "--json")
    assert r.exit_code == 0, r.output
    row = json.loads(r.stdout)
    assert row["map"] == name and (row["rows"], row["cols"]) == (rows, cols)
    assert row["size"] == max(rows, cols) and row["agents"] == 3
    assert row["completed"] and row["coverage"] == 1.0 and row["map_quality"] == 1.0


@pytest.mark.parametrize("selector", ["nf", "cu-lvp", "hedac"])
def test_runs_on_real_maps_complete(selector):
    # the target area (reachable free cells and their 4-neighbours) bounds both the goals and the
    # distinct-goals count, so no agent holds a goal nobody can see and none deadlocks on the last
    # cell; these seeds stalled before that
    from mazex.core import ExperimentConfig
    from mazex.core.maps import load_map, run_map

    for name, agents in (("office.yaml", 3), ("warehouse.map", 4)):
        rows = run_map(ExperimentConfig(selector=selector, agents=agents), load_map(EXAMPLES / name),
                       seeds=[5, 10])
        assert all(r["completed"] and r["map_quality"] == 1.0 for r in rows), (name, selector)


def test_explore_run_with_fixed_starts_and_summary():
    r = invoke("run", "--map", EXAMPLES / "office.yaml", "--selector", "nf", "--agents", "2",
               "--starts", "3,3;21,4", "--round-cap", "3")
    assert r.exit_code == 0, r.output
    assert "map office.yaml (28x38)" in r.stdout
    lines = dict(line.split(None, 1) for line in r.stdout.splitlines()[1:])
    assert lines["rounds"].strip() == "3" and lines["completed"].strip() == "False"  # stopped at the cap
    again = invoke("run", "--map", EXAMPLES / "office.yaml", "--selector", "nf", "--agents", "2",
                   "--starts", "3,3;21,4", "--round-cap", "3", "--json")
    row = json.loads(again.stdout)
    assert row["rounds"] == 3 and len(row["coverage_curve"]) == 3 and not row["completed"]
    assert row["exploration_cost"] <= 2 * 3  # two agents, at most one move a round each


def test_gif_has_one_frame_per_round_plus_the_start(tmp_path):
    out = tmp_path / "run.gif"
    r = invoke("run", "--selector", "nf", "--size", "11", "--agents", "2", "--seed", "3",
               "--animate", out, "--json")
    assert r.exit_code == 0, r.output
    row = json.loads(r.stdout)  # still exactly one JSON object
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == row["rounds"] + 1
        assert im.size[0] >= 11 * 12
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]  # no temporary left behind
    # the library call, on a map, with a move-mode selector (no goals to draw)
    spec = load_map(EXAMPLES / "warehouse.map")
    config = ExperimentConfig(selector="hedac", agents=2, size=spec.size,
                              options=ModelOptions(round_cap=12))
    n = animate_run(config, 0, tmp_path / "hedac.gif", maze_factory=map_factory(spec, 2))
    with Image.open(tmp_path / "hedac.gif") as im:
        assert im.n_frames == n and 2 <= n <= 13


def test_animation_into_a_missing_folder_is_one_line(tmp_path):
    r = invoke("run", "--size", "9", "--animate", tmp_path / "nope" / "a.gif")
    assert r.exit_code == 2 and r.stderr.startswith("error: animation ") and "does not exist" in r.stderr


# --------------------------------------------------------------------------- malformed maps


def _colour_png(tmp_path):
    img = np.zeros((4, 4, 3), dtype=np.uint8)
    img[1:3, 1:3] = (255, 0, 0)
    return write_image(tmp_path / "colour.png", img, "RGB")


def _no_image_key(tmp_path):
    return write(tmp_path / "noimage.yaml", "resolution: 0.05\norigin: [0, 0, 0]\n")


def _missing_image(tmp_path):
    return ros_yaml(tmp_path / "missing.yaml", "gone.pgm")


def _walls_only(tmp_path):
    return write(tmp_path / "walls.txt", "###\n###\n")


MALFORMED = {
    "wrong header": (lambda t: write(t / "hdr.map", "type octile\nwidth 3\nheight 3\nmap\n...\n...\n...\n"),
                     "wrong header"),
    "no header": (lambda t: write(t / "nohdr.map", "...\n...\n"), "wrong header"),
    "bad height": (lambda t: write(t / "h.map", "type octile\nheight x\nwidth 3\nmap\n...\n"), "integers"),
    "too few rows": (lambda t: write(t / "rows.map", movingai(["...", "..."]).replace("height 2", "height 3")),
                     "height 3"),
    "ragged movingai": (lambda t: write(t / "ragged.map", movingai(["...", "..", "..."])), "ragged"),
    "ragged text": (lambda t: write(t / "ragged.txt", "####\n#..#\n#.#\n####\n"), "ragged"),
    "unknown char movingai": (lambda t: write(t / "char.map", movingai(["@@@", "@x@", "@@@"])), "'x'"),
    "unknown char text": (lambda t: write(t / "char.txt", "###\n#o#\n###\n"), "'o'"),
    "colour png": (_colour_png, "black-and-white"),
    "yaml without image": (_no_image_key, "'image'"),
    "missing image": (_missing_image, "gone.pgm"),
    "bad yaml": (lambda t: write(t / "bad.yaml", "image: [unclosed\n"), "YAML"),
    "bad threshold": (lambda t: ros_yaml(t / "th.yaml", "x.pgm", occupied_thresh=2), "occupied_thresh"),
    "not an image": (lambda t: write(t / "fake.png", "hello"), "cannot read"),
    "no free cell": (_walls_only, "no free cell"),
    "empty text": (lambda t: write(t / "empty.txt", "\n\n"), "empty"),
    "too many agents": (lambda t: write(t / "small.txt", "#####\n#...#\n#####\n"), "do not fit"),
    "unknown suffix": (lambda t: write(t / "m.csv", "1,0"), "unknown map format"),
    "no such file": (lambda t: t / "absent.map", "no such file"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_map_is_one_line_exit_2(tmp_path, case):
    make, needle = MALFORMED[case]
    path = make(tmp_path)
    r = invoke("run", "--map", path, "--agents", "4")
    assert r.exit_code == 2, r.output
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"error: map {path}: ") and needle in lines[0], lines[0]
    assert "Traceback" not in r.output
