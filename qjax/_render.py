"""CartPole pictures and animations of observation sequences, drawn with matplotlib.

The scene follows Gym's CartPole renderer: a track spanning the termination
limits ``x = +-2.4``, a cart centred at ``obs[0]`` and a pole of full length
``2 * 0.5`` hinged on the cart's top at angle ``obs[2]`` from upright (positive
leans right). Everything is drawn in world units on equal-aspect axes, so the
angles on screen are the physical ones.

Only the Agg canvas is used (no pyplot, no display). matplotlib and Pillow are
imported when a function first needs them, so ``import qjax`` works without
them; MP4 output also needs ``imageio`` and ``imageio-ffmpeg``.
"""

from __future__ import annotations

import itertools
import os
import pathlib
import secrets
from collections.abc import Iterator
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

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

_BACKGROUND = "#ffffff"
_GROUND_COLOR = "#eef0f2"
_TRACK_COLOR = "#000000"
_LIMIT_COLOR = "#c0392b"
_CART_COLOR = "#2c3e50"
_POLE_COLOR = "#ca9865"  # Gym's (202, 152, 101).
_AXLE_COLOR = "#8184cb"  # Gym's (129, 132, 203).
_TEXT_COLOR = "#333333"

_DPI = 100
_SUFFIXES = (".gif", ".mp4")
_OBS_DIM = 4


class _Scene(NamedTuple):
    """The matplotlib artists of one CartPole picture; frames only move them."""

    ax: Axes
    cart: Rectangle
    pole: Polygon
    axle: Circle
    step_text: Text


def render_frame(
    obs: ArrayLike,
    step: int,
    *,
    ax: Axes | None = None,
    title: str | None = None,
) -> Axes:
    """Draws one CartPole observation on matplotlib axes.

    Args:
      obs: float ``(4,)`` CartPole observation ``(x, x_dot, theta, theta_dot)``;
        only ``x`` (metres) and ``theta`` (radians, 0 upright, positive leans
        right) are drawn.
      step: the time step shown in the picture's corner.
      ax: axes to draw on; they are cleared, their limits set and their aspect
        made equal. ``None`` draws on a new 400x300 px Agg figure.
      title: optional text shown at the top, e.g. the policy's name.

    Returns:
      The axes drawn on (``ax.figure`` is the figure).

    Example:
      >>> import qjax
      >>> ax = qjax.render_frame([0.5, 0.0, 0.1, 0.0], 12, title="greedy")
      >>> ax.figure.savefig("frame.png")  # doctest: +SKIP
    """
    obs = _check_obs(np.asarray(obs, np.float64), "obs", (_OBS_DIM,))
    if ax is None:
        ax = _new_figure((400, 300))
    else:
        ax.clear()
    # Fit the world to the axes' box so that equal aspect leaves no empty band.
    width, height = ax.figure.get_size_inches() * ax.get_position().size
    aspect = height / width
    scene = _draw_scene(ax, aspect=aspect, title=title, animated=False)
    _update_scene(scene, obs, int(step))
    return ax


def frames(
    obs_sequence: ArrayLike,
    *,
    title: str | None = None,
    size: tuple[int, int] = (400, 300),
) -> np.ndarray:
    """Renders each observation of an episode to an RGB image.

    One figure is drawn once; each frame only moves the cart, the pole and the
    step text and blits them over the cached background.

    Args:
      obs_sequence: float ``(T, 4)`` CartPole observations, e.g.
        ``trajectory.obs[: trajectory.length + 1]`` from :func:`~qjax.rollout`.
        Row ``t`` is shown as step ``t``.
      title: optional text shown at the top of every frame.
      size: ``(width, height)`` of each frame in pixels.

    Returns:
      uint8 ``(T, height, width, 3)`` RGB frames.

    Example:
      >>> import qjax
      >>> qjax.frames([[0.0, 0.0, 0.1, 0.0]] * 3, size=(200, 150)).shape
      (3, 150, 200, 3)
    """
    obs_sequence = _check_obs_sequence(obs_sequence)
    width, height = _check_size(size)
    out = np.empty((len(obs_sequence), height, width, 3), np.uint8)
    for t, frame in enumerate(_iter_frames(obs_sequence, title, (width, height))):
        out[t] = frame
    return out


