"""The gymnax environment of a finite table of outcomes (see ``_finite``).

Imported on first use: gymnax and flax start JAX's backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from qjax.envs._gymnax import import_gymnax

# Before gymnax's first import, so that its renderers' plotting libraries stay
# unimported (see qjax.envs._gymnax).
import_gymnax()
from gymnax.environments import environment, spaces  # noqa: E402


@struct.dataclass
class FiniteState(environment.EnvState):
    """The row of a finite task and gymnax's step counter ``time``."""

    row: jax.Array  # int32 ()


@struct.dataclass
class MaskedFiniteState(FiniteState):
    """A finite task's state with the legal actions of its row."""

    legal_action_mask: jax.Array  # bool (A,)


@struct.dataclass
class FiniteParams:
    """A finite task's table: its outcomes in float32/int32, one set per phase
    (gymnax's ``EnvParams`` fields, and the table's)."""

    cumulative: jax.Array  # float32 (P, S, A, K): cumulative probabilities
    last: jax.Array  # int32 (P, S, A): the last outcome with probability > 0
    next_row: jax.Array  # int32 (P, S, A, K)
    reward: jax.Array  # float32 (P, S, A, K)
    done: jax.Array  # bool (P, S, A, K)
    initial: jax.Array  # float32 (S,): cumulative start probabilities
    phase_starts: jax.Array  # int32 (P,): the step each phase is used from
    legal: jax.Array | None = None  # bool (S, A), or None: every action
    # int32 (S,): the row each state shows the learner, or None: its own.
    observed: jax.Array | None = None
    max_steps_in_episode: int = 1_000_000


# murmur3's 32-bit finalizer (Appleby, MurmurHash3, fmix32): every input bit
# flips each output bit with probability about 1/2.
_FMIX = (np.uint32(0x85EBCA6B), np.uint32(0xC2B2AE35))
_GOLDEN = np.uint32(0x9E3779B9)


def key_uniform(key: jax.Array) -> jax.Array:
    """A float32 uniform in [0, 1) from a key's own data, in a dozen operations.

    The key's words are mixed by murmur3's finalizer, and the top 24 bits of
    the result are the draw, so it is a pure function of the key. A key from
    ``split`` or ``fold_in`` (as the training loop's step keys are) is already
    the output of a Threefry block, and mixing it is a bijection of random
    words; a key made straight from a seed, ``jax.random.key(i)``, is mixed
    too. ``jax.random.uniform`` would run Threefry again, which XLA:CPU
    lowers to a loop of its own inside every step.
    """
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    words = jnp.asarray(key).astype(jnp.uint32).reshape(-1)
    h = jnp.uint32(0)
    for i in range(words.shape[0]):
        h = (h ^ words[i]) * _GOLDEN + np.uint32(i)
        h = h ^ (h >> np.uint32(16))
        h = h * _FMIX[0]
        h = h ^ (h >> np.uint32(13))
        h = h * _FMIX[1]
        h = h ^ (h >> np.uint32(16))
    return (h >> np.uint32(8)).astype(jnp.float32) * np.float32(2.0**-24)


def _draw(key: jax.Array, cumulative: jax.Array, last: jax.Array) -> jax.Array:
    """The first index whose cumulative probability exceeds a uniform draw.

    Gymnasium's ``categorical_sample``; clipped to ``last`` so that a float32
    sum a few ulps below 1 never picks an unused slot. A table of one outcome
    a row (a deterministic task, CliffWalking's) draws nothing: the shape is
    static, so its step reads no key.
    """
    if cumulative.shape[-1] == 1:
        return jnp.int32(0)
    u = key_uniform(key)
    return jnp.minimum(count_at_most(cumulative, u), last)


# Outcome rows up to this long are searched in one pass; longer ones (a start
# spread over Taxi's 300 rows or Blackjack's hands) in two.
ONE_PASS_MAX = 32


