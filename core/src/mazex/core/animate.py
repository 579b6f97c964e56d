"""Animated GIFs of one run: :func:`animate_run` (``explore run --animate out.gif``).

One frame per round, the first showing the state after the start (so ``rounds + 1`` frames). A
frame shows the ground truth in greys where the central map does not know it yet (mid-grey free
cells, dark grey walls), the central known map (white free cells, near-black walls), each agent's
region tinted with the agent's colour (strongly on known cells, faintly on the grey unknown ones,
so known and unknown stay apart; a cell in several regions gets diagonal stripes of their
colours), the agents (discs), and for frontier selectors (``mode == "goal"``) each agent's goal (a
square outline) and its planned path (dots). The planned path is
recomputed for display like the engine plans it: a BFS from the agent on its own known map
(unknown and free cells passable, walls and agents blocking), traced back in the selector's
``path_order`` (the engine also avoids cells barred by the anti-revisit rule, which the picture
does not). A strip below the grid holds the round number, the coverage and a legend, whose
swatches are drawn exactly like the cells: each agent's disc on its region's tint.

Colours come from one fixed palette (Okabe-Ito first, colour-blind safe), so every frame shares it.
``max_bytes`` keeps a GIF under a size by keeping every k-th frame (the first and last always).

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

TRUTH_FREE = (168, 168, 168)   # unknown free: mid grey
TRUTH_WALL = (108, 108, 108)   # unknown wall: dark grey
KNOWN_FREE = (255, 255, 255)
KNOWN_WALL = (28, 28, 34)
BACKGROUND = (250, 250, 250)
TEXT = (20, 20, 20)
OUTLINE = (120, 120, 120)
RULE = (200, 200, 200)
REGION_ALPHA = 0.40   # region tint on known cells
UNKNOWN_ALPHA = 0.20  # and on cells the central map does not know yet
#: Okabe & Ito's colour-blind-safe colours (black left for the walls), then a few more
_BASE_COLOURS = (
    (0, 114, 178), (230, 159, 0), (0, 158, 115), (213, 94, 0), (204, 121, 167),
    (86, 180, 233), (240, 228, 66), (128, 64, 160), (120, 80, 40), (0, 80, 80),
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


def tinted(base, colour, alpha: float) -> tuple[int, int, int]:
    """``base`` with ``alpha`` of ``colour`` over it, rounded as the frames round it."""
    mixed = (1 - alpha) * np.asarray(base, dtype=np.float64) + alpha * np.asarray(colour, dtype=np.float64)
    return tuple(int(v) for v in mixed.astype(np.uint8))


def frame_colours(agent_cols) -> list[tuple[int, int, int]]:
    """Every colour a frame draws: the cells, each agent's tints, disc and goal colour, the text."""
    out = [KNOWN_FREE, KNOWN_WALL, TRUTH_FREE, TRUTH_WALL, BACKGROUND, TEXT, OUTLINE, RULE, (0, 0, 0)]
    for col in agent_cols:
        out += [tuple(col), _darker(col), tinted(KNOWN_FREE, col, REGION_ALPHA),
                tinted(TRUTH_FREE, col, UNKNOWN_ALPHA)]
    return list(dict.fromkeys(out))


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
        self._palette = None  # built on the first frame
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
            items.append(("agent", col, f"agent {i} + region"))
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
        d.line([(0, 0), (self.width, 0)], fill=RULE)
        for x, y, kind, col, text in places:
            top = y + (line_h - sw) // 2 - 2
            box = [x, top, x + sw - 1, top + sw - 1]
            if kind == "rect":
                d.rectangle(box, fill=col, outline=OUTLINE)
            elif kind == "agent":  # the disc on its region's tint, as on the grid
                d.rectangle(box, fill=tinted(KNOWN_FREE, col, REGION_ALPHA), outline=OUTLINE)
                d.ellipse([box[0] + 2, box[1] + 2, box[2] - 2, box[3] - 2], fill=col, outline=(0, 0, 0))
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
        self.frames.append(self._to_palette(img))

    def _to_palette(self, img):
        """The frame in palette mode: on the fixed palette of :func:`frame_colours` (shared by
        every frame, so the GIF needs one) when it fits in 256 colours."""
        if self._palette is None:
            colours = frame_colours(self.colours)
            if len(colours) > 256:
                self._palette = False
            else:
                flat = [v for c in colours for v in c]
                self._palette = self._Image.new("P", (1, 1))
                self._palette.putpalette(flat + flat[:3] * (256 - len(colours)))
        if self._palette is False:
            return img.convert("P", palette=self._Image.Palette.ADAPTIVE, colors=255)
        return img.quantize(palette=self._palette, dither=self._Image.Dither.NONE)

    def encode(self, stride: int = 1) -> tuple[bytes, int]:
        """The GIF of every ``stride``-th frame (the last always), and its frame count."""
        import io

        keep = self.frames[::stride]
        if (len(self.frames) - 1) % stride:
            keep.append(self.frames[-1])
        durations = [FRAME_MS] * len(keep)
        durations[-1] = LAST_FRAME_MS
        buf = io.BytesIO()
        keep[0].save(buf, format="GIF", save_all=True, append_images=keep[1:], duration=durations,
                     loop=0, disposal=1, optimize=False)
        return buf.getvalue(), len(keep)

    def save(self, path: str | Path, max_bytes: int | None = None) -> int:
        """Write the frames as a looping GIF, atomically (a temporary file, then ``os.replace``).

        :param max_bytes: keep every k-th frame, k as small as gives a file of at most this size.
        :returns: the frames written.
        """
        if not self.frames:
            raise ExploreError("no frames to write")
        path = Path(path)
        data, count = self.encode()
        stride = 1
        while max_bytes is not None and len(data) > max_bytes and count > 2:
            # frames cost about the same: aim at the size, then step on if still too big
            stride = max(stride + 1, int(stride * len(data) / max_bytes))
            data, count = self.encode(stride)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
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
        return count


