"""What every adapter shares: the public ask/tell, counters, best, the private RNG, checkpoints.

:class:`Adapter` turns an outside optimiser (a pycma strategy, a nevergrad optimiser, any object
with ``ask`` and ``tell``) into the package's protocol (:class:`~optimizers.protocol.AskTell`).
Like :class:`~optimizers.base.Optimizer` it writes the public ``ask``/``tell`` once; a subclass
implements only its calls into the library (``_ask``, ``_tell``, ``_current_mean``, ...).

Numpy's global RNG. Every call into the wrapped object runs with its private stream of numpy's
global RNG active (:mod:`optimizers.adapters.rng`), so pycma's and nevergrad's draws from it are
reproducible, saved in the checkpoint, and leave the caller's global RNG as found.

Checkpoints. :meth:`Adapter.state_dict` pickles the wrapped object (each library's own way) and
embeds the bytes base64-encoded in a strict-JSON dict, with the adapter's counters, best sample,
cached mean and sigma and the private RNG stream; :func:`optimizers.from_state_dict` restores it,
and the restored adapter continues exactly as the saved one would have. Unpickling runs code named
in the data: restore checkpoints only from sources you trust.
"""

from __future__ import annotations

import base64
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.adapters.rng import PrivateGlobalRNG, loads, preserved_global_rng
from optimizers.core import RepairSummary, TellCore
from optimizers.errors import CheckpointError, OptimizerError
from optimizers.registration import register_state_loader
from optimizers.validation import check_bounds, positive_vector, start_vector

__all__ = ["STATE_NAME", "STATE_VERSION", "Adapter", "check_start"]

STATE_NAME = "adapted"
"""The ``"name"`` of every adapter's state dict (:func:`optimizers.from_state_dict` reads it)."""

STATE_VERSION = 1
"""Version of the :meth:`Adapter.state_dict` format."""


def check_start(
    mean: ArrayLike, sigma: ArrayLike, bounds: tuple[ArrayLike, ArrayLike] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], tuple[NDArray, NDArray] | None]:
    """The checked start of a search: mean, sigma and bounds, as the optimisers require them.

    Args:
        mean: the starting point  # (dim,); finite
        sigma: initial spread, one number or one per parameter  # () or (dim,); finite, > 0
        bounds: None or ``(lower, upper)``, numbers or arrays (dim,), with lower < upper and the
            mean inside (+-inf for an open side).

    Returns:
        ``(mean (dim,), sigma (dim,), None or (lower (dim,), upper (dim,)))``

    Raises:
        OptimizerError: naming the bad value and what was expected.
    """
    x0 = start_vector("mean", mean)
    dim = x0.size
    sigma_vec = positive_vector("sigma", sigma, dim)
    if bounds is None:
        return x0, sigma_vec, None
    return x0, sigma_vec, check_bounds(bounds, x0, strict=True)


