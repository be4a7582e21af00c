"""Renders of a run: its execution before and after optimisation (paper Fig. 6), and a video."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from mtof_gym.errors import OptimizationError
from mtof_gym.render import Renderer, check_video_encoder, timelapse, write_video
from mtof_gym.run.evaluators import EnvSpec
from mtof_gym.run.readers import load_params
from mtof_gym.run.settings import check_env_id, check_env_kwargs

__all__ = ["render_run"]


def render_run(
    run: str | os.PathLike,
    png: str | os.PathLike | None = None,
    *,
    frames: int = 5,
    size: tuple[int, int] = (320, 240),
    video: bool = True,
    after_label: str = "optimised",
) -> list[Path]:
    """Time-lapse of a run's execution before (action 0) and after optimisation (paper Fig. 6).

    Replays both episodes with recording on, draws ``frames`` evenly spaced configurations of the
    motion (after the settle) side by side, the fitted tasks above the optimised ones, with the
    goals as markers; with ``video`` also an mp4 of the optimised one (the ``video`` extra).

    Args:
        run: run directory (or its checkpoint / params JSON).
        png: output image (default ``render.png`` in the run directory).
        frames: configurations per row.
        size: (width, height) of one frame [px].
        video: also write ``render.mp4`` (needs the ``video`` extra: imageio, imageio-ffmpeg).
        after_label: title of the second row.

    Returns:
        The files written.

    Raises:
        RenderUnavailable: no offscreen OpenGL; its subclass VideoUnavailable (raised before
            anything is rendered) for ``video`` without the encoder.
        OptimizationError: no parameters in ``run``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if video:
        check_video_encoder()
    action, meta = load_params(run)
    if "env_id" not in meta:
        raise OptimizationError(f"{run}: the parameters do not say which env they are for")
    base_dir = Path(run) if Path(run).is_dir() else Path(run).parent
    check_env_id(meta["env_id"])
    kwargs = {**check_env_kwargs(meta.get("env_kwargs", {})), "record": True}
    env = EnvSpec(meta["env_id"], kwargs).make()
    try:
        scenario = env.unwrapped.scenario
        rows = []
        for label, act in (("fitted tasks", np.zeros_like(action)), (after_label, action)):
            _, _, _, _, info = env.step(act)
            rows.append((label, info))
        renderer = Renderer(
            env.unwrapped.runner.simulator, *size, goals={t.name: t.goal for t in scenario.tasks}
        )
        strips = []
        for _, info in rows:
            rec = info["recording"]
            motion = rec.t >= 0
            strips.append(timelapse(renderer, rec.qpos[motion], frames))
        times = np.linspace(0.0, float(rows[-1][1]["recording"].t[-1]), frames)
        written = []
        width, height = size
        fig, axes = plt.subplots(
            2, 1, figsize=(frames * width / 100, 2 * height / 100 + 0.9), dpi=100
        )
        for ax, (label, info), strip in zip(axes, rows, strips, strict=True):
            ax.imshow(strip)
            ax.set_axis_off()
            errors = ", ".join(f"{n} {100 * e:.2f} cm" for n, e in info["final_errors"].items())
            ax.set_title(f"{label}: cost {info['cost']:.4g}; final errors {errors}", fontsize=9)
        fig.suptitle(
            f"{scenario.id}: t = " + ", ".join(f"{t:.1f}" for t in times) + " s", fontsize=10
        )
        fig.tight_layout()
        out = Path(png) if png is not None else base_dir / "render.png"
        fig.savefig(out)
        plt.close(fig)
        written.append(out)
        if video:
            rec = rows[-1][1]["recording"]
            written.append(write_video(renderer, rec.qpos, rec.t, out.with_suffix(".mp4")))
        renderer.close()
        return written
    finally:
        env.close()
