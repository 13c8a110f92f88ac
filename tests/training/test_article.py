"""qjax learns like the article: seed statistics against the NumPy/Gymnasium loop.

The two implementations draw different random numbers, so single seeds differ;
over 200 seeds their distributions of episodes-before-solve and of episodes
run must agree. The reference is the article's loop over arrays, one row per
seed, on Gymnasium's NumPy CartPole (``article_reference.run_article_batch``);
slow (about a minute).
"""

from __future__ import annotations

import jax
import numpy as np
import pytest
from article_reference import run_article_batch

import qjax

pytestmark = pytest.mark.slow

NUM_SEEDS = 200
MEDIAN_RTOL = 0.10
QUARTILE_RTOL = 0.15
MIN_SOLVE_RATE = 0.97


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    runs = run_article_batch(NUM_SEEDS, seed=0)
    return {
        "num_episodes": runs["num_episodes"],
        "solved_episode": runs["solved_episode"],
        "num_steps": runs["num_steps"],
        "first_100_mean_length": runs["episode_length"][:, :100].mean(axis=1),
    }


@pytest.fixture(scope="module")
def ours() -> dict[str, np.ndarray]:
    result = jax.device_get(qjax.study(jax.random.key(0), qjax.Config(), NUM_SEEDS))
    length = np.asarray(result.episode_length)
    return {
        "num_episodes": np.asarray(result.num_episodes),
        "solved_episode": np.asarray(result.solved_episode),
        "num_steps": np.asarray(result.num_steps),
        "first_100_mean_length": length[:, :100].mean(axis=1),
    }


def _stats(runs: dict[str, np.ndarray]) -> dict[str, float]:
    solved = runs["solved_episode"] >= 0
    episodes = runs["num_episodes"]
    return {
        "solve rate": float(solved.mean()),
        "median solved_episode": float(np.median(runs["solved_episode"][solved])),
        "median num_episodes": float(np.median(episodes)),
        "p25 num_episodes": float(np.percentile(episodes, 25)),
        "p75 num_episodes": float(np.percentile(episodes, 75)),
        "median num_steps": float(np.median(runs["num_steps"])),
        "mean length, episodes 0-99": float(runs["first_100_mean_length"].mean()),
    }


@pytest.fixture(scope="module")
def table(ours, reference):
    a, b = _stats(ours), _stats(reference)
    print(f"\n{NUM_SEEDS} seeds of qjax.Config() on CartPole-v0")
    print(f"{'':28s} {'qjax':>10s} {'reference':>10s}")
    for name in a:
        print(f"{name:28s} {a[name]:10.3f} {b[name]:10.3f}")
    return a, b


def _close(a: float, b: float, rtol: float) -> bool:
    return abs(a - b) <= rtol * abs(b)


def test_solves_in_nearly_every_seed(table):
    ours, reference = table
    assert ours["solve rate"] >= MIN_SOLVE_RATE
    assert reference["solve rate"] >= MIN_SOLVE_RATE
    assert abs(ours["solve rate"] - reference["solve rate"]) <= 0.03


@pytest.mark.parametrize("name", ["median solved_episode", "median num_episodes"])
def test_medians_match_the_reference(table, name):
    ours, reference = table
    assert _close(ours[name], reference[name], MEDIAN_RTOL), (ours, reference)


@pytest.mark.parametrize(
    "name", ["p25 num_episodes", "p75 num_episodes", "median num_steps"]
)
def test_distributions_match_the_reference(table, name):
    ours, reference = table
    assert _close(ours[name], reference[name], QUARTILE_RTOL), (ours, reference)


def test_early_learning_curve_matches(table):
    """How long episodes last while learning (before the streak), on average."""
    ours, reference = table
    name = "mean length, episodes 0-99"
    assert _close(ours[name], reference[name], MEDIAN_RTOL), (ours, reference)


def test_stopping_rule_matches(ours, reference):
    """Seeds that solve stop 121 full episodes after their streak starts."""
    for runs in (ours, reference):
        solved = runs["solved_episode"] >= 0
        stopped = runs["num_episodes"] < 1000
        # Solving needs 100 episodes averaging >= 195; the loop stops after
        # 121 consecutive 200-step ones: every early stop has solved.
        assert np.all(solved[stopped])
        assert np.all(runs["num_episodes"][stopped] >= 121)
