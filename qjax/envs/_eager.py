"""Building a task outside any trace, even when it is first asked for inside one.

A task is built on first use, and first use may be inside ``jax.jit``
(``qjax.Config(env_id=...)`` or ``qjax.mdp(...)`` in a jitted function). Its
tables are NumPy arrays read from the environment's steps, which a trace
would turn into tracers, so there it is built under
``jax.ensure_compile_time_eval``. That context also runs every jitted
program inside it operation by operation, each operation compiled on its
own, which makes tabulating a model from a gymnax step several times as
long; outside a trace the task is built as it is, its programs compiled
whole.

Reference: JAX's documentation of ``jax.ensure_compile_time_eval``.
"""

from __future__ import annotations

import contextlib
from typing import Any

import jax
import jax.numpy as jnp


def under_trace() -> bool:
    """Whether the caller runs inside a JAX trace (``jit``, ``scan``,
    ``make_jaxpr``, ...): a constant made there is a tracer."""
    return isinstance(jnp.zeros(()), jax.core.Tracer)


def eager() -> Any:
    """``jax.ensure_compile_time_eval()`` inside a trace, else no context.

    Example:
      >>> import jax
      >>> from qjax.envs._eager import eager, under_trace
      >>> with eager():
      ...     under_trace()
      False
      >>> def f(x):
      ...     with eager():
      ...         assert not under_trace()
      ...     return x
      >>> float(jax.jit(f)(1.0))
      1.0
    """
    return jax.ensure_compile_time_eval() if under_trace() else contextlib.nullcontext()