def count_at_most(cumulative: jax.Array, u: jax.Array) -> jax.Array:
    """``sum(cumulative <= u)`` of a non-decreasing 1-D ``cumulative``.

    Rows longer than ``ONE_PASS_MAX`` are searched in two passes of about
    ``sqrt(n)`` comparisons: the blocks whose last entry is at most ``u``
    (every entry of such a block is, the row being non-decreasing), then the
    entries of the next block. The count is the same as one pass over all
    ``n`` entries; the loop compares each seed's draw every transition (the
    start of an episode is computed whether one begins or not), where ``n``
    comparisons of a long start row cost more than the rest of the step.
    """
    n = cumulative.shape[-1]
    if n <= ONE_PASS_MAX:
        return jnp.sum(cumulative <= u).astype(jnp.int32)
    width = int(np.ceil(np.sqrt(n)))
    blocks = -(-n // width)
    # Padding above any u in [0, 1): never counted.
    padded = jnp.concatenate(
        [cumulative, jnp.full((blocks * width - n,), 2.0, cumulative.dtype)]
    ).reshape(blocks, width)
    full = jnp.sum(padded[:, -1] <= u).astype(jnp.int32)
    # All blocks full only for u at or above the last entry: the next block
    # is then past the end, and the count n.
    inside = jnp.sum(padded[jnp.minimum(full, blocks - 1)] <= u).astype(jnp.int32)
    return jnp.where(full == blocks, jnp.int32(n), full * width + inside)


class FiniteEnv(environment.Environment):
    """A finite table of outcomes as a gymnax ``Environment``.

    The observation is the row (``spaces.Discrete(S)``): the state itself,
    or ``observed[state]`` where the parameters hold an ``observed`` table (a
    hidden state shown as another row, as Blackjack shows a natural as the
    soft 21 it looks like); the parameters (:class:`FiniteParams`, from
    :func:`finite_params`) hold the table.

    Args:
      num_states, num_actions: ``S`` and ``A``.
      masked: whether the state carries ``legal_action_mask`` (the params
        then hold ``legal``).
      name: the id reported by ``name``.
      start: the row every episode starts in, where the start distribution
        is that one row (a reset then draws nothing: the training loop
        resets every step under ``vmap``); None: drawn from the params'
        ``initial``.
    """

    def __init__(
        self,
        num_states: int,
        num_actions: int,
        *,
        masked: bool,
        name: str,
        start: int | None = None,
    ):
        super().__init__()
        self.num_states = int(num_states)
        self.n_actions = int(num_actions)
        self.masked = bool(masked)
        self._name = name
        self.start = None if start is None else int(start)

    @property
    def name(self) -> str:
        return self._name

    @property
    def num_actions(self) -> int:
        return self.n_actions

    def _state(self, row: jax.Array, time: jax.Array, params: FiniteParams):
        if self.masked:
            return MaskedFiniteState(
                time=time, row=row, legal_action_mask=params.legal[row]
            )
        return FiniteState(time=time, row=row)

    def _observe(self, row: jax.Array, params: FiniteParams) -> jax.Array:
        # None is static (a pytree with no leaf): the branch is Python's.
        return row if params.observed is None else params.observed[row]

    def reset_env(self, key: jax.Array, params: FiniteParams):
        if self.start is None:
            row = _draw(key, params.initial, jnp.int32(self.num_states - 1))
        else:
            row = jnp.int32(self.start)
        return self._observe(row, params), self._state(row, jnp.int32(0), params)

    def step_env(self, key, state, action, params: FiniteParams):
        action = jnp.asarray(action, jnp.int32).reshape(())
        phase = jnp.sum(state.time >= params.phase_starts) - 1
        at = (phase, state.row, action)
        k = _draw(key, params.cumulative[at], params.last[at])
        row = params.next_row[at][k]
        reward = params.reward[at][k]
        done = params.done[at][k]
        obs = self._observe(row, params)
        return obs, self._state(row, state.time + 1, params), reward, done, {}

    def is_terminated(self, state, params) -> jax.Array:
        del state, params
        return jnp.bool_(False)  # the step says when an episode ends

    def action_space(self, params=None) -> spaces.Discrete:
        return spaces.Discrete(self.n_actions)

    def observation_space(self, params) -> spaces.Discrete:
        return spaces.Discrete(self.num_states)


def finite_params(
    phases: Sequence[Any],
    initial: np.ndarray,
    *,
    phase_starts: Sequence[int] = (0,),
    legal: np.ndarray | None = None,
    observed: np.ndarray | None = None,
) -> FiniteParams:
    """The :class:`FiniteParams` of checked outcome tables (``_finite.Outcomes``,
    one per phase), the legal actions and the rows shown (``observed``, checked
    by ``_finite.check_observed``)."""
    width = max(p.prob.shape[-1] for p in phases)

    def pad(array, value):
        extra = width - array.shape[-1]
        return np.pad(array, ((0, 0), (0, 0), (0, extra)), constant_values=value)

    prob = np.stack([pad(p.prob, 0.0) for p in phases])
    used = prob > 0
    # The last used slot (0 where none is: a row that cannot be stood in).
    last = np.where(used.any(-1), width - 1 - np.argmax(used[..., ::-1], -1), 0)
    return FiniteParams(
        cumulative=jnp.asarray(np.cumsum(prob, axis=-1), jnp.float32),
        last=jnp.asarray(last, jnp.int32),
        next_row=jnp.asarray(np.stack([pad(p.next_row, 0) for p in phases]), jnp.int32),
        reward=jnp.asarray(np.stack([pad(p.reward, 0.0) for p in phases]), jnp.float32),
        done=jnp.asarray(np.stack([pad(p.done, True) for p in phases]), jnp.bool_),
        initial=jnp.asarray(np.cumsum(initial), jnp.float32),
        phase_starts=jnp.asarray(phase_starts, jnp.int32),
        legal=None if legal is None else jnp.asarray(legal, jnp.bool_),
        observed=None if observed is None else jnp.asarray(observed, jnp.int32),
    )
