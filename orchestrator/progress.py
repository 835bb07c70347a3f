"""Progress bars on stderr, fed by the engine's thermo output.

On a terminal the bar redraws in place; otherwise (CI, files) it prints a line
at most every 10 % or 30 s, so logs stay short.
"""
from __future__ import annotations

import sys
import time
from typing import Optional

from .parse import ThermoFollower


class Progress:
    def __init__(self, enabled: bool = True, label: str = "", stream=None, width: int = 28):
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.label = label
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_print = 0.0
        self._last_frac = -1.0
        self._t0 = time.monotonic()
        self._drawn = False

    def update(self, phase: str, frac: float, text: str = "") -> None:
        if not self.enabled:
            return
        frac = min(max(frac, 0.0), 1.0)
        now = time.monotonic()
        if not self.tty and frac - self._last_frac < 0.1 and now - self._last_print < 30 and frac < 1.0:
            return
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        line = f"{self.label} {phase:5s} [{bar}] {frac * 100:5.1f}% {text} ({now - self._t0:.0f} s)"
        if self.tty:
            self.stream.write("\r" + line[:160].ljust(100))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self._drawn = True
        self._last_print, self._last_frac = now, frac

    def close(self) -> None:
        if self.enabled and self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()


class ThermoWatcher:
    """Feeds a Progress from log text: x (a thermo column) against an expected total."""

    def __init__(self, bar: Progress, phase: str, x_column: str, x_total: float,
                 unit: str = ""):
        self.bar = bar
        self.phase = phase
        self.x_column = x_column
        self.x_total = max(float(x_total), 1e-30)
        self.follower = ThermoFollower()
        self.last: Optional[dict] = None

    def feed(self, text: str) -> None:
        for row in self.follower.feed(text):
            self.last = row
            x = row.get(self.x_column)
            if x is None:
                continue
            frac = x / self.x_total
            label = f"{self.x_column}={x:.4g}/{self.x_total:.4g}"
            if frac > 1.0:
                label += " (past the expected value)"
            self.bar.update(self.phase, min(frac, 0.99), label)
