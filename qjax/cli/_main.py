"""The ``qjax`` command: train, evaluate and render the article's Q-learner.

``qjax train`` trains seeds of one :class:`~qjax.Config` with a
:class:`~qjax.Study` and writes a run directory (see :mod:`qjax.rundir._rundir`);
``qjax evaluate`` and ``qjax render`` read one back. Every ``Config`` field is
a flag of ``qjax train``, generated from the dataclass with its help text.

Exit statuses: 0 success; 1 an unusable run directory or a failed write; 2 a
bad flag or value (nothing is written); 130 (143) interrupted by SIGINT
(SIGTERM), after writing a checkpoint to resume from.
"""

from __future__ import annotations

import collections.abc
import contextlib
import dataclasses
import datetime
import functools
import io
import math
import pathlib
import re
import signal
import sys
import time
import typing
import warnings
from collections.abc import Callable, Sequence
from typing import Annotated, Any, Literal, TextIO

import numpy as np
import tyro

from qjax.rundir import _rundir
from qjax._config import BOOTSTRAP_MODES, Config
from qjax.envs._classic_control import env_ids
from qjax.rundir._rundir import RunDirError, RunInfo
from qjax.runners._study import use_cpu_cores

PROG = "qjax"
RENDER_SUFFIXES = (".gif", ".mp4")
MAX_SEED = 2**32 - 1
# The episode of policy.gif starts from this key (and so does `qjax render`'s
# default), so that `qjax render RUN_DIR` shows the same episode.
POLICY_EPISODE_SEED = 0


class UsageError(Exception):
    """A bad flag or value: exit status 2, nothing written."""


# --- flags -----------------------------------------------------------------------
#
# The Config flags are generated from the dataclass: one flag per init field,
# with the field's default, type and metadata["doc"]. Fields whose values are
# Python functions (the schedules) cannot be given on a command line.

_CHOICES: dict[str, Any] = {
    "env_id": Literal[env_ids()],
    "bootstrap": Literal[BOOTSTRAP_MODES],
}


def _is_function_type(tp: Any) -> bool:
    args = typing.get_args(tp) or (tp,)
    return any(
        typing.get_origin(a) is collections.abc.Callable
        or a is collections.abc.Callable
        for a in args
    )


def _config_flag_fields() -> list[tuple[str, Any, Any]]:
    hints = typing.get_type_hints(Config)
    fields = []
    for field in _rundir.config_fields():
        tp = hints[field.name]
        if _is_function_type(tp):
            continue
        tp = _CHOICES.get(field.name, tp)
        arg = tyro.conf.arg(help=field.metadata["doc"])
        fields.append(
            (field.name, Annotated[tp, arg], dataclasses.field(default=field.default))
        )
    return fields


ConfigFlags = dataclasses.make_dataclass(
    "ConfigFlags", _config_flag_fields(), frozen=True
)
CONFIG_FLAG_NAMES = tuple(f.name for f in dataclasses.fields(ConfigFlags))
PYTHON_ONLY_FIELDS = tuple(
    f.name for f in _rundir.config_fields() if f.name not in CONFIG_FLAG_NAMES
)
ConfigFlags.__doc__ = "The qjax.Config fields (see help(qjax.Config))" + (
    f"; {' and '.join(PYTHON_ONLY_FIELDS)} take Python functions and keep"
    " their defaults here."
    if PYTHON_ONLY_FIELDS
    else "."
)


def flag(name: str) -> str:
    """The command-line flag of a field name: ``max_episodes`` -> ``--max-episodes``."""
    return "--" + name.replace("_", "-")


def _arg(help: str, metavar: str | None = None, **kwargs: Any) -> Any:
    return tyro.conf.arg(help=help, metavar=metavar, **kwargs)


# Why an episode that ended before its time limit ended, per task.
_TERMINATED = {
    "CartPole-v0": "the pole fell or the cart left the track",
    "CartPole-v1": "the pole fell or the cart left the track",
    "MountainCar-v0": "the car reached the flag",
    "Acrobot-v1": "the tip swung above the line",
}


