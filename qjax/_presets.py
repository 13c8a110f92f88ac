"""Named configurations: the article's setup and settings that learn faster.

Each preset is a plain :class:`~qjax.Config`, beside the table of each
task's defaults (``qjax/_defaults.py``), which several of them are; how the
tuned ones were found (the sweep, its size, the runner-up settings) is
recorded in the notebooks.
"""

from __future__ import annotations

from collections.abc import Callable

from qjax._config import Config

_PRESETS: dict[str, Callable[[], Config]] = {
    # The article, "Balancing CartPole with Machine Learning": Config() itself.
    "article": Config,
    # --- tuned CartPole presets (notebooks/03_sweep.ipynb; figures in the README)
    # CartPole-v0, the article's buckets and solve rule, faster schedules (decay
    # constant 4.5: epsilon falls to its floor of 0.005 after 45 episodes),
    # learning rate 1 -> 0.2, textbook bootstrap and a tighter pole-velocity
    # range (+-0.5 rad/s).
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
    # floor of 0.002 (with a floor of 0 some seeds never solve).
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
    # --- other tasks: each task's defaults (the table of qjax/_defaults.py),
    # which are the settings that learn it; measured in the README and
    # notebooks/05_classic_control.ipynb.
    "mountaincar-v0": lambda: Config(env_id="MountainCar-v0"),
    "acrobot-v1": lambda: Config(env_id="Acrobot-v1"),
    "pendulum-v1": lambda: Config(env_id="Pendulum-v1"),
    # FrozenLake: the tasks' defaults, tuned against the exact optimum
    # (benchmarks/presets.py measures each seed's greedy policy exactly).
    "frozenlake-4x4": lambda: Config(env_id="FrozenLake-v1"),
    "frozenlake-8x8": lambda: Config(env_id="FrozenLake8x8-v1"),
    # Sutton & Barto's Example 6.6 (cliff walking): epsilon 0.1, step size
    # 0.5, undiscounted, 500 episodes; each is one learner of the figure.
    "cliffwalking-sarsa": lambda: _cliff_walking("sarsa"),
    "cliffwalking-q-learning": lambda: _cliff_walking("q_learning"),
    "cliffwalking-expected-sarsa": lambda: _cliff_walking("expected_sarsa"),
}


def _cliff_walking(algorithm: str) -> Config:
    return Config(
        env_id="CliffWalking-v1",
        algorithm=algorithm,
        max_episodes=500,
        # The book sets no limit; this one is never reached after the first
        # few episodes and keeps one wandering episode from running forever.
        max_time_steps=CLIFF_WALKING_MAX_STEPS,
        discount=1.0,
        min_explore_rate=0.1,
        max_explore_rate=0.1,
        min_learning_rate=0.5,
        max_learning_rate=0.5,
        tie_break="random",
    )


CLIFF_WALKING_MAX_STEPS = 5000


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
