"""The progress bar of ``qjax train``, and the time and rate formats it uses."""

from __future__ import annotations

import math
import time
from typing import Any, TextIO

import numpy as np


class ProgressBar:
    """One status line on stderr, redrawn after device calls (at most 10 per second).

    It reads the study's per-seed episode counts and stop flags (no training
    work) and keeps the time it spends in :attr:`seconds`. On a stream that is
    not a terminal it writes a plain line every few seconds instead.
    """

    WIDTH = 24

    def __init__(
        self, stream: TextIO, *, num_seeds: int, max_episodes: int, enabled: bool
    ) -> None:
        self.stream = stream
        self.num_seeds = num_seeds
        self.max_episodes = max_episodes
        self.enabled = enabled
        self.tty = enabled and _isatty(stream)
        self.interval = 0.1 if self.tty else 5.0
        self.seconds = 0.0
        self._last_draw = -math.inf
        self._first: tuple[float, int] | None = None
        self._start = time.perf_counter()
        self._drawn = False

    def start(self) -> None:
        self._start = time.perf_counter()
        self._draw("training: compiling...")

    def begin(self, study: Any) -> None:
        """Marks the end of compilation: rates count from here."""
        steps = int(np.asarray(study.states.running.num_steps)[: self.num_seeds].sum())
        self._first = (time.perf_counter(), steps)

    def update(self, study: Any, *, final: bool = False) -> None:
        if not self.enabled:
            return
        begin = time.perf_counter()
        if final or begin - self._last_draw >= self.interval:
            self._draw(self._line(study, begin))
            self._last_draw = begin
        self.seconds += time.perf_counter() - begin

    def _line(self, study: Any, now: float) -> str:
        n = self.num_seeds
        episodes = study.episodes_done()
        stopped = np.asarray(study.states.running.stopped)[:n]
        steps = int(
            np.asarray(study.states.running.num_steps)[:n].astype(np.int64).sum()
        )
        since, steps0 = self._first or (now, steps)
        rate = (steps - steps0) / (now - since) if now > since else None
        fraction = float(
            np.where(stopped, 1.0, np.minimum(episodes / self.max_episodes, 1.0)).mean()
        )
        filled = round(fraction * self.WIDTH)
        bar = "#" * filled + "." * (self.WIDTH - filled)
        rate_text = f"{si(rate)} transitions/s" if rate else "- transitions/s"
        return (
            f"training [{bar}] {100 * fraction:3.0f}% | {int(episodes.sum()):,}"
            f" episodes | {int(stopped.sum())}/{n} seeds stopped | {rate_text}"
            f" | {duration(now - self._start)}"
        )

    def _draw(self, line: str) -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + line + "\x1b[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False


def _isatty(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def si(value: float) -> str:
    """``1234567`` -> ``1.2M``."""
    for unit, scale in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
        if value >= scale:
            return f"{value / scale:.1f}{unit}"
    return f"{value:.0f}"


def secs(seconds: float) -> str:
    return f"{seconds:.2f} s" if seconds < 10 else f"{seconds:.1f} s"


def duration(seconds: float) -> str:
    minutes, seconds_ = divmod(int(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return (
        f"{hours}:{minutes:02d}:{seconds_:02d}"
        if hours
        else f"{minutes}:{seconds_:02d}"
    )
