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
        timeout=1800,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.read_text())
    assert [row["num_seeds"] for row in report["study"]] == [1, 8]
    unfused = report["study_kernel_by_kernel"]
    assert [row["num_seeds"] for row in unfused] == [8]
    for row in report["study"] + unfused:
        for key in ("compile_s", "run_s", "transitions_per_s", "peak_rss_mib"):
            assert row[key] > 0, key
        assert 0 <= row["wasted_fraction"] < 1
        # Every transition the study reports was a learned transition.
        assert row["transitions"] == sum(r["transitions"] for r in row["runs"]) / len(
            row["runs"]
        )
    assert report["study"][0]["fused"] and not unfused[0]["fused"]
    # Both modes run the same seeds to the same results.
    assert unfused[0]["transitions"] == report["study"][1]["transitions"]
    # Startup: a cold and a warm process, phase by phase.
    startup = report["startup"]
    for name in ("cold", "warm"):
        for key in ("launch_s", "import_s", "setup_s", "compile_s", "run_s"):
            assert startup[name][key] >= 0, (name, key)
        assert startup[name]["wall_s"] >= startup[name]["to_result_s"] > 0
        assert startup[name]["transitions"] == startup["cold"]["transitions"]
    assert startup["warm_over_cold"] > 0
    assert "warm / cold wall time" in proc.stdout
    # The quick start's command, cold and warm, next to importing gymnax.
    for name in ("train_cold", "train_warm"):
        assert startup[name]["wall_s"] > 0, name
    assert startup["train_seeds"] == 8
    assert startup["import_gymnax_s"] > 0
    assert len(startup["import_gymnax_runs"]) == 1
    assert startup["trace"]["trace_s"] > 0 and startup["trace"]["lower_s"] > 0
    assert set(startup["targets"]) == {
        "train_warm_s", "study_warm_s", "study_cold_s", "warm_loop_s"
    }  # fmt: skip
    for value, bound in startup["targets"].values():
        assert value > 0 and bound > 0
    assert 'python -c "import gymnax"' in proc.stdout
    assert "target study_warm_s" in proc.stdout
    # The plain C loop ran, or says why not.
    c_loop = report["c_loop"]
    assert "skipped" in c_loop or c_loop["transitions_per_s"] > 0
    assert report["article"]["transitions_per_s"] > 0
    assert report["gymnax_random"]["env_steps_per_s"] > 0
    for mode in ("study", "study_kernel_by_kernel"):
        assert set(report["ratios"][mode]) - {"over_c_loop"} == {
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
    # Every task against random stepping and the NumPy learner (two, tiny),
    # and an algorithm against Q-learning, the two studies run in turn.
    tasks = report["tasks"]
    assert [row["config"] for row in tasks] == [
        {"env_id": "FrozenLake-v1"},
        {"env_id": "CliffWalking-v1"},
        {"env_id": "FrozenLake-v1", "algorithm": "sarsa"},
    ]
    (q_rate,) = tasks[2]["q_learning_transitions_per_s"]
    assert tasks[2]["over_q_learning"] == tasks[2]["transitions_per_s"] / q_rate
    assert "over_q_learning" not in tasks[0]
    for row in tasks:
        assert row["num_seeds"] == 8 and row["max_episodes_cap"] == 40
        for key in ("transitions_per_s", "random_env_steps_per_s"):
            assert row[key] > 0, key
        assert row["over_random_stepping"] > 0 and row["over_numpy"] > 0
        assert row["numpy"]["transitions_per_s"] > 0
        assert row["numpy"]["transitions"] > 0 and row["numpy"]["max_episodes"] == 40
        # The jaxpr operations of one transition, and the same learner as a
        # plain C loop over the task's outcome table (or why not: no cc).
        assert row["jaxpr_ops"] > 0
        c_loop = row["c_loop"]
        if "skipped" in c_loop:
            assert row["over_c_loop"] is None
        else:
            assert c_loop["runs"][0]["source"] == "c_loop_finite.c"
            assert c_loop["transitions_per_s"] > 0 and row["over_c_loop"] > 0
            assert c_loop["episodes"] == 8 * 40 and c_loop["last_episodes"] == 40
            assert row["c_last_100_return"] == c_loop["last_return"]
        assert row["last_100_return"] == row["study"]["last_100_return"]
    assert "| task | study M/s |" in proc.stdout
    lake = report["c_loop_frozenlake"]
    assert "skipped" in lake or (
        lake["transitions_per_s"] > 0 and lake["study_over_c_loop"] > 0
    )
    # XLA's intra-op threads: the default and one, the same runs.
    (threads,) = report["threads"]
    assert threads["config"] == {"env_id": "MountainCar-v0"}
    assert threads["num_seeds"] == 8 and threads["same_transitions"]
    for name in ("default", "one"):
        assert threads[name]["transitions_per_s"] > 0, name
        assert len(threads[name]["runs"]) == 1, name
    assert threads["one_over_default"] > 0
    assert "(PJRT_NPROC=1)" in proc.stdout
    blackjack = report["blackjack"]
    for key in ("study_episodes_per_s", "python_episodes_per_s", "over_python"):
        assert blackjack[key] > 0, key
    assert blackjack["study"]["episodes"] == 2 * 200
    assert blackjack["python"]["episodes"] == 2 * 200