@dataclasses.dataclass(frozen=True)
class Train:
    """Train seeds of the article's tabular Q-learner and write a run directory.

    Seed i trains on jax.random.split(jax.random.key(SEED), SEEDS)[i], exactly
    as qjax.train would, through qjax.Study. A progress bar on stderr shows
    the episodes done, the seeds stopped and the transitions per second; a
    summary on stdout ends the run.

    The run directory (--out) receives config.json (every Config field),
    run.json (seeds, PRNG seed, command line), results.npz (each seed's
    TrainResult, arrays with a leading seed axis), summary.json,
    learning_curve.png (median and 25-75% band of the episode length over
    seeds, with the task's solved line) and policy.gif (seed 0's greedy policy
    for one episode: one frame per observation, the initial one included, so
    an episode of L steps has L + 1 frames). While training,
    checkpoint.npz is rewritten every --checkpoint-every seconds and on Ctrl-C,
    and removed once the results are written. Continue an interrupted run with
    qjax train --resume DIR: it ends with the same results as an uninterrupted
    run.
    """

    config: Annotated[ConfigFlags, tyro.conf.OmitArgPrefixes] = dataclasses.field(
        default_factory=ConfigFlags
    )
    seeds: Annotated[int, _arg("number of seeds to train", "N")] = 1
    seed: Annotated[
        int, _arg("PRNG seed of the study: seed i trains on split(key(K), N)[i]", "K")
    ] = 0
    out: Annotated[
        pathlib.Path | None,
        _arg(
            "run directory; it must be new, empty, or an unfinished run of the same"
            " config and seeds (which is then resumed)",
            "DIR",
            help_behavior_hint="(default: runs/<timestamp>)",
        ),
    ] = None
    resume: Annotated[
        pathlib.Path | None,
        _arg(
            "continue the interrupted run in RUN_DIR from its config.json and"
            " checkpoint.npz (config flags may be repeated but must not differ);"
            " for a finished run, rewrite the outputs derived from results.npz",
            "RUN_DIR",
        ),
    ] = None
    force: Annotated[
        bool,
        _arg(
            "train afresh in --out even if it holds another run (its run files are"
            " replaced, other files are left alone)"
        ),
    ] = False
    checkpoint_every: Annotated[
        float,
        _arg("seconds between checkpoints (0: after every device call)", "SECONDS"),
    ] = 10.0
    verbose: Annotated[
        bool,
        _arg(
            "after training, print seed 0's per-episode metrics as the article's"
            " loop does (episode, steps, explore rate, learning rate, streak), then"
            " the best Q value of its final Q-table (the article prints the best Q"
            " value at every step; a TrainResult keeps only the final table)"
        ),
    ] = False
    progress: Annotated[bool, _arg("show the progress bar on stderr")] = True


@dataclasses.dataclass(frozen=True)
class Render:
    """Write an animation of an episode: random actions, or a run's greedy policy.

    Without RUN_DIR, as the article's "Running an environment" (CartPole-v0
    unless --env-id says otherwise): random actions for up to --steps steps
    (default 100), stopping early when the environment ends the episode (the
    pole falls or the cart leaves the track). With RUN_DIR, one episode of the
    greedy policy of a seed's final Q-table (with the defaults, the episode of
    policy.gif). One frame per observation, the initial one included: an
    episode of L steps gives L + 1 frames. GIF or MP4 by the suffix of --out.
    """

    out: Annotated[pathlib.Path, _arg("output file, .gif or .mp4", "FILE")]
    run_dir: Annotated[
        tyro.conf.Positional[pathlib.Path | None],
        _arg("run directory of qjax train; omit for the random policy", "[RUN_DIR]"),
    ] = None
    steps: Annotated[
        int | None,
        _arg(
            "at most this many steps (default: 100 for the random policy, the"
            " episode's time limit for a run's policy)",
            "N",
        ),
    ] = None
    seed: Annotated[
        int,
        _arg("PRNG seed of the initial state (and of the random actions)", "K"),
    ] = 0
    seed_index: Annotated[
        int, _arg("which trained seed's Q-table to show (with RUN_DIR)", "I")
    ] = 0
    env_id: Annotated[
        Literal[env_ids()] | None,
        _arg("task of the random policy (default: CartPole-v0)"),
    ] = None
    fps: Annotated[
        float | None,
        _arg(
            "frames per second (default: Gym's render_fps for the task; 50 for"
            " CartPole, real time at its 0.02 s step)"
        ),
    ] = None


@dataclasses.dataclass(frozen=True)
class Evaluate:
    """Evaluate the greedy policy of each seed's final Q-table.

    Runs --episodes episodes per seed with qjax.evaluate (episode j starts from
    jax.random.split(jax.random.key(K), N)[j], the same starts for every seed)
    and prints the mean and minimum episode length and return.
    """

    run_dir: Annotated[
        tyro.conf.Positional[pathlib.Path],
        _arg("run directory of qjax train", "RUN_DIR"),
    ]
    episodes: Annotated[int, _arg("evaluation episodes per seed", "N")] = 100
    seed: Annotated[int, _arg("PRNG seed of the episodes' initial states", "K")] = 0
    seed_index: Annotated[
        int | None, _arg("evaluate only this trained seed (default: every seed)", "I")
    ] = None


COMMANDS: dict[str, type] = {"train": Train, "evaluate": Evaluate, "render": Render}


# --- parsing and errors -----------------------------------------------------------


