"""Animated GIFs of one run: :func:`animate_run` (``explore run --animate out.gif``).

One frame per round, the first showing the state after the start (so ``rounds + 1`` frames). A
frame shows the ground truth faded (light grey free cells, mid-grey walls) where the central map
does not know it yet, the central known map (white free cells, dark walls), each agent's region
tinted with the agent's colour (strongly on known cells, lightly on unknown ones; a cell in several
regions gets diagonal stripes of their colours), the agents (discs), and for frontier selectors (``mode ==
"goal"``) each agent's goal (a square outline) and its planned path (dots). The planned path is
recomputed for display like the engine plans it: a BFS from the agent on its own known map
(unknown and free cells passable, walls and agents blocking), traced back in the selector's
``path_order`` (the engine also avoids cells barred by the anti-revisit rule, which the picture
does not). A strip below the grid holds the round number, the coverage and a legend.

Cells are drawn at 14 px up to 42 cells a side and smaller on larger maps (at least 3 px).
"""

from __future__ import annotations

import colorsys
import os
import tempfile
from pathlib import Path

import numpy as np

from mazex.core.api import AGENT, FREE, UNKNOWN, WALL, Kernels
from mazex.core.errors import ExploreError

FRAME_MS = 150
LAST_FRAME_MS = 1500
MAX_CELL_PX = 14
MIN_CELL_PX = 3
TARGET_PX = 600
MIN_WIDTH = 360

TRUTH_FREE = (226, 226, 226)
TRUTH_WALL = (172, 172, 172)
KNOWN_FREE = (255, 255, 255)
KNOWN_WALL = (40, 40, 48)
BACKGROUND = (250, 250, 250)
TEXT = (20, 20, 20)
REGION_ALPHA = 0.40   # region tint on known cells
UNKNOWN_ALPHA = 0.15  # and on cells the central map does not know yet
_BASE_COLOURS = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207), (0, 0, 128),
)


def agent_colours(n: int) -> list[tuple[int, int, int]]:
    """``n`` distinct colours: ten fixed ones, then hues spaced by the golden angle."""
    out = list(_BASE_COLOURS[:n])
    for k in range(len(out), n):
        h = (k * 0.6180339887) % 1.0
        r, g, b = colorsys.hsv_to_rgb(h, 0.75, 0.85)
        out.append((int(r * 255), int(g * 255), int(b * 255)))
    return out


