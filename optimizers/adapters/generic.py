"""Any object with ``ask()`` and ``tell(samples, costs)`` behind the package's protocol.

The object's ``ask()`` returns a (popsize, dim) array or a list of (dim,) vectors; its
``tell(samples, costs)`` gets them back in the same form (the very objects asked, for the rows
told unchanged) with the costs as a (popsize,) float array. What the object lacks, the adapter
supplies:

- ``mean``: the object's ``mean`` if it has one, else the best sample told so far, and before the
  first update the ``mean`` given to :func:`optimizers.adapt` (the starting point);
- ``sigma``: the object's ``sigma`` (a number or one per parameter) if it has one, else the
  standard deviation per parameter of the last told population, and before the first update the
  ``sigma`` given to :func:`optimizers.adapt` (else 0);
- ``stop()``: the object's ``stop()`` if it has one, else never;
- ``popsize``: the size of the last asked population (before the first ask, the object's
  ``popsize``, the one given to :func:`optimizers.adapt`, else 0);
- counters and ``best``: the adapter's.

Checkpoints pickle the object (:func:`~optimizers.adapters.rng.dumps`). An object that does not
pickle (a class defined inside a function, an open file, a lambda in an attribute, ...) cannot be
checkpointed:
``state_dict()`` raises :class:`~optimizers.errors.CheckpointError` saying why, and the object
still runs in :func:`optimizers.minimize` and :func:`optimizers.drive`, which never checkpoint.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.adapters.core import Adapter
from optimizers.adapters.rng import PrivateGlobalRNG, dumps
from optimizers.errors import AdaptError, CheckpointError
from optimizers.validation import start_vector

__all__ = ["AskTellAdapter"]


class AskTellAdapter(Adapter):
    """An ask/tell object behind the protocol (see the module docstring).

    Args:
        obj: the object, with callable ``ask`` and ``tell``.
        rng: its private stream of numpy's global RNG.
        mean: the starting point (dim,), needed when the object has no ``mean``.
        sigma: the spread before the first update, one number or one per parameter.
        popsize: the size of a population before the first ask (None: the object's ``popsize``,
            else 0).

    Raises:
        AdaptError: neither the object nor the caller gives a mean, or they disagree on the
            dimension.
    """

    kind = "ask-tell"

    def __init__(
        self,
        obj: Any,
        *,
        rng: PrivateGlobalRNG,
        mean: ArrayLike | None = None,
        sigma: ArrayLike | None = None,
        popsize: int | None = None,
    ) -> None:
        name = type(obj).__name__
        own_mean = getattr(obj, "mean", None)
        if mean is None and own_mean is None:
            raise AdaptError(
                f"{name} has no mean: pass optimizers.adapt(obj, mean=x0), the starting point "
                "(the adapter's mean until the first tell, then the best sample told)"
            )
        source = f"{name}.mean" if mean is None else "mean"
        start = start_vector(source, own_mean if mean is None else mean, AdaptError)
        dim = start.size
        if mean is not None and own_mean is not None and np.size(own_mean) != dim:
            raise AdaptError(
                f"mean has {dim} entries but {name}.mean has {np.size(own_mean)}: they must agree"
            )
        own_dim = getattr(obj, "dim", None)
        if isinstance(own_dim, int | np.integer) and own_dim != dim:
            raise AdaptError(f"{name}.dim is {own_dim} but its mean has {dim} entries")
        if popsize is None:
            own = getattr(obj, "popsize", None)
            popsize = int(own) if isinstance(own, int | np.integer) else 0
        if sigma is None:
            sigma = getattr(obj, "sigma", 0.0)
        super().__init__(
            obj,
            rng=rng,
            dim=dim,
            popsize=popsize,
            mean=None if mean is None else start,
            sigma=np.broadcast_to(np.asarray(sigma, dtype=float), (dim,)),
        )

    def _ask(self) -> tuple[ArrayLike, Any]:
        asked = self._wrapped.ask()
        return asked, asked

    def _tell(
        self, samples: NDArray[np.float64], costs: NDArray[np.float64], rows: NDArray[np.intp]
    ) -> None:
        asked = self._handles
        if len(rows) == 0:
            told: Any = asked
        elif isinstance(asked, np.ndarray):
            told = samples.astype(asked.dtype, copy=True)
        else:
            told = list(asked)
            for i in rows:
                told[i] = samples[i].copy()
        self._wrapped.tell(told, costs.copy())

    def _current_mean(self) -> ArrayLike:
        own = getattr(self._wrapped, "mean", None)
        if own is not None:
            return own
        if self._best is not None:
            return self._best.x
        return self._mean  # not told yet: the starting point

    def _current_sigma(self) -> ArrayLike | None:
        return getattr(self._wrapped, "sigma", None)

    def _stop(self) -> bool:
        stop = getattr(self._wrapped, "stop", None)
        return bool(stop()) if callable(stop) else False

    def _dumps(self) -> bytes:
        try:
            return dumps(self._wrapped)
        except Exception as exc:
            raise CheckpointError(
                f"cannot checkpoint the adapted {self._type_name()}: an ask/tell object is saved "
                f"by pickling it, and pickle failed ({type(exc).__name__}: {exc}). Run it "
                "without checkpoints (optimizers.minimize and optimizers.drive never take one), "
                "or make it picklable (a module-level class, no open files or lambdas)"
            ) from exc
