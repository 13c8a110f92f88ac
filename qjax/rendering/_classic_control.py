"""Gym's classic-control renderers: CartPole, MountainCar, Acrobot, Pendulum.

Each task is drawn from its feature rows (the features of its
:class:`~qjax.envs.EnvAdapter`, a row of :class:`~qjax.Trajectory`'s ``obs``)
as Gym's renderers draw it, with Gym's sizes and colours, in world units on
equal-aspect axes so that angles and slopes on screen are the physical ones:

* CartPole: a track spanning the termination limits ``x = +-2.4``, a cart
  centred at ``obs[0]`` and a pole of full length ``2 * 0.5`` hinged on the
  cart's top at angle ``obs[2]`` from upright (positive leans right).
* MountainCar: the hill ``y = 0.45 sin(3x) + 0.55`` over ``x`` in [-1.2, 0.6],
  the goal flag at ``x = 0.5`` and the car at position ``obs[0]``, tilted
  along the slope.
* Acrobot: two links of length 1 hanging from a fixed pivot, the first at
  angle ``obs[0]`` from straight down (positive turns counterclockwise), the
  second at ``obs[1]`` relative to the first, and the goal line one link
  length above the pivot.
* Pendulum: a rod of length 1 at angle ``obs[0]`` from upright (positive turns
  counterclockwise, the direction of a positive torque).

Each is a :class:`Drawing` (:data:`CARTPOLE`, :data:`MOUNTAIN_CAR`,
:data:`ACROBOT`, :data:`PENDULUM`): a function that draws the static
background and creates the moving artists (a scene), one that moves them to a
row, and the axes' limits. :data:`DRAWINGS` holds them by the key an
adapter's ``drawing`` names. matplotlib is imported when a scene is first
drawn.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from qjax.rendering._drawing import MOVES as _MOVES
from qjax.rendering._drawing import Drawing, fit_limits

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.patches import Circle, Polygon, Rectangle
    from matplotlib.text import Text

# Gym CartPole's physical constants (gymnax uses the same).
_X_THRESHOLD = 2.4
_POLE_LENGTH = 2 * 0.5
# Gym draws a 50x30 px cart and a 10 px wide pole on a 600 px wide, 4.8-unit
# world: 0.4 x 0.24 and 0.08 world units.
_CART_WIDTH = 0.4
_CART_HEIGHT = 0.24
_POLE_WIDTH = 0.08
_MARGIN = 0.5
# The visible content spans roughly y in [-0.35, 1.25]; the frame is centred on it.
_Y_CENTRE = 0.45

_GROUND_COLOR = "#eef0f2"
_TRACK_COLOR = "#000000"
_LIMIT_COLOR = "#c0392b"
_CART_COLOR = "#2c3e50"
_POLE_COLOR = "#ca9865"  # Gym's (202, 152, 101).
_AXLE_COLOR = "#8184cb"  # Gym's (129, 132, 203).

# MountainCar (Gym's renderer: a 600 px wide screen for the 1.8-unit track, a
# 40x20 px car riding 10 px above the hill on wheels of radius 8 px).
_MC_MIN_X, _MC_MAX_X, _MC_GOAL_X = -1.2, 0.6, 0.5
_MC_CAR_WIDTH, _MC_CAR_HEIGHT = 0.12, 0.06
_MC_CLEARANCE, _MC_WHEEL_RADIUS = 0.03, 0.024
_MC_FLAG_HEIGHT = 0.15
_MC_MARGIN = 0.08
_HILL_COLOR = "#000000"
_FLAG_COLOR = "#cccc00"  # Gym's (204, 204, 0).
_WHEEL_COLOR = "#808080"  # Gym's (128, 128, 128).

# Acrobot (Gym's renderer: links of length 1, a 4.4-unit wide view, joints
# drawn as circles of radius 0.1).
_LINK_LENGTH = 1.0
_LINK_WIDTH = 0.1
_JOINT_RADIUS = 0.1
_ACROBOT_BOUND = 2.2
_LINK_COLOR = "#00cccc"  # Gym's (0, 204, 204).
_JOINT_COLOR = "#cccc00"  # Gym's (204, 204, 0).
_GOAL_COLOR = "#000000"

# Pendulum (Gym's renderer: a rod of length 1 and width 0.2 with rounded ends,
# a black axle of radius 0.05, a 4.4-unit wide view).
_ROD_LENGTH = 1.0
_ROD_WIDTH = 0.2
_PENDULUM_BOUND = 2.2
_ROD_COLOR = "#cc4d4d"  # Gym's (204, 77, 77).
_PIVOT_COLOR = "#000000"


class _Scene(NamedTuple):
    """The matplotlib artists of one CartPole picture; frames only move them.

    Every scene holds its axes first and then its moving artists, in drawing
    order, the step text last.
    """

    ax: Axes
    cart: Rectangle
    pole: Polygon
    axle: Circle
    step_text: Text


class _MountainCarScene(NamedTuple):
    ax: Axes
    car: Polygon
    back_wheel: Circle
    front_wheel: Circle
    step_text: Text


class _AcrobotScene(NamedTuple):
    ax: Axes
    link1: Polygon
    link2: Polygon
    pivot: Circle  # fixed, but drawn over the first link as Gym does
    joint: Circle
    step_text: Text


class _PendulumScene(NamedTuple):
    ax: Axes
    rod: Polygon
    rod_end: Circle
    axle: Circle
    step_text: Text


# --- CartPole ----------------------------------------------------------------------


def _draw_cartpole(ax: Axes, ylim: tuple[float, float], animated: bool) -> _Scene:
    from matplotlib import patches

    half_width = _X_THRESHOLD + _MARGIN
    ax.axhspan(ylim[0], 0.0, color=_GROUND_COLOR, lw=0)
    ax.plot([-half_width, half_width], [0.0, 0.0], color=_TRACK_COLOR, lw=1.5)
    for x in (-_X_THRESHOLD, _X_THRESHOLD):
        ax.plot([x, x], [-0.12, 0.12], color=_LIMIT_COLOR, lw=2.0)
        ax.text(
            x, -0.16, f"{x:+.1f}", color=_LIMIT_COLOR, ha="center", va="top", size=8
        )
    cart = patches.Rectangle(
        (0.0, 0.0),
        _CART_WIDTH,
        _CART_HEIGHT,
        color=_CART_COLOR,
        lw=0,
        animated=animated,
    )
    pole = patches.Polygon(
        np.zeros((4, 2)), closed=True, color=_POLE_COLOR, lw=0, animated=animated
    )
    axle = patches.Circle(
        (0.0, 0.0), _POLE_WIDTH / 2, color=_AXLE_COLOR, lw=0, animated=animated
    )
    for patch in (cart, pole, axle):
        ax.add_patch(patch)
    return _Scene(ax, cart, pole, axle, None)


def _move_cartpole(scene: _Scene, obs: np.ndarray) -> None:
    x, theta = float(obs[0]), float(obs[2])
    scene.cart.set_xy((x - _CART_WIDTH / 2, 0.0))
    hinge = np.array([x, _CART_HEIGHT])
    scene.pole.set_xy(_bar(hinge, theta, _POLE_LENGTH, _POLE_WIDTH))
    scene.axle.set_center(tuple(hinge))


def _cartpole_limits(aspect: float) -> tuple[tuple[float, float], ...]:
    """CartPole keeps a fixed width (the track and a margin), height centred."""
    half_width = _X_THRESHOLD + _MARGIN
    half_height = half_width * aspect
    return (-half_width, half_width), (_Y_CENTRE - half_height, _Y_CENTRE + half_height)


def _bar(start: np.ndarray, angle: float, length: float, width: float) -> np.ndarray:
    """Corners of a bar of ``length`` and ``width`` from ``start``.

    ``angle`` is measured from straight up, positive turning clockwise (the
    way CartPole's pole leans right).
    """
    along = np.array([np.sin(angle), np.cos(angle)])
    across = np.array([along[1], -along[0]]) * (width / 2)
    end = start + length * along
    return np.stack([start - across, start + across, end + across, end - across])


# --- MountainCar -------------------------------------------------------------------


def _mountain_car_height(x: ArrayLike) -> np.ndarray:
    """Gym's MountainCar hill: ``0.45 sin(3x) + 0.55``."""
    return 0.45 * np.sin(3.0 * np.asarray(x, np.float64)) + 0.55


def _draw_mountain_car(
    ax: Axes, ylim: tuple[float, float], animated: bool
) -> _MountainCarScene:
    from matplotlib import patches

    xs = np.linspace(_MC_MIN_X, _MC_MAX_X, 200)
    ys = _mountain_car_height(xs)
    ax.fill_between(xs, ylim[0], ys, color=_GROUND_COLOR, lw=0)
    ax.plot(xs, ys, color=_HILL_COLOR, lw=1.5)
    flag_y = float(_mountain_car_height(_MC_GOAL_X))
    top = flag_y + _MC_FLAG_HEIGHT
    ax.plot([_MC_GOAL_X, _MC_GOAL_X], [flag_y, top], color=_HILL_COLOR, lw=1.0)
    ax.add_patch(
        patches.Polygon(
            [
                (_MC_GOAL_X, top),
                (_MC_GOAL_X, top - 0.04),
                (_MC_GOAL_X + 0.1, top - 0.02),
            ],
            closed=True,
            color=_FLAG_COLOR,
            lw=0,
        )
    )
    car = patches.Polygon(
        np.zeros((4, 2)), closed=True, color=_CART_COLOR, lw=0, animated=animated
    )
    wheels = [
        patches.Circle(
            (0.0, 0.0), _MC_WHEEL_RADIUS, color=_WHEEL_COLOR, lw=0, animated=animated
        )
        for _ in range(2)
    ]
    for patch in (car, *wheels):
        ax.add_patch(patch)
    return _MountainCarScene(ax, car, wheels[0], wheels[1], None)


def _move_mountain_car(scene: _MountainCarScene, obs: np.ndarray) -> None:
    x = float(obs[0])
    ground = np.array([x, float(_mountain_car_height(x))])
    # The car sits on the hill's tangent: the slope of 0.45 sin(3x) is
    # 1.35 cos(3x).
    slope = math.atan(1.35 * math.cos(3.0 * x))
    along = np.array([math.cos(slope), math.sin(slope)])
    up = np.array([-along[1], along[0]])
    bottom = ground + _MC_CLEARANCE * up
    half = along * (_MC_CAR_WIDTH / 2)
    height = up * _MC_CAR_HEIGHT
    scene.car.set_xy(
        np.stack(
            [
                bottom - half,
                bottom + half,
                bottom + half + height,
                bottom - half + height,
            ]
        )
    )
    for wheel, side in ((scene.back_wheel, -1), (scene.front_wheel, 1)):
        centre = bottom + side * along * (_MC_CAR_WIDTH / 4)
        wheel.set_center(tuple(centre))


# --- Acrobot -----------------------------------------------------------------------


def _acrobot_points(obs: ArrayLike) -> np.ndarray:
    """The joint and the tip of Acrobot's links for ``obs = (theta1, theta2, ...)``.

    As in Gym: the pivot at the origin, ``theta1`` from straight down,
    ``theta2`` relative to the first link; returns float ``(2, 2)``.
    """
    theta1, theta2 = float(obs[0]), float(obs[1])
    joint = _LINK_LENGTH * np.array([math.sin(theta1), -math.cos(theta1)])
    tip = joint + _LINK_LENGTH * np.array(
        [math.sin(theta1 + theta2), -math.cos(theta1 + theta2)]
    )
    return np.stack([joint, tip])


def _draw_acrobot(ax: Axes, ylim: tuple[float, float], animated: bool) -> _AcrobotScene:
    from matplotlib import patches

    del ylim
    # The goal: the tip above the pivot by one link length.
    ax.plot(
        [-_ACROBOT_BOUND, _ACROBOT_BOUND], [_LINK_LENGTH] * 2, color=_GOAL_COLOR, lw=1.0
    )
    links = [
        patches.Polygon(
            np.zeros((4, 2)), closed=True, color=_LINK_COLOR, lw=0, animated=animated
        )
        for _ in range(2)
    ]
    pivot, joint = (
        patches.Circle(
            (0.0, 0.0), _JOINT_RADIUS, color=_JOINT_COLOR, lw=0, animated=animated
        )
        for _ in range(2)
    )
    for patch in (*links, pivot, joint):
        ax.add_patch(patch)
    return _AcrobotScene(ax, links[0], links[1], pivot, joint, None)


def _move_acrobot(scene: _AcrobotScene, obs: np.ndarray) -> None:
    joint, tip = _acrobot_points(obs)
    origin = np.zeros(2)
    for link, start, end in ((scene.link1, origin, joint), (scene.link2, joint, tip)):
        direction = end - start
        angle = math.atan2(direction[0], direction[1])
        link.set_xy(_bar(start, angle, _LINK_LENGTH, _LINK_WIDTH))
    scene.joint.set_center(tuple(joint))


# --- Pendulum ----------------------------------------------------------------------


def _draw_pendulum(
    ax: Axes, ylim: tuple[float, float], animated: bool
) -> _PendulumScene:
    from matplotlib import patches

    del ylim
    rod = patches.Polygon(
        np.zeros((4, 2)), closed=True, color=_ROD_COLOR, lw=0, animated=animated
    )
    rod_end = patches.Circle(
        (0.0, _ROD_LENGTH), _ROD_WIDTH / 2, color=_ROD_COLOR, lw=0, animated=animated
    )
    # The rod's rounded foot stays put; the axle is drawn over the moving rod.
    ax.add_patch(patches.Circle((0.0, 0.0), _ROD_WIDTH / 2, color=_ROD_COLOR, lw=0))
    axle = patches.Circle((0.0, 0.0), 0.05, color=_PIVOT_COLOR, lw=0, animated=animated)
    for patch in (rod, rod_end, axle):
        ax.add_patch(patch)
    return _PendulumScene(ax, rod, rod_end, axle, None)


def _move_pendulum(scene: _PendulumScene, obs: np.ndarray) -> None:
    theta = float(obs[0])
    # Pendulum's angle turns counterclockwise; _bar's turns clockwise.
    corners = _bar(np.zeros(2), -theta, _ROD_LENGTH, _ROD_WIDTH)
    scene.rod.set_xy(corners)
    scene.rod_end.set_center(
        tuple(_ROD_LENGTH * np.array([-math.sin(theta), math.cos(theta)]))
    )


CARTPOLE = Drawing(
    "CartPole",
    "(x, x_dot, theta, theta_dot)",
    4,
    50.0,
    _draw_cartpole,
    _move_cartpole,
    _cartpole_limits,
)
MOUNTAIN_CAR = Drawing(
    "MountainCar",
    "(position, velocity)",
    2,
    30.0,
    _draw_mountain_car,
    _move_mountain_car,
    # The hill spans y in [0.1, 1.0]; the flag and the car stand above it.
    fit_limits(
        (_MC_MIN_X - _MC_MARGIN, _MC_MAX_X + _MC_MARGIN),
        (0.1 - _MC_MARGIN, 1.0 + _MC_FLAG_HEIGHT + _MC_MARGIN),
    ),
)
ACROBOT = Drawing(
    "Acrobot",
    "(theta1, theta2, omega1, omega2): the joint angles and velocities",
    4,
    15.0,
    _draw_acrobot,
    _move_acrobot,
    fit_limits((-_ACROBOT_BOUND, _ACROBOT_BOUND), (-_ACROBOT_BOUND, _ACROBOT_BOUND)),
)
PENDULUM = Drawing(
    "Pendulum",
    "(theta, theta_dot): the wrapped angle from upright and its velocity",
    2,
    30.0,
    _draw_pendulum,
    _move_pendulum,
    fit_limits(
        (-_PENDULUM_BOUND, _PENDULUM_BOUND), (-_PENDULUM_BOUND, _PENDULUM_BOUND)
    ),
)
_MOVES.update(
    {
        _Scene: _move_cartpole,
        _MountainCarScene: _move_mountain_car,
        _AcrobotScene: _move_acrobot,
        _PendulumScene: _move_pendulum,
    }
)
# The classic-control drawings, by the key an adapter's ``drawing`` holds.
DRAWINGS = {
    "cartpole": CARTPOLE,
    "mountain_car": MOUNTAIN_CAR,
    "acrobot": ACROBOT,
    "pendulum": PENDULUM,
}