def _parse(argv: list[str], command: str | None) -> Any:
    """Parses ``argv`` with tyro; tyro's boxed error becomes one UsageError line."""
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            args = tyro.extras.subcommand_cli_from_dict(
                COMMANDS,
                prog=PROG,
                description=(
                    "Tabular Q-learning on CartPole (Sean Saito's 'Balancing"
                    " CartPole with Machine Learning') as pure JAX functions."
                ),
                args=argv,
                config=(tyro.conf.FlagCreatePairsOff,),
            )
    except SystemExit as exit:
        if exit.code not in (0, None):
            message = _condense_tyro_error(captured.getvalue(), command)
            raise UsageError(message) from None
        raise
    # Whatever tyro wrote without failing (e.g. a warning) goes through.
    sys.stderr.write(captured.getvalue())
    return args


def _condense_tyro_error(text: str, command: str | None) -> str:
    """The gist of tyro's boxed error message, on one line.

    tyro draws a titled box, with UTF-8 lines when stdout is UTF-8 and ASCII
    ones otherwise; rules inside the box separate its sections.
    """
    lines = text.splitlines()
    utf8 = any(line.lstrip().startswith("╭") for line in lines)
    sections: list[list[tuple[int, str]]] = [[]]  # (indent, text) per line
    for raw in lines:
        if raw.strip().startswith(("╭", "╰")):
            continue  # the box's top (with the title) and bottom
        content = raw.rstrip()
        if content.endswith("│"):
            content = content[:-1].rstrip()
        if content.lstrip().startswith("│"):
            content = content.lstrip()[1:]
        stripped = content.strip()
        if stripped and set(stripped) <= {"─", "-"}:
            sections.append([])
        else:
            sections[-1].append((len(content) - len(content.lstrip()), stripped))
    if not utf8 and len([t for _, t in sections[0] if t]) == 1 and len(sections) > 1:
        sections = sections[1:]  # the ASCII box's first section is its title

    def significant(section):
        return [(i, t) for i, t in section if t]

    main: list[str] = []
    base = min((i for i, _ in significant(sections[0])), default=0)
    started = False
    for indent, line in sections[0]:
        if not line:
            if started:
                break  # details follow a blank line
            continue
        started = True
        if indent - base < 8:  # deeper lines repeat an argument's help text
            main.append(line)
    parts = [" ".join(main).rstrip(".")] if main else []
    for section in sections[1:]:
        texts = [t for _, t in significant(section)]
        if not texts:
            continue
        head = texts[0]
        if head.startswith("Perhaps you meant"):
            flags = [t.split()[0] for t in texts[1:] if t.startswith("-")]
            if flags:
                parts.append(f"did you mean {' or '.join(dict.fromkeys(flags))}?")
        elif head.startswith("Argument helptext") and len(texts) > 1:
            parts.append(f"expected {texts[1]}")
        elif head.startswith("Available subcommands"):
            parts.append(head)
        elif head.startswith("For full helptext"):
            parts.append(f"see {' '.join(filter(None, (PROG, command)))} --help")
    if not parts:
        texts = [t for section in sections for _, t in section if t]
        parts = texts[:1] or ["invalid command line"]
    return "; ".join(parts)


_FIELD_RE = re.compile(
    r"\b(?:Config\.)?(" + "|".join(CONFIG_FLAG_NAMES) + r")(\[\d+\])?="
)


def config_error_to_flags(message: str) -> str:
    """Names flags in a Config error: ``Config.discount=2`` -> ``--discount 2``."""
    return _FIELD_RE.sub(lambda m: f"{flag(m.group(1))}{m.group(2) or ''} ", message)


def _config_from_flags(flags: Any) -> Config:
    kwargs = {name: getattr(flags, name) for name in CONFIG_FLAG_NAMES}
    try:
        return Config(**kwargs)
    except ValueError as error:
        raise UsageError(config_error_to_flags(str(error))) from None


def _error(command: str | None, message: str) -> None:
    where = f"{PROG} {command}" if command else PROG
    print(f"{where}: error: {message}", file=sys.stderr)


def _check_int(name: str, value: int, low: int, high: int | None = None) -> None:
    if value < low or (high is not None and value > high):
        allowed = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise UsageError(f"{flag(name)} {value} must be an integer {allowed}")


# --- main ---------------------------------------------------------------------------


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
    try:
        args = _parse(argv, command)
    except SystemExit as exit:  # --help
        return exit.code if isinstance(exit.code, int) else 0
    except UsageError as error:
        _error(command, str(error))
        return 2
    runner = {Train: _train, Evaluate: _evaluate, Render: _render}[type(args)]
    try:
        return runner(args, argv)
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


# --- qjax train ----------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Plan:
    run_dir: pathlib.Path
    config: Config
    info: RunInfo
    mode: Literal["fresh", "resume", "finish"]
    clear: bool = False  # remove an old run's files first (--force)
    checkpoint: dict[str, np.ndarray] | None = None  # the saved loop states


