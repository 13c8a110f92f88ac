"""The registry: register_env checks an environment at once and refuses, with
the reason, what qjax cannot use; registered tasks work everywhere."""

from __future__ import annotations

import math

import gymnax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax


@pytest.fixture
def clean_ids():
    added = []
    yield added
    for env_id in added:
        qjax.envs.unregister_env(env_id)


def test_register_a_gymnax_env_and_train_on_it(clean_ids):
    adapter = qjax.register_env(
        "test/Lake-v0",
        lambda: gymnax.make("FrozenLake-misc"),
        defaults={"max_episodes": 30, "bootstrap": "textbook"},
        score="success",
    )
    clean_ids.append("test/Lake-v0")
    assert "test/Lake-v0" in qjax.registered_envs()
    assert qjax.envs.env_adapter("test/Lake-v0") is adapter
    assert isinstance(adapter.features, qjax.envs.Discrete) and adapter.features.n == 16
    assert adapter.num_actions == 4 and adapter.time_limit == 100
    config = qjax.Config(env_id="test/Lake-v0")
    assert config.buckets == (16,) and config.max_episodes == 30
    assert config.bootstrap == "textbook"
    result = jax.jit(qjax.train)(jax.random.key(0), config)
    assert result.q_table.shape == (16, 4)
    assert int(result.num_episodes) == 30


def test_duplicate_ids_are_refused(clean_ids):
    with pytest.raises(ValueError, match="'CartPole-v0' is already registered"):
        qjax.register_env("CartPole-v0", lambda: gymnax.make("CartPole-v1"))
    qjax.register_env("test/Twice-v0", lambda: gymnax.make("FrozenLake-misc"))
    clean_ids.append("test/Twice-v0")
    with pytest.raises(ValueError, match="already registered"):
        qjax.register_env("test/Twice-v0", lambda: gymnax.make("FrozenLake-misc"))


@pytest.mark.parametrize(
    "gymnax_id,reason",
    [
        ("Breakout-MinAtar", r"observation is an image of shape \(10, 10, 4\)"),
        ("MetaMaze-misc", r"observation is a vector of shape \(15,\)"),
        ("Reacher-misc", r"action is a Box of shape \(2,\)"),
        ("CartPole-v1", r"dimension\(s\) \[1, 3\] are unbounded"),
    ],
)
def test_unusable_envs_are_refused_at_registration(gymnax_id, reason):
    with pytest.raises(ValueError, match=f"register_env refused 'test/x'.*{reason}"):
        qjax.register_env("test/x", lambda: gymnax.make(gymnax_id))
    assert "test/x" not in qjax.registered_envs()


def test_unbounded_box_with_bounds_is_accepted(clean_ids):
    adapter = qjax.register_env(
        "test/Pole-v0",
        lambda: gymnax.make("CartPole-v1"),
        obs_low=(-4.8, -1.0, -0.42, -2.0),
        obs_high=(4.8, 1.0, 0.42, 2.0),
    )
    clean_ids.append("test/Pole-v0")
    assert adapter.features.low == (-4.8, -1.0, -0.42, -2.0)
    # A Box task needs its buckets: the article's (1, 1, 6, 3) fit four features.
    assert qjax.Config(env_id="test/Pole-v0").num_states == 18


@pytest.mark.parametrize(
    "make,match",
    [
        ("not callable", "make='not callable' must be a callable"),
        (lambda: 3, "make\\(\\) returned int"),
    ],
)
def test_bad_make_is_refused(make, match):
    with pytest.raises(ValueError, match=match):
        qjax.register_env("test/bad", make)


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="unexpected keyword argument 'colour'"):
        qjax.register_env("test/bad", lambda: gymnax.make("FrozenLake-misc"), colour=1)
    with pytest.raises(ValueError, match="score='speed'"):
        qjax.register_env(
            "test/bad", lambda: gymnax.make("FrozenLake-misc"), score="speed"
        )
    with pytest.raises(ValueError, match="register_env: env_id=''"):
        qjax.register_env("", lambda: gymnax.make("FrozenLake-misc"))


