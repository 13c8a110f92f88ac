"""Sutton & Barto's 10-armed testbed (section 2.3) and its nonstationary
variant (Exercise 2.5), as tasks.

Each run of the book's experiment draws its own bandit: the true values
``q*(a)`` of the arms, ``N(mean, 1)`` each (``mean`` 0; Figure 2.5 uses
+4), fixed for the run (stationary); or all equal to ``mean`` at the start
and each taking an independent random walk, ``q*(a) += N(0, walk^2)`` after
every pull (``walk`` 0.01, Exercise 2.5). A pull of arm ``a`` pays
``R ~ N(q*(a), 1)``.

How a bandit fits qjax's loop: one *run* is one *episode* of the task's
1,000 pulls (its time limit), and one *seed* one run. The loop starts every
episode from a fresh ``reset`` (the environment state lives for one
episode), so the run's ``q*`` lives in the environment state, drawn at the
reset from the episode's key, and walks there step by step; a bandit of one
pull per episode could keep neither the run's ``q*`` nor its walk. The
bandit has one state (the table has one row); the episode's exploration and
learning rates are the run's constant epsilon and alpha; the run's curve of
rewards and of optimal actions is recorded pull by pull
(``Config.record_steps``), and the optimal actions of a state are the task's
``EnvAdapter.optimal_actions``: the arms of largest ``q*`` before the pull
(all of them at the start of the nonstationary run, where all are equal).

The rewards and walks are Gaussian draws from the step's own random words
(murmur3-mixed, then Box-Muller): a step draws no key with JAX's Threefry,
which XLA:CPU lowers to a loop of its own inside the loop body (see
``qjax.envs._finite_env.key_uniform``). The reset, once a run, draws its
``q*`` with ``jax.random.normal``.

Reference: Sutton & Barto (2018), *Reinforcement Learning: An
Introduction*, 2nd ed., sections 2.3 to 2.8, Exercise 2.5.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from qjax.envs._adapter import AdapterError, Discrete, EnvAdapter
from qjax.envs._bandit_learner import TESTBED_LEARNER
from qjax.envs._from_gymnax import from_gymnax
from qjax.envs._gymnax import import_gymnax

NUM_ARMS = 10
STEPS = 1000
# The most arms and pulls accepted: every seed holds its q* (and the walk's
# draws), and a run's steps are counted in int32, so larger values would fail
# deep inside XLA instead of here.
MAX_ARMS = 1 << 16
MAX_STEPS = 1 << 30
# Exercise 2.5's standard deviation of each q*(a)'s step.
WALK = 0.01

# murmur3's 32-bit finalizer (Appleby, MurmurHash3, fmix32).
_FMIX = (np.uint32(0x85EBCA6B), np.uint32(0xC2B2AE35))
_GOLDEN = np.uint32(0x9E3779B9)


def _fmix32(h: jax.Array) -> jax.Array:
    h = h ^ (h >> np.uint32(16))
    h = h * _FMIX[0]
    h = h ^ (h >> np.uint32(13))
    h = h * _FMIX[1]
    return h ^ (h >> np.uint32(16))


def key_normals(key: jax.Array, count: int) -> jax.Array:
    """``count`` float32 standard normal draws from a key's own data.

    Each draw takes two uniforms in (0, 1] on a 2**-24 grid, words of the
    key mixed with the draw's index by murmur3's finalizer, and Box-Muller's
    ``sqrt(-2 ln u1) cos(2 pi u2)``; the key from the loop is already the
    output of a Threefry block, so mixing it is a bijection of random words.
    The draws reach +-5.8 (the grid's smallest ``u1``).
    """
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    words = jnp.asarray(key).astype(jnp.uint32).reshape(-1)
    index = jnp.arange(2 * count, dtype=jnp.uint32)
    h = _fmix32(words[0] ^ _fmix32(words[-1] ^ (index * _GOLDEN)))
    u = ((h >> np.uint32(8)) + np.uint32(1)).astype(jnp.float32) * np.float32(2.0**-24)
    u1, u2 = u[:count], u[count:]
    return jnp.sqrt(-2.0 * jnp.log(u1)) * jnp.cos(np.float32(2 * math.pi) * u2)


def _environment(num_arms: int, mean: float, walk: float, steps: int):
    """The testbed as a gymnax ``Environment`` and its parameters (gymnax is
    imported here, on first use)."""
    from flax import struct

    import_gymnax()
    from gymnax.environments import environment, spaces

    @struct.dataclass
    class TestbedState(environment.EnvState):
        q_star: jax.Array  # float32 (num_arms,): the arms' true values now

    class TenArmedTestbed(environment.Environment):
        """One run of the k-armed testbed: ``q*`` drawn at the reset."""

        @property
        def name(self) -> str:
            return "TenArmedTestbed"

        @property
        def num_actions(self) -> int:
            return num_arms

        @property
        def default_params(self) -> environment.EnvParams:
            return environment.EnvParams(max_steps_in_episode=steps)

        def reset_env(self, key, params):
            if walk > 0:  # Exercise 2.5: all equal at the start
                q_star = jnp.full((num_arms,), mean, jnp.float32)
            else:
                q_star = mean + jax.random.normal(key, (num_arms,), jnp.float32)
            return jnp.int32(0), TestbedState(time=jnp.int32(0), q_star=q_star)

        def step_env(self, key, state, action, params):
            action = jnp.asarray(action, jnp.int32).reshape(())
            z = key_normals(key, 1 + num_arms if walk > 0 else 1)
            reward = state.q_star[action] + z[0]
            q_star = state.q_star
            if walk > 0:
                q_star = q_star + np.float32(walk) * z[1:]
            state = TestbedState(time=state.time + 1, q_star=q_star)
            return jnp.int32(0), state, reward, jnp.bool_(False), {}

        def is_terminated(self, state, params) -> jax.Array:
            del state, params
            return jnp.bool_(False)

        def action_space(self, params=None) -> spaces.Discrete:
            return spaces.Discrete(num_arms)

        def observation_space(self, params) -> spaces.Discrete:
            return spaces.Discrete(1)

    env = TenArmedTestbed()
    return env, env.default_params


def _one_state(obs, env_state) -> jax.Array:
    del obs, env_state
    return jnp.int32(0)


def optimal_arms(env_state: Any) -> jax.Array:
    """bool ``(num_arms,)``: the arms of largest ``q*`` now (an
    ``EnvAdapter.optimal_actions``)."""
    q_star = env_state.q_star
    return q_star == jnp.max(q_star)


def make_testbed(
    env_id: str,
    *,
    num_arms: int = NUM_ARMS,
    mean: float = 0.0,
    walk: float = 0.0,
    steps: int = STEPS,
    defaults: dict | None = None,
) -> EnvAdapter:
    """The adapter of one testbed (see :func:`ten_armed_testbed`)."""
    env, params = _environment(num_arms, mean, walk, steps)
    kind = (
        f"q* walks from {mean:g} by N(0, {walk:g}^2) a pull"
        if walk > 0
        else f"q* ~ N({mean:g}, 1) per run"
    )
    return from_gymnax(
        env_id,
        env,
        params,
        observe=_one_state,
        features=Discrete(1, "the bandit's one state"),
        score="return",
        terminated=f"never (a run is one episode of {steps} pulls)",
        optimal_actions=optimal_arms,
        defaults=defaults,
        description=f"Sutton & Barto's {num_arms}-armed testbed ({kind}; reward"
        f" ~ N(q*(a), 1), {steps} pulls)",
    )


def ten_armed_testbed(
    *,
    mean: float = 0.0,
    walk: float = 0.0,
    num_arms: int = NUM_ARMS,
    steps: int = STEPS,
) -> EnvAdapter:
    """Sutton & Barto's k-armed testbed as a task (section 2.3, Exercise 2.5).

    One episode is one run of ``steps`` pulls with its own bandit: with
    ``walk=0`` (stationary) each arm's ``q*(a) ~ N(mean, 1)``, drawn at the
    reset and fixed for the run; with ``walk > 0`` every ``q*(a)`` starts at
    ``mean`` and takes an independent random walk, ``+ N(0, walk^2)`` after
    each pull. A pull of arm ``a`` pays ``N(q*(a), 1)``. The task has one
    state, and its ``optimal_actions`` are the arms of largest ``q*`` (the
    per-step "% optimal action" of ``TrainResult.step_optimal``).

    The book's settings are the registered ``TenArmedTestbed-sutton-barto``
    (mean 0, stationary) and ``TenArmedTestbedNonstationary-sutton-barto``
    (walk 0.01), whose twins this returns; another setting (Figure 2.5's
    ``mean=4``) gets the id
    ``TenArmedTestbed-sutton-barto[mean=4,...]`` and the testbed's learner
    settings as its defaults (one run of ``steps`` pulls a seed, constant
    epsilon and alpha 0.1, every pull recorded).

    Args:
      mean: the mean of the arms' values (stationary) or their common start
        (nonstationary).
      walk: the standard deviation of each value's step per pull, >= 0; 0
        for a stationary bandit.
      num_arms: the number of arms k, 2 to 65,536.
      steps: pulls per run (the time limit), 1 to 2**30.

    Returns:
      An :class:`~qjax.envs.EnvAdapter`.

    Raises:
      AdapterError: (a ``ValueError``) naming the argument and what is
        allowed.

    Example:
      >>> import qjax
      >>> task = qjax.envs.ten_armed_testbed(mean=4.0)
      >>> task.env_id, task.num_actions, task.time_limit
      ('TenArmedTestbed-sutton-barto[mean=4]', 10, 1000)
    """
    for name, value in (("mean", mean), ("walk", walk)):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise AdapterError(f"ten_armed_testbed: {name}={value!r} must be a float")
        if not math.isfinite(value):
            raise AdapterError(f"ten_armed_testbed: {name}={value!r} must be finite")
    if walk < 0:
        raise AdapterError(f"ten_armed_testbed: walk={walk!r} must be >= 0")
    for name, value, low, high in (
        ("num_arms", num_arms, 2, MAX_ARMS),
        ("steps", steps, 1, MAX_STEPS),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise AdapterError(
                f"ten_armed_testbed: {name}={value!r} must be an integer >= {low}"
            )
        if value > high:
            raise AdapterError(
                f"ten_armed_testbed: {name}={value:,} must be at most {high:,}"
            )
    base = (
        "TenArmedTestbedNonstationary-sutton-barto"
        if walk > 0
        else "TenArmedTestbed-sutton-barto"
    )
    standard = {"mean": 0.0, "walk": WALK if walk > 0 else 0.0}
    standard.update(num_arms=NUM_ARMS, steps=STEPS)
    given = {"mean": mean, "walk": walk, "num_arms": num_arms, "steps": steps}
    changed = [f"{k}={v:g}" for k, v in given.items() if v != standard[k]]
    return _built(
        f"{base}[{','.join(changed)}]" if changed else base,
        num_arms, float(mean), float(walk), steps, bool(changed),
    )  # fmt: skip


@functools.cache
def _built(
    env_id: str, num_arms: int, mean: float, walk: float, steps: int, own: bool
) -> EnvAdapter:
    """One adapter per setting, so that configs of it share their programs."""
    return make_testbed(
        env_id, num_arms=num_arms, mean=mean, walk=walk, steps=steps,
        defaults=dict(TESTBED_LEARNER) if own else None,
    )  # fmt: skip


def stationary() -> EnvAdapter:
    return make_testbed("TenArmedTestbed-sutton-barto")


def nonstationary() -> EnvAdapter:
    return make_testbed("TenArmedTestbedNonstationary-sutton-barto", walk=WALK)
