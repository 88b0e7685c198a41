"""A progress bar for long runs: drawn only on a terminal, after the run has taken a while."""

from __future__ import annotations

import time

SHOW_AFTER = 1.5  # s: short runs never show a bar
REDRAW = 0.1  # s between redraws


class ProgressBar:
    """Callable(done, total) for `simulate(progress=...)`; silent unless `stream` is a terminal."""

    def __init__(self, stream, label: str = "simulating"):
        self.stream = stream
        self.label = label
        isatty = getattr(stream, "isatty", None)
        try:
            self.enabled = bool(isatty and isatty())
        except (OSError, ValueError):
            self.enabled = False
        self.started = time.monotonic()
        self.last = 0.0
        self.drawn = False

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        now = time.monotonic()
        if now - self.started < SHOW_AFTER or (now - self.last < REDRAW and done < total):
            return
        self.last = now
        width = 30
        filled = int(width * done / total)
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] {100 * done / total:3.0f}%")
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\r" + " " * 60 + "\r")
            self.stream.flush()
