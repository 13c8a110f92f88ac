"""``qjax train``: train seeds of one Config with qjax.Study, write a run directory.

A run goes: the flags (:mod:`qjax.cli._train_flags`) -> the plan, which reads
and never writes (:mod:`qjax.cli._train_plan`) -> config.json and run.json ->
``Study.run`` with the progress bar, checkpoints and interrupts
(:mod:`qjax.cli._interrupts`) -> results.npz -> the derived outputs
(:mod:`qjax.cli._train_outputs`: summary.json, learning_curve.png,
policy.gif, policy.png) -> the printed summary (:mod:`qjax.cli._train_report`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import pathlib
import sys
import time
from collections.abc import Callable
from typing import Any

import jax
import numpy as np

from qjax._config import Config
from qjax.cli import _interrupts
from qjax.cli._flags import MAX_SEED, PROG, UsageError, check_int
from qjax.cli._interrupts import Interrupts, Stop
from qjax.cli._progress import ProgressBar
from qjax.cli._train_flags import TrainOptions, parser_class
from qjax.cli._train_outputs import write_outputs
from qjax.cli._train_plan import load_checkpoint, plan_locked
from qjax.cli._train_report import print_episodes, print_summary
from qjax.rundir import _rundir
from qjax.rundir._rundir import RunInfo
from qjax.runners._study import Study

# A command's interface (see qjax.cli._main.COMMANDS).
__all__ = ["TrainOptions", "parser_class", "run"]


def run(args: Any, argv: list[str], given: dict[str, list[str]]) -> int:
    """Runs ``qjax train``; returns its exit status (see :mod:`qjax.cli._main`)."""
    with contextlib.ExitStack() as held:  # the run directory's lock
        return _run(args, argv, given, held)


def _run(
    args: Any, argv: list[str], given: dict[str, list[str]], held: contextlib.ExitStack
) -> int:
    wall_start = time.perf_counter()
    check_int("seeds", args.seeds, 1)
    check_int("seed", args.seed, 0, MAX_SEED)
    if not math.isfinite(args.checkpoint_every) or args.checkpoint_every < 0:
        raise UsageError(
            f"--checkpoint-every {args.checkpoint_every} must be a number of"
            " seconds >= 0"
        )
    plan = plan_locked(args, given, held)
    run_dir, config, info = plan.run_dir, plan.config, plan.info
    checkpoint = run_dir / _rundir.CHECKPOINT_FILE
    resume = f"{PROG} train --resume {run_dir}"

    def where_to_resume() -> str:
        if (run_dir / _rundir.RESULTS_FILE).exists():
            return f"{resume} writes the outputs from its results"
        if checkpoint.exists():
            return f"{resume} continues from the last checkpoint, {checkpoint}"
        return f"{resume} starts the run from its first episode"

    # Everything is checked: from here on, files are written, each pair of
    # them whole (a signal waits for a critical section, see _interrupts).
    if plan.mode == "fresh":
        with _interrupts.critical():
            run_dir.mkdir(parents=True, exist_ok=True)
            stale = _rundir.remove_run_temporaries(run_dir)
            if plan.clear:
                replaced = _rundir.remove_run_files(run_dir)
                if replaced:
                    print(
                        f"--force: replacing the run files {', '.join(replaced)}"
                        f" in {run_dir} (other files are kept)",
                        file=sys.stderr,
                    )
            _rundir.write_config(run_dir, config)
            _rundir.write_run_info(run_dir, info, [PROG, *argv])
    else:
        # The lock is held: no qjax process writes here now, so these are
        # the leftovers of one killed mid-write.
        stale = _rundir.remove_run_temporaries(run_dir)
        if plan.mode == "resume":
            print(f"resuming the run in {run_dir}", file=sys.stderr)
    if stale:
        print(
            f"removed {len(stale)} temporary file{'s' * (len(stale) != 1)} of an"
            f" interrupted write from {run_dir}: {', '.join(stale)}",
            file=sys.stderr,
        )

    timing: dict[str, float] = {}
    if plan.mode == "finish":
        result, train_seconds = _rundir.read_results(run_dir, config, info)
        if _rundir.results_predate_hash(run_dir):  # its shapes and seed fit
            _rundir.write_results(
                run_dir, result, config, info, _key_data(info), train_seconds
            )
    else:
        with _interrupts.on_exit(
            lambda: f"{PROG} train: interrupted; {where_to_resume()}"
        ):
            # The checkpoint's arrays go to the study and are then let go: no
            # frame keeps them while training (see _run_study).
            saved = [plan.checkpoint]
            plan = dataclasses.replace(plan, checkpoint=None)
            outcome = _run_study(
                run_dir, config, info, saved, args, timing, where_to_resume
            )
            if isinstance(outcome, int):
                return outcome
            result, train_seconds = outcome
            with _interrupts.critical():
                _rundir.write_results(
                    run_dir, result, config, info, _key_data(info), train_seconds
                )

    unfinished = (
        f"{PROG} train: interrupted while writing the outputs; finish them with:"
        f" {resume}"
    )
    try:
        with _interrupts.on_exit(unfinished):
            summary = write_outputs(
                run_dir, config, info, result, train_seconds, timing, wall_start,
                pictures=args.pictures,
            )  # fmt: skip
    except KeyboardInterrupt:  # main() called in a process of one's own
        print(unfinished, file=sys.stderr)
        return 130
    _rundir.remove_file(checkpoint)
    if args.verbose:
        print_episodes(result)
    print_summary(run_dir, config, summary)
    return 0


def _key_data(info: RunInfo) -> np.ndarray:
    keys = jax.random.split(jax.random.key(info.seed), info.num_seeds)
    return np.asarray(jax.random.key_data(keys))


def _run_study(
    run_dir: pathlib.Path,
    config: Config,
    info: RunInfo,
    saved: list[dict[str, np.ndarray] | None],
    args: Any,
    timing: dict[str, float],
    where_to_resume: Callable[[], str],
):
    """Trains (or continues) the study; returns (result, seconds) or an exit status.

    ``saved`` holds the checkpoint's arrays to start from (or None); they are
    taken out of it, so that nothing holds them once they are on the devices.
    A signal while compiling ends the process at once (the run directory is
    as it was); while training, see :class:`~qjax.cli._interrupts.Interrupts`.
    """
    checkpoint = run_dir / _rundir.CHECKPOINT_FILE
    bar = ProgressBar(
        sys.stderr,
        num_seeds=info.num_seeds,
        max_episodes=config.max_episodes,
        enabled=args.progress,
    )
    checkpoint_seconds = 0.0

    interrupts = Interrupts(where_to_resume)

    def save(study: Study) -> None:
        nonlocal checkpoint_seconds
        start = time.perf_counter()
        with interrupts.saving():
            arrays = study.state_arrays()
            _rundir.write_checkpoint(run_dir, arrays, config, info, study.num_devices)
        checkpoint_seconds += time.perf_counter() - start

    loop_start = time.perf_counter()
    try:
        bar.start()
        study = Study(jax.random.key(info.seed), config, info.num_seeds)
        arrays = saved.pop()  # the caller's list lets go of them
        if arrays is not None:
            load_checkpoint(study, arrays, info, checkpoint)
            arrays = None  # on the devices now
        compile_seconds = study.compile()
        bar.begin(study)
        with interrupts:

            def progress(_: Any) -> None:
                bar.update(study)
                if interrupts.signum is not None:
                    interrupts.begin_stop()
                    raise Stop

            try:
                result = study.run(
                    progress, checkpoint=save, checkpoint_every=args.checkpoint_every
                )
            except Stop:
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
    except KeyboardInterrupt:  # main() called in a process of one's own
        bar.close()
        print(f"\ninterrupted; {where_to_resume()}", file=sys.stderr)
        return 130
    result = jax.tree.map(np.asarray, result)
    timing.update(
        compile_s=compile_seconds,
        loop_s=time.perf_counter() - loop_start,
        progress_bar_s=bar.seconds,
        checkpoint_s=checkpoint_seconds,
    )
    return result, study.elapsed
