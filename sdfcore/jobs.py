"""Progress and cancellation for long work (export, dataset, predict, train).

Long functions take ``progress`` (a callable ``progress(fraction, message)``) and ``cancel``
(anything with ``is_set()``, e.g. a ``threading.Event`` or ``CancelToken``). They call
``check(cancel)`` between steps; the CLI wraps them in a text progress bar, the editor in a job.
"""
from __future__ import annotations

import sys
import threading
import time
from typing import Callable, Optional, Protocol

ProgressFn = Callable[[float, str], None]


class Cancelled(Exception):
    """Raised inside a job when its cancel token is set; the job leaves nothing partial."""


class CancelLike(Protocol):
    def is_set(self) -> bool: ...


class CancelToken(threading.Event):
    """A cancel flag shared between a job and whoever may cancel it."""

    def cancel(self) -> None:
        self.set()


def check(cancel: Optional[CancelLike]) -> None:
    if cancel is not None and cancel.is_set():
        raise Cancelled("cancelled")


def no_progress(fraction: float, message: str = "") -> None:
    pass


# bars whose line is written but not ended: a message printed now would continue that line
_OPEN_BARS: list["TextProgress"] = []


def end_progress_lines() -> None:
    """End every progress bar's unfinished line, so what is printed next (an error, issue 13
    item 17) starts on a line of its own."""
    while _OPEN_BARS:
        _OPEN_BARS.pop().end_line()


class TextProgress:
    """A one-line progress bar for the CLI, throttled to ~10 updates a second."""

    def __init__(self, label: str, stream=None, width: int = 30):
        self.label, self.stream, self.width = label, stream or sys.stderr, width
        self._last = 0.0

    def end_line(self) -> None:
        if self in _OPEN_BARS:
            _OPEN_BARS.remove(self)
        self.stream.write("\n")
        self.stream.flush()

    def __call__(self, fraction: float, message: str = "") -> None:
        now = time.monotonic()
        if fraction < 1.0 and now - self._last < 0.1:
            return
        self._last = now
        fraction = min(max(fraction, 0.0), 1.0)
        filled = int(round(fraction * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {fraction * 100:5.1f}% {message[:40]:40s}")
        if fraction >= 1.0:
            self.stream.write("\n")
            if self in _OPEN_BARS:
                _OPEN_BARS.remove(self)
        elif self not in _OPEN_BARS:
            _OPEN_BARS.append(self)
        self.stream.flush()
