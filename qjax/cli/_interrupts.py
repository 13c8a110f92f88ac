"""SIGINT and SIGTERM from the command's first line to its exit.

Python's own SIGINT handler raises ``KeyboardInterrupt`` wherever the main
thread happens to be: inside a garbage-collection callback (where it is
"ignored" and the run goes on), inside an import (a traceback), or, while the
main thread waits in XLA (compiling, a device call), not until XLA returns.
So the ``qjax`` command takes both signals over before its imports
(``qjax/__init__.py`` calls :func:`install_if_command` first of all) and
answers them on a thread of its own, woken through
:func:`signal.set_wakeup_fd` the moment a signal arrives, whatever the main
thread is doing:

- by default, it prints one line (the :func:`on_exit` message of the phase
  the command is in) and ends the process at once with ``os._exit(128 +
  signum)``: 130 for SIGINT, 143 for SIGTERM. Every file is written through
  :mod:`qjax._atomic`, so none is left half-written, and the temporary file
  of a write that is cut is removed first;
- inside :func:`critical` (the run files, a checkpoint, the results), the exit
  waits for the section to end: those writes are short and never cut;
- inside :class:`Interrupts` (the training loop), the first signal asks the
  loop to stop after the device call in flight and write a checkpoint; if
  that stop has not begun within :data:`GRACE_SECONDS` (a long device call,
  a compilation), the process exits without a new checkpoint (a checkpoint
  write that has begun is finished first); a second signal exits at once.

Signal handling belongs to the process, so this module keeps one state for it
(:data:`_STATE`); :func:`install` only ever runs in the ``qjax`` command, never
when ``qjax`` is imported as a library or :func:`qjax.cli._main.main` is
called in a process of one's own (there :class:`Interrupts` alone catches the
signals, as a flag, while training).

This module imports only the standard library: it runs before JAX is loaded.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any

SIGNALS = (signal.SIGINT, signal.SIGTERM)
# How long the training loop has, after the first signal, to begin its stop
# (end the device call in flight); a device call is aimed at 0.5-1 s.
GRACE_SECONDS = 1.0

Message = Callable[[], str]


def _default_message() -> str:
    return "qjax: interrupted"


class _State:
    """The process's signal handling (one per process, see :func:`install`)."""

    def __init__(self) -> None:
        self.lock = threading.RLock()
        self.installed = False
        self.message: Message = _default_message  # printed on an exit at once
        self.critical = 0  # depth of sections an exit waits for
        self.pending: int | None = None  # a signal whose exit waits for them
        self.training: Interrupts | None = None


_STATE = _State()


def is_the_command(argv: list[str], orig_argv: list[str]) -> bool:
    """True while Python starts the ``qjax`` command (``python -m qjax``, the script).

    Args:
      argv: ``sys.argv`` (``["-m", ...]`` while ``-m`` locates its module).
      orig_argv: ``sys.orig_argv``, the interpreter's own command line.
    """
    if argv[:1] == ["-m"]:
        for i, token in enumerate(orig_argv):
            if token == "-m":
                return orig_argv[i + 1 : i + 2] == ["qjax"]
            if token == "-mqjax":
                return True
        return False
    return bool(argv) and pathlib.PurePath(argv[0]).name in ("qjax", "qjax.exe")


def install_if_command() -> None:
    """:func:`install`, if this process is the ``qjax`` command."""
    if is_the_command(sys.argv, getattr(sys, "orig_argv", [])):
        install()


def install() -> None:
    """Takes SIGINT and SIGTERM over for the rest of the process (idempotent).

    Each signal is answered on a daemon thread (see the module docstring);
    Python's own handler is replaced by one that does nothing, so no
    ``KeyboardInterrupt`` is ever raised.
    """
    with _STATE.lock:
        main = threading.current_thread() is threading.main_thread()
        if _STATE.installed or not main:  # signal.signal needs the main thread
            return
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)  # set_wakeup_fd's requirement
        for signum in SIGNALS:
            signal.signal(signum, _ignore)
        signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        threading.Thread(
            target=_watch, args=(read_fd,), name="qjax-signals", daemon=True
        ).start()
        _STATE.installed = True


def installed() -> bool:
    """True in the ``qjax`` command, once :func:`install` has run."""
    return _STATE.installed


def _ignore(signum: int, frame: Any) -> None:
    # The signal was already written to the wakeup fd, which _watch reads.
    pass


def _watch(read_fd: int) -> None:
    while True:
        data = os.read(read_fd, 64)
        for signum in data:
            if signum in SIGNALS:
                _on_signal(signum)


def _on_signal(signum: int) -> None:
    with _STATE.lock:
        training = _STATE.training
        if training is not None:
            if training.signum is None:
                training.first_signal(signum)
                return
            exit_now(signum, training.second_message)
        if _STATE.critical:
            if _STATE.pending is None:
                _STATE.pending = signum
            return
        exit_now(signum)


