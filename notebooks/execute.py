"""Executes the notebooks at full size and writes them back with their outputs.

    .venv/bin/python notebooks/execute.py [NOTEBOOK ...]

Each notebook (by default every ``notebooks/*.ipynb``) runs top to bottom in a
fresh kernel with ``QJAX_NOTEBOOK_SIZE=full``, in its own folder, as the tests
run them through nbmake at the ``ci`` size (``notebooks/conftest.py``). The
executed notebook replaces the file atomically: it is written to a temporary
file in the same folder, then renamed over the original. A cell that raises,
or runs longer than ``--timeout`` seconds, or a kernel that dies, stops the run
with exit status 1 and the cell's error, and leaves that notebook's file as it
was (the notebooks before it are written).

Nothing volatile is written: no execution timestamps, a cell's printed text as
one output however the kernel happened to flush it, and the notebook's own
metadata as it was (not the kernel's Python version), so running this again
changes a notebook only where its results change.
"""

from __future__ import annotations

import argparse
import copy
import os
import pathlib
import sys
import tempfile
import time

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

NOTEBOOKS_DIR = pathlib.Path(__file__).resolve().parent
# The longest full-size cell (notebook 05's 40,000 MountainCar episodes on 32
# seeds) takes a few minutes on two cores; the limit catches a hang, not a
# slow machine.
DEFAULT_TIMEOUT_S = 1800


def execute(path: pathlib.Path, *, timeout: int) -> None:
    """Runs ``path`` in a fresh kernel and writes it back with its outputs.

    Args:
      path: the notebook.
      timeout: the most seconds one cell may run.

    Raises:
      CellExecutionError: if a cell raises; ``path`` is left unchanged.
      CellTimeoutError: if a cell runs longer than ``timeout``.
      DeadKernelError: if the kernel dies (out of memory, for example).
    """
    nb = nbformat.read(path, as_version=4)
    metadata = copy.deepcopy(nb.metadata)
    if not any("parameters" in cell.metadata.get("tags", ()) for cell in nb.cells):
        print(
            f"{path.name}: no cell tagged 'parameters', so it has one size only",
            file=sys.stderr,
        )
    client = NotebookClient(nb, timeout=timeout, record_timing=False)
    client.execute(cwd=str(path.parent))
    nb.metadata = metadata
    tidy(nb)
    # Same folder, so that the rename is atomic; a name no glob of *.ipynb sees.
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            nbformat.write(nb, f)
        os.chmod(tmp, path.stat().st_mode & 0o777)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def tidy(nb: nbformat.NotebookNode) -> None:
    """Drops what changes from one run to the next without the results changing.

    That is the cells' execution timestamps, and where a cell's printed text
    was cut into pieces: the kernel flushes its output on a timer, so one
    cell's stream arrives in as many outputs as it happened to take time.
    """
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
        if cell.cell_type != "code":
            continue
        outputs = []
        for output in cell.outputs:
            last = outputs[-1] if outputs else None
            if (
                output.output_type == "stream"
                and last is not None
                and last.output_type == "stream"
                and last.name == output.name
            ):
                last.text += output.text
            else:
                outputs.append(output)
        cell.outputs = outputs
    nbformat.validate(nb)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Execute notebooks at full size and write their outputs back."
    )
    parser.add_argument(
        "notebooks",
        nargs="*",
        type=pathlib.Path,
        metavar="NOTEBOOK",
        help="notebooks to execute (default: every notebooks/*.ipynb)",
    )
    parser.add_argument(
        "--timeout",
        type=int,
        default=DEFAULT_TIMEOUT_S,
        help=f"seconds one cell may run (default: {DEFAULT_TIMEOUT_S})",
    )
    args = parser.parse_args(argv)
    if args.timeout < 1:
        parser.error(f"--timeout={args.timeout} must be at least 1 second")
    paths = args.notebooks or sorted(NOTEBOOKS_DIR.glob("*.ipynb"))
    for path in paths:
        if path.suffix != ".ipynb" or not path.is_file():
            parser.error(f"{path} is not a notebook file (*.ipynb)")

    # The kernel inherits this process's environment.
    os.environ["QJAX_NOTEBOOK_SIZE"] = "full"
    for path in paths:
        name = os.path.relpath(path)
        print(f"{name}: executing ...", flush=True)
        start = time.perf_counter()
        try:
            execute(path.resolve(), timeout=args.timeout)
        except (CellExecutionError, CellTimeoutError, DeadKernelError) as error:
            print(f"{name}: failed, left unchanged\n{error}", file=sys.stderr)
            return 1
        print(f"{name}: done in {time.perf_counter() - start:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
