"""The benchmark script runs end to end on tiny sizes (no timing assertions)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_benchmark_smoke_writes_every_figure(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, "benchmarks/bench.py", "--smoke", "--json", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.read_text())
    assert [row["num_seeds"] for row in report["study"]] == [1, 8]
    assert [row["num_seeds"] for row in report["study_fused"]] == [8]
    for row in report["study"] + report["study_fused"]:
        for key in ("compile_s", "run_s", "transitions_per_s", "peak_rss_mib"):
            assert row[key] > 0, key
        assert 0 <= row["wasted_fraction"] < 1
        # Every transition the study reports was a learned transition.
        assert row["transitions"] == sum(r["transitions"] for r in row["runs"]) / len(
            row["runs"]
        )
    assert not report["study"][0]["fused"] and report["study_fused"][0]["fused"]
    # Both modes run the same seeds to the same results.
    assert report["study_fused"][0]["transitions"] == report["study"][1]["transitions"]
    assert report["article"]["transitions_per_s"] > 0
    assert report["gymnax_random"]["env_steps_per_s"] > 0
    for mode in ("study", "study_fused"):
        assert set(report["ratios"][mode]) == {
            "over_article",
            "over_gymnax_random",
            "over_vmap_train",
        }
    others = report["other_studies"]
    assert [row["runs"][0]["config"] for row in others] == [
        {"algorithm": "sarsa", "max_episodes": 40},
        {"algorithm": "expected_sarsa", "max_episodes": 40},
        {"algorithm": "double_q_learning", "max_episodes": 40},
        {"env_id": "FrozenLake-v1", "max_episodes": 40},
        {"env_id": "CliffWalking-v1", "max_episodes": 40},
    ]
    for row in others:
        assert row["transitions_per_s"] > 0 and row["over_random_stepping"] > 0
    assert "study" in proc.stdout and "ratios" in proc.stdout
    assert "FrozenLake-v1" in proc.stdout
