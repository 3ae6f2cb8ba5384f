"""Progress on long work: a one-line bar on stderr (a plain line per step when not a terminal)."""

from __future__ import annotations

import sys
import time


class Progress:
    """``Progress("model-check", total)``; call ``update(done, note)``; ``close()`` ends the line."""

    def __init__(self, label: str, total: int | None = None, stream=None, min_interval: float = 0.2):
        self.label = label
        self.total = total
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = time.monotonic()
        self._last = 0.0
        self.min_interval = min_interval

    def update(self, done: int, note: str = "", force: bool = False) -> None:
        now = time.monotonic()
        final = self.total is not None and done >= self.total
        interval = self.min_interval if self.tty else max(self.min_interval, 2.0)
        if not (force or final or now - self._last >= interval):
            return
        self._last = now
        elapsed = now - self.start
        if self.total:
            frac = min(done / self.total, 1.0)
            bar = "#" * int(24 * frac) + "-" * (24 - int(24 * frac))
            text = f"{self.label} [{bar}] {done}/{self.total} {elapsed:6.1f}s {note}"
        else:
            text = f"{self.label} {done} {elapsed:6.1f}s {note}"
        if self.tty:
            self.stream.write("\r" + text[:160].ljust(100))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def __call__(self, done: int, total: int | None = None, note: str = "") -> None:
        if total is not None:
            self.total = total
        self.update(done, note)

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
