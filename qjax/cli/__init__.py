"""The ``qjax`` command line: ``train``, ``evaluate``, ``render`` and ``optimum``.

It parses flags and calls the library; it does not re-implement it.

- ``_main``: parse a command line, dispatch to a command, map errors to exit
  statuses.
- ``_flags``: the Config flags generated from the dataclass; checking a
  command line before tyro parses it.
- ``_train``: ``qjax train``'s flow: plan, write the run files, run the study,
  write the results, outputs and summary.
- ``_train_flags``: ``qjax train``'s options, ``--preset`` and the two-pass
  parser whose Config flags default to the task's or preset's values.
- ``_train_plan``: train afresh, resume or finish a run, checked against the
  run directory (read, never written); starting a study from a checkpoint.
- ``_interrupts``: SIGINT/SIGTERM from the command's first line to its exit:
  a prompt exit (130/143), a stop between device calls while training.
- ``_progress``: the progress bar on stderr.
- ``_train_outputs``: summary.json, learning_curve.png, policy.gif and
  policy.png from a run's results.
- ``_train_report``: the summary printed when a run ends.
- ``_evaluate``: ``qjax evaluate``, each seed's greedy policy evaluated.
- ``_render``: ``qjax render``, an animation of one episode (and policy.gif's
  episode).
- ``_optimum``: ``qjax optimum``, a task's exact optimum.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the ``qjax`` command (the console script): :func:`qjax.cli._main.main`."""
    # Imported here, not above: qjax/__init__.py imports qjax.cli._interrupts
    # before JAX, so that Ctrl-C is handled during the seconds of imports,
    # and this package must not load the commands (and JAX) with it.
    from qjax.cli import _interrupts
    from qjax.cli._main import main as run

    status = run(argv)
    if _interrupts.installed():
        # The command has ended (interrupted or not) with every file written
        # and closed: skip the second or so that the interpreter's teardown of
        # JAX, gymnax and what gymnax imports takes.
        _interrupts.exit_quietly(status)
    return status
