"""The persistent compilation cache: a second process skips XLA's compiler.

A study's device program takes seconds to compile and every new process would
compile it again. JAX can keep compiled executables on disk, keyed by the
program, the backend, the devices and the XLA flags; a process that finds its
program there loads it instead (``benchmarks/bench.py`` measures cold and warm
processes side by side). ``import qjax`` turns that cache on, in this order:

* ``QJAX_CACHE_DIR=off`` (or ``0``/``none``) leaves it off;
* ``QJAX_CACHE_DIR=/some/dir`` puts it there;
* otherwise ``$XDG_CACHE_HOME/qjax``, by default ``~/.cache/qjax``.

A cache directory the user gave JAX already (``jax_compilation_cache_dir``,
also through ``JAX_COMPILATION_CACHE_DIR``) is kept as it is. qjax also lowers
JAX's minimum compile time for an entry from 1 s to ``MIN_COMPILE_SECONDS``,
so that the setup and result programs of a study, each a fraction of a second
to compile, are kept too. Call :func:`disable_compile_cache` to stop using the
cache in a running process, and :func:`enable_compile_cache` to choose another
directory. The cache only grows; delete the directory to empty it.

JAX computes an entry's key from the lowered program, so a process must still
trace and lower it. For a study of a built-in task and algorithm, qjax keeps
the programs themselves too, exported with ``jax.export``, in ``export/``
inside the same directory: a later process loads them instead of tracing the
transition loop (``qjax/runners/_export.py``, which says what their key holds
and when a program is traced instead).

Reference: JAX, "Persistent compilation cache"
(https://docs.jax.dev/en/latest/persistent_compilation_cache.html), and
"Exporting and serializing staged-out computations"
(https://docs.jax.dev/en/latest/export/export.html).
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import jax
from jax.experimental.compilation_cache import compilation_cache

ENV_VAR = "QJAX_CACHE_DIR"
OFF_VALUES = ("off", "0", "none")
# Programs that compile faster than this are not worth a file each: eager
# jax.numpy calls compile in milliseconds, and reading them back costs as much.
MIN_COMPILE_SECONDS = 0.1

# Where qjax put the cache itself (None: qjax did not, or turned it off).
_ours: str | None = None


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/qjax``, or ``~/.cache/qjax`` when that is unset."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(
        os.path.expanduser("~"), ".cache"
    )
    return Path(base) / "qjax"


def compile_cache_dir() -> Path | None:
    """The directory JAX's persistent compilation cache uses now, or None (off).

    Returns:
      A ``pathlib.Path``, or None when the cache is off (``QJAX_CACHE_DIR=off``,
      or after :func:`disable_compile_cache`).

    Example:
      >>> import qjax
      >>> where = qjax.compile_cache_dir()
      >>> where is None or where.is_dir()
      True
    """
    if not jax.config.jax_enable_compilation_cache:
        return None
    path = jax.config.jax_compilation_cache_dir
    return Path(path) if path else None


def enable_compile_cache(directory: str | os.PathLike | None = None) -> Path:
    """Turns on JAX's persistent compilation cache in ``directory``.

    Args:
      directory: where to keep compiled programs; None uses ``QJAX_CACHE_DIR``
        if it names a directory, else :func:`default_cache_dir`.

    Returns:
      The cache directory (created if missing).

    Raises:
      ValueError: if ``directory`` exists and is not a directory, or cannot be
        created or written.

    Example:
      >>> import tempfile, qjax
      >>> before = qjax.compile_cache_dir()
      >>> with tempfile.TemporaryDirectory() as directory:
      ...     path = qjax.enable_compile_cache(directory)
      ...     print(qjax.compile_cache_dir() == path)
      True
      >>> if before is None:  # as it was
      ...     qjax.disable_compile_cache()
      ... else:
      ...     _ = qjax.enable_compile_cache(before)
    """
    global _ours
    if directory is None:
        value = os.environ.get(ENV_VAR, "")
        directory = value if value and value.lower() not in OFF_VALUES else None
    path = Path(directory).expanduser() if directory is not None else None
    path = (path or default_cache_dir()).absolute()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(
            f"compile cache directory {str(path)!r} cannot be created: {error}"
        ) from None
    if not os.access(path, os.W_OK):
        raise ValueError(f"compile cache directory {str(path)!r} is not writable")
    if compile_cache_dir() != path:
        # JAX opens its cache once, at the first compilation: start it afresh.
        compilation_cache.reset_cache()
    jax.config.update("jax_enable_compilation_cache", True)
    jax.config.update("jax_compilation_cache_dir", str(path))
    # JAX writes an entry in place, so a process that reads it while another
    # writes it (two studies sharing the cache, the test suite's workers)
    # finds it truncated; JAX then compiles the program instead, the same
    # program, and says so on stderr, which would break a one-line error.
    warnings.filterwarnings(
        "ignore", "Error reading persistent compilation cache entry", UserWarning
    )
    if jax.config.jax_persistent_cache_min_compile_time_secs > MIN_COMPILE_SECONDS:
        jax.config.update(
            "jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS
        )
    _ours = str(path)
    return path


def disable_compile_cache() -> None:
    """Stops reading and writing the persistent compilation cache in this process.

    Programs compiled afterwards are neither looked up nor stored;
    :func:`enable_compile_cache` turns it on again.

    Example:
      >>> import qjax
      >>> before = qjax.compile_cache_dir()
      >>> qjax.disable_compile_cache()
      >>> print(qjax.compile_cache_dir())
      None
      >>> if before is not None:  # as it was
      ...     _ = qjax.enable_compile_cache(before)
    """
    global _ours
    jax.config.update("jax_enable_compilation_cache", False)
    compilation_cache.reset_cache()  # JAX decides once whether to use it
    _ours = None


def enable_compile_cache_by_default() -> Path | None:
    """What ``import qjax`` does: the cache, unless turned off or set by the user.

    Returns:
      The directory in use, or None when the cache stays off.
    """
    value = os.environ.get(ENV_VAR, "")
    if value.lower() in OFF_VALUES:
        return None
    if jax.config.jax_compilation_cache_dir and _ours is None:
        return compile_cache_dir()  # the user's own choice
    try:
        return enable_compile_cache(value or None)
    except ValueError as error:
        # A cache that cannot be written must not stop qjax from working.
        warnings.warn(f"qjax: compile cache off: {error}", stacklevel=2)
        return None
