"""Numpy's global RNG, shielded: a private stream of it per wrapped object, and pickles that
keep referring to it.

pycma samples from ``numpy.random`` (the global, legacy RNG) by default and nevergrad uses it in
places (e.g. its meta-model and some configured optimisers), so such a library's numbers depend on
whatever else draws from the global RNG, and a pickled optimiser does not carry them. An adapter
therefore gives the wrapped object a private stream of it (:class:`PrivateGlobalRNG`): around
every call into the object it swaps the global state for the private one and back, so the
object's draws neither disturb nor depend on other users of the global RNG, and the stream is
saved in the checkpoint. This is not thread-safe: do not use the global RNG from another thread
while an adapter runs.
"""

from __future__ import annotations

import io
import pickle
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from optimizers.serialisation import plain

__all__ = ["PrivateGlobalRNG", "dumps", "loads", "preserved_global_rng"]


@contextmanager
def preserved_global_rng() -> Iterator[None]:
    """Leave numpy's global RNG as found (e.g. around ``import nevergrad``, which draws from it)."""
    saved = np.random.get_state(legacy=False)  # noqa: NPY002 (the global RNG is what is shielded)
    try:
        yield
    finally:
        np.random.set_state(saved)  # noqa: NPY002


class PrivateGlobalRNG:
    """A private stream of numpy's global (legacy MT19937) RNG for one wrapped object.

    Args:
        state: the stream's state, as ``numpy.random.get_state(legacy=False)`` returns it or as
            :meth:`to_json` wrote it.
    """

    def __init__(self, state: dict[str, Any]) -> None:
        self._state = state

    @classmethod
    def capture(cls) -> PrivateGlobalRNG:
        """A stream starting from the global state now (e.g. where pycma's seed put it)."""
        return cls(np.random.get_state(legacy=False))  # noqa: NPY002

    @classmethod
    def seeded(cls, seed: int | np.random.SeedSequence) -> PrivateGlobalRNG:
        """A stream seeded like ``numpy.random.seed(seed)`` (an int) or from a SeedSequence."""
        if isinstance(seed, np.random.SeedSequence):
            return cls(np.random.RandomState(np.random.MT19937(seed)).get_state(legacy=False))
        return cls(np.random.RandomState(seed).get_state(legacy=False))

    @contextmanager
    def active(self) -> Iterator[None]:
        """Make the private stream numpy's global RNG inside, and restore the outer one after."""
        outer = np.random.get_state(legacy=False)  # noqa: NPY002
        np.random.set_state(self._state)  # noqa: NPY002
        try:
            yield
        finally:
            self._state = np.random.get_state(legacy=False)  # noqa: NPY002
            np.random.set_state(outer)  # noqa: NPY002

    def to_json(self) -> dict[str, Any]:
        """The stream's state as strict-JSON data (the MT19937 key as 624 ints)."""
        return plain(self._state)


_GLOBAL_RNG_ID = "numpy.random.mtrand._rand"


class _Pickler(pickle.Pickler):
    """Pickles numpy's global RandomState as a reference to it, not as a copy."""

    def persistent_id(self, obj: Any) -> str | None:
        return _GLOBAL_RNG_ID if obj is np.random.mtrand._rand else None


class _Unpickler(pickle.Unpickler):
    def persistent_load(self, pid: Any) -> Any:
        if pid == _GLOBAL_RNG_ID:
            return np.random.mtrand._rand
        raise pickle.UnpicklingError(f"unknown persistent id {pid!r} in an adapter's pickle")


def dumps(obj: Any) -> bytes:
    """``pickle.dumps(obj)``, but numpy's global RNG stays a reference to the global RNG.

    pycma's default ``randn`` option, ``numpy.random.randn``, is a method of numpy's global
    RandomState; a plain pickle copies that RandomState, so the unpickled strategy would draw from
    a frozen copy of it instead of from its adapter's private stream. With this pickler it draws
    from the global RNG again (which the adapter sets to the private stream, saved beside).
    """
    buffer = io.BytesIO()
    _Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buffer.getvalue()


def loads(data: bytes) -> Any:
    """Inverse of :func:`dumps` (it runs code named in the data: trusted data only)."""
    return _Unpickler(io.BytesIO(data)).load()
