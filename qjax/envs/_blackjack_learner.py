"""The learner's settings for Blackjack, written once.

Blackjack-v1's entry in the table of task defaults (``qjax/_defaults.py``)
and the variants that :func:`qjax.envs.blackjack` builds (other ``sab`` and
``natural`` rules, whose defaults travel with the task) read the same dict.
It lives beside the environments, a layer below the table, and imports
nothing, so that ``import qjax`` reading it starts no environment library.

20,000 hands, undiscounted, the textbook bootstrap, exploration 0.5 -> 0.05
and learning 0.1 -> 0.01 (decay constant 2,000); ``benchmarks/presets.py``
measures the policy it learns against the exact infinite-deck optimum.
"""

from __future__ import annotations

BLACKJACK_LEARNER = dict(
    max_episodes=20_000,
    max_time_steps=20,
    streak_to_end=None,
    bootstrap="textbook",
    discount=1.0,
    max_explore_rate=0.5,
    min_explore_rate=0.05,
    min_learning_rate=0.01,
    max_learning_rate=0.1,
    decay_constant=2000.0,
)
