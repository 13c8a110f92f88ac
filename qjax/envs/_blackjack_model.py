"""Blackjack's exact model over qjax's 380 rows, with an infinite deck.

Gymnasium's Blackjack deals from an infinite deck: each card is 1 (an ace)
to 9 with probability 1/13 and 10 with 4/13. The rows are ``_toy_text``'s
(player sum 4..21, 22 for a bust; the dealer's showing card 1..10; a usable
ace), and from them the game is Markov:

* hit (action 1): a card ``c``; a hard sum ``s`` becomes ``s + c``, or ``s +
  c + 10`` with a usable ace when ``c`` is an ace that fits; a soft sum ``s``
  becomes ``s + c`` while it fits, else the hard ``s + c - 10``; above 21 is
  a bust (-1, the episode ends);
* stick (action 0): the dealer turns the hole card and draws while below 17
  (a soft 17 stands); the reward is the expected ``cmp(player, dealer)``
  (+1 when the dealer busts), and the episode ends.

The step that ends the episode leads, in the model, to the bust row of the
same dealer card, a terminal sink (the environment shows the last sum
instead; only the rewards and ends matter to the values).

A natural (an ace and a ten as the first two cards) is the row of a soft 21,
but Gymnasium pays it apart when it sticks: with ``sab=True`` it wins +1
unless the dealer also has one (a draw); with ``natural=True`` (and
``sab=False``) a win pays +1.5. A hit on it draws a card, as on any soft 21,
and the three-card hand is no natural any more. A row cannot tell a natural
from a soft 21 reached by hitting, so the model holds a natural in a state of
its own, one of the rows no hand can be in (a usable ace with a sum of 11:
``NATURAL_SUM``): sticking there pays the natural's reward, hitting goes on
as from a soft 21. The learner sees a natural as the soft 21 it shows, so the
MDP's ``observed`` maps that state to the soft 21's row, and
:func:`~qjax.exact.policy_value` acts there as the policy acts on a soft 21.
So the model is exact for every policy over the rows, one that hits on a
soft 21 included. With neither rule a natural is an ordinary soft 21 and the
model needs no state of its own.

Reference: Sutton & Barto (2018), Example 5.1; Gymnasium,
``gymnasium/envs/toy_text/blackjack.py``.
"""

from __future__ import annotations

import functools

import numpy as np

from qjax.envs._mdp import MDP, make_mdp

MIN_SUM = 4
SUMS = 19  # 4..21, and 22 for a bust
BUST = 22
NUM_ROWS = SUMS * 10 * 2
# The unreachable (sum, usable ace) a natural starts in, in the model only.
NATURAL_SUM = 11
STICK, HIT = 0, 1
# An infinite deck: 1 (ace) to 9 with probability 1/13 each, 10 with 4/13.
CARD_PROBS = np.array([1.0] * 9 + [4.0]) / 13.0
CARDS = np.arange(1, 11)


def row_of(total: int, dealer: int, ace: int) -> int:
    """The table row of (player sum, dealer card 1..10, usable ace)."""
    total = min(max(total, MIN_SUM), BUST)
    return ((total - MIN_SUM) * 10 + (dealer - 1)) * 2 + ace


def _soft(hard: int, has_ace: bool) -> tuple[int, int]:
    """A hand's (sum, usable ace) from its hard sum (aces as 1)."""
    usable = int(has_ace and hard + 10 <= 21)
    return hard + 10 * usable, usable


@functools.cache
def _dealer_from(hard: int, has_ace: bool) -> tuple[float, ...]:
    """The dealer's final sum's distribution from a hand: P(17..21), P(bust)."""
    total, _ = _soft(hard, has_ace)
    if total > 21:
        return (0.0,) * 5 + (1.0,)
    if total >= 17:
        return tuple(float(total == t) for t in range(17, 22)) + (0.0,)
    out = np.zeros(6)
    for card, p in zip(CARDS, CARD_PROBS, strict=True):
        out += p * np.asarray(_dealer_from(hard + int(card), has_ace or card == 1))
    return tuple(out)


def dealer_outcomes(showing: int) -> tuple[np.ndarray, float]:
    """The dealer's final-sum distribution (17..21, bust) from its showing card,
    and the probability that its first two cards are a natural."""
    out = np.zeros(6)
    natural = 0.0
    for card, p in zip(CARDS, CARD_PROBS, strict=True):
        hard, ace = showing + int(card), showing == 1 or card == 1
        out += p * np.asarray(_dealer_from(hard, ace))
        natural += p * float(_soft(hard, ace)[0] == 21)
    return out, natural


