"""Offscreen renders of recorded episodes: single frames, time-lapses (paper Fig. 6), videos.

The physics model has no visual meshes (they cost load time and do not change the dynamics), so
renders use a second MuJoCo model built from the same URDF with the meshes kept, and replay the
recorded configurations on it. Offscreen OpenGL: the user's ``MUJOCO_GL`` if set, else EGL or
OSMesa, chosen when the first renderer is built (Debian packages ``libegl1`` or ``libosmesa6``).
Videos are encoded by the ffmpeg that the ``imageio-ffmpeg`` wheel bundles, through ``imageio``
(the ``video`` extra, ``pip install 'mtof-gym[video]'``), never by a system ffmpeg.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from mtof_gym.errors import InvalidArgument, RenderUnavailable, VideoUnavailable
from mtof_gym.robots.robot_files import load_robot
from mtof_gym.robots.scene import build_mujoco_model
from mtof_gym.robots.urdf import clean_urdf

__all__ = [
    "RenderUnavailable",
    "Renderer",
    "VideoUnavailable",
    "check_video_encoder",
    "timelapse",
    "write_video",
]


@functools.lru_cache(maxsize=2)
def _visual_model(robot: str, markers: tuple) -> mujoco.MjModel:
    spec = load_robot(robot)
    urdf, _ = clean_urdf(spec, keep_visual=True)
    model = build_mujoco_model(
        urdf,
        base=spec.base,
        sites=spec.site_frames,
        markers={name: np.array(p) for name, p in markers},
    )
    # Offscreen framebuffer large enough for full-HD frames (MuJoCo's default is 640 x 480).
    model.vis.global_.offwidth, model.vis.global_.offheight = 1920, 1080
    model.vis.headlight.ambient[:] = 0.35
    model.vis.headlight.diffuse[:] = 0.6
    return model


def _ensure_offscreen_backend() -> str:
    """Name of MuJoCo's GL backend module, switched to EGL or OSMesa if it chose GLFW headless.

    Called only when a render is requested. A ``MUJOCO_GL`` of the user's always wins: then
    nothing is patched. Without it, MuJoCo picked its windowed GLFW backend when it was first
    imported; with no display, the offscreen context class the renderer instantiates is swapped
    for EGL's, else OSMesa's (Debian: libegl1, libosmesa6).
    """
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # older MuJoCo layout: nothing to patch, report what it has
        return getattr(mujoco, "GLContext", object).__module__
    current = getattr(gl_context, "GLContext", None)
    name = getattr(current, "__module__", "none")
    if "MUJOCO_GL" in os.environ or "glfw" not in name or os.environ.get("DISPLAY"):
        return name
    for module in ("egl", "osmesa"):
        try:
            context = __import__(f"mujoco.{module}", fromlist=["GLContext"]).GLContext
        except (ImportError, OSError, AttributeError, RuntimeError):
            continue
        gl_context.GLContext = context
        return context.__module__
    return name


class Renderer:
    """Offscreen renderer of a simulator's robot, with goal markers.

    Args:
        simulator: the :class:`~mtof_gym.sim.simulator.Simulator` whose configurations are drawn.
        width, height: frame size [px].
        goals: task name -> goal (3,) [m], drawn as spheres.
    """

    def __init__(self, simulator, width: int = 480, height: int = 360, goals=None) -> None:
        markers = tuple(sorted((k, tuple(map(float, v))) for k, v in (goals or {}).items()))
        self.model = _visual_model(simulator.robot.name, markers)
        self.data = mujoco.MjData(self.model)
        self.simulator = simulator
        src = simulator.model

        # Same URDF and tree, so the same joints; map qpos by joint name all the same.
        def span(model, j):
            width = 7 if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 1
            return model.jnt_qposadr[j] + np.arange(width)

        self._src = np.concatenate([span(src, j) for j in range(src.njnt)])
        self._map = np.concatenate(
            [span(self.model, self.model.joint(src.joint(j).name).id) for j in range(src.njnt)]
        )
        if not (0 < width <= 1920 and 0 < height <= 1080):
            raise InvalidArgument(
                f"render size {width}x{height}: expected at most 1920x1080 pixels"
            )
        backend = _ensure_offscreen_backend()
        if "glfw" in backend and not os.environ.get("DISPLAY"):
            raise RenderUnavailable(
                "MuJoCo uses its GLFW (windowed) backend and there is no display: unset "
                "MUJOCO_GL, or set it to egl or osmesa (Debian: libegl1, libosmesa6)"
            )
        try:
            self._renderer = mujoco.Renderer(self.model, height, width)
        except Exception as exc:  # GL backends raise various types
            raise RenderUnavailable(
                f"no offscreen OpenGL ({backend}): install Debian's libegl1 or libosmesa6 "
                f"(MUJOCO_GL=egl or osmesa) to render ({exc})"
            ) from None
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        # Aimed at the standing waist height, to the decimetre (0.6 m for the iCub).
        waist = round(float(simulator.robot.q0[2]), 1)
        self.camera.lookat[:] = (0.05, 0.0, waist)
        self.camera.distance = 2.0
        self.camera.azimuth = 150.0
        self.camera.elevation = -15.0

    def frame(self, qpos: np.ndarray | None = None) -> np.ndarray:
        """An RGB frame (height, width, 3) uint8 of ``qpos`` (default: the simulator's state)."""
        qpos = self.simulator.data.qpos if qpos is None else qpos
        self.data.qpos[self._map] = np.asarray(qpos)[self._src]
        mujoco.mj_kinematics(self.model, self.data)
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        self._renderer.close()


def timelapse(renderer: Renderer, qpos: np.ndarray, n_frames: int = 4) -> np.ndarray:
    """Frames at evenly spaced ticks of a recording's ``qpos`` (n, nq), side by side."""
    idx = np.linspace(0, len(qpos) - 1, n_frames).round().astype(int)
    return np.concatenate([renderer.frame(qpos[i]) for i in idx], axis=1)


def _imageio() -> Any:
    """``imageio.v2`` with its ffmpeg plugin's encoder present, else :class:`VideoUnavailable`."""
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()  # the bundled binary (raises if this platform has none)
    except (ImportError, RuntimeError) as exc:
        raise VideoUnavailable(
            f"no mp4 encoder ({exc}): install the video extra, pip install 'mtof-gym[video]' "
            "(imageio, imageio-ffmpeg)"
        ) from None
    return imageio


def check_video_encoder() -> None:
    """Check that :func:`write_video` can encode, before anything is rendered.

    Raises:
        VideoUnavailable: imageio or imageio-ffmpeg is not installed (the message says how to).
    """
    _imageio()


def _even(frame: np.ndarray) -> np.ndarray:
    """The frame padded (edge pixels repeated) to an even width and height, as yuv420p needs."""
    rows, cols = frame.shape[0] % 2, frame.shape[1] % 2
    return np.pad(frame, ((0, rows), (0, cols), (0, 0)), mode="edge") if rows or cols else frame


def write_video(
    renderer: Renderer, qpos: np.ndarray, t: np.ndarray, path: str | os.PathLike, fps: int = 30
) -> Path:
    """Write an H.264 mp4 of a recording, ``fps`` frames per second of simulated time.

    Args:
        renderer: the renderer of the recording's robot.
        qpos: recorded configurations  # (n_ticks, nq)
        t: their times [s]  # (n_ticks,)
        path: the mp4 to write.
        fps: frames per second.

    Returns:
        ``path``.

    Raises:
        VideoUnavailable: the video extra (imageio, imageio-ffmpeg) is not installed.
    """
    imageio = _imageio()
    ticks = np.searchsorted(t, np.arange(t[0], t[-1], 1.0 / fps))
    with imageio.get_writer(
        str(path),
        format="FFMPEG",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=1,  # frames are padded to even sizes here, not rescaled by imageio
        ffmpeg_log_level="error",
    ) as writer:
        for i in ticks:
            writer.append_data(_even(renderer.frame(qpos[i])))
    return Path(path)
