"""Ctrl-C and SIGTERM while training: stop between device calls, not inside one."""

from __future__ import annotations

import contextlib
import signal
import sys
from typing import Any


class Interrupts:
    """Turns the first SIGINT/SIGTERM into a flag, checked between device calls.

    A device call donates the loop states' buffers, so interrupting one midway
    could lose them; instead the study stops after the call in flight (the
    progress callback raises :class:`Stop`), writes a checkpoint and exits. A
    second signal interrupts at once (the previous checkpoint stays intact).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum
        print(
            "\nstopping after the current device call (press Ctrl-C again to"
            " stop at once)...",
            file=sys.stderr,
        )

    def __enter__(self) -> Interrupts:
        with contextlib.suppress(ValueError):  # not the main thread
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc: Any) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


class Stop(Exception):
    """Raised from Study.run's progress callback: a signal asked to stop."""
