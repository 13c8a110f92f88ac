"""How XLA:CPU compiles qjax's loops: each small loop as a single kernel.

XLA's CPU runtime runs a loop body as a sequence of small kernels ("thunks"),
each dispatched on its own: tens of nanoseconds per kernel while every buffer
in the body is at most 512 bytes, far more once one is larger (the runtime then
hands the kernels to a thread pool). qjax's per-transition body is about
eighty kernels of a few nanoseconds of arithmetic each, so kernel by kernel,
dispatch rather than arithmetic sets its speed.

XLA also has a pass that compiles a whole small while loop (no scatter, sort
or custom call inside) into one kernel. Its size limit is the backend option
``xla_cpu_small_while_loop_byte_threshold`` (1 kB by default);
:func:`fuse_small_loops` raises it to 64 MiB, which covers a chunk of the
training loop for a block of seeds with a table of up to
``qjax.training._tables.LANE_WRITE_MAX`` cells, and about doubles a study's
speed (``benchmarks/bench.py`` measures both ways side by side). A larger
loop (a ``vmap`` over very many seeds) stays kernel by kernel, where XLA's
thread pool shares its lanes among the cores.

Inside one kernel LLVM may contract a multiply into the add that uses it (one
rounding instead of two) wherever both sit in one basic block. Over a batch,
each of the body's fusions is a loop over the seeds, and values pass between
fusions through memory, so only a multiply-add inside one fusion can be
contracted, as kernel by kernel. Two things break that, and qjax removes both:
XLA unrolling a short lane loop into straight-line code (so
:func:`fuse_small_loops` also sets ``xla_cpu_disable_loop_unrolling``), and a
single seed, which has no lane loop at all (so the loop runs one seed as two
identical lanes, see ``qjax.training._train``). The same key then gives the
same bits through ``train``, ``vmap(train)``, stacked configs and studies, on
one device or several, with loops fused or not (``tests/training/test_golden.py``
pins them, and runs both ways).

One difference stays: XLA emits a loop compiled as one kernel with its
elemental IR emitter and the kernel-by-kernel runtime's kernels with its MLIR
fusion emitters, and where an expression leaves LLVM a choice of which
multiply to contract into an add (Pendulum's velocity update,
``y + (a * sin(x) + b * y) * dt``), their code can lead it to different
choices. Such dynamics then round differently in a loop that is one kernel
than kernel by kernel; the pinned cases' do not (the README's *Loops as
single kernels* has the measurement).

``import qjax`` calls :func:`fuse_small_loops` unless ``QJAX_FUSE_LOOPS=0``.
XLA reads the options from ``XLA_FLAGS`` when JAX's backend starts: if JAX ran
a computation before ``import qjax``, the options cannot take effect and the
loops run kernel by kernel, slower but with the same results.
"""

from __future__ import annotations

import os
import re

OPTION = "xla_cpu_small_while_loop_byte_threshold"
LOOP_BYTES = 1 << 26
# Keeps the loops over a batch's lanes as loops (see the module docstring).
NO_UNROLL = "xla_cpu_disable_loop_unrolling"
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

    Adds ``xla_cpu_small_while_loop_byte_threshold`` and
    ``xla_cpu_disable_loop_unrolling`` to the backend options in ``XLA_FLAGS``
    (keeping any other options there, and a value the user set for either).
    ``import qjax`` does this already unless ``QJAX_FUSE_LOOPS=0``; see the
    module documentation for why results stay the same.

    Args:
      threshold: the size limit in bytes (XLA's default is 1024).

    Returns:
      True if the options are set and the backend had not started yet (so XLA
      uses them), or the threshold was in ``XLA_FLAGS`` already; False if
      JAX's backend had already started, in which case nothing is changed.

    Raises:
      ValueError: for a negative or non-integer ``threshold``.

    Example:
      After ``import qjax`` the options are set (True), unless
      ``QJAX_FUSE_LOOPS=0`` and JAX has started (False: too late):

      >>> import os
      >>> from qjax.internal import fuse_small_loops
      >>> option = "xla_cpu_small_while_loop_byte_threshold"
      >>> fuse_small_loops() == (option in os.environ.get("XLA_FLAGS", ""))
      True
    """
    if isinstance(threshold, bool) or not isinstance(threshold, int) or threshold < 0:
        raise ValueError(f"threshold={threshold!r} must be an integer >= 0 (bytes)")
    flags = os.environ.get("XLA_FLAGS", "")
    if OPTION in flags:
        return True
    if _backend_started():
        return False
    settings = [f"{OPTION}={threshold}"]
    if NO_UNROLL not in flags:
        settings.append(f"{NO_UNROLL}=true")
    setting = ",".join(settings)
    match = _EXTRA.search(flags)
    if match:  # join the backend options already there
        joined = f"{match.group(1)},{setting}" if match.group(1) else setting
        flags = flags[: match.start(1)] + joined + flags[match.end(1) :]
    else:
        flags = f"{flags} --xla_backend_extra_options={setting}".strip()
    os.environ["XLA_FLAGS"] = flags
    return True


def loops_fused() -> bool:
    """Whether this process's XLA compiles small loops as single kernels."""
    return OPTION in os.environ.get("XLA_FLAGS", "")


def fuse_small_loops_unless_asked_not() -> bool:
    """:func:`fuse_small_loops`, unless ``QJAX_FUSE_LOOPS=0`` (``import qjax``).

    Raises:
      ValueError: for a value of ``QJAX_FUSE_LOOPS`` other than 0 or 1.
    """
    value = os.environ.get(ENV_VAR, "")
    if value == "0":
        return False
    if value not in ("", "1"):
        raise ValueError(f"{ENV_VAR}={value!r}; allowed: 1 (fuse loops) or 0 (do not)")
    return fuse_small_loops()
