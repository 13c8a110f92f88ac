"""The ``qjax`` command: parse, dispatch, exit statuses.

``qjax train`` (:mod:`qjax.cli._train`) trains seeds of one
:class:`~qjax.Config` with a :class:`~qjax.Study` and writes a run directory
(see :mod:`qjax.rundir._rundir`); ``qjax evaluate`` (:mod:`qjax.cli._evaluate`)
and ``qjax render`` (:mod:`qjax.cli._render`) read one back; ``qjax optimum``
(:mod:`qjax.cli._optimum`) prints a task's exact optimum. Every ``Config``
field is a flag of ``qjax train`` (:mod:`qjax.cli._flags`).

A command line is checked by :func:`qjax.cli._flags.scan` before tyro parses
it, so a usage error is one line that names the flag; tyro then builds the
command's dataclass (and prints ``--help``).

Exit statuses: 0 success; 1 an unusable run directory or a failed write; 2 a
bad flag or value (nothing is written); 130 (143) interrupted by SIGINT
(SIGTERM), at any moment from the command's start (see
:mod:`qjax.cli._interrupts`), leaving a run directory that ``--resume``
continues.
"""

from __future__ import annotations

import difflib
import sys
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import Any

import tyro

from qjax._memory import memory_limit
from qjax.cli import _evaluate, _flags, _interrupts, _optimum, _render, _train
from qjax.cli._flags import PROG, UsageError
from qjax.rundir._rundir import RunDirError
from qjax.runners._study import use_cpu_cores

# Each command's module has parser_class(tokens) -> dataclass and
# run(args, argv, given) -> exit status.
COMMANDS: dict[str, ModuleType] = {
    "train": _train,
    "evaluate": _evaluate,
    "render": _render,
    "optimum": _optimum,
}
DESCRIPTION = (
    "Tabular TD learning (the article's Q-learner of 'Balancing CartPole with"
    " Machine Learning', Sarsa, Expected Sarsa, Double Q-learning) on the"
    " registered tasks, as pure JAX functions."
)


def _top_help() -> str:
    lines = [f"usage: {PROG} {{{','.join(COMMANDS)}}} [OPTIONS]", "", DESCRIPTION, ""]
    lines.append("commands:")
    docs = {
        "train": _train.TrainOptions.__doc__,
        "evaluate": _evaluate.Evaluate.__doc__,
        "render": _render.RenderOptions.__doc__,
        "optimum": _optimum.OptimumOptions.__doc__,
    }
    for name in COMMANDS:
        lines.append(f"  {name:<9} {(docs[name] or '').strip().splitlines()[0]}")
    lines += ["", f"See {PROG} COMMAND --help for a command's flags."]
    return "\n".join(lines)


def parse(argv: Sequence[str]) -> tuple[str, Any, dict[str, list[str]]]:
    """``(command, args, given)`` of a command line (after the program name).

    ``given`` maps each field whose flag appears in ``argv`` to its raw values.

    Raises:
      UsageError: for a bad command line (one line, naming the flag).
      SystemExit: after printing ``--help``.
    """
    argv = list(argv)
    if argv and argv[0] in _flags.HELP_FLAGS:
        print(_top_help())
        raise SystemExit(0)
    if not argv:
        raise UsageError(f"choose a command: {', '.join(COMMANDS)} (see {PROG} --help)")
    command, tokens = argv[0], argv[1:]
    if command not in COMMANDS:
        close = difflib.get_close_matches(command, list(COMMANDS), n=1)
        hint = f"; did you mean {close[0]}?" if close else ""
        raise UsageError(
            f"unknown command {command!r}{hint} (commands: {', '.join(COMMANDS)})"
        )
    cls = COMMANDS[command].parser_class(tokens)
    helping = _flags.wants_help(tokens)
    given = (
        {} if helping else _flags.scan(tokens, _flags.flag_specs(cls), command).given
    )

    def cli(console: bool) -> Any:
        return tyro.cli(
            cls,
            prog=f"{PROG} {command}",
            args=tokens,
            console_outputs=console,
            config=(tyro.conf.FlagCreatePairsOff,),
        )

    try:
        # Errors were reported by scan; whatever tyro still refuses gets the
        # line below rather than tyro's drawn box, with --help among the
        # tokens too (--episodes --help).
        args = cli(console=False)
    except SystemExit as exit:
        if exit.code not in (0, None):
            raise UsageError(
                f"invalid command line (see {PROG} {command} --help)"
            ) from None
        if helping:
            cli(console=True)  # prints the help, and exits 0
        raise
    return command, args, given


def _error(command: str | None, message: str) -> None:
    where = f"{PROG} {command}" if command else PROG
    # One line, whatever a value in the message holds (a newline).
    message = message.replace("\r", "\\r").replace("\n", "\\n")
    print(f"{where}: error: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the ``qjax`` command; returns its exit status.

    Args:
      argv: the arguments after the program name; None reads ``sys.argv``.

    Returns:
      0 on success, 1 for an unusable run directory or a failed write, 2 for a
      bad flag or value, 128 + signal number when interrupted.
    """
    # Before any JAX computation (the backend starts with the first one).
    use_cpu_cores()
    argv = list(sys.argv[1:] if argv is None else argv)
    command = argv[0] if argv and argv[0] in COMMANDS else None
    try:  # read by the size checks (a Config's among them): refuse a bad one first
        memory_limit()
    except ValueError as error:
        _error(command, str(error))
        return 2
    try:
        command, args, given = parse(argv)
    except SystemExit as exit:  # --help
        return exit.code if isinstance(exit.code, int) else 0
    except UsageError as error:
        _error(command, str(error))
        return 2
    runner: Callable[..., int] = COMMANDS[command].run
    try:
        with _interrupts.on_exit(f"{PROG} {command}: interrupted"):
            return runner(args, argv, given)
    except UsageError as error:
        _error(command, str(error))
        return 2
    except RunDirError as error:
        _error(command, str(error))
        return 1
    except OSError as error:
        where = f"{error.filename}: " if error.filename else ""
        _error(command, f"{where}{error.strerror or error}")
        return 1
    except KeyboardInterrupt:
        _error(command, "interrupted")
        return 130
