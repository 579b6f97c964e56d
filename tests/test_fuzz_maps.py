"""Fuzzed map files (issue 13, item 5): random bytes and mutations of valid ``.map``,
``.yaml`` + ``.pgm``, ``.png`` and ``.txt`` files. Every one either loads into a walled grid or
fails with one line ``map FILE: ...`` (exit code 2 on the command line), never a traceback, and
within a bounded time (the size limits of :mod:`mazex.core.limits` refuse large declared grids
before they are decoded).

Each test writes ``examples(n)`` files (the Hypothesis default profile: n; ``long``: 20 n)."""

import io
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from typer.testing import CliRunner

from conftest import examples
from mazex.cli.app import app
from mazex.core import ExploreError
from mazex.core.maps import MapSpec, load_map

ROOT = Path(__file__).resolve().parents[1]
WAREHOUSE = (ROOT / "examples" / "maps" / "warehouse.map").read_bytes()
OFFICE_YAML = (ROOT / "examples" / "maps" / "office.yaml").read_bytes()
OFFICE_PGM = (ROOT / "examples" / "maps" / "office.pgm").read_bytes()
TEXT = b"#######\n#..#..#\n#.....#\n#######\n"
SECONDS = 5.0  # far above any load of a valid small file; a bounded parser stays well under it


def png_bytes() -> bytes:
    img = np.full((6, 8), 255, dtype=np.uint8)
    img[0], img[-1], img[:, 0], img[:, -1], img[2, 3] = 0, 0, 0, 0, 0
    buf = io.BytesIO()
    Image.fromarray(img, "L").save(buf, "PNG")
    return buf.getvalue()


PNG = png_bytes()
VALID = {".map": WAREHOUSE, ".txt": TEXT, ".png": PNG, ".pgm": OFFICE_PGM}


@st.composite
def mutated(draw, data: bytes):
    """``data`` with a few random edits: overwrite, insert, delete a range, truncate."""
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["overwrite", "insert", "delete", "truncate", "digits"]))
        at = draw(st.integers(0, max(0, len(out) - 1)))
        if kind == "overwrite" and out:
            out[at] = draw(st.integers(0, 255))
        elif kind == "insert":
            out[at:at] = draw(st.binary(min_size=1, max_size=8))
        elif kind == "delete":
            del out[at:at + draw(st.integers(1, 32))]
        elif kind == "truncate":
            del out[at:]
        else:  # a number made huge or odd: headers declare sizes
            out[at:at] = draw(st.sampled_from([b"99999", b"-1", b"0", b"4294967296", b"1e9", b"\n"]))
    return bytes(out)


def check_loads_or_one_line(path: Path) -> None:
    t0 = time.monotonic()
    try:
        spec = load_map(path)
    except ExploreError as exc:
        text = str(exc)
        assert text.startswith(f"map {path}: ") and "\n" not in text, text
        assert "Traceback" not in text
    else:
        assert isinstance(spec, MapSpec) and spec.grid.ndim == 2 and spec.grid.dtype == np.int8
        g = spec.grid
        assert g[0].all() and g[-1].all() and g[:, 0].all() and g[:, -1].all()
        assert (g == 0).any() and set(np.unique(g)) <= {0, 1}
    assert time.monotonic() - t0 < SECONDS


@pytest.mark.parametrize("suffix", [".map", ".txt", ".png", ".pgm", ".yaml"])
@settings(max_examples=examples(25))
@given(data=st.binary(max_size=512))
def test_random_bytes_load_or_fail_in_one_line(tmp_path_factory, suffix, data):
    path = tmp_path_factory.mktemp("fuzz") / f"random{suffix}"
    path.write_bytes(data)
    check_loads_or_one_line(path)


@pytest.mark.parametrize("suffix", sorted(VALID))
@settings(max_examples=examples(40))
@given(data=st.data())
def test_mutated_valid_files_load_or_fail_in_one_line(tmp_path_factory, suffix, data):
    path = tmp_path_factory.mktemp("fuzz") / f"mutated{suffix}"
    path.write_bytes(data.draw(mutated(VALID[suffix])))
    check_loads_or_one_line(path)


@settings(max_examples=examples(40))
@given(yaml=mutated(OFFICE_YAML), pgm=st.one_of(st.just(OFFICE_PGM), mutated(OFFICE_PGM)))
def test_mutated_ros_maps_load_or_fail_in_one_line(tmp_path_factory, yaml, pgm):
    where = tmp_path_factory.mktemp("fuzz")
    (where / "office.pgm").write_bytes(pgm)
    path = where / "office.yaml"
    path.write_bytes(yaml)
    check_loads_or_one_line(path)


@pytest.mark.parametrize("suffix", sorted(VALID))
@settings(max_examples=examples(6))
@given(data=st.data())
def test_the_command_line_exits_0_or_2_with_one_line(tmp_path_factory, suffix, data):
    path = tmp_path_factory.mktemp("fuzz") / f"cli{suffix}"
    path.write_bytes(data.draw(mutated(VALID[suffix])))
    r = CliRunner().invoke(app, ["run", "--map", str(path), "--agents", "1", "--round-cap", "2",
                                 "--selector", "nf", "--json"])
    assert r.exit_code in (0, 2), r.output
    assert "Traceback" not in r.output
    if r.exit_code == 2:
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"error: map {path}: "), r.stderr
