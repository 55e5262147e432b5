"""The progress line of ``bid-wbc run`` on a terminal: simulated time, ticks/s and an ETA.

It appears once the run has taken :data:`SHOW_AFTER` seconds of wall time (a short run prints
nothing), is rewritten in place with ``\\r`` at most every :data:`REDRAW_EVERY` seconds and is
erased when the run ends, so that the summary stands alone.  Only on a terminal: with a stream
whose ``isatty()`` is false (a pipe, a log file, a CI job) :meth:`RunProgress.for_stream`
returns None and nothing is printed; ``--quiet`` turns it off too.

It counts its own calls, one per tick, and reads nothing of the simulation (not even the row it
is passed); the wall clock is read for the display only, so a run's log is the same with or
without it.
"""
from __future__ import annotations

import sys
import time
from typing import Callable, TextIO

SHOW_AFTER = 2.0
"""Wall-clock seconds from the first tick before the line is first drawn."""
REDRAW_EVERY = 0.2
"""Shortest wall-clock interval between two redraws [s]."""

wall_clock: Callable[[], float] = time.monotonic
"""The clock RunProgress reads by default (tests replace it)."""


def clock_text(seconds: float) -> str:
    """``1:02:03`` / ``2:03``."""
    seconds = max(0, int(round(seconds)))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


def is_terminal(stream) -> bool:
    """``stream.isatty()``, False for a stream without one or whose check fails."""
    try:
        return bool(stream.isatty())
    except (AttributeError, OSError, ValueError):
        return False


class RunProgress:
    """``on_tick(row=None)`` after each tick of a run of ``ticks`` ticks of ``dt`` seconds;
    ``close()`` when the run ends (erases the line if one was drawn).

    ``clock`` defaults to :data:`wall_clock` (looked up when the object is made).
    """

    def __init__(self, ticks: int, dt: float, stream: TextIO | None = None,
                 clock: Callable[[], float] | None = None, show_after: float = SHOW_AFTER,
                 redraw_every: float = REDRAW_EVERY):
        self.ticks, self.dt = int(ticks), float(dt)
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock if clock is not None else wall_clock
        self.show_after, self.redraw_every = show_after, redraw_every
        self.done = 0
        self.started: float | None = None
        self._last_draw: float | None = None
        self._drawn_width = 0

    @classmethod
    def for_stream(cls, ticks: int, dt: float, stream: TextIO | None = None,
                   **kwargs) -> RunProgress | None:
        """A RunProgress on ``stream`` (default stderr) if it is a terminal, else None."""
        stream = stream if stream is not None else sys.stderr
        return cls(ticks, dt, stream, **kwargs) if is_terminal(stream) else None

    def line(self, now: float) -> str:
        """``run: 4.20 / 12.00 s simulated  35%  2,913 ticks/s  ETA 0:03``."""
        elapsed = now - (self.started if self.started is not None else now)
        rate = (self.done - 1) / elapsed if elapsed > 0 else 0.0   # ticks since the first
        frac = self.done / self.ticks if self.ticks else 1.0
        eta = clock_text((self.ticks - self.done) / rate) if rate > 0 else "?"
        return (f"run: {self.done * self.dt:.2f} / {self.ticks * self.dt:.2f} s simulated  "
                f"{100 * frac:3.0f}%  {rate:,.0f} ticks/s  ETA {eta}")

    def on_tick(self, row=None) -> None:
        self.done += 1
        now = self.clock()
        if self.started is None:
            self.started = now
            return
        if now - self.started < self.show_after:
            return
        if self._last_draw is not None and now - self._last_draw < self.redraw_every:
            return
        self._last_draw = now
        text = self.line(now)
        pad = " " * max(0, self._drawn_width - len(text))  # cover a longer previous line
        self._drawn_width = len(text)
        self._write("\r" + text + pad)

    def close(self) -> None:
        """Erase the line (if one was drawn)."""
        if self._drawn_width:
            self._write("\r" + " " * self._drawn_width + "\r")
            self._drawn_width = 0

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # a closed or broken terminal does not end the run
            pass
