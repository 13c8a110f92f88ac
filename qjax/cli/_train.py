"""``qjax train``: train seeds of one Config with qjax.Study, write a run directory.

Parsing is two-pass (see :func:`parser_class`): ``--preset`` and ``--env-id``
are read first, and the Config flags then default to that config's values.
A run goes: plan (read, never write) -> write config.json and run.json ->
``Study.run`` with the progress bar and checkpoints -> results.npz -> the
derived outputs (summary.json, learning_curve.png, policy.gif, policy.png).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import math
import pathlib
import signal
import sys
import time
from typing import Annotated, Any, Literal

import numpy as np
import tyro

from qjax._config import Config
from qjax.cli import _flags
from qjax.cli._flags import (
    CONFIG_FLAG_NAMES,
    MAX_SEED,
    PROG,
    UsageError,
    arg,
    check_int,
    flag,
)
from qjax.cli._progress import ProgressBar, secs
from qjax.cli._render import (
    POLICY_EPISODE_SEED,
    drawable,
    policy_episode,
    save_animation,
)
from qjax.rundir import _rundir
from qjax.rundir._rundir import RunDirError, RunInfo


@dataclasses.dataclass(frozen=True)
class TrainOptions:
    """Train seeds of a tabular TD learner (the article's Q-learner by default).

    Seed i trains on jax.random.split(jax.random.key(SEED), SEEDS)[i], exactly
    as qjax.train would, through qjax.Study. The Config flags default to the
    task's settings (qjax.Config(env_id=...)), or to those of --preset; the
    flags given override them. A progress bar on stderr shows the episodes
    done, the seeds stopped and the transitions per second; a summary on
    stdout ends the run.

    The run directory (--out) receives config.json (every Config field),
    run.json (seeds, PRNG seed, command line), results.npz (each seed's
    TrainResult, arrays with a leading seed axis), summary.json,
    learning_curve.png (median and 25-75% band over seeds of what the task
    scores: episode length, return, or success rate; with the task's solved
    line) and policy.gif (seed 0's greedy policy for one episode: one frame
    per observation, the initial one included, so an episode of L steps has
    L + 1 frames; skipped, with a note, for a task qjax cannot draw) and
    policy.png (seed 0's greedy Q-table as a picture: for a grid task such as
    FrozenLake, CliffWalking or FourRooms, the greedy policy's arrows over the
    map on a heat map of max_a Q; for a Box task whose buckets vary in two
    features, such as CartPole's (1, 1, 6, 3), the Q-table as one heat map per
    action and the greedy action per cell; no file for other tasks). While
    training, checkpoint.npz is rewritten every --checkpoint-every seconds and
    on Ctrl-C, and removed once the results are written. Continue an
    interrupted run with qjax train --resume DIR: it ends with the same
    results as an uninterrupted run.
    """

    seeds: Annotated[int, arg("number of seeds to train", "N")] = 1
    seed: Annotated[
        int, arg("PRNG seed of the study: seed i trains on split(key(K), N)[i]", "K")
    ] = 0
    out: Annotated[
        pathlib.Path | None,
        arg(
            "run directory; it must be new, empty, or an unfinished run of the same"
            " config and seeds (which is then resumed)",
            "DIR",
            help_behavior_hint="(default: runs/<timestamp>)",
        ),
    ] = None
    resume: Annotated[
        pathlib.Path | None,
        arg(
            "continue the interrupted run in RUN_DIR from its config.json and"
            " checkpoint.npz (config flags may be repeated but must not differ);"
            " for a finished run, rewrite the outputs derived from results.npz",
            "RUN_DIR",
        ),
    ] = None
    force: Annotated[
        bool,
        arg(
            "train afresh in --out even if it holds another run (its run files are"
            " replaced, other files are left alone)"
        ),
    ] = False
    checkpoint_every: Annotated[
        float,
        arg("seconds between checkpoints (0: after every device call)", "SECONDS"),
    ] = 10.0
    verbose: Annotated[
        bool,
        arg(
            "after training, print seed 0's per-episode metrics as the article's"
            " loop does (episode, steps, explore rate, learning rate, streak), then"
            " the best Q value of its final Q-table (the article prints the best Q"
            " value at every step; a TrainResult keeps only the final table)"
        ),
    ] = False
    progress: Annotated[bool, arg("show the progress bar on stderr")] = True


def _command_class(defaults: Config) -> type:
    from qjax.runners._presets import preset_names

    flags_class = _flags.config_flags_class(defaults)
    cls = dataclasses.make_dataclass(
        "Train",
        [
            (
                "preset",
                Annotated[
                    Literal[preset_names()] | None,
                    arg(
                        "start from qjax.preset(NAME); the Config flags given"
                        " override its values",
                        "NAME",
                    ),
                ],
                dataclasses.field(default=None),
            ),
            (
                "config",
                Annotated[flags_class, tyro.conf.OmitArgPrefixes],
                dataclasses.field(default_factory=flags_class),
            ),
        ],
        bases=(TrainOptions,),
        frozen=True,
    )
    cls.__doc__ = TrainOptions.__doc__
    return cls


def base_config(preset: str | None, env_id: str | None) -> Config:
    """The config the flags default to: the preset's, else the task's."""
    from qjax.runners._presets import preset as make_preset

    try:
        if preset is not None:
            config = make_preset(preset)
            return config if env_id is None else config.replace(env_id=env_id)
        return Config() if env_id is None else Config(env_id=env_id)
    except ValueError as error:
        raise UsageError(_flags.config_error_to_flags(str(error))) from None


def parser_class(tokens: list[str]) -> type:
    """Pass one reads --preset and --env-id; pass two's flags default to them."""
    generic = _command_class(Config())
    specs = _flags.flag_specs(generic)
    if not _flags.wants_help(tokens):
        _flags.scan(tokens, specs, "train")  # bad values fail before they are used
    preset = _flags.tokens_value(tokens, "--preset")
    env_id = _flags.tokens_value(tokens, "--env-id")
    if preset is None and env_id is None:
        return generic
    return _command_class(base_config(preset, env_id))


def config_from_flags(args: Any) -> Config:
    return _flags.build_config(**_flags.flag_values(args.config))


# --- planning --------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Plan:
    run_dir: pathlib.Path
    config: Config
    info: RunInfo
    mode: Literal["fresh", "resume", "finish"]
    clear: bool = False  # remove an old run's files first (--force)
    checkpoint: dict[str, np.ndarray] | None = None  # the saved loop states


def run(args: Any, argv: list[str], given: dict[str, list[str]]) -> int:
    wall_start = time.perf_counter()
    check_int("seeds", args.seeds, 1)
    check_int("seed", args.seed, 0, MAX_SEED)
    if not math.isfinite(args.checkpoint_every) or args.checkpoint_every < 0:
        raise UsageError(
            f"--checkpoint-every {args.checkpoint_every} must be a number of"
            " seconds >= 0"
        )
    plan = _plan_run(args, given)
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
        _flags_error(
            "interrupted while writing the outputs; finish them with:"
            f" {PROG} train --resume {run_dir}"
        )
        return 130
    _rundir.remove_file(run_dir / _rundir.CHECKPOINT_FILE)
    if args.verbose:
        _print_episodes(result)
    _print_summary(run_dir, config, summary)
    return 0


def _flags_error(message: str) -> None:
    print(f"{PROG} train: error: {message}", file=sys.stderr)


def _plan_run(args: Any, given: dict[str, list[str]]) -> _Plan:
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
        _check_resume_flags(args, given, config, info, run_dir)
        if (run_dir / _rundir.RESULTS_FILE).exists():
            return _Plan(run_dir, config, info, "finish")
        return _Plan(run_dir, config, info, "resume", checkpoint=_checkpoint(run_dir))

    config = config_from_flags(args)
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
    args: Any,
    given: dict[str, list[str]],
    config: Config,
    info: RunInfo,
    run_dir: pathlib.Path,
) -> None:
    """The flags given with --resume must agree with the run's (the others are
    not looked at); with --preset, the whole config it makes must."""
    if args.preset is not None:
        names = CONFIG_FLAG_NAMES
        ours = config_from_flags(args)
    else:
        names = tuple(n for n in CONFIG_FLAG_NAMES if n in given)
        ours = args.config
    for name in names:
        value = getattr(ours, name)
        if value != getattr(config, name):
            via = f" (from --preset {args.preset})" if name not in given else ""
            raise UsageError(
                f"{flag(name)} {_show(value)}{via} differs from the resumed run's"
                f" {_show(getattr(config, name))} ({run_dir / _rundir.CONFIG_FILE});"
                " a resumed run keeps its config"
            )
    for cli, stored in (("seeds", info.num_seeds), ("seed", info.seed)):
        value = getattr(args, cli)
        if cli in given and value != stored:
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


