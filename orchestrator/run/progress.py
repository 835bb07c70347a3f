"""Progress on stderr, fed by the engine's thermo output: one bar per run, one board per campaign.

On a terminal bars redraw in place; otherwise (CI, files) a line is printed when a run has moved
10 % or REFRESH_S seconds have passed, so logs stay short. The decks print thermo lines at least
every few seconds of wall time at any bead count (scene/cost.py progress_cap_steps).
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Callable, Optional

from orchestrator.readers.log import ThermoFollower

REFRESH_S = 6.0
"""Progress lines when not on a terminal: one once this much wall time passed (thermo lines come at
least every scene.cost.PROGRESS_WALL_S, so two lines are at most about 10 s apart)."""


def _bar(frac: float, width: int = 24) -> str:
    filled = int(round(min(max(frac, 0.0), 1.0) * width))
    return "#" * filled + "." * (width - filled)


def fmt_duration(s: float) -> str:
    """Seconds as '42 s', '3.5 min' or '2.1 h'."""
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


class Progress:
    """One run's bar. With `sink`, updates go to the sink (a campaign board) instead of a stream."""

    def __init__(
        self,
        enabled: bool = True,
        label: str = "",
        stream=None,
        sink: Optional[Callable[[str, str, float, str], None]] = None,
    ):
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.sink = sink
        self.label = label
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_print = 0.0
        self._last_frac = -1.0
        self._t0 = time.monotonic()
        self._drawn = False
        self._phase = ""
        self._phase_t0 = self._t0

    def update(self, phase: str, frac: float, text: str = "", eta: bool = True) -> None:
        """Draw the bar; eta=False when the fraction is only a floor (past the expected total)."""
        if not self.enabled:
            return
        if self.sink is not None:
            self.sink(self.label, phase, frac, text)
            return
        frac = min(max(frac, 0.0), 1.0)
        now = time.monotonic()
        if phase != self._phase:  # a new phase (or bed attempt) starts its own clock for the ETA
            self._phase, self._phase_t0 = phase, now
        if (
            not self.tty
            and frac - self._last_frac < 0.1
            and now - self._last_print < REFRESH_S
            and frac < 1.0
        ):
            return
        elapsed = now - self._phase_t0
        eta_s = (
            f", ETA {fmt_duration(elapsed * (1.0 - frac) / frac)}"
            if eta and 0.005 < frac < 1.0 and elapsed > 1
            else ""
        )
        took = f"({now - self._t0:.0f} s{eta_s})"
        line = f"{self.label} {phase:5s} [{_bar(frac)}] {frac * 100:5.1f}% {text} {took}"
        self.stream.write(("\r" + line[:160].ljust(100)) if self.tty else line + "\n")
        self.stream.flush()
        self._drawn = True
        self._last_print, self._last_frac = now, frac

    def close(self) -> None:
        if self.sink is not None:
            self.sink(self.label, "done", 1.0, "")
        elif self.enabled and self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()


class ThermoWatcher:
    """Feeds a Progress from log text: x (a thermo column) against an expected total."""

    def __init__(self, bar: Progress, phase: str, x_column: str, x_total: float):
        self.bar = bar
        self.phase = phase
        self.x_column = x_column
        self.x_total = max(float(x_total), 1e-30)
        self.follower = ThermoFollower()

    def restart(self, phase: str) -> None:
        """A new engine run under this bar (the next bed of a packing search)."""
        self.phase = phase
        self.follower = ThermoFollower()

    def feed(self, text: str) -> None:
        for row in self.follower.feed(text):
            x = row.get(self.x_column)
            if x is None:
                continue
            frac = x / self.x_total
            label = f"{self.x_column}={x:.4g}/{self.x_total:.4g}" + (
                " (past the expected value)" if frac > 1 else ""
            )
            self.bar.update(self.phase, min(frac, 0.99), label, eta=frac <= 1.0)


class Board:
    """Campaign progress: runs done of total with an ETA from the cost estimate, and each run in
    flight."""

    def __init__(
        self, total: int, estimated_total_s: float, jobs: int, enabled: bool = True, stream=None
    ):
        self.total = total
        self.est_total = max(estimated_total_s, 1e-9)
        self.jobs = max(jobs, 1)
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = 0
        self.failed = 0
        self.not_run = 0  # stopped or skipped before they ran (a campaign being stopped)
        self.est_done = 0.0
        self.flight: dict[str, str] = {}
        self.sink_frac: dict[str, float] = {}  # runs in their sink phase: the fraction done
        self._lock = threading.Lock()
        self._t0 = time.monotonic()
        self._lines = 0
        self._last = 0.0

    def runs_start(self) -> None:
        """The beds are ready and the sinks start: the rate of work is measured from here (the
        estimate is of the sinks alone; counting the beds' packing time as time spent on it put a
        run that followed a 25-min bed search at 2.3 h left instead of 20 min)."""
        with self._lock:
            self._t0 = time.monotonic()

    def eta_s(self) -> Optional[float]:
        """Estimated work left over the rate work is done: work = the estimates of the finished runs
        plus, for each run in its sink, its fraction times a mean run's estimate. Before any work is
        measured, the estimate counts down with wall time (None once past it)."""
        elapsed = time.monotonic() - self._t0
        per_run = self.est_total / max(self.total, 1)
        work = self.est_done + per_run * sum(self.sink_frac.values())
        if work <= 0:
            left = self.est_total / self.jobs - elapsed
            return left if left > 0 else None
        speed = work / max(elapsed, 1e-9)  # estimated seconds of work done per wall second
        return max(self.est_total - work, 0.0) / max(speed, 1e-9)

    def run_update(self, label: str, phase: str, frac: float, text: str) -> None:
        with self._lock:
            if phase == "done":
                self.flight.pop(label, None)
                self.sink_frac.pop(label, None)
            else:
                self.flight[label] = f"{phase:5s} [{_bar(frac, 16)}] {frac * 100:4.0f}% {text}"
                if phase.startswith("sink"):
                    self.sink_frac[label] = min(max(frac, 0.0), 1.0)
            self._draw()

    def finished(self, label: str, ok: bool, est_s: float, ran: bool = True) -> None:
        """A run left the campaign: finished (ok or failed), or, with ran=False, stopped or skipped
        before it finished (it is neither done nor failed, and `sinkdem campaign` continues it)."""
        with self._lock:
            if ran:
                self.done += 1
                self.failed += 0 if ok else 1
                self.est_done += est_s
            else:
                self.not_run += 1
            self.flight.pop(label, None)
            self.sink_frac.pop(label, None)
            self._draw(force=True)

    def _draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        eta = self.eta_s()
        head = (
            f"campaign [{_bar(self.done / max(self.total, 1))}] {self.done}/{self.total} runs"
            f"{f' ({self.failed} failed)' if self.failed else ''}"
            f"{f', {self.not_run} stopped before the end' if self.not_run else ''}, ETA "
            f"{fmt_duration(eta) if eta is not None else '?'}"
        )
        if self.tty:
            if self._lines:
                self.stream.write(f"\x1b[{self._lines}F")
            lines = [head] + [f"  {k}: {v}" for k, v in sorted(self.flight.items())]
            for ln in lines:
                self.stream.write("\x1b[2K" + ln[:150] + "\n")
            self._lines = len(lines)
        elif force or now - self._last > REFRESH_S:
            flight = "; ".join(f"{k} {v.split(']')[0]}]" for k, v in sorted(self.flight.items()))
            self.stream.write(head + (f" | {flight}" if flight else "") + "\n")
            self._last = now
        self.stream.flush()
