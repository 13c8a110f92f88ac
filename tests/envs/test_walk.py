"""One random walk for every task: ``register_env``, ``add_env`` and
``Config(env=...)`` of a task ``from_gymnax`` built walk it once, before it is
trained on, and refuse with the step and the value a task that leaves its
declared space or pays a non-finite reward (Reliability III, item 4)."""

from __future__ import annotations

import gymnax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import qjax
from qjax.envs import _probe

_environment = gymnax.environments.environment
_spaces = gymnax.environments.spaces


class _Liar(_environment.Environment):
    """Declares Discrete(5) (or a Box of [0, 1]^2) and breaks it at step 4:
    ``"row"`` emits row 9, ``"nan"`` pays NaN, ``"box"`` a feature of 3."""

    def __init__(self, lie: str | None):
        super().__init__()
        self.lie = lie

    @property
    def default_params(self):
        return _environment.EnvParams(max_steps_in_episode=20)

    def _obs(self, time):
        if self.lie == "box":
            return jnp.array([0.5, jnp.where(time == 4, 3.0, 0.5)], jnp.float32)
        return jnp.int32(jnp.where((time == 4) & (self.lie == "row"), 9, time % 5))

    def step_env(self, key, state, action, params):
        new = state.replace(time=state.time + 1)
        reward = jnp.where((new.time == 4) & (self.lie == "nan"), jnp.nan, 1.0)
        return self._obs(new.time), new, reward, new.time >= 10, {}

    def reset_env(self, key, params):
        return self._obs(0), _environment.EnvState(time=0)

    def observation_space(self, params):
        if self.lie == "box":
            return _spaces.Box(0.0, 1.0, (2,))
        return _spaces.Discrete(5)

    def action_space(self, params):
        return _spaces.Discrete(2)


def _task(lie: str | None, env_id: str = "test/Liar-v1") -> qjax.envs.EnvAdapter:
    env = _Liar(lie)
    return qjax.envs.from_gymnax(env_id, env, env.default_params)


REASONS = {
    "row": r"at step 4 of a random walk its state \(a table row\) is 9, outside its"
    r" declared Discrete\(5\) \(rows 0 to 4\)",
    "nan": r"at step 4 of a random walk its reward is nan; rewards must be finite",
    "box": r"at step 4 of a random walk its feature 1 \(x1\) is 3.0, outside its"
    r" declared bounds \[0.0, 1.0\]",
}


@pytest.mark.parametrize("lie", REASONS)
def test_a_config_of_a_lying_task_is_one_line(lie):
    task = _task(lie)
    with pytest.raises(ValueError, match=f"^Config.env: test/Liar-v1: {REASONS[lie]}$"):
        qjax.Config(env=task)
    with pytest.raises(
        ValueError,
        match=f"^add_env refused 'test/Liar-v1': test/Liar-v1: {REASONS[lie]}$",
    ):
        qjax.envs.add_env("test/Liar-v1", task)
    assert "test/Liar-v1" not in qjax.registered_envs()


def test_a_task_is_walked_once_per_value(monkeypatch):
    walks = []
    real = _probe.check_random_walk
    monkeypatch.setattr(
        _probe, "check_random_walk", lambda a, *r: walks.append(a) or real(a, *r)
    )
    task = _task(None)
    qjax.Config(env=task)
    qjax.Config(env=task, discount=0.5)
    qjax.Config(env=task.with_time_limit(7))  # the task as built was walked
    assert walks == [task]
    other = _task(None)  # another value of the same environment: walked anew
    qjax.Config(env=other)
    assert walks == [task, other]
    qjax.envs.add_env("test/Walked-v0", other)  # walked already
    try:
        assert qjax.Config(env_id="test/Walked-v0").env is other
    finally:
        qjax.envs.unregister_env("test/Walked-v0")
    assert walks == [task, other]


def test_not_under_jit_then_at_the_first_use_outside(monkeypatch):
    walks = []
    real = _probe.check_random_walk
    monkeypatch.setattr(
        _probe, "check_random_walk", lambda a, *r: walks.append(a) or real(a, *r)
    )
    task = _task("nan")
    inside = jax.jit(lambda: jnp.int32(qjax.Config(env=task).num_states))()
    assert int(inside) == 5 and walks == []  # no walk inside the trace
    with pytest.raises(ValueError, match="^Config.env: test/Liar-v1: at step 4"):
        qjax.Config(env=task)
    # A config that a jitted function built and returned: train walks its task.
    made = jax.jit(lambda: qjax.Config(env=_task("nan"), max_episodes=2))()
    with pytest.raises(ValueError, match="^train: config.env: test/Liar-v1: at step"):
        qjax.train(jax.random.key(0), made)


def test_finite_and_builtin_tasks_are_not_walked(monkeypatch):
    monkeypatch.setattr(_probe, "check_random_walk", lambda *a: pytest.fail("walked"))
    p = np.zeros((2, 2, 2))
    p[:, :, 1] = 1.0
    model = qjax.envs.make_mdp(p, np.ones((2, 2, 2)), [False, True], [1.0, 0.0])
    qjax.Config(env=qjax.envs.from_mdp(model, env_id="test/two", time_limit=5))
    qjax.Config(env=qjax.envs.frozen_lake(["SF", "FG"]))
    qjax.Config(env_id="FrozenLake-v1")
    qjax.Config(env=qjax.envs.env_adapter("MountainCar-v0").with_time_limit(None))


def test_a_finite_table_is_checked_whole_when_built():
    from qjax.envs._finite import Outcomes, finite_adapter

    shape = (2, 1, 1)
    outcomes = Outcomes(
        np.ones(shape), np.array([[[1]], [[7]]]), np.zeros(shape), np.ones(shape, bool)
    )
    with pytest.raises(
        ValueError,
        match=r"^test/bad: outcome 0 of row 1 under action 0 has next state 7,"
        r" outside Discrete\(2\) \(rows 0 to 1\)$"
    ):  # fmt: skip
        finite_adapter([outcomes], np.array([1.0, 0.0]), env_id="test/bad")
    nan = outcomes._replace(next_row=np.ones(shape, int), reward=np.full(shape, np.nan))
    with pytest.raises(
        ValueError, match=r"outcome 0 of row 0 under action 0 has reward nan"
    ):
        finite_adapter([nan], np.array([1.0, 0.0]), env_id="test/bad")


def test_observe_declares_its_box_and_obs_bounds_only_cut():
    env = _Liar("box")
    # obs_low/obs_high set the discretizer's bounds, narrower than the space:
    # what lies beyond goes to the edge buckets, as CartPole's velocity does.
    cut = qjax.envs.from_gymnax(
        "test/Cut-v0", env, env.default_params, obs_low=(0.4, 0.4), obs_high=(0.6, 0.6)
    )
    assert cut.observation_bounds == ((0.0, 0.0), (1.0, 1.0))

    def derived(high):
        return qjax.envs.from_gymnax(
            f"test/Derived-{high}", env, env.default_params,
            observe=lambda obs, state: obs * 0.1,
            features=qjax.envs.Box((0.0, 0.0), (high, high), ("a", "b")),
        )  # fmt: skip

    # features=Box(...) with observe declares the features' bounds.
    assert derived(0.5).observation_bounds == ((0.0, 0.0), (0.5, 0.5))
    qjax.Config(env=derived(0.5), buckets=(2, 2))  # 0.05, and 0.3 at step 4
    with pytest.raises(
        ValueError, match=r"its feature 1 \(b\) is 0.3\d*, outside its declared"
        r" bounds \[0.0, 0.1\d*\]$"
    ):  # fmt: skip
        qjax.Config(env=derived(0.1))
