"""What a checkpoint of an optimiser is made of, as strict-JSON data: RNG states, bounds, numpy
values made plain."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optimizers.errors import OptimizerError

__all__ = [
    "bound_from_json",
    "bound_to_json",
    "new_rng_for",
    "plain",
    "rng_state",
    "set_rng_state",
]


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """The bit generator's state as plain data (PCG64's 128-bit ints are Python ints: JSON-safe)."""
    return plain(rng.bit_generator.state)


def plain(obj: Any) -> Any:
    """Recursively turn numpy containers and scalars into lists, ints and floats."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def set_rng_state(rng: np.random.Generator, state: dict[str, Any]) -> None:
    """Put ``rng`` back to a state :func:`rng_state` saved."""
    kind = type(rng.bit_generator).__name__
    if state.get("bit_generator") != kind:
        # The generator kind follows the state (e.g. a Generator(MT19937) passed as seed).
        raise OptimizerError(f"RNG state is for {state.get('bit_generator')!r}, expected {kind!r}")
    rng.bit_generator.state = state


def new_rng_for(state: dict[str, Any]) -> np.random.Generator:
    """A generator of the bit generator kind a saved state names (its state set after)."""
    kind = state.get("bit_generator")
    bit_generator_cls = getattr(np.random, str(kind), None)
    if not (
        isinstance(bit_generator_cls, type)
        and issubclass(bit_generator_cls, np.random.BitGenerator)
    ):
        raise OptimizerError(f"unknown bit generator {kind!r} in state dict")
    return np.random.Generator(bit_generator_cls())


def bound_to_json(values: NDArray[np.float64]) -> list[float | None]:
    """A bound as strict JSON: an infinite side becomes None (JSON has no "Infinity")."""
    return [float(v) if math.isfinite(v) else None for v in values]


def bound_from_json(values: list[float | None], fill: float) -> NDArray[np.float64]:
    """Inverse of :func:`bound_to_json`, None read as ``fill`` (+-inf)."""
    return np.array([fill if v is None else float(v) for v in values], dtype=float)
