"""The curated top level, the subpackage namespaces, and values over lookups."""

from __future__ import annotations

import importlib

import gymnax
import jax
import numpy as np
import pytest

import qjax

SUBPACKAGES = (
    "algorithms",
    "analysis",
    "envs",
    "exact",
    "features",
    "rendering",
    "training",
    "internal",
)


def test_the_top_level_holds_what_a_user_calls():
    names = qjax.__all__
    assert 25 <= len(names) <= 40
    assert len(set(names)) == len(names)
    for name in names:
        assert not name.startswith("_"), name
        assert getattr(qjax, name) is not None
    # The loop's pieces and the building blocks live in their namespaces.
    for inner in ("td_error", "env_adapter", "frames", "TrainState", "MDP"):
        assert inner not in names


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_every_subpackage_namespace_is_importable_and_documented(name):
    module = importlib.import_module(f"qjax.{name}")
    assert module.__doc__ and len(module.__doc__) > 80
    for exported in module.__all__:
        assert hasattr(module, exported), f"qjax.{name}.{exported}"
    assert getattr(qjax, name) is module


def test_a_config_holds_its_task_and_algorithm_as_values(tmp_path):
    def make():
        return gymnax.make("FrozenLake-misc")

    qjax.register_env("test/Held-v0", make)
    try:
        config = qjax.Config(env_id="test/Held-v0", max_episodes=5)
    finally:
        qjax.envs.unregister_env("test/Held-v0")
    # The id is gone from the registry; the config still holds the task.
    assert "test/Held-v0" not in qjax.registered_envs()
    assert config.env.env_id == "test/Held-v0"
    assert config.algorithm is qjax.algorithms.q_learning()
    result = jax.jit(qjax.train)(jax.random.key(0), config)
    assert int(result.num_episodes) == 5
    # Flattening and rebuilding a config keeps the same values (no lookup).
    leaves, treedef = jax.tree.flatten(config)
    rebuilt = jax.tree.unflatten(treedef, leaves)
    assert rebuilt.env is config.env
    # The algorithm is a pytree node of its own: its functions are the same,
    # its hyperparameters (none here) are leaves.
    assert rebuilt.algorithm == config.algorithm
    assert rebuilt.algorithm.update is config.algorithm.update


def test_a_task_passed_directly_and_its_id_must_agree():
    env, params = gymnax.make("FrozenLake-misc")
    task = qjax.envs.from_gymnax("test/Direct-v0", env, params)
    config = qjax.Config(env=task, max_episodes=3)
    assert config.env_id == "test/Direct-v0" and config.env is task
    with pytest.raises(ValueError, match="Config.env_id='CartPole-v0' differs"):
        qjax.Config(env=task, env_id="CartPole-v0")
    with pytest.raises(ValueError, match="Config.env=str must be a qjax.envs"):
        qjax.Config(env="FrozenLake-v1")
    # replace() to another task drops the old task's value and defaults.
    lake = config.replace(env_id="FrozenLake-v1")
    assert lake.env is qjax.envs.env_adapter("FrozenLake-v1")
    assert lake.max_episodes == 3  # given, so kept
    assert lake.tie_break == "random"  # FrozenLake's default
    back = lake.replace(env=task)
    assert back.env is task and back.env_id == "test/Direct-v0"
    np.testing.assert_equal(back.buckets, (16,))


def test_the_exact_tools_take_the_task_a_config_holds():
    lake = qjax.envs.env_adapter("FrozenLake-v1")
    # The same task, not registered under any id: found by value, not by id.
    task = lake._replace(env_id="test/UnregisteredLake-v0")
    # Its id is not in the table of defaults: the tie-break is given.
    config = qjax.Config(env=task, max_episodes=2, tie_break="random")
    assert qjax.optimum(task).value == qjax.optimum("FrozenLake-v1").value
    np.testing.assert_array_equal(
        qjax.mdp(task).transitions, qjax.mdp("FrozenLake-v1").transitions
    )
    table = np.zeros(config.buckets + (config.num_actions,), np.float32)
    value = qjax.greedy_value(table, config)
    assert value == qjax.greedy_value(table, qjax.Config(env_id="FrozenLake-v1"))