def save_animation(
    path: str | os.PathLike[str],
    obs_sequence: ArrayLike,
    *,
    fps: float = 50,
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
      obs_sequence: float ``(T, 4)`` CartPole observations, one frame per row.
      fps: frames per second; CartPole's time step is 0.02 s, so 50 is real
        time. GIF stores delays in 10 ms units and browsers slow delays below
        20 ms, so GIFs play at most at 50 fps.
      title: optional text shown at the top of every frame.
      size: ``(width, height)`` of each frame in pixels; MP4 (yuv420p) rounds
        odd sides up to even ones.

    Returns:
      The path written.

    Raises:
      ValueError: for an unsupported suffix, a bad ``obs_sequence``, ``fps`` or
        ``size``.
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
    obs_sequence = _check_obs_sequence(obs_sequence)
    size = _check_size(size)
    if not isinstance(fps, int | float) or not np.isfinite(fps) or fps <= 0:
        raise ValueError(f"save_animation: fps={fps!r} must be a positive number")
    write = _write_gif if suffix == ".gif" else _write_mp4
    if suffix == ".mp4":
        _require_ffmpeg()

    tmp = _create_temp(path)
    try:
        write(tmp, _iter_frames(obs_sequence, title, size), fps)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _iter_frames(
    obs_sequence: np.ndarray, title: str | None, size: tuple[int, int]
) -> Iterator[np.ndarray]:
    """Yields uint8 ``(H, W, 3)`` frames, blitting the moving artists."""
    width, height = size
    ax = _new_figure(size)
    scene = _draw_scene(ax, aspect=height / width, title=title, animated=True)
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


def _draw_scene(
    ax: Axes, *, aspect: float, title: str | None, animated: bool
) -> _Scene:
    """Draws the static track and creates the moving artists on ``ax``."""
    from matplotlib import patches

    half_width = _X_THRESHOLD + _MARGIN
    half_height = half_width * aspect
    ax.set_xlim(-half_width, half_width)
    ax.set_ylim(_Y_CENTRE - half_height, _Y_CENTRE + half_height)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.figure.set_facecolor(_BACKGROUND)

    ax.axhspan(_Y_CENTRE - half_height, 0.0, color=_GROUND_COLOR, lw=0)
    ax.plot([-half_width, half_width], [0.0, 0.0], color=_TRACK_COLOR, lw=1.5)
    for x in (-_X_THRESHOLD, _X_THRESHOLD):
        ax.plot([x, x], [-0.12, 0.12], color=_LIMIT_COLOR, lw=2.0)
        ax.text(
            x, -0.16, f"{x:+.1f}", color=_LIMIT_COLOR, ha="center", va="top", size=8
        )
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
    for patch in (cart, pole, axle):
        ax.add_patch(patch)
    return _Scene(ax, cart, pole, axle, step_text)


def _update_scene(scene: _Scene, obs: np.ndarray, step: int) -> None:
    """Moves the cart and pole to ``obs`` and shows ``step``."""
    x, theta = float(obs[0]), float(obs[2])
    scene.cart.set_xy((x - _CART_WIDTH / 2, 0.0))
    hinge = np.array([x, _CART_HEIGHT])
    along = np.array([np.sin(theta), np.cos(theta)])
    across = np.array([along[1], -along[0]]) * (_POLE_WIDTH / 2)
    tip = hinge + _POLE_LENGTH * along
    scene.pole.set_xy(
        np.stack([hinge - across, hinge + across, tip + across, tip - across])
    )
    scene.axle.set_center(tuple(hinge))
    scene.step_text.set_text(f"step {step}")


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


def _create_temp(path: pathlib.Path) -> pathlib.Path:
    """Creates an empty, hidden sibling of ``path`` with the same suffix."""
    while True:
        tmp = path.with_name(f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}")
        try:
            # O_EXCL: never clobber; mode 0o666 lets the umask apply as for open().
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return tmp


def _check_obs(
    obs: np.ndarray, name: str, expected: tuple[int | None, ...]
) -> np.ndarray:
    shape_ok = obs.ndim == len(expected) and all(
        e is None or s == e for s, e in zip(obs.shape, expected, strict=True)
    )
    if not shape_ok:
        want = "(T, 4)" if len(expected) == 2 else "(4,)"
        raise ValueError(
            f"{name} has shape {obs.shape}; expected {want} CartPole observations "
            "(x, x_dot, theta, theta_dot)"
        )
    if not np.all(np.isfinite(obs)):
        raise ValueError(f"{name} contains non-finite values (nan or inf)")
    return obs


def _check_obs_sequence(obs_sequence: ArrayLike) -> np.ndarray:
    try:
        array = np.asarray(obs_sequence, np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(
            "obs_sequence must be a float array-like of shape (T, 4)"
        ) from error
    array = _check_obs(array, "obs_sequence", (None, _OBS_DIM))
    if len(array) == 0:
        raise ValueError("obs_sequence has shape (0, 4); it needs at least one row")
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
