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
    # PLACEHOLDER-CLASSIC-CONTROL
    "mountaincar-v0": lambda: Config(
        env_id="MountainCar-v0",
        buckets=(60, 60),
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
    "acrobot-v1": lambda: Config(
        env_id="Acrobot-v1",
        buckets=(3, 3, 8, 8),
        max_episodes=3000,
        max_time_steps=500,
        streak_return=-150.0,
        streak_to_end=50,
        bootstrap="textbook",
        discount=1.0,
        decay_constant=150.0,
    ),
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