# --- training ------------------------------------------------------------------------


class _Interrupts:
    """Turns the first SIGINT/SIGTERM into a flag, checked between device calls.

    A device call donates the loop states' buffers, so interrupting one midway
    could lose them; instead the study stops after the call in flight (the
    progress callback raises :class:`_Stop`), writes a checkpoint and exits. A
    second signal interrupts at once (the previous checkpoint stays intact).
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


class _Stop(Exception):
    """Raised from Study.run's progress callback: a signal asked to stop."""


def _run_study(
    run_dir: pathlib.Path,
    config: Config,
    info: RunInfo,
    saved: dict[str, np.ndarray] | None,
    args: Any,
    timing: dict[str, float],
):
    """Trains (or continues) the study; returns (result, seconds) or an exit status."""
    import jax

    from qjax.runners._study import Study

    checkpoint = run_dir / _rundir.CHECKPOINT_FILE
    bar = ProgressBar(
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
                _load_checkpoint(study, saved, info, checkpoint)
            compile_seconds = study.compile()
            bar.begin(study)

            def progress(_: Any) -> None:
                bar.update(study)
                if interrupts.signum is not None:
                    raise _Stop

            try:
                result = study.run(
                    progress, checkpoint=save, checkpoint_every=args.checkpoint_every
                )
            except _Stop:
                bar.close()
                save(study)
                done = int(study.episodes_done().sum())
                print(
                    f"interrupted after {done:,} episodes; checkpoint written to"
                    f" {checkpoint}\nresume with: {PROG} train --resume {run_dir}",
                    file=sys.stderr,
                )
                return 128 + interrupts.signum
            bar.update(study, final=True)
            bar.close()
    except KeyboardInterrupt:
        bar.close()
        where = f"the last checkpoint, {checkpoint}" if checkpoint.exists() else ""
        print(
            f"\ninterrupted; resume from {where or 'the start'} with: {PROG} train"
            f" --resume {run_dir}",
            file=sys.stderr,
        )
        return 130
    result = jax.tree.map(np.asarray, result)
    timing.update(
        compile_s=compile_seconds,
        loop_s=time.perf_counter() - loop_start,
        progress_bar_s=bar.seconds,
        checkpoint_s=checkpoint_seconds,
    )
    return result, study.elapsed


def _load_checkpoint(
    study: Any, saved: dict[str, np.ndarray], info: RunInfo, path: pathlib.Path
) -> None:
    arrays = _rundir.fit_checkpoint(saved, study.state_arrays(), info, path)
    try:
        study.load_state_arrays(arrays)
    except ValueError as error:
        raise RunDirError(f"{path}: {error}") from None
    devices = _rundir.checkpoint_devices(saved)
    if devices is not None and devices != study.num_devices:
        print(
            f"warning: {path} was written with {devices} devices, this run has"
            f" {study.num_devices}; seeds are batched per device, and other"
            " batches may round floats differently, so the results can drift"
            " from an uninterrupted run's",
            file=sys.stderr,
        )


# --- outputs -----------------------------------------------------------------------


def _write_outputs(
    run_dir: pathlib.Path,
    config: Config,
    result: Any,
    train_seconds: float,
    timing: dict[str, float],
    wall_start: float,
) -> dict[str, Any]:
    """Writes summary.json, learning_curve.png, policy.gif and policy.png.

    policy.gif needs a task qjax can draw, policy.png a grid task or a
    two-feature Box table (see :func:`_policy_picture`). Returns the summary.
    """
    from qjax.analysis._plots import plot_learning_curve, save_figure
    from qjax.analysis._stats import summarize

    summary = summarize(result, max_episodes=config.max_episodes)
    total_steps = summary["total_steps"]
    timing = {
        "train_s": train_seconds,
        "transitions_per_s": total_steps / train_seconds if train_seconds else None,
        **timing,
    }
    exact = _exact_summary(result, config)
    if exact is not None:
        summary = {**summary, "exact": exact}
    ax = plot_learning_curve(
        result,
        env_id=config.env_id,
        optimum=None if exact is None else exact["optimum"],
        title=f"{config.env_id}, {summary['num_seeds']} seed"
        f"{'s' if summary['num_seeds'] != 1 else ''}",
    )
    save_figure(ax.figure, run_dir / _rundir.CURVE_FILE)
    if drawable(config.env_id):
        obs, _ = policy_episode(result.q_table[0], config, POLICY_EPISODE_SEED, None)
        save_animation(
            run_dir / _rundir.POLICY_FILE, obs, config.env_id, None,
            "greedy policy, seed 0",
        )  # fmt: skip
    else:
        print(f"{_rundir.POLICY_FILE} skipped: qjax cannot draw {config.env_id}")
    picture = _policy_picture(result.q_table[0], config)
    if picture is not None:
        save_figure(picture, run_dir / _rundir.POLICY_MAP_FILE)
    timing["wall_s"] = time.perf_counter() - wall_start
    summary = {**summary, "timing": timing}
    _rundir.write_json(run_dir / _rundir.SUMMARY_FILE, summary)
    return summary


def _exact_summary(result: Any, config: Config) -> dict[str, Any] | None:
    """The exact score of each seed's greedy policy, where the task's MDP is known."""
    if config.env.model is None:
        return None
    from qjax.exact import fraction_of_optimum, greedy_value, optimum

    best = optimum(config.env_id)
    values = np.asarray(greedy_value(result.q_table, config), np.float64)
    fractions = fraction_of_optimum(values, best.value)
    median = float(np.median(values))
    # JSON has no infinity: null marks a greedy policy that never ends its
    # episodes (worth -inf with no time limit).
    return {
        "score": best.score,
        "horizon": best.horizon,
        "optimum": best.value,
        "greedy_values": [float(v) if np.isfinite(v) else None for v in values],
        "median_greedy_value": median if np.isfinite(median) else None,
        "fractions_of_optimum": [float(f) for f in fractions],
        "median_fraction_of_optimum": float(np.median(fractions)),
    }


def _policy_picture(q_table: np.ndarray, config: Config) -> Any:
    """policy.png's figure of one seed's greedy Q-table, or None for no picture."""
    from qjax.rendering._policy_map import has_policy_map, plot_policy_map
    from qjax.rendering._q_table import has_q_table_map, plot_q_table

    if has_policy_map(config.env_id):
        rows = np.asarray(q_table).reshape(config.num_states, -1)
        title = f"{config.env_id}: greedy policy of seed 0 ({config.algorithm})"
        return plot_policy_map(config.env_id, q_table=rows, title=title).figure
    if has_q_table_map(config):
        return plot_q_table(q_table, config)
    return None


def _print_episodes(result: Any) -> None:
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
        f"{config.env_id} ({config.algorithm}): {solved} of {n}"
        f" seed{'s' if n != 1 else ''} solved ({100 * summary['success_rate']:.0f}%)"
        f" within {max_episodes} episodes"
    )
    print(
        "episodes before solve: median "
        + (f"{median:.1f} (solved seeds)" if median is not None else "n/a (none)")
        + f", IQM {summary['iqm_episodes_before_solve']:.1f} (unsolved count as"
        f" {max_episodes}), 95% bootstrap CI {ci_text}"
    )
    print(
        f"wall time {secs(timing['wall_s'])}, training {secs(timing['train_s'])}"
        + (
            f" (+ compilation {secs(timing['compile_s'])})"
            if "compile_s" in timing
            else ""
        )
        + (f", {rate:,.0f} transitions/s" if rate else "")
        + f" ({summary['total_steps']:,} transitions)"
    )
    exact = summary.get("exact")
    if exact is not None:
        within = (
            f"within {exact['horizon']} steps" if exact["horizon"] else "no time limit"
        )
        print(
            f"greedy policies, exact expected {exact['score']} ({within}): median"
            f" {exact['median_greedy_value'] or float('-inf'):.4f}, that is"
            f" {exact['median_fraction_of_optimum']:.3f} of the optimum"
            f" {exact['optimum']:.4f}"
        )
    print(f"run directory: {run_dir}")