@pytest.mark.parametrize(
    ("defaults", "reason"),
    [
        ({"gamma": 1}, r"unknown fields \['gamma'\]"),
        ({"discount": 1.5}, r"Config.discount=1.5 must be in \[0, 1\]"),
        ({"buckets": (4,)}, r"Config.buckets=\(4,\)"),
        ({"learning_schedule": lambda e: 2.0}, r"learning_schedule returned 2.0"),
    ],
)
def test_defaults_are_checked_against_config_at_registration(defaults, reason):
    make = lambda: gymnax.make("FrozenLake-misc")  # noqa: E731
    with pytest.raises(ValueError, match=f"register_env refused 'test/D-v0'.*{reason}"):
        qjax.register_env("test/D-v0", make, defaults=defaults)
    assert "test/D-v0" not in qjax.registered_envs()  # nothing stored


class _Liar(gymnax.environments.environment.Environment):
    """Declares Discrete(5) but walks states 0 to 9; or pays a NaN reward."""

    def __init__(self, nan_reward: bool = False):
        super().__init__()
        self.nan_reward = nan_reward

    @property
    def default_params(self):
        return gymnax.environments.environment.EnvParams(max_steps_in_episode=50)

    def step_env(self, key, state, action, params):
        position = (state.time + 1) % 10
        reward = jnp.where(self.nan_reward & (position == 3), jnp.nan, 0.0)
        new = state.replace(time=state.time + 1)
        return jnp.int32(0 if self.nan_reward else position), new, reward, False, {}

    def reset_env(self, key, params):
        state = gymnax.environments.environment.EnvState(time=0)
        return jnp.int32(0), state

    def observation_space(self, params):
        return gymnax.environments.spaces.Discrete(5)

    def action_space(self, params):
        return gymnax.environments.spaces.Discrete(2)


@pytest.mark.parametrize(
    ("nan_reward", "reason"),
    [
        (False, r"at step 5 of a random walk its state \(a table row\) is 5, outside"
         r" its declared Discrete\(5\)"),
        (True, r"at step 3 of a random walk its reward is nan"),
    ],
)  # fmt: skip
def test_a_task_leaving_its_space_or_paying_nan_is_refused(nan_reward, reason):
    env = _Liar(nan_reward)
    with pytest.raises(
        ValueError, match=f"register_env refused 'test/Liar-v0'.*{reason}"
    ):
        qjax.register_env("test/Liar-v0", lambda: (env, env.default_params))
    assert "test/Liar-v0" not in qjax.registered_envs()


@pytest.mark.parametrize(
    "env_id", ["Breakout-MinAtar", "Pong-misc", "MNISTBandit-bsuite"]
)
def test_known_untabulable_ids_say_why(env_id):
    with pytest.raises(
        ValueError, match=f"Config.env_id='{env_id}' cannot be tabulated"
    ):
        qjax.Config(env_id=env_id)


def test_unknown_id_lists_the_registered_ones():
    with pytest.raises(
        ValueError, match="'CartPole-v9' is not registered;.*CartPole-v0"
    ):
        qjax.Config(env_id="CartPole-v9")


def test_builtins_cannot_be_unregistered():
    with pytest.raises(ValueError, match="built in"):
        qjax.envs.unregister_env("CartPole-v0")
    with pytest.raises(ValueError, match="not registered"):
        qjax.envs.unregister_env("test/never")


def test_replace_env_id_follows_the_new_task_defaults():
    config = qjax.Config(discount=0.9).replace(env_id="MountainCar-v0")
    assert config.buckets == (80, 80) and config.bootstrap == "textbook"
    assert config.discount == 0.9  # set by the user: kept
    back = config.replace(env_id="CartPole-v0")
    assert back.buckets == (1, 1, 6, 3) and back.discount == 0.9
    assert qjax.Config().replace(env_id="CartPole-v0") == qjax.Config()


@pytest.mark.parametrize("env_id", ["CartPole-v0", "MountainCar-v0", "Pendulum-v1"])
def test_every_default_is_resolved(env_id):
    config = qjax.Config(env_id=env_id)
    for name in ("buckets", "max_episodes", "discount", "algorithm", "obs_low"):
        assert getattr(config, name) is not qjax.TASK_DEFAULT
    np.testing.assert_array_equal(
        config.obs_low, qjax.envs.env_adapter(env_id).features.low
    )


# --- how short a task's episodes are -----------------------------------------------