def exit_now(signum: int, message: Message | None = None) -> None:
    """Prints the phase's message (or ``message``) and ends the process, 128 + signum.

    Temporary files of writes in progress are removed first; nothing else
    runs (no ``finally``, no ``atexit``: the main thread may be inside XLA).
    """
    atomic = sys.modules.get("qjax._atomic")  # not loaded: nothing written yet
    if atomic is not None:
        with contextlib.suppress(Exception):
            atomic.remove_temporaries()
    text = "interrupted"
    with contextlib.suppress(Exception):
        text = (message or _STATE.message)()
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    with contextlib.suppress(OSError):
        os.write(2, f"\n{text}\n".encode())
    os._exit(128 + signum)


def exit_quietly(status: int) -> None:
    """Flushes stdout and stderr and ends the process with ``status`` at once."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(status)


@contextlib.contextmanager
def on_exit(message: str | Message) -> Iterator[None]:
    """Within it, an exit at once prints ``message`` (a line, or a function of none)."""
    text = message if callable(message) else (lambda: message)
    with _STATE.lock:
        previous, _STATE.message = _STATE.message, text
    try:
        yield
    finally:
        with _STATE.lock:
            _STATE.message = previous


@contextlib.contextmanager
def critical() -> Iterator[None]:
    """A section no signal cuts: an exit it asks for happens when the section ends.

    For short writes that must be whole: a run's config.json with its
    run.json, the results.
    """
    with _STATE.lock:
        _STATE.critical += 1
    try:
        yield
    finally:
        with _STATE.lock:
            _STATE.critical -= 1
            signum = _STATE.pending if _STATE.critical == 0 else None
    if signum is not None:  # reached when the section ended without an error
        exit_now(signum)


class Interrupts:
    """The training loop's interrupts: the first signal becomes a flag.

    A device call donates the loop states' buffers, so interrupting one
    midway could lose them; instead the study stops after the call in flight
    (the progress callback calls :meth:`begin_stop` and raises :class:`Stop`),
    writes a checkpoint and exits. If the loop has not begun that stop within
    :data:`GRACE_SECONDS` of the signal, the process exits without a new
    checkpoint, or, if one is being written (:meth:`saving`), as soon as it
    is written. A second signal exits at once, cutting a checkpoint write if
    need be (its temporary file is removed; the previous checkpoint stays).

    Args:
      resume_hint: a function of no arguments giving where ``--resume`` goes
        on from, printed when the process exits from here.
    """

    def __init__(self, resume_hint: Message = lambda: "interrupted") -> None:
        self.signum: int | None = None
        self.stopping = False  # the loop has begun its stop (or has ended)
        self._saving = False
        self._exit_after_save = False
        self._hint = resume_hint
        self._previous: dict[int, Any] = {}

    def first_signal(self, signum: int) -> None:
        """Called by the signal thread, with the lock held."""
        self.signum = signum
        with contextlib.suppress(OSError):
            os.write(
                2,
                b"\nstopping after the current device call (press Ctrl-C again"
                b" to stop at once)...\n",
            )
        timer = threading.Timer(GRACE_SECONDS, self._grace_over)
        timer.daemon = True
        timer.start()

    def _grace_over(self) -> None:
        with _STATE.lock:
            if self.stopping or _STATE.training is not self:
                return
            if self._saving:
                self._exit_after_save = True
                return
            assert self.signum is not None
            exit_now(
                self.signum,
                lambda: (
                    f"the device call did not end within {GRACE_SECONDS:g} s;"
                    f" stopped without a new checkpoint; {self._hint()}"
                ),
            )

    def second_message(self) -> str:
        return f"stopped at once; {self._hint()}"

    def begin_stop(self) -> None:
        """The loop is stopping (and will write its checkpoint): no exit before."""
        with _STATE.lock:
            self.stopping = True

    @contextlib.contextmanager
    def saving(self) -> Iterator[None]:
        """A checkpoint being written: the first signal's exit waits for it."""
        with _STATE.lock:
            self._saving = True
        try:
            yield
        finally:
            with _STATE.lock:
                self._saving = False
                exit_after = self._exit_after_save and not self.stopping
        if exit_after:
            assert self.signum is not None
            exit_now(
                self.signum, lambda: f"stopped after the checkpoint; {self._hint()}"
            )

    def __enter__(self) -> Interrupts:
        if _STATE.installed:
            with _STATE.lock:
                _STATE.training = self
            return self
        # Not the qjax command (main() called in a process of one's own):
        # catch the signals as a flag while training, as before.
        with contextlib.suppress(ValueError):  # not the main thread
            for signum in SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum
        print(
            "\nstopping after the current device call (press Ctrl-C again to"
            " stop at once)...",
            file=sys.stderr,
        )

    def __exit__(self, *exc: Any) -> None:
        with _STATE.lock:
            self.stopping = True
            if _STATE.training is self:
                _STATE.training = None
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


class Stop(Exception):
    """Raised from Study.run's progress callback: a signal asked to stop."""
