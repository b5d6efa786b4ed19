"""Animations of a simulated climb, side view: MuJoCo's renderer, or matplotlib without OpenGL.

``renderer="mujoco"`` draws each frame with MuJoCo's offscreen renderer (needs an
OpenGL context: EGL or OSMesa, chosen by MuJoCo's ``MUJOCO_GL`` variable);
``"matplotlib"`` draws the robot's links, wheels (with a spoke, to show them turn) and
the terrain from the simulated states, with MuJoCo's kinematics and no OpenGL; ``"auto"``
tries MuJoCo and falls back to matplotlib. GIFs are written with Pillow, MP4s with
ffmpeg (which must be on the PATH). Short climbs play in slow motion so that every
animation lasts at least :data:`MIN_PLAYBACK_S`.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.simulation.result import ClimbResult
from admissible_energy.dynamics.simulation.robot import WHEELS, SimRobot

from admissible_energy.studies.infra.atomic import output_file, write_with

if TYPE_CHECKING:
    import mujoco  # at run time imported where used, after the simulation package has checked MUJOCO_GL

RENDERERS = ("auto", "mujoco", "matplotlib")
FORMATS = (".gif", ".mp4")
FPS = 20
MIN_PLAYBACK_S = 3.0
MAX_FRAMES = 100
SIZE_PX = (640, 360)


@dataclass(frozen=True)
class Camera:
    """MuJoCo's side view: its distance from the centre of mass it follows, m, and the
    height it looks at, m (``follow_height``: the centre of mass's own height, so that a
    robot high on the slope stays in view)."""

    distance_m: float = 1.3
    height_m: float = 0.15
    follow_height: bool = False


def check_animation_path(path: str, renderer: str) -> Path:
    """The animation file, checked before a simulation runs (format, renderer, ffmpeg for
    MP4), then its folder created and checked writable (:func:`studies.infra.atomic.output_file`),
    so that a bad destination fails at once and not after the rendering.

    Raises
    ------
    InputError
        Naming ``--animate`` (or ``--renderer``), the value and what is allowed.
    """
    target = Path(path)
    if target.suffix.lower() not in FORMATS:
        raise InputError(f"--animate {path!r} must end in {' or '.join(FORMATS)}")
    if renderer not in RENDERERS:
        raise InputError(f"--renderer is {renderer!r}; allowed: {', '.join(RENDERERS)}")
    if target.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise InputError(f"--animate {path!r}: writing MP4 needs ffmpeg on the PATH; write a .gif instead")
    return output_file(target, "--animate")


def frame_indices(result: ClimbResult, max_frames: int = MAX_FRAMES) -> tuple[np.ndarray, float]:
    """Recorded steps to draw and the slow-motion factor (playback time over simulated time)."""
    n = len(result.recording)
    duration = max(result.recording.t[-1], result.recording.dt)
    slow = max(1.0, MIN_PLAYBACK_S / duration)
    count = int(min(max_frames, max(2, round(duration * slow * FPS))))
    return np.unique(np.linspace(0, n - 1, count).round().astype(int)), slow


def write_animation(robot: SimRobot, result: ClimbResult, path: str | Path, renderer: str = "auto",
                    max_frames: int = MAX_FRAMES) -> str:
    """Write the climb's animation to ``path`` (at most ``max_frames`` frames); returns the renderer used."""
    frames_at, slow = frame_indices(result, max_frames)
    frames, used = render_frames(robot, result, frames_at, renderer, slow=slow)
    write_with(path, lambda tmp: _write_frames(frames, tmp, Path(path).suffix.lower()), "--animate")
    return used


def render_frames(robot: SimRobot, result: ClimbResult, steps: np.ndarray, renderer: str = "auto",
                  size_px: tuple[int, int] = SIZE_PX, camera: Camera | None = None,
                  slow: float = 1.0) -> tuple[list[np.ndarray], str]:
    """Side views of the recorded ``steps``, shape (height, width, 3) each, and the renderer
    that drew them: MuJoCo's where ``renderer`` is ``"mujoco"`` (an error if it is not
    available) or ``"auto"`` (matplotlib where it is not), else matplotlib."""
    if renderer in ("auto", "mujoco"):
        try:
            return _mujoco_frames(robot, result, steps, size_px, camera or Camera()), "mujoco"
        except Exception as exc:  # no OpenGL context: the documented fallback, or the chosen renderer failed
            if renderer == "mujoco":
                raise InputError(f"MuJoCo's renderer is not available here ({exc}); use --renderer matplotlib") \
                    from None
    return _matplotlib_frames(robot, result, steps, slow, size_px), "matplotlib"


