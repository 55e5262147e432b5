"""A plain-text progress bar with an ETA on stderr (no extra dependency).

On a terminal one line is redrawn in place (at most 5 times a second); otherwise (a log file,
a CI job) a line is printed every 10 % of the runs.
"""
from __future__ import annotations

import sys
import time
from collections import Counter
from typing import TextIO


def clock(seconds: float) -> str:
    """``1:02:03`` / ``2:03``."""
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


class Progress:
    """``update(status)`` after each run; ``close()`` prints the final line."""

    def __init__(self, total: int, skipped: int = 0, stream: TextIO | None = None,
                 enabled: bool = True, width: int = 24):
        self.total, self.skipped = total, skipped
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.width = width
        self.counts: Counter = Counter()
        self.started = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_draw = 0.0
        self._last_decile = -1
        if enabled and skipped:
            print(f"sweep: {skipped} of {total + skipped} runs already done, "
                  f"{total} to run", file=self.stream, flush=True)

    @property
    def done(self) -> int:
        return sum(self.counts.values())

    def line(self) -> str:
        done, total = self.done, self.total
        frac = done / total if total else 1.0
        filled = int(round(frac * self.width))
        elapsed = time.perf_counter() - self.started
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = clock((total - done) / rate) if rate > 0 else "?"
        counts = " ".join(f"{k} {self.counts[k]}" for k in ("ok", "fell", "error"))
        return (f"sweep [{'#' * filled}{'-' * (self.width - filled)}] {done}/{total} "
                f"{100 * frac:3.0f}%  {counts}  {rate:.1f} runs/s  "
                f"{'elapsed ' + clock(elapsed) if done == total else 'ETA ' + eta}")

    def update(self, status: str) -> None:
        self.counts[status] += 1
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.tty:
            if now - self._last_draw >= 0.2 or self.done == self.total:
                self._last_draw = now
                print("\r" + self.line(), end="", file=self.stream, flush=True)
        else:
            decile = int(10 * self.done / self.total) if self.total else 10
            if decile != self._last_decile:
                self._last_decile = decile
                print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        if self.enabled and self.tty:
            print("\r" + self.line(), file=self.stream, flush=True)