def _train(args: Train, argv: list[str]) -> int:
    wall_start = time.perf_counter()
    _check_int("seeds", args.seeds, 1)
    _check_int("seed", args.seed, 0, MAX_SEED)
    if not math.isfinite(args.checkpoint_every) or args.checkpoint_every < 0:
        raise UsageError(
            f"--checkpoint-every {args.checkpoint_every} must be a number of"
            " seconds >= 0"
        )
    plan = _plan_run(args)
    run_dir, config, info = plan.run_dir, plan.config, plan.info

    # Everything is checked: from here on, files are written.
    if plan.mode == "fresh":
        run_dir.mkdir(parents=True, exist_ok=True)
        if plan.clear:
            _rundir.remove_run_files(run_dir)
        _rundir.write_config(run_dir, config)
        _rundir.write_run_info(run_dir, info, [PROG, *argv])
    elif plan.mode == "resume":
        print(f"resuming the run in {run_dir}", file=sys.stderr)

    timing: dict[str, float] = {}
    if plan.mode == "finish":
        result, train_seconds = _rundir.read_results(run_dir, config, info)
    else:
        outcome = _run_study(run_dir, config, info, plan.checkpoint, args, timing)
        if isinstance(outcome, int):
            return outcome
        result, train_seconds = outcome
        _rundir.write_results(run_dir, result, info, _key_data(info), train_seconds)

    try:
        summary = _write_outputs(
            run_dir, config, result, train_seconds, timing, wall_start
        )
    except KeyboardInterrupt:
        _error(
            "train",
            "interrupted while writing the outputs; finish them with:"
            f" {PROG} train --resume {run_dir}",
        )
        return 130
    _rundir.remove_file(run_dir / _rundir.CHECKPOINT_FILE)
    if args.verbose:
        _print_episodes(result, config)
    _print_summary(run_dir, config, summary)
    return 0


def _plan_run(args: Train) -> _Plan:
    """Decides where and what to train, reading (never writing) existing files."""
    if args.resume is not None:
        if args.force:
            raise UsageError("--force and --resume exclude each other")
        if args.out is not None and args.out.resolve() != args.resume.resolve():
            raise UsageError(
                f"--out {args.out} and --resume {args.resume} name different"
                " directories; a resumed run stays in its directory"
            )
        run_dir = args.resume
        config, info = _rundir.read_run(run_dir)
        _check_resume_flags(args, config, info, run_dir)
        has_results = (run_dir / _rundir.RESULTS_FILE).exists()
        if has_results:
            return _Plan(run_dir, config, info, "finish")
        return _Plan(run_dir, config, info, "resume", checkpoint=_checkpoint(run_dir))

    config = _config_from_flags(args.config)
    info = RunInfo(num_seeds=args.seeds, seed=args.seed)
    try:
        _rundir.config_to_json(config)
    except ValueError as error:  # not reachable from flags; kept for safety
        raise UsageError(str(error)) from None
    run_dir = args.out if args.out is not None else _default_run_dir()
    if run_dir.exists() and not run_dir.is_dir():
        raise RunDirError(f"--out {run_dir} exists and is not a directory")
    if _rundir.is_empty(run_dir):
        return _Plan(run_dir, config, info, "fresh")
    if args.force:
        return _Plan(run_dir, config, info, "fresh", clear=True)
    try:
        old_config, old_info = _rundir.read_run(run_dir)
    except RunDirError:
        raise RunDirError(
            f"--out {run_dir} is not empty and holds no readable qjax run; choose"
            " another --out, or pass --force to write into it"
        ) from None
    differences = _differences(config, info, old_config, old_info)
    if differences:
        raise RunDirError(
            f"--out {run_dir} holds a run with other settings"
            f" ({'; '.join(differences)}); choose another --out or pass --force"
        )
    if (run_dir / _rundir.RESULTS_FILE).exists():
        raise RunDirError(
            f"--out {run_dir} already holds a finished run of this config; pass"
            f" --force to train again, or `qjax train --resume {run_dir}` to"
            " rewrite its outputs"
        )
    return _Plan(
        run_dir, old_config, old_info, "resume", checkpoint=_checkpoint(run_dir)
    )


def _checkpoint(run_dir: pathlib.Path) -> dict[str, np.ndarray] | None:
    """The checked checkpoint of an unfinished run, or None if it has none yet."""
    if not (run_dir / _rundir.CHECKPOINT_FILE).exists():
        return None
    config, info = _rundir.read_run(run_dir)
    try:
        return _rundir.read_checkpoint(run_dir, config, info)
    except RunDirError as error:
        raise RunDirError(
            f"{error}; remove it to restart this run from its first episode"
        ) from None


def _differences(
    config: Config, info: RunInfo, old_config: Config, old_info: RunInfo
) -> list[str]:
    out = []
    for name in CONFIG_FLAG_NAMES:
        new, old = getattr(config, name), getattr(old_config, name)
        if new != old:
            out.append(f"{flag(name)} {_show(old)} there, {_show(new)} here")
    for name in ("num_seeds", "seed"):
        new, old = getattr(info, name), getattr(old_info, name)
        if new != old:
            cli = "seeds" if name == "num_seeds" else "seed"
            out.append(f"{flag(cli)} {old} there, {new} here")
    return out


