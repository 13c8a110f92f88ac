"""Tests for the CartPole renderer: pixels, file formats, validation, atomic writes."""

from __future__ import annotations

import importlib.util
import os
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

import qjax
from qjax.rendering import _animation, _classic_control
from qjax.rendering._render import frames, render_frame, save_animation

WIDTH, HEIGHT = 400, 300
# World x in [-2.9, 2.9] fills the frame's width.
PX_PER_METRE = WIDTH / (2 * (2.4 + 0.5))

# imageio-ffmpeg starts ffmpeg with subprocess (fork + exec), which JAX warns
# about; exec follows at once, so the warning does not apply.
FORK_WARNING = "ignore:os.fork\\(\\) was called:RuntimeWarning"

HAS_FFMPEG = (
    importlib.util.find_spec("imageio") is not None
    and importlib.util.find_spec("imageio_ffmpeg") is not None
)


def _hex_rgb(color: str) -> np.ndarray:
    return np.array([int(color[i : i + 2], 16) for i in (1, 3, 5)])


def _mask(frame: np.ndarray, color: str, tol: int = 12) -> np.ndarray:
    """Pixels within ``tol`` of ``color`` in every channel."""
    diff = np.abs(frame.astype(int) - _hex_rgb(color))
    return np.all(diff <= tol, axis=-1)


def _single(x: float = 0.0, theta: float = 0.0) -> np.ndarray:
    return frames([[x, 0.0, theta, 0.0]], size=(WIDTH, HEIGHT))[0]


@pytest.fixture(scope="module")
def episode_obs() -> np.ndarray:
    q_table = jnp.zeros((1, 1, 6, 3, 2))
    trajectory = qjax.rollout(jax.random.key(0), q_table, qjax.Config())
    return np.asarray(trajectory.obs[: int(trajectory.length) + 1])


# --- frames ------------------------------------------------------------------


def test_frames_shape_and_dtype(episode_obs):
    out = frames(episode_obs, title="greedy")
    assert out.shape == (len(episode_obs), HEIGHT, WIDTH, 3)
    assert out.dtype == np.uint8


@pytest.mark.parametrize("size", [(200, 150), (333, 217), (640, 480)])
def test_frames_size_is_width_height(size):
    out = frames(np.zeros((2, 4)), size=size)
    assert out.shape == (2, size[1], size[0], 3)


def test_frames_accepts_jax_arrays_and_lists(episode_obs):
    from_jax = frames(jnp.asarray(episode_obs))
    from_list = frames(episode_obs.tolist())
    np.testing.assert_array_equal(from_jax, from_list)


def test_pole_tip_follows_theta():
    for theta, side in [(-0.2, "left"), (0.2, "right")]:
        pole = _mask(_single(theta=theta), _classic_control._POLE_COLOR)
        rows, cols = np.nonzero(pole)
        assert len(rows) > 100, "pole not found"
        tip_col = cols[rows == rows.min()].mean()
        # sin(0.2) m of lean is ~14 px at this scale; the tip is clearly off-centre.
        expected = WIDTH / 2 + np.sin(theta) * 1.0 * PX_PER_METRE
        assert abs(tip_col - expected) < 4
        assert (tip_col < WIDTH / 2) == (side == "left")


def test_upright_pole_is_vertical_and_one_metre_long():
    pole = _mask(_single(theta=0.0), _classic_control._POLE_COLOR)
    rows, cols = np.nonzero(pole)
    assert abs(cols.mean() - WIDTH / 2) < 1.5
    # The axle circle covers the pole's foot, so the visible pole is a bit shorter.
    height_px = rows.max() - rows.min() + 1
    assert 0.9 * PX_PER_METRE < height_px < 1.05 * PX_PER_METRE


def test_mirrored_theta_gives_mirrored_pole():
    left = _mask(_single(theta=-0.2), _classic_control._POLE_COLOR)
    right = _mask(_single(theta=0.2), _classic_control._POLE_COLOR)
    overlap = np.sum(left & right[:, ::-1]) / np.sum(left)
    assert overlap > 0.8


@pytest.mark.parametrize("x", [-2.0, -0.5, 0.0, 1.0, 2.4])
def test_cart_centre_follows_x(x):
    cart = _mask(_single(x=x), _classic_control._CART_COLOR)
    _, cols = np.nonzero(cart)
    assert len(cols) > 100, "cart not found"
    assert abs(cols.mean() - (WIDTH / 2 + x * PX_PER_METRE)) < 1.5
    assert abs(cols.max() - cols.min() + 1 - 0.4 * PX_PER_METRE) < 2