def check_gif_path(path) -> Path:
    """The animation's file: it must end in ``.gif`` (the only format written), and its folder
    must exist.

    :raises ExploreError: one line naming the problem.
    """
    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise ExploreError(f"animation {path}: only GIF is written; give a file ending in .gif")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ExploreError(f"animation {path}: folder {parent} does not exist")
    if path.is_dir():
        raise ExploreError(f"animation {path}: is a folder")
    return path


def run_animated(config, seed: int, path, maze_factory=None, max_bytes: int | None = None,
                 **kwargs) -> tuple[dict, int]:
    """One run with every round drawn; writes the GIF and returns ``(result row, frame count)``.

    :param max_bytes: keep the GIF at most this big (every k-th frame; see
        :meth:`FrameRenderer.save`).
    :param kwargs: passed on to :func:`mazex.core.run_batch` (e.g. ``registry``).
    """
    from mazex.core.experiment import run_batch

    path = check_gif_path(path)
    holder: dict = {}

    def on_round(engine):
        r = holder.get("r")
        if r is None:
            label = f"{engine.selector.name} | {engine.A} agents"
            r = holder["r"] = FrameRenderer(engine, 0, label)
        r.capture(engine)

    row = run_batch(config, [seed], maze_factory=maze_factory, on_round=on_round, **kwargs)[0]
    return row, holder["r"].save(path, max_bytes)


def animate_run(config, seed: int, path, maze_factory=None, max_bytes: int | None = None) -> int:
    """Run ``config`` once with ``seed`` and write an animated GIF of it to ``path``.

    :param config: an :class:`~mazex.core.ExperimentConfig`.
    :param seed: the run's seed (maze and starts, or starts on a map's ``maze_factory``).
    :param path: the GIF to write (atomically).
    :param maze_factory: ``seed -> (grid, starts)`` instead of the generator (e.g. a map).
    :param max_bytes: keep the GIF at most this big by keeping every k-th frame.
    :returns: the number of frames written (the run's rounds + 1 without ``max_bytes``).
    """
    return run_animated(config, seed, path, maze_factory, max_bytes)[1]
