"""The demonstration a task's DMP is fitted to: a minimum-jerk straight-line move, analytic."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mtof_gym.tasks.arrays import as_float_array, fmt_shape, positive_duration, to_float

__all__ = ["minimum_jerk"]

FloatArray = NDArray[np.float64]


def minimum_jerk(
    y0: ArrayLike, g: ArrayLike, duration: float, ts: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Minimum-jerk straight-line move from y0 to g, analytic.

    Args:
        y0: start, shape (n_dims,) (a scalar is one dimension).
        g: goal, shape (n_dims,).
        duration: movement time T [s]; before t = 0 the move rests at y0, after T at g.
        ts: sample times [s], shape (n_ticks,).

    Returns:
        positions, velocities [/s], accelerations [/s^2], each shape (n_ticks, n_dims).
    """
    y0 = np.atleast_1d(to_float("y0", y0))
    if y0.ndim != 1:
        raise ValueError(f"y0 has shape {fmt_shape(y0.shape)}, expected (n_dims,)")
    y0 = as_float_array("y0", y0, y0.shape, "(n_dims,)")
    g = as_float_array("g", np.atleast_1d(to_float("g", g)), y0.shape, "(n_dims,) like y0")
    duration = positive_duration("duration", duration)
    ts = to_float("ts", ts)
    if ts.ndim != 1:
        raise ValueError(f"ts has shape {fmt_shape(ts.shape)}, expected (n_ticks,)")
    ts = as_float_array("ts", ts, ts.shape, "(n_ticks,)")
    # Clipping s holds the ends: velocity and acceleration vanish at s = 0 and s = 1.
    s = np.clip(ts / duration, 0.0, 1.0)[:, None]
    amp = g - y0
    pos = y0 + amp * s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
    vel = amp * s**2 * (30.0 - 60.0 * s + 30.0 * s**2) / duration
    acc = amp * s * (60.0 - 180.0 * s + 120.0 * s**2) / duration**2
    return pos, vel, acc