def test_track_spans_the_frame():
    frame = _single(x=0.0)
    dark_rows = np.nonzero(np.all(frame < 40, axis=-1).sum(axis=1) > 0.9 * WIDTH)[0]
    assert len(dark_rows) >= 1
    cart_rows, _ = np.nonzero(_mask(frame, _classic_control._CART_COLOR))
    # The cart sits on the track.
    assert abs(cart_rows.max() - dark_rows.min()) <= 2


def test_track_limits_are_marked():
    limit = _mask(_single(x=0.0), _classic_control._LIMIT_COLOR, tol=20)
    _, cols = np.nonzero(limit)
    for x in (-2.4, 2.4):
        assert np.any(np.abs(cols - (WIDTH / 2 + x * PX_PER_METRE)) < 2)


def test_step_text_changes_between_frames():
    out = frames(np.zeros((3, 4)))
    assert not np.array_equal(out[0], out[1])
    assert not np.array_equal(out[1], out[2])
    # Only the step counter in the top-left corner differs.
    changed_rows, changed_cols = np.nonzero(np.any(out[0] != out[1], axis=-1))
    assert changed_rows.max() < HEIGHT / 4 and changed_cols.max() < WIDTH / 3


def test_title_is_drawn():
    plain = frames(np.zeros((1, 4)))[0]
    titled = frames(np.zeros((1, 4)), title="greedy policy")[0]
    rows, cols = np.nonzero(np.any(plain != titled, axis=-1))
    assert len(rows) > 0
    assert rows.max() < HEIGHT / 4
    assert abs((cols.min() + cols.max()) / 2 - WIDTH / 2) < 10


def test_frame_iterator_yields_independent_arrays():
    obs = np.array([[-1.0, 0.0, -0.2, 0.0], [1.0, 0.0, 0.2, 0.0]])
    first, second = _animation.iter_frames(
        _classic_control.CARTPOLE, obs, None, (WIDTH, HEIGHT)
    )
    assert not np.shares_memory(first, second)
    assert not np.array_equal(first, second)


def test_blitted_frames_match_full_redraws(episode_obs):
    out = frames(episode_obs[:4])
    for t in range(4):
        figure = Figure(figsize=(WIDTH / 100, HEIGHT / 100), dpi=100)
        canvas = FigureCanvasAgg(figure)
        render_frame(episode_obs[t], t, ax=figure.add_axes((0, 0, 1, 1)))
        canvas.draw()
        full = np.asarray(canvas.buffer_rgba())[..., :3]
        assert np.mean(np.any(full != out[t], axis=-1)) < 0.002


# --- render_frame --------------------------------------------------------------


def test_render_frame_new_figure():
    ax = render_frame([0.5, 0.0, 0.1, 0.0], 3, title="t")
    ax.figure.canvas.draw()
    image = np.asarray(ax.figure.canvas.buffer_rgba())
    assert image.shape == (300, 400, 4)
    texts = [text.get_text() for text in ax.texts]
    assert "step 3" in texts and "t" in texts


def test_render_frame_on_given_axes_clears_them():
    figure = Figure(figsize=(6, 3))
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    ax.plot([0, 1], [0, 1], label="old")
    assert render_frame(np.zeros(4), 0, ax=ax) is ax
    assert all(line.get_label() != "old" for line in ax.lines)
    assert ax.get_aspect() == 1.0


@pytest.mark.parametrize("obs", [np.zeros(3), np.zeros((1, 4)), np.zeros(5)])
def test_render_frame_rejects_bad_obs(obs):
    with pytest.raises(ValueError, match=r"obs has shape .*expected \(4,\)"):
        render_frame(obs, 0)


# --- save_animation -------------------------------------------------------------


def test_gif_has_one_frame_per_row_and_loops(tmp_path, episode_obs):
    path = save_animation(tmp_path / "episode.gif", episode_obs, fps=50)
    assert path == tmp_path / "episode.gif"
    with Image.open(path) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == len(episode_obs)
        assert gif.size == (WIDTH, HEIGHT)
        assert gif.info["loop"] == 0
        assert gif.info["duration"] == 20
    assert os.listdir(tmp_path) == ["episode.gif"]


