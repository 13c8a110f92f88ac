"""Jack's car rental (Sutton & Barto's Example 4.2), as an exact finite model.

Jack manages two locations of a car rental. The state is the number of cars
at each location at the end of a day, 0 to 20: row ``first * 21 + second``
(441 rows). Overnight he moves up to 5 cars between them, at $2 a car; action
``a`` moves ``a - 5`` cars from the first location to the second (negative:
from the second to the first), so action 5 moves none. A move of more cars
than the location has is illegal (the task's legal-action mask, as the
book's usual implementations skip those actions); a move that leaves more
than 20 cars at a location is legal, and the extra cars go back to the
nationwide company (the book's "any additional cars ... disappear"). During
the next day, requests at the two locations are Poisson with means 3 and 4,
each request met while a car is there pays $10; then returns, Poisson with
means 3 and 2, become available the day after, up to 20 a location. The
reward of a day is the rentals' $10 each minus the move's $2 a car; the
discount is 0.9 (the task's defaults).

The model is exact: requests beyond the cars available all go unmet, and
returns beyond the room left all disappear, so each Poisson's tail is summed
into its clipped outcome (``P(X >= k)``) instead of being cut off. The
book's usual implementations cut each Poisson at 11 without renormalizing
(dropping about 0.3% of the mass at mean 4), which lowers the optimal values
by up to 19 (406 to 618 rather than 421 to 637) and changes the optimal
move in 13 of the 441 states; the policies of Figure 4.2 are the same in
shape. Rows of illegal actions are those of the
same move clipped to the cars there (never used: the mask forbids them).
``rewards[s, a, s']`` is the expected reward given the next state: the
locations are independent given the move, so it is $10 times the sum of each
location's expected rentals given its own next count, minus the move's cost.

The book's task is continuing. An episode of qjax's loop is a window of 100
days of it, from a state drawn uniformly, truncated (not terminated) at its
time limit so that the learner bootstraps across the cut (0.9**100 is about
3e-5). Policy iteration on the model (``qjax.exact.policy_iteration(model,
0.9, initial_policy=np.full(441, 5))``) goes through the five policies of
Figure 4.2.

Reference: Sutton & Barto (2018), Example 4.2 and Figure 4.2.
"""

from __future__ import annotations

import numpy as np

from qjax.envs._adapter import EnvAdapter
from qjax.envs._finite import from_mdp
from qjax.envs._mdp import MDP, make_mdp

MAX_CARS = 20
MAX_MOVE = 5
RENTAL_CREDIT = 10.0
MOVE_COST = 2.0
REQUEST_MEANS = (3.0, 4.0)
RETURN_MEANS = (3.0, 2.0)
DISCOUNT = 0.9
DAYS = 100


def clipped_poisson(mean: float, caps: np.ndarray) -> np.ndarray:
    """``P(min(X, cap) = k)`` for ``X ~ Poisson(mean)``: float ``(len(caps),
    MAX_CARS + 1)``, one row per cap, ``k`` in ``0 .. MAX_CARS`` (0 past the
    cap; the tail ``P(X >= cap)`` at ``k = cap``)."""
    # Imported here: scipy.stats takes most of a second to import, which the
    # registry would otherwise pay for every process (qjax.envs._builtin).
    from scipy import stats

    k = np.arange(MAX_CARS + 1)
    caps = np.asarray(caps)[:, None]
    pmf = stats.poisson.pmf(k, mean)[None, :]
    tail = stats.poisson.sf(caps - 1, mean)  # P(X >= cap)
    return np.where(k < caps, pmf, np.where(k == caps, tail, 0.0))


def location_day(requests: float, returns: float) -> tuple[np.ndarray, np.ndarray]:
    """One location's day: from ``c`` cars in the morning (after the move),
    ``P(c' at the end of the day)`` and the expected rentals given ``c'``.

    Returns:
      ``(p, rented)``: float ``(21, 21)`` each, indexed ``[c, c']``;
      ``rented`` is 0 where ``p`` is.
    """
    cars = np.arange(MAX_CARS + 1)
    rent = clipped_poisson(requests, cars)  # [c, j]: j rentals from c cars
    left = np.clip(cars[:, None] - cars[None, :], 0, MAX_CARS)  # [c, j]
    back = clipped_poisson(returns, MAX_CARS - cars)  # [left, r]: r returns kept
    # The end-of-day count is left + r; shift each row of `back` by `left`.
    end = np.zeros((MAX_CARS + 1, MAX_CARS + 1))  # [left, c']
    for n in cars:
        end[n, n:] = back[n, : MAX_CARS + 1 - n]
    joint = rent[:, :, None] * end[left]  # [c, j, c']
    p = joint.sum(axis=1)
    rented = np.divide(
        np.einsum("cjd,j->cd", joint, cars.astype(np.float64)),
        p,
        out=np.zeros_like(p),
        where=p > 0,
    )
    return p, rented


def car_rental_mdp() -> MDP:
    """The exact model of Example 4.2 (the module docstring): 441 states, 11
    actions, the legal-action mask, a uniform start, no terminal state."""
    first, second = np.divmod(np.arange((MAX_CARS + 1) ** 2), MAX_CARS + 1)
    move = np.arange(-MAX_MOVE, MAX_MOVE + 1)[None, :]  # [1, a]
    legal = (move <= first[:, None]) & (-move <= second[:, None])
    morning_1 = np.clip(first[:, None] - move, 0, MAX_CARS)  # [s, a]
    morning_2 = np.clip(second[:, None] + move, 0, MAX_CARS)
    (p_1, rented_1), (p_2, rented_2) = (
        location_day(requests, returns)
        for requests, returns in zip(REQUEST_MEANS, RETURN_MEANS, strict=True)
    )
    shape = morning_1.shape + (-1,)
    transitions = (p_1[morning_1][..., :, None] * p_2[morning_2][..., None, :]).reshape(
        shape
    )
    rentals = rented_1[morning_1][..., :, None] + rented_2[morning_2][..., None, :]
    rewards = (
        RENTAL_CREDIT * rentals.reshape(shape) - MOVE_COST * np.abs(move)[..., None]
    )
    num_states = first.size
    return make_mdp(
        transitions,
        rewards,
        np.zeros(num_states, bool),
        np.full(num_states, 1.0 / num_states),
        legal,
        where="car_rental_mdp",
    )


def car_rental() -> EnvAdapter:
    return from_mdp(
        car_rental_mdp(),
        env_id="CarRental-sutton-barto",
        time_limit=DAYS,
        score="return",
        terminated="never: the task is continuing (an episode is a 100-day window)",
        state_name="cars at the two locations (first * 21 + second)",
        description="Jack's car rental (Sutton & Barto's Example 4.2; move up to 5"
        " cars overnight, $10 a rental, $2 a car moved; continuing, discount"
        " 0.9): 100-day windows",
    )
