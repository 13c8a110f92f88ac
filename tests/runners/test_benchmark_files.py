"""A partial benchmark run keeps its file's provenance and says what it measured.

``bench.py --tasks --task-ids X`` (or ``--algorithm-rows``) measures some rows
again and merges them into ``results_tasks.json``: the file's machine, date
and command stay those of the run that wrote the other rows, and the partial
run is listed under ``machine["merged"]``, which the performance page shows
next to them.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _bench():
    return _load("qjax_bench_script", ROOT / "benchmarks" / "bench.py")


def _page():
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        return _load("qjax_bench_page", ROOT / "docs" / "_ext" / "qjax_bench.py")
    finally:
        sys.path.remove(str(ROOT / "docs" / "_ext"))


FULL = {"date": "2026-12-20", "command": "python benchmarks/bench.py --tasks"}


def test_a_partial_run_keeps_the_files_machine_and_lists_itself():
    bench = _bench()
    previous = {
        "machine": {"cpu_count": 2, **FULL},
        "tasks": [
            {"config": {"env_id": "A"}},
            {"config": {"env_id": "B"}, "date": "x"},
        ],
        "blackjack": {"kept": True},
    }
    later = {"cpu_count": 2, "date": "2026-12-25", "command": "bench.py --task-ids B,A"}
    earlier, report = bench._partial_report(previous, later, ("B", "A"), False)
    # Rows without a date take the file's; the others keep theirs.
    assert [row["date"] for row in earlier] == ["2026-12-20", "x"]
    assert report["blackjack"] == {"kept": True}
    machine = report["machine"]
    assert (machine["date"], machine["command"]) == (FULL["date"], FULL["command"])
    assert machine["merged"] == [
        {
            "date": "2026-12-25", "command": later["command"], "rows": ["A", "B"],
            "platform": None, "processor": None, "cpu_count": 2, "python": None,
            "jax": None,
        }
    ]  # fmt: skip
    # A second partial run is listed after the first.
    again = {**later, "command": "bench.py --algorithm-rows"}
    _, second = bench._partial_report(report, again, (), True)
    assert [m["rows"] for m in second["machine"]["merged"]] == [
        ["A", "B"],
        "the algorithm rows of every task",
    ]
    assert second["machine"]["command"] == FULL["command"]


def test_the_performance_page_names_the_rows_measured_again():
    page = _page()
    data = {
        "machine": {
            **FULL,
            "merged": [
                {
                    "date": "2026-12-25",
                    "command": "bench.py --task-ids A",
                    "rows": ["A"],
                }
            ],
        }
    }
    lines = page._provenance(data)
    assert f":command: ``{FULL['command']}``" in lines
    assert ":date: 2026-12-20" in lines
    assert ":rows measured again: A on 2026-12-25 by ``bench.py --task-ids A``" in lines
    assert not any(
        "measured again" in line for line in page._provenance({"machine": FULL})
    )
    # A partial run on another machine says which.
    other = {"cpu_count": 8, "processor": "arm", "platform": "p", "python": "3"}
    data["machine"]["merged"][0].update(other, jax="1")
    (line,) = [x for x in page._provenance(data) if "measured again" in x]
    assert line.endswith(", 8 CPU cores (arm, p), Python 3, JAX 1")