# The built-in tasks whose episodes are short enough for the loop to prepare
# more than 3 episode starts per chunk, with the length their adapter states;
# CartPole-v0 and FrozenLake8x8-v1 (random episodes of about 23 and 32 steps)
# sit just above the line and must stay there.
SHORT = ["FrozenLake-v1", "FrozenLake-misc", "Blackjack-v1", "DeepSea-bsuite"]
SHORT += ["Catch-bsuite", "UmbrellaChain-bsuite"]


@pytest.mark.parametrize("env_id", [*SHORT, "CartPole-v0", "FrozenLake8x8-v1"])
def test_builtin_episode_lengths_agree_with_a_random_walk(env_id):
    from qjax.envs._probe import check_random_walk, mean_episode_steps

    adapter = qjax.envs.env_adapter(env_id)
    # The walk a user's task must pass too (a built-in task is not walked
    # when it is used): in its declared space, finite rewards.
    measured = mean_episode_steps(check_random_walk(adapter, 2048, seed=1))
    if env_id in SHORT:
        assert measured is not None
        assert adapter.episode_steps == pytest.approx(measured, rel=0.2)
    else:
        assert adapter.episode_steps is None and measured is None


class _Hands(gymnax.environments.environment.Environment):
    """A hand of one or two decisions: action 0 ends it, action 1 once more."""

    @property
    def default_params(self):
        return gymnax.environments.environment.EnvParams(max_steps_in_episode=100)

    def step_env(self, key, state, action, params):
        new = state.replace(time=state.time + 1)
        done = (action == 0) | (new.time >= 2)
        return jnp.int32(new.time % 2), new, jnp.float32(1.0), done, {}

    def reset_env(self, key, params):
        return jnp.int32(0), gymnax.environments.environment.EnvState(time=0)

    def observation_space(self, params):
        return gymnax.environments.spaces.Discrete(2)

    def action_space(self, params):
        return gymnax.environments.spaces.Discrete(2)


def test_registration_measures_short_episodes(clean_ids):
    short = qjax.register_env(
        "test/Hands-v0", lambda: (_Hands(), _Hands().default_params)
    )
    clean_ids.append("test/Hands-v0")
    assert short.episode_steps == pytest.approx(1.5, rel=0.15)
    long = qjax.register_env(
        "test/Long-v0",
        lambda: gymnax.make("MountainCar-v0"),
        defaults={"buckets": (8, 8)},
    )
    clean_ids.append("test/Long-v0")
    assert long.episode_steps is None
    # A length the user gives is kept.
    given = qjax.register_env(
        "test/Given-v0", lambda: (_Hands(), _Hands().default_params), episode_steps=5
    )
    clean_ids.append("test/Given-v0")
    assert given.episode_steps == 5.0
    # The loop then prepares 64 / 1.5 episode starts per 64-transition chunk.
    from qjax.training._transition import reset_pool

    assert reset_pool(qjax.Config(env_id="test/Hands-v0"), 64) == math.ceil(
        64 / short.episode_steps
    )
    assert reset_pool(qjax.Config(env_id="test/Given-v0"), 64) == 13
    assert reset_pool(qjax.Config(env_id="test/Long-v0"), 64) == 3


@pytest.mark.parametrize("value", [0.5, -1, float("nan"), float("inf"), "3", True])
def test_bad_episode_steps_is_refused(value):
    env, params = gymnax.make("FrozenLake-misc")
    with pytest.raises(
        ValueError, match=r"episode_steps=.* must be a finite number >= 1"
    ):
        qjax.envs.from_gymnax("test/Lake-v0", env, params, episode_steps=value)


def test_rounds_alike_is_declared_by_the_task():
    # A continuous task's tables go lane by lane only where it declares that
    # its dynamics round alike however the loop compiles (EnvAdapter).
    env, params = gymnax.make("MountainCar-v0")
    assert not qjax.envs.from_gymnax("test/Car-v0", env, params).rounds_alike
    task = qjax.envs.from_gymnax("test/Car-v0", env, params, rounds_alike=True)
    assert task.rounds_alike and task.with_time_limit(None).rounds_alike
    with pytest.raises(ValueError, match=r"rounds_alike='yes' must be True or False"):
        qjax.envs.from_gymnax("test/Car-v0", env, params, rounds_alike="yes")