def test_gif_frames_match_rendered_frames(tmp_path, episode_obs):
    path = save_animation(tmp_path / "episode.gif", episode_obs[:3], title="x")
    expected = frames(episode_obs[:3], title="x")
    with Image.open(path) as gif:
        for t in range(3):
            gif.seek(t)
            decoded = np.asarray(gif.convert("RGB"), dtype=int)
            # GIF quantizes to a 256-colour palette.
            assert np.mean(np.abs(decoded - expected[t])) < 3


def test_single_row_gif(tmp_path):
    path = save_animation(tmp_path / "one.gif", [[0.0, 0.0, 0.0, 0.0]])
    with Image.open(path) as gif:
        assert gif.n_frames == 1


def test_str_path_and_upper_case_suffix(tmp_path):
    path = save_animation(str(tmp_path / "EP.GIF"), np.zeros((2, 4)))
    assert path == tmp_path / "EP.GIF"
    with Image.open(path) as gif:
        assert gif.n_frames == 2


@pytest.mark.filterwarnings(FORK_WARNING)
@pytest.mark.skipif(not HAS_FFMPEG, reason="imageio-ffmpeg is not installed")
def test_mp4_has_one_frame_per_row(tmp_path, episode_obs):
    import imageio.v3 as iio

    path = save_animation(tmp_path / "episode.mp4", episode_obs, fps=50)
    decoded = list(iio.imiter(path, plugin="FFMPEG"))
    assert len(decoded) == len(episode_obs)
    assert decoded[0].shape == (HEIGHT, WIDTH, 3)
    assert iio.immeta(path, plugin="FFMPEG")["fps"] == pytest.approx(50)
    assert os.listdir(tmp_path) == ["episode.mp4"]


def test_mp4_without_ffmpeg_raises_runtime_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(RuntimeError, match="pip install imageio-ffmpeg"):
        save_animation(tmp_path / "episode.mp4", np.zeros((2, 4)))
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("name", ["episode.png", "episode", "episode.gif.bak"])
def test_bad_suffix_raises(tmp_path, name):
    with pytest.raises(ValueError, match=r"suffix .*allowed suffixes are .gif, .mp4"):
        save_animation(tmp_path / name, np.zeros((2, 4)))
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize(
    "obs_sequence",
    [np.zeros((5, 3)), np.zeros(4), np.zeros((2, 5, 4)), np.float32(1.0)],
    ids=["wrong-dim", "1d", "3d", "scalar"],
)
def test_bad_shapes_raise(tmp_path, obs_sequence):
    match = r"obs_sequence has shape .*expected \(T, 4\)"
    with pytest.raises(ValueError, match=match):
        frames(obs_sequence)
    with pytest.raises(ValueError, match=match):
        save_animation(tmp_path / "x.gif", obs_sequence)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("obs_sequence", [np.zeros((0, 4)), []])
def test_empty_sequence_raises(tmp_path, obs_sequence):
    with pytest.raises(ValueError, match="obs_sequence"):
        frames(obs_sequence)
    with pytest.raises(ValueError, match="obs_sequence"):
        save_animation(tmp_path / "x.gif", obs_sequence)


def test_non_finite_and_ragged_raise():
    with pytest.raises(ValueError, match="non-finite"):
        frames([[0.0, 0.0, np.nan, 0.0]])
    with pytest.raises(ValueError, match="obs_sequence"):
        frames([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0]])


def test_fps_may_be_a_numpy_or_jax_scalar(tmp_path, episode_obs):
    for fps in (np.float32(50), np.int64(50), jnp.float32(50)):
        path = save_animation(tmp_path / "episode.gif", episode_obs[:3], fps=fps)
        with Image.open(path) as gif:
            assert gif.info["duration"] == 20


@pytest.mark.parametrize("fps", [0, -5, float("nan"), "50", True])
def test_bad_fps_raises(tmp_path, fps):
    with pytest.raises(ValueError, match="fps"):
        save_animation(tmp_path / "x.gif", np.zeros((2, 4)), fps=fps)


@pytest.mark.parametrize("size", [(400,), (400, 0), (400.0, 300), "400x300"])
def test_bad_size_raises(size):
    with pytest.raises(ValueError, match="size"):
        frames(np.zeros((2, 4)), size=size)


# --- atomic writes --------------------------------------------------------------


def _fail_on_third_frame(monkeypatch):
    update = _animation.update_scene
    calls = []

    def failing(scene, obs, step):
        calls.append(step)
        if len(calls) == 3:
            raise KeyboardInterrupt("simulated interruption")
        update(scene, obs, step)

    monkeypatch.setattr(_animation, "update_scene", failing)
    return calls


