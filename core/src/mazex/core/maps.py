"""Real maps from files: MovingAI ``.map``, ROS map_server ``.yaml``, plain ``.txt`` and ``.png``.

:func:`load_map` reads a file into a :class:`MapSpec` whose ``grid`` is the grid exactly as it is
run (int8, 0 free, 1 wall); :func:`save_map` writes a grid as a MovingAI or ROS map that loads
back to the same grid (``explore map export``). :func:`map_factory` turns a grid into the ``maze_factory`` that
:func:`mazex.core.run_batch` takes, with fixed starts or random starts drawn from the seed, and
:func:`run_map` is a batch on a map with the result rows completed (``size``, ``map``).

Formats, chosen by the file's suffix:

- ``.map`` (MovingAI): the header ``type octile``, ``height H``, ``width W``, ``map``, then ``H``
  rows of ``W`` characters; ``.`` and ``G`` are free, ``@ O T S W`` are blocked (swamp and water
  included). Agents move in four directions whatever the ``type``.
- ``.yaml`` / ``.yml`` (ROS map_server): keys ``image`` (required; a PGM or PNG, relative to the
  YAML file), ``resolution``, ``origin``, ``negate`` (0), ``occupied_thresh`` (0.65),
  ``free_thresh`` (0.196), ``mode`` (``trinary``). A pixel's occupancy is
  ``p = (255 - value) / 255`` (``value / 255`` when negated), from the mean of its colour channels;
  ``p > occupied_thresh`` is a wall, ``p < free_thresh`` free, anything between is unknown and is
  treated as blocked. ``scale`` and ``raw`` maps are read as trinary (a note says so). The image's
  top row is the grid's row 0.
- ``.txt``: rows of ``#`` (wall) and ``.`` (free); trailing spaces and blank lines around the map are
  ignored.
- ``.png`` / ``.pgm`` / ``.bmp``: a black-and-white or grey image, one pixel a cell: grey value
  below 128 is a wall, 128 or above free (alpha is ignored); an image with colour is an error.

A map whose outer ring is not all blocked is padded with a ring of walls, so the grid as run (and
``rows``/``cols`` in the results, and the cells of ``starts``) are one larger on every side than
the file; ``MapSpec.padded`` says whether that happened.

Every problem is an :class:`~mazex.core.errors.ExploreError` with one line
``map FILE: problem``. Reading is bounded: a file over ``MAP_BYTES_MAX`` (64 MiB) and a grid,
declared or read, over ``MAP_SIDE_MAX`` (20,000) a side or ``MAP_CELLS_MAX`` (4,000,000) cells is
refused before it is decoded (:mod:`mazex.core.limits`).
"""

from __future__ import annotations

import json
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from mazex.core.errors import ExploreError
from mazex.core.limits import MAP_BYTES_MAX, MAP_CELLS_MAX, MAP_SIDE_MAX
from mazex.core.maze import outer_ring_is_wall

FREE, WALL = 0, 1