def _label(result: ClimbResult, t: float, slow: float) -> str:
    speed = f"   x{slow:.0f} slow motion" if slow > 1.5 else ""
    return (f"{result.drive}, {result.joints} joints, {result.angle_deg:g} deg slope   t = {t * 1e3:6.1f} ms"
            f"{speed}")


def _mujoco_frames(robot: SimRobot, result: ClimbResult, steps: np.ndarray, size_px: tuple[int, int],
                   camera: Camera) -> list[np.ndarray]:
    import mujoco

    width, height = size_px
    renderer = mujoco.Renderer(robot.model, height, width)
    data = mujoco.MjData(robot.model)
    view = mujoco.MjvCamera()
    view.azimuth, view.elevation, view.distance = 90.0, -5.0, camera.distance_m
    frames = []
    try:
        for k in steps:
            data.qpos[:] = result.recording.qpos[k]
            mujoco.mj_forward(robot.model, data)
            com = result.recording.com[k]
            view.lookat[:] = [com[0], 0.0, com[2] if camera.follow_height else camera.height_m]
            renderer.update_scene(data, view)
            frames.append(renderer.render().copy())
    finally:
        renderer.close()
    return frames


def _matplotlib_frames(robot: SimRobot, result: ClimbResult, steps: np.ndarray, slow: float,
                       size_px: tuple[int, int] = SIZE_PX) -> list[np.ndarray]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mujoco

    m = robot.model
    data = mujoco.MjData(m)
    fig, ax = plt.subplots(figsize=(size_px[0] / 100, size_px[1] / 100), dpi=100)
    frames = []
    try:
        for k in steps:
            data.qpos[:] = result.recording.qpos[k]
            mujoco.mj_kinematics(m, data)
            mujoco.mj_comPos(m, data)
            ax.clear()
            _draw(ax, robot, data, result, float(result.recording.com[k, 0]))
            ax.set_title(_label(result, float(result.recording.t[k]), slow), fontsize=9)
            fig.canvas.draw()
            frames.append(np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy())
    finally:
        plt.close(fig)
    return frames


def _draw(ax, robot: SimRobot, data: mujoco.MjData, result: ClimbResult, centre_x: float) -> None:
    """The left side of the robot and the terrain, in the x-z plane."""
    from matplotlib.patches import Circle, Polygon

    m, p = robot.model, robot.platform
    foot, angle = result.slope_foot_x_m, math.radians(result.angle_deg)
    span = (centre_x - 0.6, centre_x + 0.6)
    top = max(span[1], foot) + 0.1
    ax.fill([foot, top, top], [0.0, (top - foot) * math.tan(angle), 0.0], color="0.85", zorder=0)
    ax.plot([span[0] - 1, top], [0, 0], color="0.3", lw=1)
    body = m.body("body").id
    box = m.geom("body_box")
    half, centre = box.size, box.pos
    corners = np.array([[sx * half[0], 0.0, sz * half[2]] for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))]) + centre
    world = data.xpos[body] + corners @ data.xmat[body].reshape(3, 3).T
    ax.add_patch(Polygon(world[:, [0, 2]], closed=True, color="tab:blue", alpha=0.4, zorder=2))
    for wheel in (w for w in WHEELS if w.endswith("left")):
        chain = np.array([data.xpos[m.body(f"{wheel}_{part}_link").id] for part in ("upper", "lower", "wheel")])
        ax.plot(chain[:, 0], chain[:, 2], "-o", color="tab:orange", lw=3, ms=3, zorder=3)
        radius = p.parameters[f"{wheel.split('_')[0]}.wheel.radius_m"]
        centre_w = chain[-1][[0, 2]]
        ax.add_patch(Circle(tuple(centre_w), radius, fill=False, color="k", lw=1.5, zorder=4))
        spoke = data.xmat[m.body(f"{wheel}_wheel_link").id].reshape(3, 3)[:, 0][[0, 2]] * radius
        ax.plot(*np.transpose([centre_w, centre_w + spoke]), color="k", lw=1, zorder=4)
    com = data.subtree_com[body]
    ax.plot(com[0], com[2], marker="P", color="k", ms=8, zorder=5)
    ax.set_xlim(*span)
    ax.set_ylim(-0.03, 0.45)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")


def _write_frames(frames: list[np.ndarray], path: Path, suffix: str) -> None:
    if suffix == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / FPS), loop=0)
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter

    fig = plt.figure(figsize=(frames[0].shape[1] / 100, frames[0].shape[0] / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.axis("off")
    image = ax.imshow(frames[0])
    writer = FFMpegWriter(fps=FPS)
    with writer.saving(fig, str(path), dpi=100):
        for frame in frames:
            image.set_data(frame)
            writer.grab_frame()
    plt.close(fig)
