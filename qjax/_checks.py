"""Argument checks for the public functions: clear ``ValueError``s.

A leaf module: it imports nothing of qjax (``check_config``, which needs the
:class:`~qjax.Config` class, lives beside it in ``qjax._config``).

Each check raises a ``ValueError`` that names the function, the argument,
what it got and what is allowed.

- JAX values (:func:`check_rank`, :func:`check_shape`): shapes and ranks are
  static under ``jit``, so these run once, at trace time, and cost nothing in
  the compiled function; they use chex's assertions.
- Host arrays, the NumPy inputs of the plots and pictures
  (:func:`check_array`, :func:`check_finite`, :func:`check_dtype`), and an
  output path's suffix (:func:`check_suffix`): run when the function is
  called.
"""

from __future__ import annotations

import functools
import pathlib
from collections.abc import Sequence
from typing import Any

import chex
import jax
import jax.numpy as jnp
import numpy as np


def as_int(value: Any) -> int | None:
    """``value`` as a Python int if it is one integer, else None.

    An integer is a Python or NumPy int, or a concrete JAX integer scalar (a
    0-d integer ``jax.Array``, as ``jnp.int32(4)``); not a bool, a float, or
    a tracer (whose value is unknown until the function runs).
    """
    if isinstance(value, bool | np.bool_):
        return None
    if isinstance(value, int | np.integer):
        return int(value)
    if (
        isinstance(value, jax.Array)
        and not isinstance(value, jax.core.Tracer)
        and value.ndim == 0
        and jnp.issubdtype(value.dtype, jnp.integer)
    ):
        return int(value)
    return None


def is_int(value: Any) -> bool:
    """Whether ``value`` is an integer (see :func:`as_int`); callers store
    ``int(value)``, so that a JAX scalar does not travel on as an array."""
    return as_int(value) is not None


def as_real(value: Any) -> float | None:
    """``value`` as a Python float if it is one real number (a Python, NumPy
    or concrete JAX scalar, not a bool), else None."""
    if isinstance(value, bool | np.bool_):
        return None
    try:
        array = np.asarray(value)
    except Exception:  # noqa: BLE001 - a tracer, or not array-like: not a number
        return None
    if array.ndim != 0:
        return None
    if array.dtype == bool or not np.issubdtype(array.dtype, np.number):
        return None
    if np.issubdtype(array.dtype, np.complexfloating):
        return None
    return float(array)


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


# --- host arrays (NumPy), checked when a function is called ------------------------


def check_array(
    where: str,
    name: str,
    value: Any,
    *,
    shape: tuple[int | None, ...] | Sequence[tuple[int | None, ...]] | None = None,
    expected: str | None = None,
    dtype: Any = np.float64,
    finite: bool = True,
) -> np.ndarray:
    """``value`` as a NumPy array, checked; a ValueError naming ``name`` if not.

    Args:
      where: the public function, first in each message.
      name: the argument's name in messages.
      value: an array-like.
      shape: the allowed shape, or a list of allowed shapes; ``None`` in a
        shape allows any size there. None: any shape.
      expected: how messages write what is allowed, e.g. ``"(T, 4) CartPole
        observations"``; None: the shape(s).
      dtype: the dtype to convert to; None keeps NumPy's own.
      finite: whether every value must be finite (see :func:`check_finite`).

    Returns:
      The array.

    Example:
      >>> check_array("f", "q_table", [[0.0, 1.0]], shape=(1, 2)).shape
      (1, 2)
    """
    shapes = [shape] if isinstance(shape, tuple) else shape
    if expected is None and shapes is not None:
        expected = " or ".join(map(str, shapes))
    try:
        array = np.asarray(value, dtype)
    except (TypeError, ValueError) as error:
        floating = dtype is not None and np.issubdtype(dtype, np.floating)
        raise ValueError(
            f"{where}: {name} must be {'a float array' if floating else 'an array'}"
            + (f" of shape {expected}" if expected else "")
            + f", got {type(value).__name__} {_brief(value)}"
        ) from error
    if shapes is not None and not any(_fits(array.shape, s) for s in shapes):
        raise ValueError(
            f"{where}: {name} has shape {array.shape}; expected {expected}"
        )
    if finite:
        check_finite(where, name, array)
    return array


def check_finite(where: str, name: str, array: np.ndarray, mask: Any = None) -> None:
    """Raises ValueError unless ``array`` is finite (where ``mask``, if given).

    The message counts the nan and inf values and shows the first, e.g.
    ``q_table[3, 1]=nan``. ``mask`` broadcasts against ``array``.
    """
    bad = ~np.isfinite(array)
    if mask is not None:
        bad &= np.broadcast_to(mask, array.shape)
    if bad.any():
        count = int(bad.sum())
        index = np.unravel_index(int(np.argmax(bad)), array.shape)
        raise ValueError(
            f"{where}: {name} has {count} non-finite value{'s' * (count != 1)}"
            f" (nan or inf){', the first' if count > 1 else ':'}"
            f" {name}[{', '.join(map(str, index))}]={array[index]}"
        )


def check_dtype(where: str, name: str, array: np.ndarray, kind: type, what: str):
    """Raises ValueError unless ``array``'s dtype is a ``kind`` (``np.integer``...).

    ``what`` says what is allowed, e.g. ``"hold integer actions"``: the
    message reads ``"{where}: {name} must {what}, got dtype {dtype}"``.
    """
    if not np.issubdtype(array.dtype, kind):
        raise ValueError(f"{where}: {name} must {what}, got dtype {array.dtype}")


def check_suffix(where: str, path: pathlib.Path, suffixes: Sequence[str]) -> str:
    """``path``'s suffix, lower case; ValueError unless it is one of ``suffixes``."""
    suffix = path.suffix.lower()
    if suffix not in suffixes:
        raise ValueError(
            f"{where}: path {str(path)!r} has suffix {path.suffix!r}; "
            f"allowed suffixes are {', '.join(suffixes)}"
        )
    return suffix


def _fits(shape: tuple[int, ...], allowed: tuple[int | None, ...]) -> bool:
    return len(shape) == len(allowed) and all(
        a is None or s == a for s, a in zip(shape, allowed, strict=True)
    )


def _brief(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def one_line_errors(function: Any) -> Any:
    """``function``, whose ``ValueError`` and ``TypeError`` messages are one
    line: a value shown by a repr of several lines (a NumPy array's) is
    folded onto one, as every message of qjax is."""

    @functools.wraps(function)
    def wrapped(*args: Any, **kwargs: Any) -> Any:
        try:
            return function(*args, **kwargs)
        except (ValueError, TypeError) as error:
            message = str(error)
            if "\n" not in message:
                raise
            raise type(error)(" ".join(message.split())) from None

    return wrapped
