"""Checks shared by the data files' readers (scenarios and robots): one-line errors naming the
file's place, the bad key or value, and what is expected."""

from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["check_keys", "close_matches", "finite_number", "read_toml", "string", "vector3"]


def read_toml(path: Path, error: type[ValueError]) -> dict:
    """The TOML table of the file ``path``; invalid TOML raises ``error`` naming the file."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None


def check_keys(
    table, required: set[str], optional: set[str], where: str, error: type[ValueError]
) -> None:
    """``table`` is a mapping with every ``required`` key and no key outside ``optional``.

    Raises:
        error: not a table, an unknown key (the message lists the valid ones) or a missing one.
    """
    valid = sorted(required | optional)
    if not isinstance(table, Mapping):
        raise error(f"{where} must be a table with keys {valid}")
    unknown = sorted(set(table) - required - optional)
    if unknown:
        raise error(f"{where}: unknown key(s) {unknown}; valid keys: {valid}")
    missing = sorted(required - set(table))
    if missing:
        raise error(f"{where}: missing key(s) {missing}; required keys: {sorted(required)}")


def close_matches(name: str, choices: Sequence[str], what: str) -> str:
    """The tail of an unknown-name message: close matches, or every choice if they are few."""
    if len(choices) <= 40:
        return f"valid {what}: {sorted(choices)}"
    near = difflib.get_close_matches(name, choices, n=5, cutoff=0.5)
    return f"close {what}: {near}" if near else f"none of the {len(choices)} {what} is close"


def finite_number(
    value, key: str, error: type[ValueError], *, low: float = -math.inf, positive: bool = False
) -> float:
    """``value`` as a float: a finite number (a bool is none), at least ``low``, above 0 with
    ``positive``.

    Raises:
        error: naming ``key``, the value and the bound it misses.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise error(f"{key} = {value!r}: expected a finite number")
    if value < low or (positive and value <= 0):
        bound = "> 0" if positive else f">= {low}"
        raise error(f"{key} = {value!r}: expected a number {bound}")
    return float(value)


def string(value, key: str, error: type[ValueError], *, empty: bool = True) -> str:
    """``value``, a string (non-empty unless ``empty``).

    Raises:
        error: naming ``key`` and the value.
    """
    if not isinstance(value, str) or not (empty or value):
        what = "a string" if empty else "a non-empty string"
        raise error(f"{key} = {value!r}: expected {what} (in quotes)")
    return value


def vector3(value, key: str, error: type[ValueError]) -> tuple[float, float, float]:
    """``value`` as 3 finite floats, e.g. a position [m].

    Raises:
        error: naming ``key`` and the value.
    """
    try:
        arr = np.asarray(value, dtype=float) if not isinstance(value, str) else np.array([])
    except (TypeError, ValueError):
        arr = np.array([])
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise error(f"{key} = {value!r}: expected 3 finite numbers [m] (x, y, z)")
    return (float(arr[0]), float(arr[1]), float(arr[2]))