def stick_odds(total: int, showing: int) -> tuple[float, float, float]:
    """The probabilities that sticking on ``total`` (<= 21) wins, draws and
    loses against ``showing`` (the dealer busting is a win)."""
    final, _ = dealer_outcomes(showing)
    sums = np.arange(17, 22)
    win = final[5] + final[:5][sums < total].sum()
    draw = final[:5][sums == total].sum()
    lose = final[:5][sums > total].sum()
    return float(win), float(draw), float(lose)


def stick_value(total: int, showing: int) -> float:
    """The expected ``cmp(player, dealer)`` of sticking on ``total`` (<= 21)."""
    win, _, lose = stick_odds(total, showing)
    return win - lose


def natural_odds(showing: int, *, sab: bool, natural: bool) -> tuple[float, float]:
    """What a natural's win pays and its probability against ``showing``, as
    Gymnasium pays it (it never loses: the rest is a draw)."""
    final, dealer_natural = dealer_outcomes(showing)
    if sab:  # +1 unless the dealer has a natural too
        return 1.0, float(1.0 - dealer_natural)
    # The dealer does not reach 21; the win pays 1.5 with ``natural``.
    return (1.5 if natural else 1.0), float(1.0 - final[4])


def natural_value(showing: int, *, sab: bool, natural: bool) -> float:
    """The expected reward of a natural against ``showing``, as Gymnasium pays it."""
    pay, win = natural_odds(showing, sab=sab, natural=natural)
    return pay * win


def hit(total: int, ace: int, card: int) -> tuple[int, int]:
    """The (sum, usable ace) after drawing ``card``; a sum above 21 is a bust."""
    if ace:
        if total + card <= 21:
            return total + card, 1
        return total + card - 10, 0
    return _soft(total + card, card == 1)


def blackjack_mdp(*, sab: bool = True, natural: bool = False) -> MDP:
    """Blackjack's exact MDP over the 380 rows (see the module docstring).

    Args:
      sab: Gymnasium's ``sab`` (Sutton & Barto's rules: a natural wins unless
        the dealer has one too).
      natural: Gymnasium's ``natural`` (a natural's win pays 1.5; ignored with
        ``sab``).

    Returns:
      The :class:`~qjax.envs.MDP`, float64; with ``sab`` or ``natural`` its
      ``observed`` shows each natural's state as the soft 21 it looks like.
    """
    p = np.zeros((NUM_ROWS, 2, NUM_ROWS))
    r = np.zeros((NUM_ROWS, 2, NUM_ROWS))
    open_rows = np.zeros(NUM_ROWS, bool)
    observed = np.arange(NUM_ROWS)
    hands = [(t, 0) for t in range(MIN_SUM, 22)] + [(t, 1) for t in range(12, 22)]
    for showing in range(1, 11):
        sink = row_of(BUST, showing, 0)
        for total, ace in hands:
            s = row_of(total, showing, ace)
            open_rows[s] = True
            p[s, STICK, sink] = 1.0
            r[s, STICK, sink] = stick_value(total, showing)
            for card, prob in zip(CARDS, CARD_PROBS, strict=True):
                new_total, new_ace = hit(total, ace, int(card))
                s_next = row_of(min(new_total, BUST), showing, new_ace)
                p[s, HIT, s_next] += prob
                if new_total > 21:
                    r[s, HIT, s_next] = -1.0
        if sab or natural:
            s, soft_21 = row_of(NATURAL_SUM, showing, 1), row_of(21, showing, 1)
            open_rows[s] = True
            observed[s] = soft_21
            p[s, STICK] = 0.0
            p[s, STICK, sink] = 1.0
            r[s, STICK, sink] = natural_value(showing, sab=sab, natural=natural)
            # A third card makes it an ordinary hand: the soft 21's hit.
            p[s, HIT], r[s, HIT] = p[soft_21, HIT], r[soft_21, HIT]
    initial = np.zeros(NUM_ROWS)
    for showing, p_d in zip(CARDS, CARD_PROBS, strict=True):
        for first, p_1 in zip(CARDS, CARD_PROBS, strict=True):
            for second, p_2 in zip(CARDS, CARD_PROBS, strict=True):
                total, ace = _soft(int(first + second), 1 in (first, second))
                if (sab or natural) and {int(first), int(second)} == {1, 10}:
                    total = NATURAL_SUM
                initial[row_of(total, int(showing), ace)] += p_d * p_1 * p_2
    return make_mdp(
        p,
        r,
        ~open_rows,
        initial,
        observed=observed if sab or natural else None,
        where="blackjack_mdp",
    )
