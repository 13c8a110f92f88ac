"""Named configurations: the article's setup and settings that learn faster.

Each preset is a plain :class:`~qjax.Config`; how the tuned ones were found
(the sweep, its size, the runner-up settings) is recorded in the notebooks.
"""

from __future__ import annotations

from collections.abc import Callable

from qjax._config import Config

_PRESETS: dict[str, Callable[[], Config]] = {
    # The article, "Balancing CartPole with Machine Learning": Config() itself.
    "article": Config,
    # --- tuned CartPole presets (notebooks/03_sweep.ipynb) ---
    # CartPole-v0, the article's buckets and solve rule, faster schedules (decay
    # constant 4.5: epsilon falls to its floor of 0.005 after 45 episodes),
    # learning rate 1 -> 0.2, textbook bootstrap and a tighter pole-velocity
    # range (+-0.5 rad/s).
    # qjax.study(jax.random.key(2024), preset, 100): median episodes before
    # solve 23 (IQM 23.8, 95% CI [22.7, 25.1]), 100/100 seeds solved, median
    # 148 episodes run; 1000/1000 seeds solved with key 3000 (994/1000 with a
    # floor of 0). The article's Config() on key 2024: median 168, 98/100.
    "cartpole-v0-tuned": lambda: Config(
        bootstrap="textbook",
        min_explore_rate=0.005,
        min_learning_rate=0.2,
        max_learning_rate=1.0,
        decay_constant=4.5,
        discount=0.99,
        obs_low=(-4.8, -0.5, -0.41887903, -0.5),
        obs_high=(4.8, 0.5, 0.41887903, 0.5),
    ),
    # CartPole-v1 (500 steps, solved at 475): buckets (1, 1, 6, 5), decay
    # constant 8, learning rate 1 -> 0.2, textbook bootstrap, an exploration
    # floor of 0.002 (with a floor of 0, 2 of the same 100 seeds never solve).
    # qjax.study(jax.random.key(2024), preset, 100): median episodes before
    # solve 61 (IQM 61.2, 95% CI [59.4, 63.0]), 100/100 seeds solved within
    # 1000 episodes, median 188.5 episodes run; 500/500 seeds solved with key
    # 3001.
    "cartpole-v1-tuned": lambda: Config(
        env_id="CartPole-v1",
        max_time_steps=500,
        solved_time=499,
        buckets=(1, 1, 6, 5),
        bootstrap="textbook",
        min_explore_rate=0.002,
        min_learning_rate=0.2,
        max_learning_rate=1.0,
        decay_constant=8.0,
        discount=0.99,
    ),
    # --- other classic-control tasks (notebooks/05_classic_control.ipynb) ---
    # The article's learner with Gym's time limits (200 / 500 / 200 steps) and
    # the default bounds of qjax.env_spec (the observation space; narrower
    # velocity ranges measured worse for MountainCar and Acrobot). Common to all
    # three: the textbook bootstrap (no bootstrap through the goal) and the
    # all-zero initial Q-table, which is optimistic (every reward is <= 0), so
    # epsilon can stay small. Measured with qjax.study(jax.random.key(0),
    # preset, 32) and the greedy policy of each seed's final table over 100
    # episodes, jax.vmap(qjax.evaluate, in_axes=(0, 0, None, None))(
    # jax.random.split(jax.random.key(1), 32), q_tables, preset, 100); wall
    # times (compilation included) on 2 shared CPU cores after
    # qjax.use_cpu_cores(); a re-run while other jobs used the cores gave the
    # same returns in 173 s (MountainCar), 31 s (Acrobot) and 7 s (Pendulum).
    #
    # MountainCar-v0: a fine 80 x 80 grid (an even velocity count puts a bucket
    # edge at v = 0), undiscounted, epsilon 0.1 -> 0 and alpha 0.5 -> 0.02 over
    # 40,000 episodes (decay constant 4,000), no early stop. 32/32 seeds reach
    # -130 and 29/32 Gym's -110; median greedy return -101.6 (worst seed
    # -111.2, best -98.8); 40,000 episodes (190.7M transitions) in 142 s for
    # all 32 seeds. Coarser grids plateau: 20 x 20 at 5,000 episodes median
    # -138 (3/16 seeds at -130), 40 x 40 at 25,000 -118 (13/16), 60 x 60 at
    # 40,000 -107 (15/16).
    "mountaincar-v0": lambda: Config(
        env_id="MountainCar-v0",
        buckets=(80, 80),
        max_episodes=40_000,
        max_time_steps=200,
        streak_to_end=None,
        bootstrap="textbook",
        discount=1.0,
        max_explore_rate=0.1,
        min_explore_rate=0.0,
        min_learning_rate=0.02,
        decay_constant=4000.0,
    ),
    # Acrobot-v1: a coarse 3 x 3 x 6 x 6 grid over (angle 1, angle 2, velocity
    # 1, velocity 2), undiscounted, the article's rates with decay constant
    # 100, and an early stop once more than 50 consecutive episodes return at
    # least -150 (so a seed keeps the table that just worked), else 3,000
    # episodes. 32/32 seeds reach -150 (11/32 Gym's -100); median greedy
    # return -105.4 (worst -142.3, best -87.1); median 1,398 episodes run
    # (935 to 3,000; 15.0M transitions) in 19 s for all 32 seeds. With study
    # keys 10 and 20: 32/32 each, medians -105.6 and -102.9. Without the
    # early stop (1,000 episodes, 16 seeds): 12/16, worst seed -460.
    "acrobot-v1": lambda: Config(
        env_id="Acrobot-v1",
        buckets=(3, 3, 6, 6),
        max_episodes=3000,
        max_time_steps=500,
        streak_return=-150.0,
        streak_to_end=50,
        bootstrap="textbook",
        discount=1.0,
        decay_constant=100.0,
    ),
    # Pendulum-v1: 21 x 21 buckets over (wrapped angle, angular velocity), 3
    # torques (-2, 0, +2), discount 0.95, epsilon 0.1 -> 0 over 1,000 episodes
    # (decay constant 100), no early stop (Pendulum never terminates and has no
    # Gym threshold). 32/32 seeds reach -400; median greedy return -184.3
    # (worst -342.4, best -159.0; a random policy gets about -1,200); 1,000
    # episodes (6.4M transitions) in 6 s for all 32 seeds. 5 torques with
    # discount 0.99 and epsilon 1 -> 0.01 over 2,000 episodes: median -249.
    "pendulum-v1": lambda: Config(
        env_id="Pendulum-v1",
        buckets=(21, 21),
        num_actions=3,
        max_episodes=1000,
        max_time_steps=200,
        streak_to_end=None,
        discount=0.95,
        max_explore_rate=0.1,
        min_explore_rate=0.0,
        decay_constant=100.0,
    ),
}


def preset_names() -> tuple[str, ...]:
    """The names :func:`preset` accepts."""
    return tuple(_PRESETS)


def preset(name: str) -> Config:
    """The :class:`~qjax.Config` called ``name``.

    Args:
      name: one of :func:`preset_names`; ``"article"`` is ``Config()``.

    Returns:
      A validated :class:`~qjax.Config`.

    Raises:
      ValueError: if ``name`` is unknown.

    Example:
      >>> import qjax
      >>> qjax.preset("article") == qjax.Config()
      True
    """
    if name not in _PRESETS:
        raise ValueError(
            f"preset name={name!r} is unknown; allowed: {', '.join(preset_names())}"
        )
    return _PRESETS[name]()