MOVINGAI_FREE = frozenset(".G")
MOVINGAI_BLOCKED = frozenset("@OTSW")
GREY_THRESHOLD = 128  # black-and-white images: grey value < 128 is a wall
ROS_DEFAULTS = {"negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}
SUFFIXES = {".map": "movingai", ".yaml": "ros", ".yml": "ros", ".txt": "text",
            ".png": "image", ".pgm": "image", ".bmp": "image"}


@dataclass(frozen=True, eq=False)
class MapSpec:
    """A map read from a file.

    :param grid: ``(rows, cols)`` int8, 0 free, 1 wall, walled border: the grid as run.
    :param name: the file's name (the ``map`` column of the results).
    :param path: the file as given.
    :param format: ``movingai``, ``ros``, ``text`` or ``image``.
    :param padded: a wall ring was added around the file's cells (they are shifted by one).
    :param resolution: metres per cell (ROS maps), else ``None``.
    :param origin: the ROS ``origin`` (x, y, yaw), else ``None``.
    :param notes: things the reader did that a user may want to know (e.g. ``scale`` read as
        trinary).
    """

    grid: np.ndarray
    name: str
    path: str
    format: str
    padded: bool = False
    resolution: float | None = None
    origin: tuple | None = None
    notes: tuple[str, ...] = field(default=())

    @property
    def rows(self) -> int:
        return int(self.grid.shape[0])

    @property
    def cols(self) -> int:
        return int(self.grid.shape[1])

    @property
    def size(self) -> int:
        """``max(rows, cols)``: the ``size`` reported for runs on this map."""
        return max(self.rows, self.cols)


class _Bad(Exception):
    """A problem with the file; :func:`load_map` prefixes it with ``map FILE:``."""


# --------------------------------------------------------------------------- readers


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise _Bad("is not a text file (not UTF-8)") from None


def _check_dims(rows: int, cols: int, what: str = "the map") -> None:
    """Refuse a grid larger than the stated limits before anything that size is allocated."""
    if rows > MAP_SIDE_MAX or cols > MAP_SIDE_MAX or rows * cols > MAP_CELLS_MAX:
        raise _Bad(f"{what} is {rows}x{cols}, larger than the limit ({MAP_SIDE_MAX} a side and "
                   f"{MAP_CELLS_MAX:,} cells)")


def _char_rows(lines: list[str], first_line: int, legal: dict[str, int], what: str) -> np.ndarray:
    width = len(lines[0])
    for i, line in enumerate(lines):
        if len(line) != width:
            raise _Bad(f"ragged rows: line {first_line + i} has {len(line)} characters, expected {width}")
    _check_dims(len(lines), width)
    codes = np.frombuffer("".join(lines).encode("utf-32-le"), dtype=np.uint32).reshape(len(lines), width)
    grid = np.full(codes.shape, -1, dtype=np.int8)
    for ch, value in legal.items():
        grid[codes == ord(ch)] = value
    bad = np.argwhere(grid < 0)
    if len(bad):
        i, j = (int(v) for v in bad[0])
        raise _Bad(f"unknown character {lines[i][j]!r} at line {first_line + i}, column {j + 1} "
                   f"(expected {what})")
    return grid


def _read_movingai(path: Path) -> tuple[np.ndarray, dict]:
    lines = [line.rstrip("\r\n") for line in _read_text(path).split("\n")]
    header: dict[str, str] = {}
    expected = ("type", "height", "width", "map")
    for k, key in enumerate(expected):
        if k >= len(lines):
            raise _Bad(f"wrong header: missing '{key}' line {k + 1}")
        parts = lines[k].split()
        if not parts or parts[0].lower() != key or (key == "map") != (len(parts) == 1) or len(parts) > 2:
            want = "map" if key == "map" else f"{key} VALUE"
            raise _Bad(f"wrong header: line {k + 1} is {lines[k].strip()!r}, expected '{want}'")
        header[key] = parts[1] if len(parts) > 1 else ""
    try:
        height, width = int(header["height"]), int(header["width"])
    except ValueError:
        raise _Bad(f"wrong header: height and width must be integers, got "
                   f"{header['height']!r} and {header['width']!r}") from None
    if height < 1 or width < 1:
        raise _Bad(f"wrong header: height and width must be at least 1, got {height}x{width}")
    _check_dims(height, width, "the header's map")
    body = [line.rstrip() for line in lines[4:]]
    while body and not body[-1]:
        body.pop()
    if len(body) != height:
        raise _Bad(f"header says height {height} but the map has {len(body)} rows")
    legal = {ch: FREE for ch in MOVINGAI_FREE} | {ch: WALL for ch in MOVINGAI_BLOCKED}
    for i, line in enumerate(body):
        if len(line) != width:
            raise _Bad(f"ragged rows: line {5 + i} has {len(line)} characters, header says width {width}")
    grid = _char_rows(body, 5, legal, "one of . G @ O T S W")
    notes = []
    if header["type"].lower() != "octile":
        notes.append(f"map type {header['type']!r} is read like octile (agents move in 4 directions)")
    return grid, {"notes": notes}


def _read_plain(path: Path) -> tuple[np.ndarray, dict]:
    lines = [line.rstrip() for line in _read_text(path).splitlines()]
    first = 1
    while lines and not lines[0]:
        lines.pop(0)
        first += 1
    while lines and not lines[-1]:
        lines.pop()
    if not lines:
        raise _Bad("is empty (expected rows of '#' and '.')")
    return _char_rows(lines, first, {"#": WALL, ".": FREE}, "'#' or '.'"), {}


def _open_image(path: Path, label: str):
    from PIL import Image, UnidentifiedImageError

    if not path.is_file():
        raise _Bad(f"{label} {path} not found")
    if path.stat().st_size > MAP_BYTES_MAX:
        raise _Bad(f"{label} {path.name} is larger than the limit ({MAP_BYTES_MAX:,} bytes)")
    try:
        img = Image.open(path)  # reads the header only
        cols, rows = img.size
        _check_dims(rows, cols, f"{label} {path.name}")
        img.load()
    except _Bad:
        raise
    except (UnidentifiedImageError, Image.DecompressionBombError) as exc:
        raise _Bad(f"cannot read {label} {path.name}: {' '.join(str(exc).split())}") from None
    except Exception as exc:  # a malformed file can make the decoder raise almost anything
        raise _Bad(f"cannot read {label} {path.name}: {type(exc).__name__}: "
                   f"{' '.join(str(exc).split())}") from None
    return img


def _channels(img) -> tuple[np.ndarray, bool]:
    """``(H, W, C)`` float array of colour channels (0-255), and whether the image has colour."""
    if img.mode in ("I", "I;16", "I;16B", "I;16L", "I;16N"):
        arr = np.asarray(img, dtype=np.float64)
        top = 65535.0 if arr.max(initial=0) > 255 or img.mode.startswith("I;16") else 255.0
        return (arr * (255.0 / top))[..., None], False
    if img.mode == "F":
        return np.asarray(img, dtype=np.float64)[..., None], False
    if img.mode in ("1", "L", "LA", "La"):
        return np.asarray(img.convert("L"), dtype=np.float64)[..., None], False
    rgb = np.asarray(img.convert("RGB"), dtype=np.int16)
    colour = bool((rgb[..., 0] != rgb[..., 1]).any() or (rgb[..., 1] != rgb[..., 2]).any())
    return rgb.astype(np.float64), colour


def _read_bw_image(path: Path) -> tuple[np.ndarray, dict]:
    img = _open_image(path, "image")
    chans, colour = _channels(img)
    if colour:
        raise _Bad("is not a black-and-white or grey image (it has colour pixels)")
    value = chans[..., 0]
    return np.where(value < GREY_THRESHOLD, WALL, FREE).astype(np.int8), {}


def _number(meta: dict, key: str, lo: float | None = None, hi: float | None = None) -> float:
    value = meta.get(key, ROS_DEFAULTS.get(key))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _Bad(f"'{key}' must be a number, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise _Bad(f"'{key}' must be in [{lo}, {hi}], got {value}")
    return float(value)


def _read_ros(path: Path) -> tuple[np.ndarray, dict]:
    import yaml

    try:
        meta = yaml.safe_load(_read_text(path))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise _Bad(f"is not valid YAML{where}") from None
    if not isinstance(meta, dict):
        raise _Bad("is not a ROS map YAML (expected a mapping with 'image', 'resolution', ...)")
    if "image" not in meta:
        raise _Bad("has no 'image' key (the ROS map YAML names its PGM or PNG image)")
    if not isinstance(meta["image"], str) or not meta["image"].strip():
        raise _Bad(f"'image' must be a file name, got {meta['image']!r}")
    negate = meta.get("negate", ROS_DEFAULTS["negate"])
    if negate not in (0, 1, True, False):
        raise _Bad(f"'negate' must be 0 or 1, got {negate!r}")
    occupied = _number(meta, "occupied_thresh", 0.0, 1.0)
    free = _number(meta, "free_thresh", 0.0, 1.0)
    if free > occupied:
        raise _Bad(f"'free_thresh' ({free}) is above 'occupied_thresh' ({occupied})")
    resolution = None
    if "resolution" in meta:
        resolution = _number(meta, "resolution", 0.0)
    origin = meta.get("origin")
    if origin is not None:
        if not isinstance(origin, (list, tuple)) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in origin):
            raise _Bad(f"'origin' must be a list of numbers [x, y, yaw], got {origin!r}")
        origin = tuple(float(v) for v in origin)
    mode = str(meta.get("mode", ROS_DEFAULTS["mode"])).strip().lower()
    notes = []
    if mode in ("scale", "raw"):
        notes.append(f"mode '{mode}' is read as trinary (free below free_thresh, wall above "
                     f"occupied_thresh, unknown in between is blocked)")
    elif mode != "trinary":
        raise _Bad(f"unknown 'mode' {mode!r} (expected trinary, scale or raw)")
    image = Path(meta["image"]).expanduser()
    if not image.is_absolute():
        image = path.parent / image
    if not image.is_file():
        raise _Bad(f"image file {meta['image']!r} not found (looked for {image})")
    chans, _ = _channels(_open_image(image, "image"))
    value = chans.mean(axis=2)
    p = value / 255.0 if negate else (255.0 - value) / 255.0
    grid = np.full(value.shape, WALL, dtype=np.int8)  # unknown is blocked
    grid[p < free] = FREE
    grid[p > occupied] = WALL
    return grid, {"resolution": resolution, "origin": origin, "notes": notes}


_READERS = {"movingai": _read_movingai, "ros": _read_ros, "text": _read_plain, "image": _read_bw_image}


def load_map(path: str | Path) -> MapSpec:
    """Read a map file (format by suffix) into the grid as run.

    :raises ExploreError: ``map FILE: problem`` for a missing file, an unknown suffix or anything
        malformed, and for a map without a free cell.
    """
    label = str(path)
    p = Path(path)
    try:
        fmt = SUFFIXES.get(p.suffix.lower())
        if fmt is None:
            raise _Bad(f"unknown map format {p.suffix or '(no suffix)'!r} "
                       f"(expected .map, .yaml, .txt or .png)")
        if not p.is_file():
            raise _Bad("no such file")
        if p.stat().st_size > MAP_BYTES_MAX:
            raise _Bad(f"is {p.stat().st_size:,} bytes, larger than the limit ({MAP_BYTES_MAX:,})")
        grid, extra = _READERS[fmt](p)
        padded = not outer_ring_is_wall(grid)
        if padded:
            grid = np.pad(grid, 1, constant_values=WALL)
        if not (grid == FREE).any():
            raise _Bad("has no free cell")
    except _Bad as exc:
        raise ExploreError(f"map {label}: {exc}") from None
    except OSError as exc:
        raise ExploreError(f"map {label}: cannot read it ({exc.strerror or exc})") from None
    except Exception as exc:  # a parser's own error on a malformed file: still one line
        raise ExploreError(f"map {label}: cannot be read ({type(exc).__name__}: "
                           f"{' '.join(str(exc).split())[:200]})") from None
    return MapSpec(grid=np.ascontiguousarray(grid, dtype=np.int8), name=p.name, path=label,
                   format=fmt, padded=padded, resolution=extra.get("resolution"),
                   origin=extra.get("origin"), notes=tuple(extra.get("notes", ())))


# --------------------------------------------------------------------------- writers

#: what :func:`save_map` writes, by suffix
WRITERS = {".map": "movingai", ".yaml": "ros", ".yml": "ros"}
ROS_FREE_PIXEL, ROS_WALL_PIXEL = 254, 0  # map_saver's values: p = 0.004 (free), 1.0 (occupied)


def save_map(grid: np.ndarray, path: str | Path, resolution: float = 1.0) -> list[Path]:
    """Write ``grid`` (0 free, 1 wall, every cell as run: the outer ring included) as a map file
    that :func:`load_map` reads back to the same grid; returns the files written.

    - ``.map``: MovingAI, ``type octile``, ``.`` free and ``@`` wall.
    - ``.yaml`` / ``.yml``: ROS map_server, with its image ``NAME.pgm`` beside it (binary PGM,
      254 free, 0 wall; ``negate: 0``, the default thresholds, ``mode: trinary``, origin 0),
      ``resolution`` metres per cell.

    :raises ExploreError: one line: another suffix, a grid that is not 0/1 with a walled ring
        (it would not load back as it is), a file that cannot be written.
    """
    p = Path(path)
    fmt = writer_format(p)
    g = np.asarray(grid)
    if g.ndim != 2 or not np.isin(g, (FREE, WALL)).all() or not outer_ring_is_wall(g):
        raise ExploreError("a map to write must be a 2-D grid of 0 and 1 with a walled outer ring")
    try:
        if fmt == "movingai":
            return [_write_movingai(g, p)]
        return _write_ros(g, p, resolution)
    except OSError as exc:
        raise ExploreError(f"cannot write {path}: {exc.strerror or exc}") from None


def writer_format(path: str | Path) -> str:
    """``movingai`` or ``ros``: what :func:`save_map` writes to ``path``, by its suffix.

    :raises ExploreError: one line for any other suffix.
    """
    suffix = Path(path).suffix
    fmt = WRITERS.get(suffix.lower())
    if fmt is None:
        raise ExploreError(f"--out {path}: cannot write {suffix or '(no suffix)'!r} maps "
                           f"(expected .map for MovingAI or .yaml for ROS)")
    return fmt


def _write_movingai(grid: np.ndarray, path: Path) -> Path:
    rows = ["".join(np.where(row == WALL, "@", ".")) for row in grid]
    head = f"type octile\nheight {grid.shape[0]}\nwidth {grid.shape[1]}\nmap\n"
    path.write_text(head + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def _write_ros(grid: np.ndarray, path: Path, resolution: float) -> list[Path]:
    image = path.with_suffix(".pgm")
    pixels = np.where(grid == WALL, ROS_WALL_PIXEL, ROS_FREE_PIXEL).astype(np.uint8)
    header = f"P5\n{grid.shape[1]} {grid.shape[0]}\n255\n".encode("ascii")
    image.write_bytes(header + pixels.tobytes())
    meta = (f"image: {json.dumps(image.name)}\nmode: trinary\nresolution: {float(resolution)!r}\n"
            f"origin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: {ROS_DEFAULTS['occupied_thresh']}\n"
            f"free_thresh: {ROS_DEFAULTS['free_thresh']}\n")
    path.write_text(meta, encoding="utf-8")
    return [path, image]


# --------------------------------------------------------------------------- starts


def parse_starts(text: str) -> np.ndarray:
    """``"r,c;r,c"`` -> ``(N, 2)`` int32 (cells of the grid as run, row then column).

    :raises ExploreError: when the text is not of that form.
    """
    cells = []
    for item in str(text).split(";"):
        if not item.strip():
            continue
        parts = item.split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            cells.append((int(parts[0]), int(parts[1])))
        except ValueError:
            raise ExploreError(f"--starts needs 'row,col;row,col;...', got {text!r}") from None
    if not cells:
        raise ExploreError(f"--starts needs 'row,col;row,col;...', got {text!r}")
    return np.array(cells, dtype=np.int32).reshape(-1, 2)


def largest_component(grid: np.ndarray) -> np.ndarray:
    """``(H, W)`` bool: the largest 4-connected area of free cells (ties: the one whose first cell
    comes first in row-major order)."""
    h, w = grid.shape
    free = (np.asarray(grid) == FREE).ravel()
    label = np.full(h * w, -1, dtype=np.int64)
    best, best_size = -1, 0
    n = 0
    for start in np.flatnonzero(free):
        if label[start] >= 0:
            continue
        label[start] = n
        queue = deque([int(start)])
        size = 0
        while queue:
            cell = queue.popleft()
            size += 1
            r, c = divmod(cell, w)
            for nb, ok in ((cell - w, r > 0), (cell + w, r < h - 1), (cell - 1, c > 0),
                           (cell + 1, c < w - 1)):
                if ok and free[nb] and label[nb] < 0:
                    label[nb] = n
                    queue.append(nb)
        if size > best_size:
            best, best_size = n, size
        n += 1
    return (label == best).reshape(h, w) if best >= 0 else np.zeros((h, w), dtype=bool)


def check_starts(grid: np.ndarray, starts, agents: int, name: str | None = None) -> np.ndarray:
    """Validate fixed starts: ``agents`` distinct free cells of ``grid``; returns ``(A, 2)`` int32.

    :raises ExploreError: one line naming the first bad cell.
    """
    where = f" of map {name}" if name else ""
    st = np.asarray(starts, dtype=np.int64)
    if st.ndim != 2 or st.shape[1] != 2:
        raise ExploreError("starts must be (row, col) pairs")
    if len(st) != agents:
        raise ExploreError(f"--starts gives {len(st)} cell{'' if len(st) == 1 else 's'} "
                           f"but --agents is {agents}")
    h, w = grid.shape
    seen = set()
    for r, c in st.tolist():
        if not (0 <= r < h and 0 <= c < w):
            raise ExploreError(f"--starts cell {r},{c} is outside the {h}x{w} grid{where}")
        if grid[r, c] != FREE:
            raise ExploreError(f"--starts cell {r},{c} is a wall{where}")
        if (r, c) in seen:
            raise ExploreError(f"--starts cell {r},{c} is given twice")
        seen.add((r, c))
    return st.astype(np.int32)


def map_factory(grid, agents: int, starts=None, *, name: str | None = None):
    """The ``maze_factory`` (``seed -> (grid, starts)``) for runs on a fixed grid.

    :param grid: the grid as run (an ``(H, W)`` array with a walled border) or a :class:`MapSpec`.
    :param agents: number of agents.
    :param starts: ``(A, 2)`` fixed start cells (checked now); ``None`` draws ``agents`` distinct
        cells per seed, uniformly with ``numpy.random.default_rng(seed)``, among the free cells of
        the grid's largest 4-connected free area (so every agent can reach every other's area).
    :param name: the map's file for error messages (a :class:`MapSpec`'s ``path``).
    :raises ExploreError: bad starts, or more agents than the largest free area has cells.
    """
    if isinstance(grid, MapSpec):
        name = name or grid.path
        grid = grid.grid
    grid = np.ascontiguousarray(grid, dtype=np.int8)
    label = f"map {name}" if name else "the map"
    if grid.ndim != 2 or min(grid.shape) < 3:
        raise ExploreError(f"{label}: the grid must be 2-D and at least 3x3")
    if not outer_ring_is_wall(grid):
        raise ExploreError(f"{label}: the grid's border ring must be walls")
    if agents < 1:
        raise ExploreError(f"agents must be at least 1, got {agents}")
    if starts is not None:
        fixed = check_starts(grid, starts, agents, name)

        def fixed_factory(seed: int) -> tuple[np.ndarray, np.ndarray]:
            return grid.copy(), fixed.copy()

        return fixed_factory
    cells = np.argwhere(largest_component(grid)).astype(np.int32)
    if agents > len(cells):
        total = int((grid == FREE).sum())
        extra = f" ({total} free cells in all)" if total != len(cells) else ""
        raise ExploreError(f"{label}: {agents} agents do not fit in the {len(cells)} free cells of "
                           f"its largest connected area{extra}")

    def random_factory(seed: int) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng(seed)
        pick = rng.choice(len(cells), size=agents, replace=False)
        return grid.copy(), cells[pick].copy()

    return random_factory


# --------------------------------------------------------------------------- runs


def map_config(config, spec: MapSpec):
    """``config`` with ``size`` set to the map's ``max(rows, cols)`` (the generator's
    ``size`` and ``obstacle_prob`` are not used on a map)."""
    return replace(config, size=spec.size)


def run_map(config, spec: MapSpec, seeds: Sequence[int], starts=None, **kwargs) -> list[dict[str, Any]]:
    """A batch on a map (for ``explore run --map``, sweeps and tuning): random starts per seed
    unless ``starts`` are given; rows have ``size = max(rows, cols)`` and ``map`` = the file name.

    :param kwargs: passed on to :func:`mazex.core.run_batch` (``registry``, ``on_round``, ...).
    """
    from mazex.core.experiment import run_batch

    factory = map_factory(spec, config.agents, starts)
    rows = run_batch(map_config(config, spec), seeds, maze_factory=factory, **kwargs)
    for row in rows:
        row["map"] = spec.name
    return rows
