"""Pictures and animations of classic-control episodes, drawn with matplotlib.

Each task is drawn from the feature rows of :class:`~qjax.Trajectory` (the
features of its :class:`~qjax.envs.EnvAdapter`), as Gym's renderers draw them,
in world units on equal-aspect axes so that angles and slopes on screen are
the physical ones. The drawings live here, not in the environments: an
adapter carries only plain data on how it is drawn (its ``drawing``: a key
of one of the drawings below, or a grid map), and :func:`drawing_of` picks
the :class:`Drawing` by it:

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
* Grid tasks (FrozenLake, CliffWalking, FourRooms): their map, see ``_grids``.

Only the Agg canvas is used (no pyplot, no display). matplotlib and Pillow are
imported when a function first needs them, so ``import qjax`` works without
them; MP4 output also needs ``imageio`` and ``imageio-ffmpeg``.
"""

from __future__ import annotations

import itertools
import math
import os
import pathlib
from collections.abc import Iterator
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from qjax._atomic import atomic_path
from qjax.envs import EnvAdapter, GridMap, env_adapter, registered_envs
from qjax.rendering._drawing import MOVES as _MOVES
from qjax.rendering._drawing import Drawing, fit_limits
from qjax.rendering._grids import grid_drawing

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.patches import Circle, Polygon, Rectangle
    from matplotlib.text import Text

DEFAULT_ENV_ID = "CartPole-v0"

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

_BACKGROUND = "#ffffff"
_GROUND_COLOR = "#eef0f2"
_TRACK_COLOR = "#000000"
_LIMIT_COLOR = "#c0392b"
_CART_COLOR = "#2c3e50"
_POLE_COLOR = "#ca9865"  # Gym's (202, 152, 101).
_AXLE_COLOR = "#8184cb"  # Gym's (129, 132, 203).
_TEXT_COLOR = "#333333"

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

_DPI = 100
_SUFFIXES = (".gif", ".mp4")
_OBS_DIM = 4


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


def drawing_of(adapter: EnvAdapter) -> Drawing | None:
    """The :class:`Drawing` of a task, picked by the plain data its adapter carries.

    An adapter's ``drawing`` is a key of one of the classic-control drawings
    (``"cartpole"``, ``"mountain_car"``, ``"acrobot"``, ``"pendulum"``), a
    :class:`~qjax.envs.GridMap` (drawn as a grid of its tiles), a
    :class:`Drawing` of the user's own (returned as it is), or None.

    Raises:
      ValueError: for a key that names no drawing.
    """
    drawing = adapter.drawing
    if isinstance(drawing, GridMap):
        return grid_drawing(drawing)
    if isinstance(drawing, str):
        if drawing not in DRAWINGS:
            raise ValueError(
                f"{adapter.env_id}: drawing={drawing!r} names no drawing; known:"
                f" {', '.join(DRAWINGS)} (or pass a qjax.envs.GridMap or a"
                " qjax.rendering.Drawing)"
            )
        return DRAWINGS[drawing]
    return drawing


def _task(env_id: str) -> Drawing:
    drawing = drawing_of(env_adapter(env_id))
    if drawing is None:
        drawn = [e for e in registered_envs() if env_adapter(e).drawing is not None]
        raise ValueError(
            f"env_id={env_id!r} has no drawing; tasks qjax can draw: {', '.join(drawn)}"
        )
    return drawing