def _check_resume_flags(
    args: Train, config: Config, info: RunInfo, run_dir: pathlib.Path
) -> None:
    """Flags given with --resume must agree with the run's (defaults are ignored)."""
    defaults = ConfigFlags()
    for name in CONFIG_FLAG_NAMES:
        value = getattr(args.config, name)
        if value != getattr(defaults, name) and value != getattr(config, name):
            raise UsageError(
                f"{flag(name)} {_show(value)} differs from the resumed run's"
                f" {_show(getattr(config, name))} ({run_dir / _rundir.CONFIG_FILE});"
                " a resumed run keeps its config"
            )
    for cli, stored, default in (("seeds", info.num_seeds, 1), ("seed", info.seed, 0)):
        value = getattr(args, cli)
        if value != default and value != stored:
            raise UsageError(
                f"{flag(cli)} {value} differs from the resumed run's {stored}"
                f" ({run_dir / _rundir.RUN_FILE})"
            )


def _show(value: Any) -> str:
    if isinstance(value, tuple):
        return " ".join(str(v) for v in value)
    return str(value)


def _default_run_dir() -> pathlib.Path:
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = pathlib.Path("runs") / stamp
    suffix = 1
    while not _rundir.is_empty(run_dir):
        suffix += 1
        run_dir = pathlib.Path("runs") / f"{stamp}-{suffix}"
    return run_dir


def _key_data(info: RunInfo) -> np.ndarray:
    import jax

    keys = jax.random.split(jax.random.key(info.seed), info.num_seeds)
    return np.asarray(jax.random.key_data(keys))


