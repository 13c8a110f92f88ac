"""Argument checks for the public functions: clear ``ValueError``s.

A leaf module: it imports nothing of qjax (``check_config``, which needs the
:class:`~qjax.Config` class, lives beside it in ``qjax._config``).

Shapes and ranks are static under ``jit``, so these checks run once, at trace
time, and cost nothing in the compiled function. They use chex's assertions
and restate a failure as a ``ValueError`` that names the function, the
argument, what it got and what is allowed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import chex
import jax.numpy as jnp
import numpy as np


def is_int(value: Any) -> bool:
    """Whether ``value`` is an integer (Python or NumPy), not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def check_rank(where: str, names: Sequence[str], values: Sequence[Any], ranks) -> None:
    """Raises ValueError unless each ``values[i]`` has rank ``ranks[i]``."""
    for name, value, rank in zip(names, values, ranks, strict=True):
        try:
            chex.assert_rank(value, rank)
        except AssertionError:
            shape = jnp.shape(value)
            raise ValueError(
                f"{where}: {name} has shape {shape} (rank {len(shape)}); expected"
                f" rank {rank}" + (" (a scalar)" if rank == 0 else "")
            ) from None


def check_shape(
    where: str, name: str, value: Any, shape: tuple, hint: str = ""
) -> None:
    """Raises ValueError unless ``value`` has exactly ``shape``."""
    try:
        chex.assert_shape(value, shape)
    except AssertionError:
        raise ValueError(
            f"{where}: {name} has shape {jnp.shape(value)}; expected {shape}"
            + (f" ({hint})" if hint else "")
        ) from None
