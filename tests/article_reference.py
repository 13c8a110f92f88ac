"""Plain NumPy/Python reference for the article's tabular Q-learning on CartPole.

This module is an independent transcription of the training loop in
"Balancing CartPole with Machine Learning" (Sean Saito), running on Gymnasium's
CartPole instead of the old ``gym`` package. Tests use it as the reference that
the JAX implementation is compared against, so it sticks to the article's logic
line by line and avoids anything clever:

* the state is discretised with the article's ``bucketize_state_value``
  (Python floats, built-in ``round``, i.e. round half to even);
* explore and learning rates are chosen once per episode with
  ``max(lo, min(hi, 1 - log10((episode + 1) / decay_constant)))``;
* actions are epsilon-greedy: ``rng.random() < explore_rate`` picks a uniform
  random action, otherwise ``np.argmax`` of the Q row (ties go to the lowest
  action);
* the Q update bootstraps from the next state even when that state is terminal,
  exactly as the article does;
* when an episode ends (terminated, or truncated by Gymnasium's ``TimeLimit``)
  the streak grows if ``time_step >= solved_time`` and is reset otherwise;
  training stops after an episode once ``streak > streak_to_end``.

Rendering and printing from the article are left out.

Run as a script to train many seeds and print summary statistics::

    python tests/article_reference.py --seeds 200 --out results.json
"""

from __future__ import annotations

import argparse
import json
import math
import random
import statistics
import time
import warnings
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

__all__ = [
    "article_bounds",
    "bucketize",
    "bucketize_batch",
    "make_env",
    "rate",
    "run_article",
    "run_article_batch",
    "solved_episode",
]


def bucketize(
    state_value: Sequence[float],
    bounds: Sequence[Sequence[float]],
    buckets: Sequence[int],
) -> tuple[int, ...]:
    """Map a continuous observation to a tuple of bucket indices.

    This is the article's ``bucketize_state_value``, line for line, run the way
    the article runs it: on Gym's float32 observations (``np.float32``
    scalars) with the bounds as Python floats. Under NumPy 2 (NEP 50) every
    Python-float operand then meets the float32 value as float32, so the final
    ``scaling * value - offset`` is computed in float32, while ``bound_width``,
    ``offset`` and ``scaling`` themselves are Python (double) floats. Rounding
    uses Python's built-in ``round`` (half to even).

    Args:
        state_value: the observation, one value per dimension.
        bounds: one ``(low, high)`` pair per dimension.
        buckets: the number of buckets per dimension.

    Returns:
        One bucket index per dimension, each in ``[0, buckets[i] - 1]``.
    """
    bucket_indexes = []
    for i in range(len(state_value)):
        value = np.float32(state_value[i])
        low = float(bounds[i][0])
        high = float(bounds[i][1])
        if value <= low:
            bucket_index = 0
        elif value >= high:
            bucket_index = buckets[i] - 1
        else:
            bound_width = high - low
            offset = (buckets[i] - 1) * low / bound_width
            scaling = (buckets[i] - 1) / bound_width
            bucket_index = int(round(scaling * value - offset))  # half to even
        bucket_indexes.append(bucket_index)
    return tuple(bucket_indexes)


def article_bounds(env: gym.Env) -> list[tuple[float, float]]:
    """The article's ``state_value_bounds`` for a CartPole environment.

    The bounds come from the observation space (as Python floats), except that
    the cart velocity (dim 1) is clipped to ``(-0.5, 0.5)`` and the pole's
    angular velocity (dim 3) to ``(-radians(50), radians(50))``.
    """
    low = env.observation_space.low
    high = env.observation_space.high
    bounds = [(float(lo), float(hi)) for lo, hi in zip(low, high, strict=True)]
    bounds[1] = (-0.5, 0.5)
    bounds[3] = (-math.radians(50), math.radians(50))
    return bounds


def rate(episode: int, low: float, high: float, decay_constant: float) -> float:
    """The article's per-episode schedule for the explore and learning rates.

    ``max(low, min(high, 1 - log10((episode + 1) / decay_constant)))``.
    """
    return max(low, min(high, 1.0 - math.log10((episode + 1) / decay_constant)))


