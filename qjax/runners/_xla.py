"""An opt-in XLA:CPU setting: compile small loops as single kernels.

XLA's CPU runtime runs a loop body as a sequence of small kernels ("thunks"),
each dispatched on its own: tens of nanoseconds per kernel while every buffer
in the body is at most 512 bytes, far more once one is larger (the runtime then
hands the kernels to a thread pool). qjax's per-transition body is about
eighty kernels of a few nanoseconds of arithmetic each, so by default dispatch,
not arithmetic, sets its speed (``qjax.training._train`` keeps every buffer small).

XLA also has a pass that compiles a whole small while loop (no scatter, sort
or custom call inside) into one kernel. Its size limit is the backend option
``xla_cpu_small_while_loop_byte_threshold`` (1 kB by default);
:func:`fuse_small_loops` raises it to 1 MiB, which covers a chunk of the
training loop for a block of seeds. That runs a study about twice as fast
(``benchmarks/bench.py`` measures both). The price: inside one kernel LLVM may
fuse a multiply into the following add (one rounding instead of two) and does
so differently for different batch shapes. Runs of the same program stay
deterministic, and in the tests a study's seeds still equal ``train`` seed by
seed for ``Config()``, but a batch of *configs* (``stack_configs``,
``qjax.sweep``) or of Acrobot seeds may then differ from single runs in the last
bits, and so, after enough episodes, in their trajectories. qjax therefore
leaves the option off unless asked.

XLA reads the option from ``XLA_FLAGS`` when JAX's backend starts: call
:func:`fuse_small_loops` before the first JAX computation, or set
``QJAX_FUSE_LOOPS=1`` in the environment (``import qjax`` then calls it).
"""

from __future__ import annotations

import os
import re

OPTION = "xla_cpu_small_while_loop_byte_threshold"
LOOP_BYTES = 1 << 20
ENV_VAR = "QJAX_FUSE_LOOPS"
_EXTRA = re.compile(r"--xla_backend_extra_options=(\S*)")


def _backend_started() -> bool:
    """Whether JAX's backend has started, asked through the public config.

    JAX refuses to change ``jax_num_cpu_devices`` once its backend runs; a
    change that goes through is undone at once.
    """
    import jax

    current = jax.config.jax_num_cpu_devices
    try:
        jax.config.update("jax_num_cpu_devices", 2 if current == 1 else 1)
    except RuntimeError:
        return True
    jax.config.update("jax_num_cpu_devices", current)
    return False


def fuse_small_loops(threshold: int = LOOP_BYTES) -> bool:
    """Asks XLA:CPU to compile while loops up to ``threshold`` bytes as one kernel.

    Adds ``xla_cpu_small_while_loop_byte_threshold`` to the backend options in
    ``XLA_FLAGS`` (keeping any other options there). See the module
    documentation for what it gains and what it gives up.

    Args:
      threshold: the size limit in bytes (XLA's default is 1024).

    Returns:
      True if the option is set and the backend had not started yet (so XLA
      uses it), or it was in ``XLA_FLAGS`` already; False if JAX's backend had
      already started, in which case nothing is changed.

    Raises:
      ValueError: for a negative or non-integer ``threshold``.
    """
    if isinstance(threshold, bool) or not isinstance(threshold, int) or threshold < 0:
        raise ValueError(f"threshold={threshold!r} must be an integer >= 0 (bytes)")
    flags = os.environ.get("XLA_FLAGS", "")
    if OPTION in flags:
        return True
    if _backend_started():
        return False
    setting = f"{OPTION}={threshold}"
    match = _EXTRA.search(flags)
    if match:  # join the backend options already there
        joined = f"{match.group(1)},{setting}" if match.group(1) else setting
        flags = flags[: match.start(1)] + joined + flags[match.end(1) :]
    else:
        flags = f"{flags} --xla_backend_extra_options={setting}".strip()
    os.environ["XLA_FLAGS"] = flags
    return True


def fuse_small_loops_if_asked() -> bool:
    """Calls :func:`fuse_small_loops` when ``QJAX_FUSE_LOOPS=1`` (at import)."""
    value = os.environ.get(ENV_VAR, "")
    if value in ("", "0"):
        return False
    if value != "1":
        raise ValueError(f"{ENV_VAR}={value!r}; allowed: 1 (fuse loops) or 0 (do not)")
    return fuse_small_loops()
