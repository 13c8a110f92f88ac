"""Float64 for the exact tools, without touching the user's JAX setting.

A leaf module: it imports nothing of qjax.

JAX computes in float32 unless ``jax_enable_x64`` is on, and that flag is the
user's. An exact value is float64 (value iteration on FrozenLake8x8 in
float32 ends 2e-6 from the fixed point), so the exact tools compute under
:func:`float64`, JAX's ``enable_x64`` context: local to the call and the
thread, it leaves ``jax_enable_x64`` as it was. :func:`exact` wraps a
function in it:

- called eagerly, the function returns NumPy float64 arrays, host values that
  stay float64 whatever the user's flag (a JAX float64 array would be cut to
  float32 by the next ``jnp`` operation of an x32 session);
- called under the user's ``jit`` or ``vmap``, its values are float64 in that
  trace, and the traced function returns float64 JAX arrays. JAX casts a
  ``jit``'s float *arguments* to float32 when x64 is off, so a float64 model
  should be closed over (or vmapped) rather than passed to the ``jit``.

Reference: JAX's "64-bit precision" (``jax.enable_x64``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

import jax
import numpy as np

try:  # JAX >= 0.8
    _enable_x64 = jax.enable_x64
except AttributeError:  # pragma: no cover - JAX 0.6 and 0.7
    from jax.experimental import enable_x64 as _enable_x64

F = TypeVar("F", bound=Callable[..., Any])


def float64():
    """A context in which JAX computes with 64-bit types, here only."""
    return _enable_x64(True)


def to_host(tree: Any) -> Any:
    """A pytree's concrete arrays as NumPy; traced values are left to the trace."""
    return jax.tree.map(
        lambda x: x if isinstance(x, jax.core.Tracer) else np.asarray(x), tree
    )


def exact(fn: F) -> F:
    """``fn`` run under :func:`float64`, its concrete results as NumPy."""

    @functools.wraps(fn)
    def wrapped(*args, **kwargs):
        with float64():
            return to_host(fn(*args, **kwargs))

    return wrapped  # type: ignore[return-value]