def render_frame(
    obs: ArrayLike,
    step: int,
    *,
    env_id: str = DEFAULT_ENV_ID,
    ax: Axes | None = None,
    title: str | None = None,
) -> Axes:
    """Draws one observation on matplotlib axes.

    Args:
      obs: float ``(obs_dim,)`` feature row of ``env_id`` (a row of
        ``Trajectory.obs``). For CartPole ``(x, x_dot, theta, theta_dot)``, of
        which ``x`` (metres) and ``theta`` (radians, 0 upright, positive leans
        right) are drawn; see the module docstring for the other tasks.
      step: the time step shown in the picture's corner.
      env_id: the task, one of :func:`~qjax.registered_envs` that has a
        drawing.
      ax: axes to draw on; they are cleared, their limits set and their aspect
        made equal. ``None`` draws on a new 400x300 px Agg figure.
      title: optional text shown at the top, e.g. the policy's name.

    Returns:
      The axes drawn on (``ax.figure`` is the figure).

    Example:
      >>> import qjax
      >>> ax = qjax.rendering.render_frame([0.5, 0.0, 0.1, 0.0], 12, title="greedy")
      >>> ax = qjax.rendering.render_frame([-0.5, 0.0], 3, env_id="MountainCar-v0")
      >>> ax.figure.savefig("frame.png")  # doctest: +SKIP
    """
    task = _task(env_id)
    obs = _check_obs(np.asarray(obs, np.float64), "obs", (task.obs_dim,), task)
    if ax is None:
        ax = _new_figure((400, 300))
    else:
        ax.clear()
    # Fit the world to the axes' box so that equal aspect leaves no empty band.
    width, height = ax.figure.get_size_inches() * ax.get_position().size
    aspect = height / width
    scene = _draw_scene(ax, aspect=aspect, title=title, animated=False, env_id=env_id)
    _update_scene(scene, obs, int(step))
    return ax


def frames(
    obs_sequence: ArrayLike,
    *,
    env_id: str = DEFAULT_ENV_ID,
    title: str | None = None,
    size: tuple[int, int] = (400, 300),
) -> np.ndarray:
    """Renders each observation of an episode to an RGB image.

    One figure is drawn once; each frame only moves the task's moving parts
    (the cart and pole, the car, the links, the rod) and the step text and
    blits them over the cached background.

    Args:
      obs_sequence: float ``(T, obs_dim)`` feature rows of ``env_id``, e.g.
        ``trajectory.obs[: trajectory.length + 1]`` from :func:`~qjax.rollout`.
        Row ``t`` is shown as step ``t``.
      env_id: the task, one of :func:`~qjax.registered_envs` that has a
        drawing (see the module docstring for what is drawn).
      title: optional text shown at the top of every frame.
      size: ``(width, height)`` of each frame in pixels.

    Returns:
      uint8 ``(T, height, width, 3)`` RGB frames.

    Example:
      >>> import qjax
      >>> qjax.rendering.frames([[0.0, 0.0, 0.1, 0.0]] * 3, size=(200, 150)).shape
      (3, 150, 200, 3)
      >>> qjax.rendering.frames([[3.0, 0.0]], env_id="Pendulum-v1").shape
      (1, 300, 400, 3)
    """
    task = _task(env_id)
    obs_sequence = _check_obs_sequence(obs_sequence, task)
    width, height = _check_size(size)
    out = np.empty((len(obs_sequence), height, width, 3), np.uint8)
    frame_iter = _iter_frames(obs_sequence, title, (width, height), env_id=env_id)
    for t, frame in enumerate(frame_iter):
        out[t] = frame
    return out


