"""The export cache: a later process loads a study's programs instead of tracing them.

JAX's persistent compilation cache (``qjax/runners/_cache.py``) skips XLA's
compiler, but a process must still trace and lower each program to compute
that cache's key: for the study's device call, over a second of tracing the
transition loop. So the first process that runs a program also exports it
(``jax.export.export``: the lowered StableHLO module, its input and output
types and shardings) and writes the serialized export under
``<compile cache dir>/export/``; a later process deserializes it and calls it
inside ``jax.jit`` (``Exported.call``), which neither traces the loop nor
lowers it again, and XLA's executable then comes from the compilation cache.
Both processes run the same exported module, compiled with the same options,
and so get the same bits as tracing does (``tests/runners/test_export.py``).

Only programs whose every part is known by name are cached: the config's task
is a built-in one (``Config(env_id=...)`` of a built-in id, not a
``Config(env=...)`` or a registered one), its algorithm a built-in one, by
name, and neither schedule a user's function. Anything else is traced as
before. An entry's key is a hash of everything that determines the program:
qjax's version and a hash of its own source files; the versions of JAX,
jaxlib and gymnax; the program's name and the static part of the config; the
types, shapes and shardings of its inputs; the devices (of one process: a
study under ``jax.distributed`` is traced); the study's block size and
layout; the compiler options, ``XLA_FLAGS`` (which
``qjax/runners/_xla.py`` sets) and JAX's own settings. Entries are written
atomically (``qjax/_atomic.py``); one that cannot be read or deserialized, or
a serializer that is missing (``flatbuffers``), falls back to tracing. The
export cache is on when the compilation cache is, in the same directory, and
grows with it; delete the directory to empty both.

Reference: JAX, "Exporting and serializing staged-out computations"
(https://docs.jax.dev/en/latest/export/export.html).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import os
import pathlib
import pickle
import struct
from collections.abc import Callable, Sequence
from typing import Any

import jax

from qjax._atomic import atomic_file
from qjax._config import STATIC_FIELDS, Config
from qjax._debug import debug_checks_enabled
from qjax._version import __version__
from qjax.algorithms._names import is_builtin_algorithm
from qjax.envs._registry import is_builtin_adapter
from qjax.runners import _cache

# Bumped when the layout of an entry or of its key changes.
FORMAT = 1
SUBDIR = "export"
SUFFIX = ".jaxexport"
# An entry: MAGIC, the size of the pickled output structure (8 bytes, little
# endian), that structure, then jax.export's serialized program.
MAGIC = b"qjax-export-1\n"
# JAX settings that do not change a program: where caches and logs go.
_NOT_IN_KEY = ("cache", "log", "dump", "explain", "traceback", "pprint", "timeout")


def cacheable(config: Config) -> bool:
    """Whether ``config``'s programs may be exported and loaded: a built-in task
    by id, a built-in algorithm by name, no user schedule."""
    return (
        is_builtin_adapter(config.env)
        and is_builtin_algorithm(config.algorithm)
        and config.explore_schedule is None
        and config.learning_schedule is None
    )


def export_dir() -> pathlib.Path | None:
    """Where exported programs are kept: ``export/`` in the compile cache's
    directory, or None while that cache is off."""
    where = _cache.compile_cache_dir()
    return None if where is None else where / SUBDIR


def compiled(
    name: str,
    fn: Callable[..., Any],
    args: Sequence[Any],
    config: Config,
    *,
    parts: Any = (),
    out_shardings: jax.sharding.Sharding | None = None,
    donate_argnums: tuple[int, ...] = (),
    compiler_options: dict[str, Any] | None = None,
) -> Callable[..., Any] | None:
    """``jax.jit(fn, ...)`` compiled for ``args``, through the export cache.

    Args:
      name: the program's name (the compilation cache names its entry after it).
      fn: the program, not jitted; ``fn(*args)`` returns a pytree.
      args: example arguments, as they will be passed; ``config`` among them.
      config: the config the program is traced for.
      parts: anything else that determines the program (a block size, flags),
        as JSON-able values.
      out_shardings: one sharding for every output, or None.
      donate_argnums, compiler_options: as for ``jax.jit``.

    Returns:
      A callable taking arguments like ``args`` and returning what ``fn``
      returns, or None when the program is not cached (a user's task,
      algorithm or schedule; the cache off; an export that failed): then the
      caller traces it as before.
    """
    where = export_dir()
    # Under jax.distributed every process must run the same program: one
    # whose export failed while another's loaded could not, so none is cached.
    if where is None or not cacheable(config) or jax.process_count() > 1:
        return None
    leaves, in_tree = jax.tree.flatten(tuple(args))
    key = _key(name, leaves, args, config, parts, donate_argnums, compiler_options)
    if key in _LOADED:
        return _LOADED[key]
    path = where / f"{name}-{key}{SUFFIX}"
    entry = _read(path)
    if entry is None:
        entry = _export(name, fn, in_tree, leaves, out_shardings, path)
        if entry is None:
            _LOADED[key] = None
            return None
    exported, out_tree = entry
    donated = tuple(
        i
        for i, index in enumerate(_leaf_owners(in_tree, len(args)))
        if index in donate_argnums
    )

    def call(*flat):
        return exported.call(*flat)

    call.__name__ = call.__qualname__ = name
    program = jax.jit(
        call,
        out_shardings=out_shardings,
        donate_argnums=donated,
        compiler_options=compiler_options,
    )
    try:
        executable = program.lower(*leaves).compile()
    except Exception:  # noqa: BLE001 - an entry that does not fit: trace instead
        _LOADED[key] = None
        return None

    def run(*given):
        return jax.tree.unflatten(out_tree, executable(*jax.tree.leaves(tuple(given))))

    _LOADED[key] = run
    return run


# Programs this process has loaded or exported, by key (None: trace instead).
_LOADED: dict[str, Callable[..., Any] | None] = {}
# The names of the programs this process read from the cache, in order (for
# the tests and benchmarks: what was not traced).
READ: list[str] = []


def _read(path: pathlib.Path) -> tuple[jax.export.Exported, Any] | None:
    """An entry: the exported program and the structure of its output."""
    try:
        data = path.read_bytes()
        if not data.startswith(MAGIC):
            return None
        start = len(MAGIC) + 8
        (size,) = struct.unpack("<Q", data[len(MAGIC) : start])
        # The output's tree structure (qjax's and gymnax's NamedTuples and
        # dataclasses), pickled: the cache directory is trusted as JAX's
        # compilation cache in it is.
        out_tree = pickle.loads(data[start : start + size])
        exported = jax.export.deserialize(bytearray(data[start + size :]))
    except Exception:  # noqa: BLE001 - missing, unreadable or corrupt: export anew
        return None
    if not isinstance(out_tree, jax.tree_util.PyTreeDef):
        return None
    if out_tree.num_leaves != len(exported.out_avals):
        return None
    READ.append(path.name.split("-")[0])
    return exported, out_tree


def _export(name, fn, in_tree, leaves, out_shardings, path):
    """Exports ``fn`` over flat leaves and writes it to ``path``; None if JAX
    cannot export or serialize it."""

    out_trees = []

    def flat(*flat_args):
        out = fn(*jax.tree.unflatten(in_tree, flat_args))
        out_trees.append(jax.tree.structure(out))
        return tuple(jax.tree.leaves(out))

    flat.__name__ = flat.__qualname__ = name
    try:
        exported = jax.export.export(jax.jit(flat, out_shardings=out_shardings))(
            *leaves
        )
        tree = pickle.dumps(out_trees[-1])
        blob = MAGIC + struct.pack("<Q", len(tree)) + tree + exported.serialize()
    except Exception:  # noqa: BLE001 - not exportable here: trace as before
        return None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_file(path) as handle:
            handle.write(blob)
    except OSError:
        pass  # a cache that cannot be written costs the next process a trace
    return exported, out_trees[-1]


def _leaf_owners(in_tree, num_args: int) -> list[int]:
    """For each leaf of the flattened arguments, the index of its argument."""
    marks = jax.tree.unflatten(in_tree, range(in_tree.num_leaves))
    owners = [0] * in_tree.num_leaves
    for index, arg in enumerate(marks[:num_args]):
        for leaf in jax.tree.leaves(arg):
            owners[leaf] = index
    return owners


def _key(name, leaves, args, config, parts, donate_argnums, compiler_options) -> str:
    static = {
        n: repr(getattr(config, n))
        for n in STATIC_FIELDS
        if n not in ("env", "algorithm")
    }
    static["algorithm"] = config.algorithm.name
    shape_of_args = jax.tree.structure(
        tuple("config" if a is config else a for a in args)
    )
    described = {
        "format": FORMAT,
        "qjax": __version__,
        "source": _source_hash(),
        "versions": _versions(),
        "program": name,
        "config": static,
        "args": str(shape_of_args),
        "avals": [_describe(x) for x in leaves],
        "devices": [
            (d.platform, d.device_kind, d.id, d.process_index) for d in jax.devices()
        ],
        "process_count": jax.process_count(),
        "parts": parts,
        "donate_argnums": list(donate_argnums),
        "compiler_options": compiler_options,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "debug_checks": debug_checks_enabled(),
        "jax_config": {
            k: repr(v)
            for k, v in sorted(jax.config.values.items())
            if not any(word in k for word in _NOT_IN_KEY)
        },
    }
    text = json.dumps(described, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _describe(x: Any) -> str:
    aval = jax.typeof(x)
    sharding = getattr(x, "sharding", None)
    return f"{aval.str_short()} weak={aval.weak_type} {sharding!r}"


@functools.cache
def _versions() -> tuple[str, ...]:
    import jaxlib

    return (
        jax.__version__,
        jaxlib.__version__,
        importlib.metadata.version("gymnax"),
    )


@functools.cache
def _source_hash() -> str:
    """A hash of qjax's own source files (a program changes with them)."""
    root = pathlib.Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()
