"""A table that stops being finite is reported, naming the seed and episode."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from gymnax.environments import environment, spaces

import qjax


class NanAfter(environment.Environment):
    """One state, two actions; the reward turns NaN from step ``after`` of an
    episode."""

    def __init__(self, after: int = 300):
        super().__init__()
        self.after = after

    @property
    def default_params(self):
        return environment.EnvParams(max_steps_in_episode=self.after + 2)

    def step_env(self, key, state, action, params):
        new = state.replace(time=state.time + 1)
        reward = jnp.where(new.time >= self.after, jnp.nan, 1.0)
        return jnp.int32(0), new, reward, False, {}

    def reset_env(self, key, params):
        return jnp.int32(0), environment.EnvState(time=0)

    def observation_space(self, params):
        return spaces.Discrete(1)

    def action_space(self, params):
        return spaces.Discrete(2)


ENV = NanAfter()
# Its NaN comes after the 256 steps of the random walk that checks a task, so
# the config takes it, and training it is what reports it.
TASK = qjax.envs.from_gymnax("test/NanAfter-v0", ENV, ENV.default_params)
CONFIG = qjax.Config(env=TASK, max_episodes=4, max_time_steps=None, streak_to_end=None)


def test_a_task_paying_nan_early_is_refused_by_its_config():
    # Reliability III: it used to train to an all-NaN table with one warning.
    early = NanAfter(after=3)
    task = qjax.envs.from_gymnax("test/NanEarly-v0", early, early.default_params)
    with pytest.raises(
        ValueError,
        match=r"^Config.env: test/NanEarly-v0: at step 3 of a random walk its"
        r" reward is nan; rewards must be finite$",
    ):
        qjax.Config(env=task)


def test_a_study_warns_naming_the_first_seed_and_episode():
    with pytest.warns(RuntimeWarning, match=r"study: the Q-table of seed 0 \(3 of 3"
                      r" seeds\) is not finite; its return is first non-finite in"
                      r" episode 0"):  # fmt: skip
        result = qjax.study(jax.random.key(0), CONFIG, 3)
    assert not np.isfinite(result.q_table).all()


def test_train_called_eagerly_warns_and_under_jit_stays_pure():
    with pytest.warns(RuntimeWarning, match="train: the Q-table of seed 0"):
        qjax.train(jax.random.key(0), CONFIG)
    result = jax.jit(qjax.train)(jax.random.key(0), CONFIG)  # no warning inside
    with pytest.warns(RuntimeWarning, match="mine: the Q-table of seed 0"):
        assert not qjax.training.warn_if_not_finite(result, "mine")


def test_finite_tables_pass_silently(recwarn):
    config = qjax.Config(max_episodes=3)
    qjax.study(jax.random.key(0), config, 2)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