def save_animation(
    path: str | os.PathLike[str],
    obs_sequence: ArrayLike,
    *,
    env_id: str = DEFAULT_ENV_ID,
    fps: float | None = None,
    title: str | None = None,
    size: tuple[int, int] = (400, 300),
) -> pathlib.Path:
    """Writes an episode's observations as a looping GIF or an MP4 video.

    The format follows the suffix of ``path``: ``.gif`` (Pillow, loops forever)
    or ``.mp4`` (H.264 via ``imageio`` and ``imageio-ffmpeg``). The file is
    rendered under a temporary name in the same directory and moved into place
    with ``os.replace``, so an interrupted write leaves no partial file and an
    existing file is only replaced by a complete one.

    Args:
      path: output file ending in ``.gif`` or ``.mp4``; its directory must exist.
      obs_sequence: float ``(T, obs_dim)`` feature rows of ``env_id``, one
        frame per row.
      env_id: the task, one of :func:`~qjax.registered_envs` that has a
        drawing.
      fps: frames per second; ``None`` plays at Gym's ``render_fps`` for the
        task: 50 for CartPole (its time step is 0.02 s, so real time), 30 for
        MountainCar and Pendulum, 15 for Acrobot. GIF stores delays in 10 ms
        units and browsers slow delays below 20 ms, so GIFs play at most at 50
        fps.
      title: optional text shown at the top of every frame.
      size: ``(width, height)`` of each frame in pixels; MP4 (yuv420p) rounds
        odd sides up to even ones.

    Returns:
      The path written.

    Raises:
      ValueError: for an unsupported suffix or ``env_id``, a bad
        ``obs_sequence``, ``fps`` or ``size``.
      RuntimeError: for ``.mp4`` when ``imageio-ffmpeg`` is not installed.

    Example:
      >>> import jax, jax.numpy as jnp, qjax
      >>> config = qjax.Config()
      >>> traj = qjax.rollout(jax.random.key(0), jnp.zeros((1, 1, 6, 3, 2)), config)
      >>> qjax.save_animation("episode.gif", traj.obs[: traj.length + 1])
      ... # doctest: +SKIP
    """
    path = pathlib.Path(path)
    suffix = path.suffix.lower()
    if suffix not in _SUFFIXES:
        raise ValueError(
            f"save_animation: path {str(path)!r} has suffix {path.suffix!r}; "
            f"allowed suffixes are {', '.join(_SUFFIXES)}"
        )
    task = _task(env_id)
    obs_sequence = _check_obs_sequence(obs_sequence, task)
    size = _check_size(size)
    if fps is None:
        fps = task.fps
    if (
        isinstance(fps, bool)
        or not isinstance(fps, int | float)
        or not np.isfinite(fps)
        or fps <= 0
    ):
        raise ValueError(f"save_animation: fps={fps!r} must be a positive number")
    write = _write_gif if suffix == ".gif" else _write_mp4
    if suffix == ".mp4":
        _require_ffmpeg()

    with atomic_path(path) as tmp:
        write(tmp, _iter_frames(obs_sequence, title, size, env_id=env_id), fps)
    return path


def _iter_frames(
    obs_sequence: np.ndarray,
    title: str | None,
    size: tuple[int, int],
    *,
    env_id: str = DEFAULT_ENV_ID,
) -> Iterator[np.ndarray]:
    """Yields uint8 ``(H, W, 3)`` frames, blitting the moving artists."""
    width, height = size
    ax = _new_figure(size)
    scene = _draw_scene(
        ax, aspect=height / width, title=title, animated=True, env_id=env_id
    )
    canvas = ax.figure.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(ax.figure.bbox)
    buffer = np.asarray(canvas.buffer_rgba())
    if buffer.shape[:2] != (height, width):
        raise RuntimeError(
            f"matplotlib drew {buffer.shape[1]}x{buffer.shape[0]} px for size={size}"
        )
    for t, obs in enumerate(obs_sequence):
        canvas.restore_region(background)
        _update_scene(scene, obs, t)
        for artist in scene[1:]:
            ax.draw_artist(artist)
        # The Agg buffer is reused by the next frame: copy before yielding.
        yield np.array(buffer[..., :3])


def _new_figure(size: tuple[int, int]) -> Axes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = size
    figure = Figure(figsize=(width / _DPI, height / _DPI), dpi=_DPI)
    FigureCanvasAgg(figure)
    return figure.add_axes((0.0, 0.0, 1.0, 1.0))


def _cartpole_limits(aspect: float) -> tuple[tuple[float, float], ...]:
    """CartPole keeps a fixed width (the track and a margin), height centred."""
    half_width = _X_THRESHOLD + _MARGIN
    half_height = half_width * aspect
    return (-half_width, half_width), (_Y_CENTRE - half_height, _Y_CENTRE + half_height)


