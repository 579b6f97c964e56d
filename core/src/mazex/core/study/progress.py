"""Progress of a sweep on stderr: runs done, runs per second, time left.

On a terminal it is one bar redrawn in place; elsewhere (a batch job's log, a pipe) it is a plain
line every ``line_every`` seconds and one at the end, so logs show progress as it happens."""

from __future__ import annotations

import sys
import time


def _clock(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):
        return "--:--"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """Writes progress of ``total`` runs to ``stream``.

    :param total: runs to do.
    :param label: shown before the bar.
    :param enabled: ``True``: the redrawn bar; ``False``: nothing; ``None`` (default): the bar when
        ``stream`` is a terminal, plain lines otherwise.
    :param every: seconds between redraws of the bar.
    :param line_every: seconds between plain lines.
    """

    def __init__(self, total: int, label: str = "sweep", stream=None, enabled: bool | None = None,
                 width: int = 28, every: float = 0.2, line_every: float = 10.0):
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            isatty = getattr(self.stream, "isatty", None)
            self.mode = "bar" if isatty and isatty() else "lines"
        else:
            self.mode = "bar" if enabled else "off"
        self.enabled = self.mode != "off"
        self.total, self.label, self.width, self.every = total, label, width, every
        self.line_every = line_every
        self.done = 0
        self.start = time.monotonic()
        self._last = self.start if self.mode == "lines" else 0.0
        if self.mode == "bar":
            self._draw(force=True)

    def _numbers(self) -> str:
        elapsed = max(time.monotonic() - self.start, 1e-9)
        rate = self.done / elapsed
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        return (f"{self.done}/{self.total} runs  {rate:.1f} runs/s  "
                f"ETA {_clock(left if self.done < self.total else 0)}")

    def line(self) -> str:
        """The bar's text."""
        frac = self.done / self.total if self.total else 1.0
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        return f"{self.label} [{bar}] {self._numbers()}"

    def plain_line(self) -> str:
        """One log line: label, runs done, percentage, rate, time left and elapsed."""
        pct = 100.0 * self.done / self.total if self.total else 100.0
        return (f"{self.label}: {self._numbers()}  ({pct:.0f}%, "
                f"{_clock(time.monotonic() - self.start)} elapsed)")

    def _draw(self, force: bool = False) -> None:
        now = time.monotonic()
        if self.mode == "bar":
            if not force and now - self._last < self.every:
                return
            self._last = now
            self.stream.write("\r" + self.line() + "\x1b[K")
            self.stream.flush()
        elif self.mode == "lines" and now - self._last >= self.line_every:
            self._last = now
            self.stream.write(self.plain_line() + "\n")
            self.stream.flush()

    def update(self, n: int) -> None:
        self.done += n
        self._draw(force=self.done >= self.total)

    def close(self) -> None:
        if self.mode == "bar":
            self._draw(force=True)
            self.stream.write("\n")
        elif self.mode == "lines":
            self.stream.write(self.plain_line() + "\n")
        if self.enabled:
            self.stream.flush()
