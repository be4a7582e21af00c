"""Argument checks shared by the optimisers and the adapters: each error names the bad value and
what was expected."""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.errors import NonFiniteCostError, OptimizerError

__all__ = [
    "as_vector",
    "check_bounds",
    "check_finite_costs",
    "check_inside",
    "is_number",
    "positive_vector",
]


def is_number(value: object) -> bool:
    """A finite real number that is not a bool (``True`` is an int to Python, not a setting)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def start_vector(
    name: str, value: ArrayLike, error: type[OptimizerError] = OptimizerError
) -> NDArray[np.float64]:
    """``value`` as a non-empty, finite 1-D float array (a copy), else ``error`` naming ``name``."""
    try:
        x = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be a 1-D array of numbers (dim,), got {value!r}") from exc
    if x.ndim != 1 or x.size == 0 or not np.all(np.isfinite(x)):
        raise error(
            f"{name} must be a non-empty, finite 1-D array (dim,), got shape {x.shape}: {value!r}"
        )
    return x


def as_vector(name: str, value: ArrayLike, dim: int) -> NDArray[np.float64]:
    """Broadcast a scalar or a length-``dim`` sequence to a float vector, or raise.

    Args:
        name: argument name, used in the error message.
        value: a scalar or an array of shape (dim,).
        dim: expected length.

    Returns:
        A new float array of shape (dim,).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise OptimizerError(
            f"{name} must be a number or an array of shape ({dim},), got {value!r}"
        ) from exc
    if arr.ndim == 0:
        return np.full(dim, float(arr))
    if arr.shape != (dim,):
        raise OptimizerError(
            f"{name} must be a number or an array of shape ({dim},), got shape {arr.shape}: "
            f"{value!r}"
        )
    return arr.copy()


def positive_vector(name: str, value: ArrayLike, dim: int, *, allow_zero: bool = False) -> NDArray:
    """Like :func:`as_vector`, and every entry must be finite and positive (or zero if allowed)."""
    arr = as_vector(name, value, dim)
    bad = ~np.isfinite(arr) | (arr < 0 if allow_zero else arr <= 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        what = "non-negative" if allow_zero else "positive"
        raise OptimizerError(
            f"{name} must be finite and {what}, one number or one per parameter (shape ({dim},)); "
            f"{name}[{i}] = {float(arr[i])!r}"
        )
    return arr


def check_finite_costs(costs: NDArray[np.float64]) -> None:
    """Raise :class:`NonFiniteCostError` naming the first non-finite cost, if any.

    Args:
        costs: the costs  # (n,)
    """
    bad = ~np.isfinite(costs)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise NonFiniteCostError(
            f"costs[{i}] = {float(costs[i])!r} is not finite. The envs return a finite large "
            "penalty for failed rollouts (falls, simulation errors), so a non-finite cost is a bug "
            "in the cost function."
        )


def check_bounds(
    bounds: tuple[ArrayLike, ArrayLike], mean: NDArray[np.float64], *, strict: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a box ``(lower, upper)`` for ``mean`` (dim,): numbers or arrays (dim,), no NaN,
    lower <= upper (``strict``: lower < upper, for libraries that cannot fix a coordinate), and
    ``mean`` inside. Returns the two bounds as arrays (dim,); raises :class:`OptimizerError`
    naming the bad value otherwise."""
    dim = mean.size
    if not isinstance(bounds, tuple | list) or len(bounds) != 2:
        raise OptimizerError(
            f"bounds must be a (lower, upper) pair of numbers or arrays of shape ({dim},), "
            f"got {bounds!r}"
        )
    lower = as_vector("bounds[0] (lower)", bounds[0], dim)
    upper = as_vector("bounds[1] (upper)", bounds[1], dim)
    for label, arr in (("lower", lower), ("upper", upper)):
        if np.isnan(arr).any():
            raise OptimizerError(f"{label} bound contains NaN: {arr.tolist()}")
    bad = ~(lower < upper) if strict else lower > upper
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise OptimizerError(
            f"bounds need lower {'<' if strict else '<='} upper everywhere; at index {i}: "
            f"lower {float(lower[i])}, upper {float(upper[i])}"
        )
    check_inside(mean, lower, upper)
    return lower, upper


def check_inside(
    mean: NDArray[np.float64], lower: NDArray[np.float64], upper: NDArray[np.float64]
) -> None:
    """Raise :class:`OptimizerError` naming the first coordinate of ``mean`` outside the box."""
    outside = (mean < lower) | (mean > upper)
    if outside.any():
        i = int(np.flatnonzero(outside)[0])
        raise OptimizerError(
            f"initial mean[{i}] = {float(mean[i])} lies outside bounds "
            f"[{float(lower[i])}, {float(upper[i])}]"
        )