class Adapter(TellCore, ABC):
    """An outside optimiser behind the package's ask/tell protocol (build one with
    :func:`optimizers.adapt`).

    The adapter keeps the pending population (``ask()`` again before ``tell()`` returns it
    without asking the library again), and checks told samples and costs, counts updates and
    evaluations made through it, tracks the best told sample and the repaired rows with the
    bookkeeping :class:`~optimizers.base.Optimizer` shares (:class:`~optimizers.core.TellCore`),
    and caches :attr:`mean` and :attr:`sigma` after every update (so reading
    them never calls into the library, whose recommendation may cost or draw numbers).

    Args:
        wrapped: the outside optimiser.
        rng: its private stream of numpy's global RNG.
        dim: number of parameters.
        popsize: samples per ask (0 when not known before the first ask).
        mean: the mean before the first update, or None to ask the library for it.
        sigma: the spread before the first update  # (dim,)
    """

    kind: ClassVar[str] = ""
    """Which library the subclass wraps (stored in the state dict)."""

    _kinds: ClassVar[dict[str, type[Adapter]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.kind:
            Adapter._kinds[cls.kind] = cls

    def __init__(
        self,
        wrapped: Any,
        *,
        rng: PrivateGlobalRNG,
        dim: int,
        popsize: int,
        mean: NDArray[np.float64] | None,
        sigma: NDArray[np.float64],
    ) -> None:
        self._wrapped = wrapped
        self._rng = rng
        self._start_core(dim, popsize)
        self._handles: Any = None  # what the library's ask returned, for its tell
        self._spread: NDArray[np.float64] | None = None  # std of the last told population
        self._sigma = self._checked("sigma", sigma)
        if mean is None:
            with self._rng.active():
                mean = self._current_mean()
        self._mean = self._checked("mean", mean)

    # --- hooks for subclasses ----------------------------------------------------------------

    @abstractmethod
    def _ask(self) -> tuple[ArrayLike, Any]:
        """Ask the library for a population (called with the private RNG active).

        Returns:
            ``(samples (n, dim), handles)``, handles being whatever :meth:`_tell` needs to tell
            the library about these samples.
        """

    @abstractmethod
    def _tell(
        self, samples: NDArray[np.float64], costs: NDArray[np.float64], rows: NDArray[np.intp]
    ) -> None:
        """Tell the library (called with the private RNG active).

        Args:
            samples: the told samples  # (n, dim)
            costs: their finite costs  # (n,)
            rows: indices of the samples that differ from the asked ones (repaired by the
                caller), increasing; the others are ``self._handles``'s own.
        """

    @abstractmethod
    def _current_mean(self) -> ArrayLike:
        """The library's current estimate of the optimum  # (dim,)."""

    def _current_sigma(self) -> ArrayLike | None:
        """The library's spread per parameter (dim,), or None to use the last population's."""
        return None

    def _stop(self) -> bool:
        return False

    @abstractmethod
    def _dumps(self) -> bytes:
        """The wrapped object's pickle (raise :class:`CheckpointError` when it cannot be made)."""

    @classmethod
    def _loads(cls, data: bytes) -> Any:
        """Inverse of :meth:`_dumps`."""
        return loads(data)

    # --- public protocol -----------------------------------------------------------------------

    @property
    def wrapped(self) -> Any:
        """The outside optimiser, to inspect only (asking or telling it breaks the adapter)."""
        return self._wrapped

    @property
    def mean(self) -> NDArray[np.float64]:
        """The estimate of the optimum after the last update (a copy)  # (dim,)."""
        return self._mean.copy()

    @property
    def sigma(self) -> NDArray[np.float64]:
        """The spread per parameter after the last update (a copy)  # (dim,)."""
        return self._sigma.copy()

    def ask(self) -> NDArray[np.float64]:
        """Ask the library for the next population; again before :meth:`tell`, the same one.

        Returns:
            samples  # (popsize, dim)

        Raises:
            OptimizerError: the library returned something else than finite vectors of ``dim``
                numbers.
        """
        if self._pending is None:
            with self._rng.active():
                samples, handles = self._ask()
            try:
                arr = np.array(samples, dtype=float)
            except (TypeError, ValueError) as exc:
                raise OptimizerError(
                    f"{self._type_name()}.ask() returned {type(samples).__name__}, not a "
                    f"(popsize, {self._dim}) array or a list of vectors: {exc}"
                ) from exc
            if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] != self._dim:
                raise OptimizerError(
                    f"{self._type_name()}.ask() returned shape {arr.shape}, expected "
                    f"(popsize, {self._dim}): one row of {self._dim} numbers per sample"
                )
            if not np.all(np.isfinite(arr)):
                raise OptimizerError(f"{self._type_name()}.ask() returned non-finite samples")
            arr.flags.writeable = False
            self._pending, self._handles = arr, handles
            self._popsize = arr.shape[0]
        return self._pending.copy()

    def tell(self, samples: ArrayLike, costs: ArrayLike) -> RepairSummary:
        """Tell the library the costs of the last asked population.

        Rows told unchanged reach the library as its own objects (pycma's arrays, nevergrad's
        candidates); rows that differ (repaired by the caller) are handed to it as new points,
        which each library handles its own way (pycma repairs long steps, nevergrad tells them
        as not asked, an ask/tell object gets them as they are).

        Args:
            samples: the evaluated population, as asked (possibly repaired)  # (popsize, dim)
            costs: one finite cost per sample, lower is better  # (popsize,)

        Returns:
            Which told samples differ from the asked ones, and by how much.

        Raises:
            InvalidTellError: no pending :meth:`ask`, or samples or costs of the wrong shape, or a
                non-finite sample. A refused call changes nothing: tell again.
            NonFiniteCostError: a cost is NaN or infinite.
        """
        pending, told, costs_arr = self._checked_tell(samples, costs)
        summary = self._repair_summary(told, pending)
        with self._rng.active():
            self._tell(told, costs_arr, np.asarray(summary.rows, dtype=np.intp))
        self._record_tell(told, costs_arr, summary)
        self._spread = told.std(axis=0)
        self._handles = None
        with self._rng.active():
            mean, sigma = self._current_mean(), self._current_sigma()
        self._mean = self._checked("mean", mean)
        self._sigma = self._checked("sigma", self._spread if sigma is None else sigma)
        return summary

    def stop(self) -> bool:
        """Whether the library's own termination criteria (or its budget) are met."""
        with self._rng.active():
            return bool(self._stop())

    def close(self) -> None:
        """Release what the library holds while it runs (a thread, a pool), so that nothing is
        left running once a run ends; :func:`optimizers.drive` calls it when it returns or
        raises. The adapter stays usable: a pending population is dropped (the next ``ask``
        asks anew), and a library that needs its thread starts a new one, as after restoring a
        checkpoint."""
        self._pending = self._handles = None
        with self._rng.active():
            self._close()

    def _close(self) -> None:
        """Hook: release the library's threads or pools (nothing by default)."""

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}({self._type_name()}, dim={self._dim}, "
            f"popsize={self._popsize}, n_updates={self._n_updates})"
        )

    def _type_name(self) -> str:
        return type(self._wrapped).__name__

    @property
    def algorithm(self) -> str:
        """The algorithm that draws the samples: the wrapped type's name (a meta-optimiser's
        adapter names its pick too)."""
        return self._type_name()

    def _checked(self, name: str, value: ArrayLike) -> NDArray[np.float64]:
        """``value`` as a finite float vector (dim,) (a scalar is broadcast), or raise."""
        try:
            arr = np.array(np.broadcast_to(np.asarray(value, dtype=float), (self._dim,)))
        except (TypeError, ValueError) as exc:
            raise OptimizerError(
                f"the {name} of {self._type_name()} must be a number or {self._dim} numbers, got "
                f"{value!r}"
            ) from exc
        if not np.all(np.isfinite(arr)):
            raise OptimizerError(f"the {name} of {self._type_name()} is not finite: {value!r}")
        return arr

    # --- checkpoints ---------------------------------------------------------------------------

    def _extra_state(self) -> dict[str, Any]:
        """A kind's own entries of :meth:`state_dict` (strict JSON data); none by default."""
        return {}

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`_extra_state` saved (the adapter is otherwise rebuilt)."""

    def state_dict(self) -> dict[str, Any]:
        """The adapter and the wrapped object as strict-JSON data (the object pickled, base64).

        Returns:
            A dict for :func:`json.dumps`; restore it with :func:`optimizers.from_state_dict`.

        Raises:
            CheckpointError: between :meth:`ask` and :meth:`tell` (the library's pending asks are
                part of its state: tell first), or when the wrapped object cannot be pickled.
        """
        if self._pending is not None:
            raise CheckpointError(
                f"cannot checkpoint the adapted {self._type_name()} between ask() and tell(): "
                "its pending population is part of the library's state; tell it first"
            )
        data = self._dumps()
        return {
            "name": STATE_NAME,
            "version": STATE_VERSION,
            "kind": self.kind,
            "type": f"{type(self._wrapped).__module__}.{type(self._wrapped).__qualname__}",
            "dim": self._dim,
            "popsize": self._popsize,
            **self._core_state(),
            "mean": self._mean.tolist(),
            "sigma": self._sigma.tolist(),
            "spread": None if self._spread is None else self._spread.tolist(),
            "rng": {"numpy_global": self._rng.to_json()},
            **self._extra_state(),
            "pickle_bytes": len(data),
            "pickle": base64.b64encode(data).decode("ascii"),
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> Adapter:
        """Rebuild an adapter from :meth:`state_dict` output (after a JSON round trip too).

        Raises:
            CheckpointError: a malformed state, another format version, an unknown kind, or a
                pickle that does not load (e.g. its library is not installed).
        """
        if not isinstance(state, dict) or state.get("name") != STATE_NAME:
            raise CheckpointError(f"not an adapter state dict (name {STATE_NAME!r} expected)")
        if state.get("version") != STATE_VERSION:
            raise CheckpointError(
                f"adapter state dict version {state.get('version')!r} is not supported "
                f"(expected {STATE_VERSION})"
            )
        kind = state.get("kind")
        if kind not in Adapter._kinds:
            raise CheckpointError(
                f"adapter state dict of unknown kind {kind!r}; known: {', '.join(Adapter._kinds)}"
            )
        sub = Adapter._kinds[kind]
        try:
            data = base64.b64decode(state["pickle"], validate=True)
            with preserved_global_rng():  # unpickling may import the library, which may draw
                wrapped = sub._loads(data)
        except CheckpointError:
            raise
        except Exception as exc:
            raise CheckpointError(
                f"cannot restore the adapted {state.get('type')}: its pickle does not load "
                f"({type(exc).__name__}: {exc})"
            ) from exc
        adapter = sub.__new__(sub)
        Adapter.__init__(
            adapter,
            wrapped,
            rng=PrivateGlobalRNG(state["rng"]["numpy_global"]),
            dim=int(state["dim"]),
            popsize=int(state["popsize"]),
            mean=np.asarray(state["mean"], dtype=float),
            sigma=np.asarray(state["sigma"], dtype=float),
        )
        adapter._load_core_state(state)
        adapter._load_extra_state(state)
        if state["spread"] is not None:
            adapter._spread = np.array(state["spread"], dtype=float)
        return adapter


register_state_loader(STATE_NAME, Adapter.from_state_dict)
