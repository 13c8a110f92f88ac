"""Blackjack as a table of outcomes: Gymnasium's sampled game, one draw a step.

``_blackjack_model`` gives the game's expectation (a stick pays its expected
``cmp(player, dealer)``), which the exact solvers want; a learner must see
what Gymnasium's ``Blackjack-v1`` deals it instead, one hand at a time. This
table holds that game over the model's states (380 rows, a natural in a row
of its own where the rules pay it apart), so a step is one uniform draw
against a row of cumulative probabilities (``_finite_env``), with no loop
over the dealer's cards:

* hit (action 1): ten outcomes, one per card (1..9 with probability 1/13
  each, 10 with 4/13); a card that busts the hand pays -1 and ends the
  episode in the row of the busted sum, clipped to 22 with no usable ace (as
  Gymnasium shows it); any other card pays 0 and goes on;
* stick (action 0): the episode ends with a win (+1), a draw (0) or a loss
  (-1), each with the exact probability of the dealer's final total against
  its showing card (``stick_odds``: the dealer draws to 17, a soft 17
  stands); a natural wins or draws (``natural_odds``: +1 unless the dealer
  has one too under ``sab``, +1.5 for a win with ``natural``). The next row
  is the player's own, unchanged, as Gymnasium shows it after a stick.

The start is the initial deal's distribution over the model's states, and a
state is shown as its model's ``observed`` row (a natural as the soft 21 it
looks like). The model's expected stick rewards are this table's means
(``tests/envs/test_toy_text.py`` checks both against Gymnasium's own game).

Reference: Gymnasium, ``gymnasium/envs/toy_text/blackjack.py`` (``step``,
``_get_obs``); Sutton & Barto (2018), Example 5.1.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from qjax.envs._blackjack_model import (
    CARD_PROBS,
    CARDS,
    HIT,
    MIN_SUM,
    NATURAL_SUM,
    NUM_ROWS,
    STICK,
    blackjack_mdp,
    hit,
    natural_odds,
    row_of,
    stick_odds,
)
from qjax.envs._finite import Outcomes
from qjax.envs._mdp import MDP


class BlackjackTable(NamedTuple):
    """Blackjack's outcome table, where episodes start, what each state shows,
    and the exact model over the same states."""

    outcomes: Outcomes
    initial: np.ndarray  # float64 (380,): the deal's distribution over states
    observed: np.ndarray  # int64 (380,): the row each state shows
    model: MDP  # blackjack_mdp under the same rules


def blackjack_table(*, sab: bool = True, natural: bool = False) -> BlackjackTable:
    """The sampled game under Gymnasium's ``sab`` and ``natural`` rules.

    Args:
      sab, natural: as :func:`~qjax.envs._blackjack_model.blackjack_mdp`.

    Returns:
      A :class:`BlackjackTable`; rows no hand is in loop to themselves and end
      the episode (no episode steps from them).
    """
    model = blackjack_mdp(sab=sab, natural=natural)
    shape = (NUM_ROWS, 2, len(CARDS))  # a hit's ten cards; a stick's results fit
    prob = np.zeros(shape)
    next_row = np.zeros(shape, np.int64)
    reward = np.zeros(shape)
    done = np.ones(shape, bool)
    prob[..., 0] = 1.0
    next_row[..., 0] = np.arange(NUM_ROWS)[:, None]
    hands = [(t, 0) for t in range(MIN_SUM, 22)] + [(t, 1) for t in range(12, 22)]
    if sab or natural:
        hands.append((NATURAL_SUM, 1))
    for showing in range(1, 11):
        for total, ace in hands:
            s = row_of(total, showing, ace)
            if total == NATURAL_SUM and ace:
                pay, win = natural_odds(showing, sab=sab, natural=natural)
                results = ((win, pay), (1.0 - win, 0.0))
                total = 21  # a third card makes it an ordinary soft 21
            else:
                win, draw, lose = stick_odds(total, showing)
                results = ((win, 1.0), (draw, 0.0), (lose, -1.0))
            prob[s, STICK] = 0.0
            for k, (p, paid) in enumerate(results):
                prob[s, STICK, k], reward[s, STICK, k], next_row[s, STICK, k] = (
                    p,
                    paid,
                    s,
                )
            for k, (card, p) in enumerate(zip(CARDS, CARD_PROBS, strict=True)):
                new_total, new_ace = hit(total, ace, int(card))
                bust = new_total > 21
                prob[s, HIT, k] = p
                next_row[s, HIT, k] = row_of(new_total, showing, 0 if bust else new_ace)
                reward[s, HIT, k] = -1.0 if bust else 0.0
                done[s, HIT, k] = bust
    observed = np.arange(NUM_ROWS) if model.observed is None else model.observed
    return BlackjackTable(
        Outcomes(prob, next_row, reward, done),
        np.asarray(model.initial, np.float64),
        np.asarray(observed, np.int64),
        model,
    )