class _Interrupts:
    """Turns the first SIGINT/SIGTERM into a flag, checked between device calls.

    A device call donates the loop states' buffers, so interrupting one midway
    could lose them; instead the loop stops after the call in flight, writes a
    checkpoint and exits. A second signal interrupts at once (the previous
    checkpoint stays intact).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum
        print(
            "\nstopping after the current device call (press Ctrl-C again to"
            " stop at once)...",
            file=sys.stderr,
        )

    def __enter__(self) -> _Interrupts:
        with contextlib.suppress(ValueError):  # not the main thread
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc: Any) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


def _run_study(
    run_dir: pathlib.Path,
    config: Config,
    info: RunInfo,
    saved: dict[str, np.ndarray] | None,
    args: Train,
    timing: dict[str, float],
):
    """Trains (or continues) the study; returns (result, seconds) or an exit status."""
    import jax

    from qjax.runners._study import Study

    checkpoint = run_dir / _rundir.CHECKPOINT_FILE
    bar = _ProgressBar(
        sys.stderr,
        num_seeds=info.num_seeds,
        max_episodes=config.max_episodes,
        enabled=args.progress,
    )
    checkpoint_seconds = 0.0

    def save(study: Study) -> None:
        nonlocal checkpoint_seconds
        start = time.perf_counter()
        arrays = study.state_arrays()
        _rundir.write_checkpoint(run_dir, arrays, config, info, study.num_devices)
        checkpoint_seconds += time.perf_counter() - start

    loop_start = time.perf_counter()
    try:
        with _Interrupts() as interrupts:
            bar.start()
            study = Study(jax.random.key(info.seed), config, info.num_seeds)
            if saved is not None:
                arrays = _rundir.fit_checkpoint(
                    saved, study.state_arrays(), info, checkpoint
                )
                try:
                    study.load_state_arrays(arrays)
                except ValueError as error:
                    raise RunDirError(f"{checkpoint}: {error}") from None
                devices = _rundir.checkpoint_devices(saved)
                if devices is not None and devices != study.num_devices:
                    print(
                        f"warning: {checkpoint} was written with {devices}"
                        f" devices, this run has {study.num_devices}; seeds are"
                        " batched per device, and other batches may round floats"
                        " differently, so the results can drift from an"
                        " uninterrupted run's",
                        file=sys.stderr,
                    )
            compile_seconds = study.compile()
            bar.begin(study)
            last_save = time.perf_counter()
            while not study.done and interrupts.signum is None:
                study.advance()
                bar.update(study)
                if time.perf_counter() - last_save >= args.checkpoint_every:
                    save(study)
                    last_save = time.perf_counter()
            bar.update(study, final=True)
            bar.close()
            if interrupts.signum is not None:
                save(study)
                done = int(np.asarray(_episodes_done(study)).sum())
                print(
                    f"interrupted after {done:,} episodes; checkpoint written to"
                    f" {checkpoint}\nresume with: {PROG} train --resume {run_dir}",
                    file=sys.stderr,
                )
                return 128 + interrupts.signum
    except KeyboardInterrupt:
        bar.close()
        where = f"the last checkpoint, {checkpoint}" if checkpoint.exists() else ""
        print(
            f"\ninterrupted; resume from {where or 'the start'} with: {PROG} train"
            f" --resume {run_dir}",
            file=sys.stderr,
        )
        return 130
    result = jax.tree.map(np.asarray, study.result())
    timing.update(
        compile_s=compile_seconds,
        loop_s=time.perf_counter() - loop_start,
        progress_bar_s=bar.seconds,
        checkpoint_s=checkpoint_seconds,
    )
    return result, study.elapsed


def _episodes_done(study: Any) -> np.ndarray:
    states, n = study.states, study.num_seeds
    episode = np.asarray(states.episode)[:n].astype(np.int64)
    ended = np.asarray(states.stopped)[:n] | np.asarray(states.waiting)[:n]
    return episode + ended


class _ProgressBar:
    """One status line on stderr, redrawn after device calls (at most 10 per second).

    It reads four small per-seed arrays from the study (no device computation)
    and keeps the time it spends in :attr:`seconds`. On a stream that is not a
    terminal it writes a plain line every few seconds instead.
    """

    WIDTH = 24

    def __init__(
        self, stream: TextIO, *, num_seeds: int, max_episodes: int, enabled: bool
    ) -> None:
        self.stream = stream
        self.num_seeds = num_seeds
        self.max_episodes = max_episodes
        self.enabled = enabled
        self.tty = enabled and _isatty(stream)
        self.interval = 0.1 if self.tty else 5.0
        self.seconds = 0.0
        self._last_draw = -math.inf
        self._first: tuple[float, int] | None = None
        self._start = time.perf_counter()
        self._drawn = False

    def start(self) -> None:
        self._start = time.perf_counter()
        self._draw("training: compiling...")

    def begin(self, study: Any) -> None:
        """Marks the end of compilation: rates count from here."""
        steps = int(np.asarray(study.states.num_steps)[: self.num_seeds].sum())
        self._first = (time.perf_counter(), steps)

    def update(self, study: Any, *, final: bool = False) -> None:
        if not self.enabled:
            return
        begin = time.perf_counter()
        if final or begin - self._last_draw >= self.interval:
            self._draw(self._line(study, begin))
            self._last_draw = begin
        self.seconds += time.perf_counter() - begin

    def _line(self, study: Any, now: float) -> str:
        states, n = study.states, self.num_seeds
        episodes = _episodes_done(study)
        stopped = np.asarray(states.stopped)[:n]
        steps = int(np.asarray(states.num_steps)[:n].astype(np.int64).sum())
        since, steps0 = self._first or (now, steps)
        rate = (steps - steps0) / (now - since) if now > since else None
        fraction = float(
            np.where(stopped, 1.0, np.minimum(episodes / self.max_episodes, 1.0)).mean()
        )
        filled = round(fraction * self.WIDTH)
        bar = "#" * filled + "." * (self.WIDTH - filled)
        rate_text = f"{_si(rate)} transitions/s" if rate else "- transitions/s"
        return (
            f"training [{bar}] {100 * fraction:3.0f}% | {int(episodes.sum()):,}"
            f" episodes | {int(stopped.sum())}/{n} seeds stopped | {rate_text}"
            f" | {_duration(now - self._start)}"
        )

    def _draw(self, line: str) -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + line + "\x1b[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False


def _isatty(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def _si(value: float) -> str:
    for unit, scale in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
        if value >= scale:
            return f"{value / scale:.1f}{unit}"
    return f"{value:.0f}"


def _secs(seconds: float) -> str:
    return f"{seconds:.2f} s" if seconds < 10 else f"{seconds:.1f} s"


def _duration(seconds: float) -> str:
    minutes, secs = divmod(int(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


def _write_outputs(
    run_dir: pathlib.Path,
    config: Config,
    result: Any,
    train_seconds: float,
    timing: dict[str, float],
    wall_start: float,
) -> dict[str, Any]:
    """Writes summary.json, learning_curve.png and policy.gif; returns the summary."""
    from qjax.analysis._plots import plot_learning_curve, save_figure
    from qjax.analysis._stats import summarize

    summary = summarize(result, max_episodes=config.max_episodes)
    total_steps = summary["total_steps"]
    timing = {
        "train_s": train_seconds,
        "transitions_per_s": total_steps / train_seconds if train_seconds else None,
        **timing,
    }
    threshold = config.env.threshold
    ax = plot_learning_curve(
        result.episode_length,
        num_episodes=result.num_episodes,
        threshold=threshold,
        title=f"{config.env_id}, {summary['num_seeds']} seed"
        f"{'s' if summary['num_seeds'] != 1 else ''}",
    )
    save_figure(ax.figure, run_dir / _rundir.CURVE_FILE)
    obs, _ = _policy_episode(result.q_table[0], config, POLICY_EPISODE_SEED, None)
    _save_animation(
        run_dir / _rundir.POLICY_FILE, obs, config.env_id, None, "greedy policy, seed 0"
    )
    timing["wall_s"] = time.perf_counter() - wall_start
    summary = {**summary, "timing": timing}
    _rundir.write_json(run_dir / _rundir.SUMMARY_FILE, summary)
    return summary


def _print_episodes(result: Any, config: Config) -> None:
    count = int(result.num_episodes[0])
    print("seed 0, per episode (steps: the episode's length):")
    print(f"{'episode':>8} {'steps':>6} {'explore rate':>13} {'learning rate':>14}"
          f" {'streak':>7}")  # fmt: skip
    for e in range(count):
        print(
            f"{e:8d} {int(result.episode_length[0, e]):6d}"
            f" {float(result.explore_rate[0, e]):13.4f}"
            f" {float(result.learning_rate[0, e]):14.4f}"
            f" {int(result.streak[0, e]):7d}"
        )
    best = float(np.max(result.q_table[0]))
    print(f"best Q value (max of seed 0's final Q-table): {best:.6f}")


def _print_summary(run_dir: pathlib.Path, config: Config, summary: dict) -> None:
    n, solved = summary["num_seeds"], summary["seeds_solved"]
    max_episodes = summary["max_episodes"]
    median = summary["median_episodes_before_solve"]
    ci = summary["iqm_ci95"]
    ci_text = f"[{ci[0]:.1f}, {ci[1]:.1f}]" if ci else "n/a (one seed)"
    timing = summary["timing"]
    rate = timing.get("transitions_per_s")
    print(
        f"{config.env_id}: {solved} of {n} seed{'s' if n != 1 else ''} solved"
        f" ({100 * summary['success_rate']:.0f}%) within {max_episodes} episodes"
    )
    print(
        "episodes before solve: median "
        + (f"{median:.1f} (solved seeds)" if median is not None else "n/a (none)")
        + f", IQM {summary['iqm_episodes_before_solve']:.1f} (unsolved count as"
        f" {max_episodes}), 95% bootstrap CI {ci_text}"
    )
    print(
        f"wall time {_secs(timing['wall_s'])}, training {_secs(timing['train_s'])}"
        + (
            f" (+ compilation {_secs(timing['compile_s'])})"
            if "compile_s" in timing
            else ""
        )
        + (f", {rate:,.0f} transitions/s" if rate else "")
        + f" ({summary['total_steps']:,} transitions)"
    )
    print(f"run directory: {run_dir}")


# --- episodes and animations ------------------------------------------------------


def _terminated(env_id: str) -> str:
    return _TERMINATED.get(env_id, "the environment ended it")


def _policy_episode(
    q_table: np.ndarray, config: Config, seed: int, steps: int | None
) -> tuple[np.ndarray, str]:
    """One greedy episode: its observations ``obs[: length + 1]`` and why it ended."""
    import jax

    from qjax.training._rollout import rollout

    trajectory = jax.jit(rollout)(jax.random.key(seed), q_table, config)
    length = int(trajectory.length)
    ended = (
        _terminated(config.env_id)
        if length < config.horizon
        else f"stopped at the {length}-step limit"
    )
    if steps is not None and steps < length:
        length, ended = steps, f"stopped at --steps {steps}"
    return np.asarray(trajectory.obs[: length + 1]), ended


@functools.cache
def _random_episode_fn(env_id: str, num_steps: int) -> Callable:
    """Jitted ``key -> (obs (num_steps + 1, obs_dim), length, fell)``, random actions.

    As the article's "Running an environment" loop, but the episode stops when
    the environment terminates (``fell``) or truncates it.
    """
    import jax
    import jax.numpy as jnp

    from qjax.envs._classic_control import env_spec

    spec = env_spec(env_id)

    def episode(key):
        reset_key, act_key = jax.random.split(key)
        obs0, env_state = spec.reset(reset_key)

        def step(carry, step_key):
            env_state, obs, done = carry
            action = jax.random.randint(step_key, (), 0, spec.num_actions)
            next_obs, next_state, _, terminated, truncated = spec.step(
                step_key, env_state, action, spec.num_actions
            )
            keep = lambda new, old: jnp.where(done, old, new)  # noqa: E731
            next_state = jax.tree.map(keep, next_state, env_state)
            next_obs = keep(next_obs, obs)
            now_done = done | terminated | truncated
            fell = ~done & terminated
            return (next_state, next_obs, now_done), (next_obs, now_done, fell)

        keys = jax.random.split(act_key, num_steps)
        _, (obs, done, fell) = jax.lax.scan(
            step, (env_state, obs0, jnp.bool_(False)), keys
        )
        # An episode that never ends runs all num_steps steps.
        length = jnp.where(done[-1], num_steps - jnp.sum(done) + 1, num_steps)
        return jnp.concatenate([obs0[None], obs]), length, jnp.any(fell)

    return jax.jit(episode)


def _save_animation(
    path: pathlib.Path, obs: np.ndarray, env_id: str, fps: float | None, title: str
) -> None:
    from qjax.rendering._render import save_animation

    with warnings.catch_warnings():
        # MP4s go through an ffmpeg subprocess (fork + exec at once), which JAX
        # warns about; the warning does not apply to an immediate exec.
        warnings.filterwarnings(
            "ignore", message=r"os\.fork\(\) was called", category=RuntimeWarning
        )
        save_animation(path, obs, env_id=env_id, fps=fps, title=title)


# --- qjax render ----------------------------------------------------------------------


def _render(args: Render, argv: list[str]) -> int:
    if args.out.suffix.lower() not in RENDER_SUFFIXES:
        raise UsageError(
            f"--out {args.out}: the suffix must be one of {', '.join(RENDER_SUFFIXES)}"
        )
    if args.steps is not None:
        _check_int("steps", args.steps, 1)
    _check_int("seed", args.seed, 0, MAX_SEED)
    if args.fps is not None and (not math.isfinite(args.fps) or args.fps <= 0):
        raise UsageError(f"--fps {args.fps} must be a number > 0")
    if args.out.exists() and args.out.is_dir():
        raise UsageError(f"--out {args.out} is a directory; name a .gif or .mp4 file")

    if args.run_dir is None:
        import jax

        env_id = args.env_id or "CartPole-v0"
        steps = args.steps if args.steps is not None else 100
        episode = _random_episode_fn(env_id, steps)
        obs, length, fell = episode(jax.random.key(args.seed))
        obs = np.asarray(obs[: int(length) + 1])
        if bool(fell):
            ended = _terminated(env_id)
        elif int(length) < steps:
            ended = f"stopped at the {int(length)}-step time limit"
        else:
            ended = f"stopped at --steps {steps}"
        title = "random policy"
    else:
        config, info = _rundir.read_run(args.run_dir)
        if args.env_id is not None and args.env_id != config.env_id:
            raise UsageError(
                f"--env-id {args.env_id} differs from the run's {config.env_id};"
                " --env-id is for the random policy"
            )
        _check_seed_index(args.seed_index, info)
        result, _ = _rundir.read_results(args.run_dir, config, info)
        obs, ended = _policy_episode(
            result.q_table[args.seed_index], config, args.seed, args.steps
        )
        title = f"greedy policy, seed {args.seed_index}"
        env_id = config.env_id

    args.out.parent.mkdir(parents=True, exist_ok=True)
    _save_animation(args.out, obs, env_id, args.fps, title)
    print(
        f"wrote {args.out}: {len(obs)} frames, one per observation (the initial"
        f" one included) of an episode of {len(obs) - 1} steps ({ended})"
    )
    return 0


def _check_seed_index(index: int, info: RunInfo) -> None:
    if not 0 <= index < info.num_seeds:
        raise UsageError(
            f"--seed-index {index} is out of range; the run has {info.num_seeds}"
            f" seed{'s' if info.num_seeds != 1 else ''} (0..{info.num_seeds - 1})"
        )


# --- qjax evaluate --------------------------------------------------------------------


def _evaluate(args: Evaluate, argv: list[str]) -> int:
    import jax

    from qjax.training._rollout import evaluate, rollout

    _check_int("episodes", args.episodes, 1)
    _check_int("seed", args.seed, 0, MAX_SEED)
    config, info = _rundir.read_run(args.run_dir)
    if args.seed_index is not None:
        _check_seed_index(args.seed_index, info)
    result, _ = _rundir.read_results(args.run_dir, config, info)
    indices = (
        [args.seed_index]
        if args.seed_index is not None
        else list(range(info.num_seeds))
    )
    key = jax.random.key(args.seed)
    n = args.episodes

    def one(q_table):
        returns = evaluate(key, q_table, config, n)
        # The same episodes as evaluate's, for their lengths.
        keys = jax.random.split(key, n)
        lengths = jax.vmap(rollout, in_axes=(0, None, None))(keys, q_table, config)
        return lengths.length, returns

    # Seeds in batches, so that memory stays bounded for large studies.
    q_tables = result.q_table[np.asarray(indices)]
    lengths, returns = jax.jit(lambda q: jax.lax.map(one, q, batch_size=16))(q_tables)
    lengths, returns = np.asarray(lengths), np.asarray(returns)
    print(
        f"greedy policy of {config.env_id} Q-tables, {n} episode"
        f"{'s' if n != 1 else ''} each (starts from jax.random.key({args.seed})):"
    )
    header = f"{'seed':>6} {'mean length':>12} {'min length':>11}"
    print(header + f" {'mean return':>12} {'min return':>11}")
    rows = [(str(i), lengths[j], returns[j]) for j, i in enumerate(indices)]
    if len(indices) > 1:
        rows.append(("all", lengths.reshape(-1), returns.reshape(-1)))
    for name, length, ret in rows:
        print(
            f"{name:>6} {length.mean():12.2f} {int(length.min()):11d}"
            f" {ret.mean():12.2f} {ret.min():11.2f}"
        )
    return 0