@pytest.mark.filterwarnings(FORK_WARNING)
@pytest.mark.parametrize(
    "suffix",
    [
        ".gif",
        pytest.param(
            ".mp4", marks=pytest.mark.skipif(not HAS_FFMPEG, reason="no ffmpeg")
        ),
    ],
)
def test_failed_render_keeps_existing_file(tmp_path, monkeypatch, suffix):
    path = tmp_path / f"episode{suffix}"
    path.write_bytes(b"previous animation")
    calls = _fail_on_third_frame(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        save_animation(path, np.zeros((10, 4)))
    assert len(calls) == 3
    assert path.read_bytes() == b"previous animation"
    assert os.listdir(tmp_path) == [path.name]


def test_failed_render_leaves_no_file(tmp_path, monkeypatch):
    _fail_on_third_frame(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        save_animation(tmp_path / "episode.gif", np.zeros((10, 4)))
    assert os.listdir(tmp_path) == []


def test_success_replaces_existing_file(tmp_path):
    path = tmp_path / "episode.gif"
    path.write_bytes(b"previous animation")
    save_animation(path, np.zeros((4, 4)))
    with Image.open(path) as gif:
        assert gif.n_frames == 4
    assert os.listdir(tmp_path) == ["episode.gif"]


@pytest.mark.skipif(os.name != "posix", reason="POSIX permissions")
def test_written_file_has_umask_permissions(tmp_path):
    mask = os.umask(0o022)
    try:
        path = save_animation(tmp_path / "episode.gif", np.zeros((2, 4)))
    finally:
        os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o644


def test_missing_directory_raises_and_creates_nothing(tmp_path):
    with pytest.raises(FileNotFoundError):
        save_animation(tmp_path / "missing" / "episode.gif", np.zeros((2, 4)))
    assert os.listdir(tmp_path) == []


# --- MountainCar, Acrobot and Pendulum ---------------------------------------------

NEW_ENV_IDS = ("MountainCar-v0", "Acrobot-v1", "Pendulum-v1")


def _env_single(env_id: str, obs) -> np.ndarray:
    return frames([obs], env=env_id, size=(WIDTH, HEIGHT))[0]


def _to_pixel(env_id: str, xy) -> np.ndarray:
    """World ``(x, y)`` to frame ``(column, row)`` for the default frame size."""
    drawing = qjax.rendering.drawing_of(qjax.envs.env_adapter(env_id))
    (x0, x1), (y0, y1) = drawing.limits(HEIGHT / WIDTH)
    x, y = xy
    return np.array([(x - x0) / (x1 - x0) * WIDTH, (y1 - y) / (y1 - y0) * HEIGHT])


def _centroid(mask: np.ndarray) -> np.ndarray:
    rows, cols = np.nonzero(mask)
    assert len(rows) > 20, "shape not found"
    return np.array([cols.mean(), rows.mean()])


def _far_end(mask: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """The pixel of ``mask`` farthest from ``origin`` (column, row)."""
    rows, cols = np.nonzero(mask)
    points = np.stack([cols, rows], axis=1)
    return points[np.argmax(np.linalg.norm(points - origin, axis=1))]


def test_render_tasks_are_qjax_envs():
    drawn = {e for e in qjax.registered_envs() if qjax.envs.env_adapter(e).drawing}
    assert {"CartPole-v0", "CartPole-v1", *NEW_ENV_IDS} <= drawn


@pytest.mark.parametrize("env_id", NEW_ENV_IDS)
def test_new_env_frames_shape_and_step_text(env_id):
    dim = qjax.envs.env_adapter(env_id).obs_dim
    out = frames(np.zeros((3, dim)), env=env_id, title=env_id)
    assert out.shape == (3, HEIGHT, WIDTH, 3) and out.dtype == np.uint8
    changed_rows, changed_cols = np.nonzero(np.any(out[0] != out[1], axis=-1))
    # Same features: only the step counter in the top-left corner differs.
    assert len(changed_rows) > 0
    assert changed_rows.max() < HEIGHT / 4 and changed_cols.max() < WIDTH / 3


@pytest.mark.parametrize("x", [-1.1, -0.5, 0.0, 0.45])
def test_mountain_car_sits_on_the_hill_at_its_position(x):
    frame = _env_single("MountainCar-v0", [x, 0.0])
    car = _centroid(_mask(frame, _classic_control._CART_COLOR))
    ground = _to_pixel(
        "MountainCar-v0", (x, float(_classic_control._mountain_car_height(x)))
    )
    # The car body is centred above its ground point: within its own size,
    # along the hill's normal.
    assert np.linalg.norm(car - ground) < 0.12 * WIDTH / 1.96
    assert car[1] < ground[1]  # above the hill (rows grow downwards)
    slope = 1.35 * np.cos(3 * x)
    normal = np.array([-slope, 1.0]) / np.hypot(slope, 1.0)
    offset = (car - ground) * np.array([1, -1])  # to world orientation
    assert offset @ normal > 0.9 * np.linalg.norm(offset)


def test_mountain_car_draws_the_hill_and_the_flag():
    frame = _env_single("MountainCar-v0", [-0.5, 0.0])
    for x in (-1.2, -np.pi / 6, 0.0, 0.5):
        col, row = _to_pixel(
            "MountainCar-v0", (x, float(_classic_control._mountain_car_height(x)))
        )
        near = frame[int(row) - 3 : int(row) + 4, max(int(col) - 3, 0) : int(col) + 4]
        assert np.any(np.all(near < 60, axis=-1)), f"no hill line at x={x}"
    flag = _centroid(_mask(frame, _classic_control._FLAG_COLOR))
    goal = _to_pixel(
        "MountainCar-v0", (0.5, float(_classic_control._mountain_car_height(0.5)))
    )
    assert flag[1] < goal[1] and abs(flag[0] - goal[0]) < 20


def test_mountain_car_moves_right_and_up_towards_the_goal():
    valley = _centroid(
        _mask(_env_single("MountainCar-v0", [-0.5, 0.0]), _classic_control._CART_COLOR)
    )
    near_goal = _centroid(
        _mask(_env_single("MountainCar-v0", [0.4, 0.0]), _classic_control._CART_COLOR)
    )
    assert near_goal[0] > valley[0] + 100
    assert near_goal[1] < valley[1] - 50


@pytest.mark.parametrize(
    ("theta1", "theta2"),
    [(0.0, 0.0), (np.pi, 0.0), (np.pi / 2, 0.0), (1.0, 0.8), (-2.0, 1.5)],
)
def test_acrobot_links_follow_the_angles(theta1, theta2):
    frame = _env_single("Acrobot-v1", [theta1, theta2, 0.0, 0.0])
    pivot = _to_pixel("Acrobot-v1", (0.0, 0.0))
    joint_world, tip_world = _classic_control._acrobot_points([theta1, theta2])
    np.testing.assert_allclose(joint_world, [np.sin(theta1), -np.cos(theta1)])
    tip = _to_pixel("Acrobot-v1", tip_world)
    links = _mask(frame, _classic_control._LINK_COLOR)
    # The farthest link pixel from the pivot is the tip (up to the link's width).
    assert np.linalg.norm(_far_end(links, pivot) - tip) < 6
    # The joint circle sits at the end of the first link.
    joints = _mask(frame, _classic_control._JOINT_COLOR)
    joint = _to_pixel("Acrobot-v1", joint_world)
    rows, cols = np.nonzero(joints)
    near_joint = np.hypot(cols - joint[0], rows - joint[1]) < 10
    assert near_joint.sum() > 20


def test_acrobot_goal_line_is_one_link_above_the_pivot():
    frame = _env_single("Acrobot-v1", [0.0, 0.0, 0.0, 0.0])
    _, row = _to_pixel("Acrobot-v1", (0.0, 1.0))
    dark = np.all(frame < 60, axis=-1)
    line_rows = np.nonzero(dark.sum(axis=1) > WIDTH / 2)[0]
    assert len(line_rows) >= 1 and np.abs(line_rows - row).min() <= 1.5


@pytest.mark.parametrize("theta", [0.0, np.pi / 2, -np.pi / 2, np.pi, 0.7, -2.5])
def test_pendulum_rod_follows_the_angle(theta):
    frame = _env_single("Pendulum-v1", [theta, 0.0])
    pivot = _to_pixel("Pendulum-v1", (0.0, 0.0))
    rod = _mask(frame, _classic_control._ROD_COLOR)
    end = _far_end(rod, pivot)
    # The rod's far end: one rod length along (-sin theta, cos theta), plus the
    # rounded end's radius.
    direction = np.array([-np.sin(theta), np.cos(theta)])
    expected = _to_pixel("Pendulum-v1", (1.1 * direction[0], 1.1 * direction[1]))
    assert np.linalg.norm(end - expected) < 4


def test_pendulum_angle_wraps():
    np.testing.assert_array_equal(
        _env_single("Pendulum-v1", [0.5, 0.0]),
        _env_single("Pendulum-v1", [0.5 + 2 * np.pi, 0.0]),
    )


@pytest.mark.parametrize("env_id", NEW_ENV_IDS)
def test_new_env_blitted_frames_match_full_redraws(env_id):
    dim = qjax.envs.env_adapter(env_id).obs_dim
    obs = np.random.default_rng(0).uniform(-1, 1, size=(3, dim))
    out = frames(obs, env=env_id)
    for t in range(3):
        figure = Figure(figsize=(WIDTH / 100, HEIGHT / 100), dpi=100)
        canvas = FigureCanvasAgg(figure)
        ax = render_frame(obs[t], t, env=env_id, ax=figure.add_axes((0, 0, 1, 1)))
        assert ax.get_aspect() == 1.0
        canvas.draw()
        full = np.asarray(canvas.buffer_rgba())[..., :3]
        assert np.mean(np.any(full != out[t], axis=-1)) < 0.002


@pytest.mark.parametrize("env_id", NEW_ENV_IDS)
def test_new_env_gif_from_a_rollout(tmp_path, env_id):
    config = qjax.Config(
        env_id=env_id, buckets=(1,) * qjax.envs.env_adapter(env_id).obs_dim
    )
    q_table = jnp.zeros(config.buckets + (config.num_actions,))
    trajectory = qjax.rollout(jax.random.key(0), q_table, config)
    obs = np.asarray(trajectory.obs[:12])
    path = save_animation(tmp_path / "episode.gif", obs, env=env_id)
    with Image.open(path) as gif:
        assert gif.n_frames == 12
        assert gif.size == (WIDTH, HEIGHT)
        # Gym's render_fps for the task when fps is not given (GIF stores
        # delays in 10 ms units).
        fps = {"MountainCar-v0": 30, "Acrobot-v1": 15, "Pendulum-v1": 30}[env_id]
        assert abs(gif.info["duration"] - 1000 / fps) <= 10


def test_cartpole_default_fps_is_real_time(tmp_path):
    path = save_animation(tmp_path / "episode.gif", np.zeros((2, 4)))
    with Image.open(path) as gif:
        assert gif.info["duration"] == 20


@pytest.mark.parametrize(
    ("env_id", "shape", "want"),
    [
        ("MountainCar-v0", (3, 4), r"\(T, 2\) MountainCar feature rows"),
        ("Acrobot-v1", (3, 2), r"\(T, 4\) Acrobot feature rows"),
        ("Pendulum-v1", (3, 3), r"\(T, 2\) Pendulum feature rows"),
    ],
)
def test_new_env_bad_shapes_raise(tmp_path, env_id, shape, want):
    with pytest.raises(ValueError, match=r"obs_sequence has shape .*expected " + want):
        frames(np.zeros(shape), env=env_id)
    with pytest.raises(ValueError, match=r"obs has shape"):
        render_frame(np.zeros(shape[1]), 0, env=env_id)
    with pytest.raises(ValueError, match="obs_sequence"):
        save_animation(tmp_path / "x.gif", np.zeros(shape), env=env_id)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize(
    ("env", "want"),
    [
        ("MountainCar-v1", "env_id='MountainCar-v1' is not registered; registered:"),
        ("cartpole", "env_id='cartpole' is not registered; registered: CartPole-v0"),
        (None, "env=None must be a qjax.Config, a qjax.envs.EnvAdapter or a"),
    ],
)
def test_unknown_task_raises(tmp_path, env, want):
    with pytest.raises(ValueError, match="frames: " + want):
        frames(np.zeros((2, 4)), env=env)
    with pytest.raises(ValueError, match="render_frame: " + want):
        render_frame(np.zeros(4), 0, env=env)
    with pytest.raises(ValueError, match="save_animation: " + want):
        save_animation(tmp_path / "x.gif", np.zeros((2, 4)), env=env)
    assert os.listdir(tmp_path) == []


def test_a_task_without_drawing_says_which_can_be_drawn(tmp_path):
    assert qjax.envs.env_adapter("Blackjack-v1").drawing is None
    with pytest.raises(
        ValueError, match="frames: Blackjack-v1 has no drawing.*CartPole-v0"
    ):
        frames(np.zeros((2, 1)), env="Blackjack-v1")
    with pytest.raises(ValueError, match="has no drawing"):
        save_animation(tmp_path / "x.gif", np.zeros((2, 1)), env="Blackjack-v1")
    assert os.listdir(tmp_path) == []