def solved_episode(
    episode_return: np.ndarray,
    num_episodes: int,
    threshold: float,
    window: int = 100,
) -> int:
    """Gym's "episodes before solve".

    Returns the first episode index ``e`` such that the mean of
    ``episode_return[e:e + window]`` is at least ``threshold``, where the whole
    window lies inside the ``num_episodes`` episodes that were run. Returns -1
    when there is no such ``e``.
    """
    returns = np.asarray(episode_return, dtype=np.float64)[:num_episodes]
    for e in range(num_episodes - window + 1):
        if float(np.mean(returns[e : e + window])) >= threshold:
            return e
    return -1


def make_env(env_id: str = "CartPole-v0") -> gym.Env:
    """``gymnasium.make(env_id)`` with the CartPole-v0 deprecation warning hidden."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.filterwarnings("ignore", message=".*out of date.*")
        return gym.make(env_id)


def run_article(
    seed: int,
    *,
    env_id: str = "CartPole-v0",
    buckets: tuple[int, ...] = (1, 1, 6, 3),
    max_episodes: int = 1000,
    max_time_steps: int = 250,
    streak_to_end: int = 120,
    solved_time: int = 199,
    discount: float = 0.99,
    min_explore_rate: float = 0.01,
    max_explore_rate: float = 1.0,
    min_learning_rate: float = 0.1,
    max_learning_rate: float = 0.5,
    decay_constant: float = 25.0,
) -> dict:
    """Train one agent with the article's loop and return per-episode records.

    The environment is seeded on its first reset with ``seed``, its action
    space is seeded with ``seed`` (random actions come from
    ``env.action_space.sample()``), and the epsilon test uses
    ``random.Random(seed)``.

    Returns:
        A dict with

        * ``episode_length``: ``np.int32`` array of shape ``(max_episodes,)``,
          ``time_step + 1`` at the end of each episode, 0 for episodes not run;
        * ``episode_return``: float64 array, the sum of rewards per episode;
        * ``streak``: int32 array, the streak after each episode;
        * ``explore_rate``, ``learning_rate``: float64 arrays, the rates used
          in each episode (0 for episodes not run);
        * ``num_episodes``: the number of episodes run;
        * ``solved_episode``: see :func:`solved_episode`, with the threshold
          ``env.spec.reward_threshold``;
        * ``q_table``: the final Q table, shape ``buckets + (num_actions,)``;
        * ``num_steps``: the total number of transitions.
    """
    env = make_env(env_id)
    env.action_space.seed(seed)
    rng = random.Random(seed)

    buckets = tuple(int(b) for b in buckets)
    num_actions = int(env.action_space.n)
    bounds = article_bounds(env)
    q_table = np.zeros(buckets + (num_actions,))

    episode_length = np.zeros(max_episodes, dtype=np.int32)
    episode_return = np.zeros(max_episodes, dtype=np.float64)
    streak_record = np.zeros(max_episodes, dtype=np.int32)
    explore_record = np.zeros(max_episodes, dtype=np.float64)
    learning_record = np.zeros(max_episodes, dtype=np.float64)

    streak = 0
    num_episodes = 0
    num_steps = 0
    for episode in range(max_episodes):
        explore_rate = rate(episode, min_explore_rate, max_explore_rate, decay_constant)
        learning_rate = rate(
            episode, min_learning_rate, max_learning_rate, decay_constant
        )

        # Seed only the first reset; later resets continue the env's RNG.
        observation, _ = env.reset(seed=seed if episode == 0 else None)
        previous_state = bucketize(observation, bounds, buckets)

        total_reward = 0.0
        time_step = -1
        for time_step in range(max_time_steps):
            # Epsilon-greedy action selection.
            if rng.random() < explore_rate:
                action = int(env.action_space.sample())
            else:
                action = int(np.argmax(q_table[previous_state]))

            observation, reward, terminated, truncated, _ = env.step(action)
            reward = float(reward)
            total_reward += reward
            num_steps += 1
            state = bucketize(observation, bounds, buckets)

            # Q-learning update; like the article, this bootstraps from the
            # next state even when the episode has just ended.
            index = previous_state + (action,)
            best_q_value = np.amax(q_table[state])
            q_table[index] += learning_rate * (
                reward + discount * best_q_value - q_table[index]
            )

            if terminated or truncated:
                if time_step >= solved_time:
                    streak += 1
                else:
                    streak = 0
                break

            previous_state = state

        episode_length[episode] = time_step + 1
        episode_return[episode] = total_reward
        streak_record[episode] = streak
        explore_record[episode] = explore_rate
        learning_record[episode] = learning_rate
        num_episodes = episode + 1

        if streak > streak_to_end:
            break

    threshold = float(env.spec.reward_threshold)
    env.close()
    return {
        "episode_length": episode_length,
        "episode_return": episode_return,
        "streak": streak_record,
        "explore_rate": explore_record,
        "learning_rate": learning_record,
        "num_episodes": num_episodes,
        "solved_episode": solved_episode(episode_return, num_episodes, threshold),
        "q_table": q_table,
        "num_steps": num_steps,
    }


def bucketize_batch(
    observations: np.ndarray,
    bounds: Sequence[Sequence[float]],
    buckets: Sequence[int],
) -> np.ndarray:
    """:func:`bucketize` of each row of a ``(num_seeds, dims)`` float32 array.

    The same arithmetic, elementwise: the final ``scaling * value - offset``
    in float32 (a Python float meeting a float32 array stays float32 under
    NumPy 2), ``np.rint`` rounding half to even as ``round`` does.

    Returns:
        int64 ``(num_seeds, dims)`` bucket indices.
    """
    observations = np.asarray(observations, np.float32)
    out = np.zeros(observations.shape, np.int64)
    for i, count in enumerate(buckets):
        if count == 1:  # one bucket: index 0 for every finite value
            continue
        value = observations[:, i]
        low, high = float(bounds[i][0]), float(bounds[i][1])
        width = high - low
        offset = (count - 1) * low / width
        scaling = (count - 1) / width
        inside = np.rint(scaling * value - offset).astype(np.int64)
        out[:, i] = np.where(
            value <= low, 0, np.where(value >= high, count - 1, inside)
        )
    return out


def run_article_batch(
    num_seeds: int,
    seed: int = 0,
    *,
    buckets: tuple[int, ...] = (1, 1, 6, 3),
    max_episodes: int = 1000,
    streak_to_end: int = 120,
    solved_time: int = 199,
    discount: float = 0.99,
    min_explore_rate: float = 0.01,
    max_explore_rate: float = 1.0,
    min_learning_rate: float = 0.1,
    max_learning_rate: float = 0.5,
    decay_constant: float = 25.0,
) -> dict:
    """The article's loop for ``num_seeds`` agents at once, on Gymnasium's
    NumPy ``CartPoleVectorEnv`` (CartPole-v0: 200-step episodes).

    The same loop as :func:`run_article`, written over arrays: one row per
    agent, each with its own Q-table, rates, streak and stop, and all of them
    stepped together (an agent that has stopped keeps stepping, ignored). The
    vector environment resets an ended episode on its next step (Gymnasium's
    "next step" autoreset), which this loop takes as the next episode's
    first observation, learning nothing from it. The random numbers differ
    from :func:`run_article`'s, so single seeds differ; the statistics over
    seeds are the article's.

    Returns:
        A dict of ``(num_seeds,)`` arrays: ``num_episodes``,
        ``solved_episode`` (threshold 195 over 100 episodes), ``num_steps``,
        and ``episode_length``, ``(num_seeds, max_episodes)``.
    """
    from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

    env = CartPoleVectorEnv(num_envs=num_seeds, max_episode_steps=200)
    bounds = article_bounds(make_env("CartPole-v0"))
    rng = np.random.default_rng(seed)
    buckets = tuple(int(b) for b in buckets)
    rows = np.arange(num_seeds)
    q_table = np.zeros((num_seeds, *buckets, 2))

    def row_of(observations):
        return tuple(bucketize_batch(observations, bounds, buckets).T)

    def rates(episode):
        ratio = np.log10((episode + 1) / decay_constant)
        explore = np.clip(1.0 - ratio, min_explore_rate, max_explore_rate)
        return explore, np.clip(1.0 - ratio, min_learning_rate, max_learning_rate)

    observations, _ = env.reset(seed=seed)
    state = row_of(observations)
    episode = np.zeros(num_seeds, np.int64)
    time_step = np.zeros(num_seeds, np.int64)
    streak = np.zeros(num_seeds, np.int64)
    num_steps = np.zeros(num_seeds, np.int64)
    episode_length = np.zeros((num_seeds, max_episodes), np.int32)
    episode_return = np.zeros((num_seeds, max_episodes))
    running = np.ones(num_seeds, bool)
    restarting = np.zeros(num_seeds, bool)  # the next step is the env's reset
    explore_rate, learning_rate = rates(episode)
    while running.any():
        greedy = np.argmax(q_table[(rows, *state)], axis=1)
        explore = rng.random(num_seeds) < explore_rate
        action = np.where(explore, rng.integers(0, 2, num_seeds), greedy)
        observations, reward, terminated, truncated, _ = env.step(action)
        next_state = row_of(observations)
        learn = running & ~restarting
        # The article's update, bootstrapping even from a terminal state.
        index = (rows, *state, action)
        best = np.max(q_table[(rows, *next_state)], axis=1)
        target = reward + discount * best - q_table[index]
        q_table[index] += np.where(learn, learning_rate * target, 0.0)
        num_steps += learn
        time_step += learn
        done = learn & (terminated | truncated)
        # An episode that ended: its streak, its record, the stop rule.
        streak = np.where(
            done, np.where(time_step - 1 >= solved_time, streak + 1, 0), streak
        )
        ended = np.flatnonzero(done)
        episode_length[ended, episode[ended]] = time_step[ended]
        episode_return[ended, episode[ended]] = time_step[ended]  # reward 1 a step
        stop = done & ((streak > streak_to_end) | (episode + 1 >= max_episodes))
        running &= ~stop
        episode = np.where(done & ~stop, episode + 1, episode)
        if done.any():  # the rates change only when an episode ends
            explore_rate, learning_rate = np.where(
                done, rates(episode), (explore_rate, learning_rate)
            )
        time_step = np.where(done, 0, time_step)
        state = tuple(
            np.where(learn & ~done, n, s)
            for n, s in zip(next_state, state, strict=True)
        )
        # After a reset step the observation is the new episode's first.
        state = tuple(
            np.where(restarting, n, s) for n, s in zip(next_state, state, strict=True)
        )
        restarting = done
    num_episodes = np.count_nonzero(episode_length, axis=1)
    solved = np.array(
        [solved_episode(episode_return[i], num_episodes[i], 195.0) for i in rows]
    )
    return {
        "num_episodes": num_episodes,
        "solved_episode": solved,
        "num_steps": num_steps,
        "episode_length": episode_length,
    }


def _run_seed(seed: int) -> dict:
    """Worker for the script: train one seed and summarise it (JSON-friendly)."""
    start = time.perf_counter()
    result = run_article(seed)
    seconds = time.perf_counter() - start
    n = result["num_episodes"]
    return {
        "seed": seed,
        "num_episodes": n,
        "solved_episode": result["solved_episode"],
        "num_steps": result["num_steps"],
        "seconds": seconds,
        "steps_per_second": result["num_steps"] / seconds,
        "episode_length": result["episode_length"][:n].tolist(),
    }


def main(argv: Sequence[str] | None = None) -> None:
    """Train ``--seeds`` seeds (0 .. N-1) over ``--processes`` processes."""
    import multiprocessing

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=200, help="number of seeds")
    parser.add_argument("--processes", type=int, default=2, help="worker processes")
    parser.add_argument("--out", type=str, default=None, help="write JSON results")
    args = parser.parse_args(argv)

    start = time.perf_counter()
    with multiprocessing.Pool(args.processes) as pool:
        results = pool.map(_run_seed, range(args.seeds), chunksize=1)
    wall = time.perf_counter() - start

    solved = [r["solved_episode"] for r in results if r["solved_episode"] >= 0]
    summary = {
        "seeds": args.seeds,
        "solve_rate": len(solved) / len(results),
        "median_solved_episode": statistics.median(solved) if solved else None,
        "median_num_episodes": statistics.median(r["num_episodes"] for r in results),
        "mean_steps_per_second": statistics.mean(
            r["steps_per_second"] for r in results
        ),
        "mean_seconds_per_seed": statistics.mean(r["seconds"] for r in results),
        "wall_seconds": wall,
    }

    print(f"seeds:                          {args.seeds}")
    print(f"fraction solved:                {summary['solve_rate']:.3f}")
    print(f"median solved_episode (solved): {summary['median_solved_episode']}")
    print(f"median num_episodes:            {summary['median_num_episodes']}")
    print(f"transitions/s per process:      {summary['mean_steps_per_second']:.0f}")
    print(f"mean seconds per seed:          {summary['mean_seconds_per_seed']:.2f}")
    print(f"wall time (s):                  {wall:.1f}")

    if args.out:
        with open(args.out, "w") as f:
            json.dump({"summary": summary, "results": results}, f)


if __name__ == "__main__":
    main()