def cell_px(rows: int, cols: int) -> int:
    """Pixels per cell for a grid: 14 px, smaller when the grid would be wider than ~600 px."""
    return int(max(MIN_CELL_PX, min(MAX_CELL_PX, TARGET_PX // max(rows, cols, 1))))


def _darker(c, f=0.6):
    return tuple(int(v * f) for v in c)


class FrameRenderer:
    """Draws frames of a batch-of-one engine; call :meth:`capture` from ``on_round``."""

    def __init__(self, engine, b: int = 0, label: str = ""):
        from PIL import Image, ImageDraw, ImageFont

        self._Image, self._ImageDraw = Image, ImageDraw
        self.font = ImageFont.load_default()
        self.b = b
        self.H, self.W, self.A = engine.H, engine.W, engine.A
        self.cell = cell_px(self.H, self.W)
        self.colours = agent_colours(self.A)
        self._colour_arr = np.asarray(self.colours, dtype=np.float64)
        yy, xx = np.mgrid[0:self.H * self.cell, 0:self.W * self.cell]
        self._diagonal = (yy + xx) // max(2, self.cell // 3)  # stripe number of each pixel
        self.goals = getattr(engine.selector, "mode", "goal") == "goal"
        self.order = getattr(engine.selector, "path_order", "durl")
        if self.order not in ("durl", "ulrd"):  # per-run priorities ("random"): drawn in SPEC order
            self.order = "durl"
        self.label = label
        self.grid_w, self.grid_h = self.W * self.cell, self.H * self.cell
        self.width = max(self.grid_w, MIN_WIDTH)
        self.frames: list = []
        self.legend, self.title_h = self._legend()
        self.height = self.grid_h + self.legend.height

    # ------------------------------------------------------------------ legend
    def _text_size(self, draw, text):
        x0, y0, x1, y1 = draw.textbbox((0, 0), text, font=self.font)
        return x1 - x0, y1 - y0

    def _legend(self):
        Image, ImageDraw = self._Image, self._ImageDraw
        probe = ImageDraw.Draw(Image.new("RGB", (4, 4)))
        _, th = self._text_size(probe, "Round 0123456789%")
        line_h = max(th, 12) + 6
        sw = 12  # swatch size
        items = [("rect", KNOWN_FREE, "known free"), ("rect", KNOWN_WALL, "known wall"),
                 ("rect", TRUTH_FREE, "unknown free"), ("rect", TRUTH_WALL, "unknown wall")]
        for i, col in enumerate(self.colours):
            items.append(("agent", col, f"agent {i}"))
        items.append(("tint", self.colours[0], "region (tint)"))
        if self.goals:
            items.append(("goal", self.colours[0], "goal"))
            items.append(("path", self.colours[0], "planned path"))
        # flow layout
        pad = 6
        x, y = pad, pad + line_h
        places = []
        for kind, col, text in items:
            tw, _ = self._text_size(probe, text)
            w = sw + 4 + tw + 14
            if x + w > self.width - pad and x > pad:
                x, y = pad, y + line_h
            places.append((x, y, kind, col, text))
            x += w
        height = y + line_h + pad
        img = Image.new("RGB", (self.width, height), BACKGROUND)
        d = ImageDraw.Draw(img)
        d.line([(0, 0), (self.width, 0)], fill=(200, 200, 200))
        for x, y, kind, col, text in places:
            top = y + (line_h - sw) // 2 - 2
            box = [x, top, x + sw - 1, top + sw - 1]
            if kind == "rect":
                d.rectangle(box, fill=col, outline=(120, 120, 120))
            elif kind == "tint":
                tint = tuple(int((1 - REGION_ALPHA) * a + REGION_ALPHA * c) for a, c in zip(KNOWN_FREE, col))
                d.rectangle(box, fill=tint, outline=(120, 120, 120))
            elif kind == "agent":
                d.ellipse(box, fill=col, outline=(0, 0, 0))
            elif kind == "goal":
                d.rectangle(box, outline=_darker(col), width=2)
            elif kind == "path":
                c = (x + sw // 2, top + sw // 2)
                for dx in (-4, 0, 4):
                    d.rectangle([c[0] + dx - 1, c[1] - 1, c[0] + dx + 1, c[1] + 1], fill=_darker(col))
            d.text((x + sw + 4, y), text, fill=TEXT, font=self.font)
        return img, pad + line_h

    # ------------------------------------------------------------------ frames
    def _paths(self, known, pos, goal):
        from mazex.kernels import bfs, trace_path

        want = np.any(goal != pos, axis=1)
        if not want.any():
            return np.zeros((self.A, self.H, self.W), dtype=bool)
        passable = Kernels.planning_passable(known)
        dist = bfs(passable, np.where(want[:, None], pos, -1).astype(np.int32))
        reach = want & (dist[np.arange(self.A), goal[:, 0], goal[:, 1]] > 0)
        targets = np.where(reach[:, None], goal, -1).astype(np.int32)
        path, _ = trace_path(dist, targets, self.order)
        return path

    def capture(self, engine) -> None:
        """Draw the engine's current state as the next frame."""
        s, b = engine.s, self.b
        truth, central = s.truth[b], s.central[b]
        pos, goal = s.pos[b].astype(int), s.goal[b].astype(int)
        rgb = np.empty((self.H, self.W, 3), dtype=np.float64)
        rgb[:] = TRUTH_FREE
        rgb[truth == WALL] = TRUTH_WALL
        rgb[(central == FREE) | (central == AGENT)] = KNOWN_FREE
        rgb[central == WALL] = KNOWN_WALL
        # region tint, stronger on known cells than on unknown ones so that the explored part
        # stands out; a cell in several agents' regions gets diagonal stripes of their colours
        c = self.cell
        not_wall = ~((central == WALL) | ((central == UNKNOWN) & (truth == WALL)))
        region = s.region[b] & not_wall[None]
        count = region.sum(axis=0)
        rank = np.cumsum(region, axis=0) - 1
        alpha = np.where(central == UNKNOWN, UNKNOWN_ALPHA, REGION_ALPHA) * (count > 0)

        def up(a):
            return np.repeat(np.repeat(a, c, axis=0), c, axis=1)

        count_px = up(count)
        stripe = self._diagonal % np.maximum(count_px, 1)
        tint = np.zeros(count_px.shape + (3,))
        for i in range(self.A):
            tint[up(region[i]) & (up(rank[i]) == stripe)] = self._colour_arr[i]
        alpha_px = up(alpha)[..., None]
        cells = ((1 - alpha_px) * up(rgb) + alpha_px * tint).astype(np.uint8)
        img = self._Image.new("RGB", (self.width, self.height), BACKGROUND)
        img.paste(self._Image.fromarray(cells, "RGB"), (0, 0))
        img.paste(self.legend, (0, self.grid_h))
        d = self._ImageDraw.Draw(img)
        if self.goals:
            path = self._paths(s.known[b], pos, goal)
            dot = max(1, c // 6)
            for i, col in enumerate(self.colours):
                dark = _darker(col)
                for r, cc in np.argwhere(path[i]):
                    if (r, cc) == tuple(pos[i]):
                        continue
                    x, y = cc * c + c // 2, r * c + c // 2
                    d.rectangle([x - dot, y - dot, x + dot, y + dot], fill=dark)
            for i, col in enumerate(self.colours):
                if (goal[i] != pos[i]).any():
                    r, cc = goal[i]
                    d.rectangle([cc * c + 1, r * c + 1, cc * c + c - 2, r * c + c - 2],
                                outline=_darker(col), width=2 if c >= 8 else 1)
        for i, col in enumerate(self.colours):
            r, cc = pos[i]
            d.ellipse([cc * c + 1, r * c + 1, cc * c + c - 2, r * c + c - 2], fill=col,
                      outline=(0, 0, 0))
        target = engine.target[b]
        cov = float(((central != UNKNOWN) & target).sum()) / max(int(target.sum()), 1)
        title = f"round {int(s.rounds[b])}   coverage {cov:.0%}"
        if self.label:
            title += f"   {self.label}"
        d.text((6, self.grid_h + 6), title, fill=TEXT, font=self.font)
        self.frames.append(img.convert("P", palette=self._Image.Palette.ADAPTIVE, colors=255))

    def save(self, path: str | Path) -> int:
        """Write the frames as a looping GIF, atomically (a temporary file, then ``os.replace``)."""
        if not self.frames:
            raise ExploreError("no frames to write")
        path = Path(path)
        durations = [FRAME_MS] * len(self.frames)
        durations[-1] = LAST_FRAME_MS
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
        try:
            with os.fdopen(fd, "wb") as fh:
                self.frames[0].save(fh, format="GIF", save_all=True, append_images=self.frames[1:],
                                    duration=durations, loop=0, disposal=1, optimize=False)
            mask = os.umask(0)
            os.umask(mask)
            os.chmod(tmp, 0o666 & ~mask)  # mkstemp's 0600 would outlive the rename
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
            raise
        return len(self.frames)


def _check_target(path) -> Path:
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ExploreError(f"animation {path}: folder {parent} does not exist")
    if path.is_dir():
        raise ExploreError(f"animation {path}: is a folder")
    return path


def run_animated(config, seed: int, path, maze_factory=None, **kwargs) -> tuple[dict, int]:
    """One run with every round drawn; writes the GIF and returns ``(result row, frame count)``.

    :param kwargs: passed on to :func:`mazex.core.run_batch` (e.g. ``registry``).
    """
    from mazex.core.experiment import run_batch

    path = _check_target(path)
    holder: dict = {}

    def on_round(engine):
        r = holder.get("r")
        if r is None:
            label = f"{engine.selector.name} | {engine.A} agents"
            r = holder["r"] = FrameRenderer(engine, 0, label)
        r.capture(engine)

    row = run_batch(config, [seed], maze_factory=maze_factory, on_round=on_round, **kwargs)[0]
    return row, holder["r"].save(path)


def animate_run(config, seed: int, path, maze_factory=None) -> int:
    """Run ``config`` once with ``seed`` and write an animated GIF of it to ``path``.

    :param config: an :class:`~mazex.core.ExperimentConfig`.
    :param seed: the run's seed (maze and starts, or starts on a map's ``maze_factory``).
    :param path: the GIF to write (atomically).
    :param maze_factory: ``seed -> (grid, starts)`` instead of the generator (e.g. a map).
    :returns: the number of frames (the run's rounds + 1).
    """
    return run_animated(config, seed, path, maze_factory)[1]
