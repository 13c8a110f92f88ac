"""How much memory qjax may plan for, and how its messages write sizes.

A leaf module: it imports nothing of qjax. The size checks (the table in
:class:`~qjax.Config`, a study's loop states and records in
``qjax.training._sizes``, an evaluation's output in ``qjax.evaluate``) compare
their estimates with :func:`memory_limit`: the machine's physical memory, or
the number of bytes in the environment variable ``QJAX_MEMORY_LIMIT`` (tests
set it small to make small sizes "too big"; a user may set it to leave room
for other work).
"""

from __future__ import annotations

import os
from typing import NamedTuple

MEMORY_ENV = "QJAX_MEMORY_LIMIT"
# Counters (episodes, steps, table rows) are int32 in the loop.
INT32_MAX = 2**31 - 1


class MemoryLimit(NamedTuple):
    """The bytes a size check allows, and how messages name them."""

    bytes: int
    text: str  # e.g. "this machine has 24 GB"


def memory_limit() -> MemoryLimit:
    """The memory a size check compares with: ``QJAX_MEMORY_LIMIT``, else RAM.

    Raises:
      ValueError: if ``QJAX_MEMORY_LIMIT`` is not a number of bytes > 0.
    """
    value = os.environ.get(MEMORY_ENV)
    if value is not None and value.strip():
        try:
            limit = int(float(value))
        except (ValueError, OverflowError):  # not a number; inf
            limit = 0
        if limit <= 0:
            raise ValueError(
                f"{MEMORY_ENV}={value!r} must be a finite number of bytes > 0"
                " (e.g. 8e9), or unset for this machine's memory"
            )
        return MemoryLimit(limit, f"{MEMORY_ENV} allows {format_bytes(limit)}")
    try:
        limit = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # no sysconf: do not refuse
        return MemoryLimit(2**63 - 1, "this machine's memory is unknown")
    return MemoryLimit(limit, f"this machine has {format_bytes(limit)}")


def format_bytes(count: float) -> str:
    """``1.2 TB``-style (decimal units), as the size messages write bytes."""
    for unit in ("bytes", "kB", "MB", "GB", "TB", "PB"):
        if count < 999.5 or unit == "PB":
            break
        count /= 1000
    if unit == "bytes":
        return f"{int(count)} bytes"
    return f"{count:.2g} {unit}" if count < 10 else f"{count:.0f} {unit}"
