"""Checks of the arrays the DMP code takes: each error names the argument, its shape or value and
what was expected."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "as_float_array",
    "check_groups",
    "check_n_basis",
    "fmt_shape",
    "positive_duration",
    "times",
    "to_float",
]

FloatArray = NDArray[np.float64]


def fmt_shape(shape: tuple[int, ...]) -> str:
    return "(" + ", ".join(str(s) for s in shape) + (",)" if len(shape) == 1 else ")")


def to_float(name: str, value: ArrayLike) -> FloatArray:
    """A float copy of ``value``, or a ValueError naming it."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of numbers, got {value!r}") from exc


def as_float_array(name: str, value: ArrayLike, shape: tuple[int, ...], what: str) -> FloatArray:
    """Convert ``value`` to a finite float array of ``shape`` or raise a ValueError saying why."""
    arr = to_float(name, value)
    if arr.shape != shape:
        raise ValueError(
            f"{name} has shape {fmt_shape(arr.shape)}, expected {fmt_shape(shape)} {what}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = [tuple(int(i) for i in ix) for ix in np.argwhere(bad)[:5]]
        raise ValueError(f"{name} must be finite, got non-finite values at indices {idx}")
    return arr


def positive_duration(name: str, value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite duration > 0 [s], got {value!r}") from exc
    if not (math.isfinite(out) and out > 0.0):
        raise ValueError(f"{name} must be a finite duration > 0 [s], got {out!r}")
    return out


def times(name: str, ts: ArrayLike, min_len: int = 1) -> FloatArray:
    """Validate a strictly increasing 1-D vector of finite times [s]."""
    arr = to_float(name, ts)
    if arr.ndim != 1 or arr.size < min_len:
        raise ValueError(
            f"{name} has shape {fmt_shape(arr.shape)}, expected (n_ticks,) with n_ticks >= "
            f"{min_len}"
        )
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got non-finite values")
    steps = np.diff(arr)
    if (steps <= 0.0).any():
        k = int(np.argmax(steps <= 0.0))
        raise ValueError(
            f"{name} must be strictly increasing, got {name}[{k}] = {float(arr[k])!r} followed "
            f"by {float(arr[k + 1])!r}"
        )
    return arr


def check_n_basis(n_basis: Any) -> int:
    if isinstance(n_basis, bool) or not isinstance(n_basis, int | np.integer) or n_basis < 1:
        raise ValueError(f"n_basis must be an integer >= 1, got {n_basis!r}")
    return int(n_basis)


def check_groups(groups: str | Sequence[str], valid: tuple[str, ...]) -> tuple[str, ...]:
    """Normalise a parameter-group selection: non-empty, unique and in the order ``valid``."""
    sel = (groups,) if isinstance(groups, str) else tuple(groups)
    unknown = [g for g in sel if g not in valid]
    if unknown:
        raise ValueError(f"unknown parameter group(s) {unknown}, valid groups are {list(valid)}")
    if not sel:
        raise ValueError(f"groups must name at least one of {list(valid)}")
    ordered = tuple(g for g in valid if g in sel)
    if sel != ordered:
        raise ValueError(
            f"groups must be unique and listed in the order {list(valid)} (slopes, "
            f"offsets, centres, widths), got {list(sel)}"
        )
    return sel
