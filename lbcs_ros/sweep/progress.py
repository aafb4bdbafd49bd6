# SPDX-License-Identifier: Apache-2.0
"""A one-line progress bar with rate and ETA on stderr.

On a terminal the line is redrawn in place (``\\r``); into a file or pipe (a background
run's log) it prints a plain line at most every `log_every` seconds instead.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


def format_duration(seconds: float) -> str:
    """``1:02:03``, ``2:03`` or ``--:--`` for an unknown duration."""
    if seconds != seconds or seconds == float("inf"):
        return "--:--"
    s = round(seconds)
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """Counts finished runs of `total`; `done` of them were finished before this session."""

    def __init__(self, total: int, done: int = 0, stream: TextIO | None = None,
                 enabled: bool = True, width: int = 28, log_every: float = 10.0) -> None:
        self.total = total
        self.start_done = done
        self.done = done
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.width = width
        self.log_every = log_every
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.monotonic()
        self._last = -float("inf")
        self._width_drawn = 0

    @property
    def elapsed(self) -> float:
        return time.monotonic() - self.t0

    @property
    def rate(self) -> float:
        """Runs per second in this session."""
        ran = self.done - self.start_done
        return ran / self.elapsed if self.elapsed > 0 and ran else 0.0

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        filled = round(frac * self.width)
        bar = "#" * filled + "." * (self.width - filled)
        rate = self.rate
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        return (f"[{bar}] {self.done}/{self.total} {100 * frac:3.0f}%  {rate:.1f} runs/s  "
                f"elapsed {format_duration(self.elapsed)}  ETA {format_duration(eta)}")

    def update(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty:
            line = self.line()
            # Pad over the end of a longer previous line (an ETA of 1:00:00 -> 59:59).
            self.stream.write("\r" + line.ljust(self._width_drawn))
            self._width_drawn = len(line)
            self.stream.flush()
        elif now - self._last >= self.log_every or self.done >= self.total:
            self._last = now
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
