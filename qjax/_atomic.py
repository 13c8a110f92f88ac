"""Atomic file writes: a temporary sibling, then a rename.

Everything qjax writes (run directories, checkpoints, plots, animations) goes
through :func:`atomic_path`, so an interrupted write leaves either the old file
or the new one, never a partial file. The temporary files of writes in
progress are known to :func:`remove_temporaries`, for a process that ends at
once (the ``qjax`` command on Ctrl-C, see ``qjax/cli/_interrupts.py``).
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import re
import secrets
from collections.abc import Iterable, Iterator
from typing import IO

# The temporary files being written now, in any thread.
_IN_FLIGHT: set[pathlib.Path] = set()
# Other files a process that ends at once removes (a run directory's lock).
_ON_EXIT: set[pathlib.Path] = set()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[pathlib.Path]:
    """Yields an empty, hidden sibling of ``path``; moves it into place on exit.

    The temporary file has the same suffix (so writers that choose a format by
    suffix still work) and open()'s usual permissions. On an exception
    (``KeyboardInterrupt`` included) it is removed and ``path`` is untouched.

    Args:
      path: the file to write.

    Yields:
      The temporary path to write to.
    """
    path = pathlib.Path(path)
    tmp = _create_temp(path)
    _IN_FLIGHT.add(tmp)
    try:
        yield tmp
        with open(tmp, "rb+") as handle:  # flush the data before the rename
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        _IN_FLIGHT.discard(tmp)
    fsync_dir(path.parent)


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str]) -> Iterator[IO[bytes]]:
    """:func:`atomic_path`, opened for binary writing."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as handle:
            yield handle


def remove_temporaries() -> None:
    """Removes the temporary files of the writes in progress (their targets
    stay), and the files held by :func:`removed_at_exit`.

    For a process about to end at once (``os._exit``), which cuts those writes.
    """
    for tmp in list(_IN_FLIGHT) + list(_ON_EXIT):
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def removed_at_exit(path: str | os.PathLike[str]) -> Iterator[None]:
    """While inside, :func:`remove_temporaries` also removes ``path`` (a lock
    file its holder would remove on a normal exit)."""
    path = pathlib.Path(path)
    _ON_EXIT.add(path)
    try:
        yield
    finally:
        _ON_EXIT.discard(path)


def _temp_name(path: pathlib.Path, token: str) -> str:
    return f".{path.stem}.{token}.tmp{path.suffix}"


def stale_temporaries(
    directory: pathlib.Path, names: Iterable[str]
) -> list[pathlib.Path]:
    """The temporary files of writes to ``directory / name`` (for each of
    ``names``) that :func:`atomic_path` made and never moved into place: a
    process killed (SIGKILL, a power cut) in the middle of a write leaves one.
    Only stale where no other process writes those files now."""
    pattern = re.compile(
        "|".join(
            re.escape(_temp_name(pathlib.Path(n), "TOKEN")).replace(
                "TOKEN", "[0-9a-f]{8}"
            )
            for n in names
        )
    )
    if not directory.is_dir():
        return []
    return sorted(p for p in directory.iterdir() if pattern.fullmatch(p.name))


def _create_temp(path: pathlib.Path) -> pathlib.Path:
    """Creates an empty, hidden sibling of ``path`` with the same suffix."""
    while True:
        tmp = path.with_name(_temp_name(path, secrets.token_hex(4)))
        try:
            # O_EXCL: never clobber; mode 0o666 lets the umask apply as for open().
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return tmp


def fsync_dir(directory: pathlib.Path) -> None:
    # Makes the rename itself durable; not every platform allows it.
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