def _draw_scene(
    ax: Axes,
    *,
    aspect: float,
    title: str | None,
    animated: bool,
    env_id: str = DEFAULT_ENV_ID,
) -> NamedTuple:
    """Draws the static background of ``env_id`` and creates its moving artists."""
    task = _task(env_id)
    xlim, ylim = task.limits(aspect)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.figure.set_facecolor(_BACKGROUND)
    if title:
        ax.text(
            0.5,
            0.97,
            title,
            transform=ax.transAxes,
            ha="center",
            va="top",
            size=11,
            color=_TEXT_COLOR,
        )
    scene = task.draw(ax, ylim, animated)
    step_text = ax.text(
        0.02,
        0.97,
        "",
        transform=ax.transAxes,
        ha="left",
        va="top",
        size=10,
        color=_TEXT_COLOR,
        family="monospace",
        animated=animated,
    )
    return scene._replace(step_text=step_text)


def _update_scene(scene: NamedTuple, obs: np.ndarray, step: int) -> None:
    """Moves a scene's artists to ``obs`` and shows ``step``."""
    _MOVES[type(scene)](scene, obs)
    scene.step_text.set_text(f"step {step}")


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


def _write_gif(path: pathlib.Path, frame_iter: Iterator[np.ndarray], fps: float):
    from PIL import Image

    # One palette for all frames, from the first: the scene's colours do not
    # change, and Pillow's per-frame adaptive palettes are 6x slower and make
    # static pixels flicker between palette entries.
    first = Image.fromarray(next(frame_iter))
    palette = first.quantize(colors=256, method=Image.Quantize.FASTOCTREE)
    images = [
        Image.fromarray(frame).quantize(palette=palette, dither=Image.Dither.NONE)
        for frame in itertools.chain([np.asarray(first)], frame_iter)
    ]
    # Consecutive frames always differ (the step text changes), so Pillow keeps
    # one GIF frame per image.
    images[0].save(
        path,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=max(10, round(1000 / fps)),
        loop=0,
    )


def _write_mp4(path: pathlib.Path, frame_iter: Iterator[np.ndarray], fps: float):
    import imageio.v2 as imageio

    # macro_block_size=2: libx264's yuv420p needs even sides, no more.
    with imageio.get_writer(
        path, format="FFMPEG", mode="I", fps=fps, codec="libx264", macro_block_size=2
    ) as writer:
        for frame in frame_iter:
            writer.append_data(frame)


def _require_ffmpeg() -> None:
    try:
        import imageio  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError as error:
        raise RuntimeError(
            "save_animation: writing .mp4 needs imageio and imageio-ffmpeg; "
            "install them with `pip install imageio-ffmpeg` (or write a .gif)"
        ) from error


def _check_obs(
    obs: np.ndarray,
    name: str,
    expected: tuple[int | None, ...],
    task: Drawing | None = None,
) -> np.ndarray:
    task = CARTPOLE if task is None else task
    shape_ok = obs.ndim == len(expected) and all(
        e is None or s == e for s, e in zip(obs.shape, expected, strict=True)
    )
    if not shape_ok:
        dim = task.obs_dim
        want = f"(T, {dim})" if len(expected) == 2 else f"({dim},)"
        kind = "observations" if task is CARTPOLE else "feature rows"
        raise ValueError(
            f"{name} has shape {obs.shape}; expected {want} {task.name} {kind} "
            f"{task.obs_names}"
        )
    if not np.all(np.isfinite(obs)):
        raise ValueError(f"{name} contains non-finite values (nan or inf)")
    return obs


def _check_obs_sequence(
    obs_sequence: ArrayLike, task: Drawing | None = None
) -> np.ndarray:
    task = CARTPOLE if task is None else task
    dim = task.obs_dim
    try:
        array = np.asarray(obs_sequence, np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"obs_sequence must be a float array-like of shape (T, {dim})"
        ) from error
    array = _check_obs(array, "obs_sequence", (None, dim), task)
    if len(array) == 0:
        raise ValueError(
            f"obs_sequence has shape (0, {dim}); it needs at least one row"
        )
    return array


def _check_size(size: tuple[int, int]) -> tuple[int, int]:
    ok = (
        isinstance(size, tuple | list)
        and len(size) == 2
        and all(isinstance(s, int | np.integer) and s >= 16 for s in size)
    )
    if not ok:
        raise ValueError(
            f"size={size!r} must be a (width, height) pair of ints >= 16 pixels"
        )
    return int(size[0]), int(size[1])
