"""The ask/tell protocol, written once.

:class:`Optimizer` owns everything the optimisers share: argument validation, the seeded
:class:`numpy.random.Generator`, bounds, the bookkeeping of ``ask``/``tell`` (checks, counters,
best sample) and the JSON-able checkpoint format. A subclass implements only its sampling
(:meth:`Optimizer._sample`), its update (:meth:`Optimizer._update`) and a few small queries.

Protocol:
    1. ``samples = opt.ask()``  # (popsize, dim)
    2. evaluate each row, giving ``costs``  # (popsize,)
    3. ``opt.tell(samples, costs)``
    4. repeat until ``opt.stop()`` or the budget is spent.

Calling ``ask()`` again before ``tell()`` returns the same population (no new random draws), so a
crashed evaluation can simply be retried.

Repaired samples. A caller may *repair* asked samples before evaluating them (typically clip them
into a box, as is common with pycma) and tell the repaired ones, i.e. what was actually evaluated.
With ``repaired="accept"`` (the default) ``tell`` takes them and the optimiser updates on them in
its own way (see each optimiser); it reports what it got in a :class:`RepairSummary` (returned, and
kept as :attr:`Optimizer.last_repair`) and warns once per run
(:class:`~optimizers.errors.RepairedSamplesWarning`). With ``repaired="strict"`` any difference from
the asked population is an :class:`~optimizers.errors.InvalidTellError`. In both modes the told
samples must have the asked shape and be finite; a repaired sample must lie inside the optimiser's
bounds, if it has any.
"""

from __future__ import annotations

import math
import numbers
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, ClassVar, Literal, NamedTuple, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.errors import (
    InvalidTellError,
    NonFiniteCostError,
    OptimizerError,
    RepairedSamplesWarning,
    UnknownOptimizerError,
)
from optimizers.protocol import AskTell, Best

__all__ = [
    "REPAIRED_MODES",
    "Best",
    "Counters",
    "Optimizer",
    "RepairSummary",
    "RepairedMode",
    "Seed",
    "from_state_dict",
    "is_number",
    "register",
    "register_state_loader",
    "registered",
]

Seed = int | np.random.Generator | None
"""An integer seed, an explicit generator the optimiser draws from, or None (fresh OS entropy)."""

STATE_VERSION = 1
"""Version of the :meth:`Optimizer.state_dict` format."""

REPAIRED_MODES = ("accept", "strict")
"""Valid values of the ``repaired`` option of every optimiser."""

RepairedMode = Literal["accept", "strict"]

_REGISTRY: dict[str, type[Optimizer]] = {}
_STATE_LOADERS: dict[str, Callable[[dict[str, Any]], AskTell]] = {}

_T = TypeVar("_T", bound="type[Optimizer]")


class RepairSummary(NamedTuple):
    """What one :meth:`Optimizer.tell` got: which told samples differ from the asked ones.

    Samples are matched to the asked ones row by row, so a reordered population counts as
    repaired rows too. An unrepaired population gives ``RepairSummary((), 0.0)``.

    Attributes:
        rows: indices of the told samples that differ from the asked ones, increasing.
        max_distance: the largest Euclidean distance between a told sample and the asked sample
            of its row, in parameter units (0.0 when no sample differs).
    """

    rows: tuple[int, ...]
    max_distance: float

    @property
    def n_repaired(self) -> int:
        """Number of told samples that differ from the asked ones."""
        return len(self.rows)


_NO_REPAIR = RepairSummary((), 0.0)


def register(name: str) -> Callable[[_T], _T]:
    """Class decorator adding an optimiser to the registry used by ``make`` and checkpoints.

    Args:
        name: the registry key, also stored as ``"name"`` in :meth:`Optimizer.state_dict`.
    """

    def decorator(cls: _T) -> _T:
        if name in _REGISTRY or name in _STATE_LOADERS:
            raise OptimizerError(f"optimiser name {name!r} is already registered")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return decorator


def registered() -> dict[str, type[Optimizer]]:
    """Return a copy of the registry, name -> class, sorted by name."""
    return dict(sorted(_REGISTRY.items()))


def register_state_loader(name: str, loader: Callable[[dict[str, Any]], AskTell]) -> None:
    """Let :func:`from_state_dict` restore state dicts named ``name`` that no registered class
    makes (the adapters of :mod:`optimizers.adapters` use it).

    Args:
        name: the ``"name"`` of the state dicts ``loader`` restores.
        loader: ``loader(state) -> optimiser``.
    """
    if name in _REGISTRY or name in _STATE_LOADERS:
        raise OptimizerError(f"state dict name {name!r} is already registered")
    _STATE_LOADERS[name] = loader


def from_state_dict(state: dict[str, Any]) -> AskTell:
    """Rebuild an optimiser of any registered kind from its ``state_dict()`` output.

    Args:
        state: the dict, dispatched on its ``"name"`` key: a registered optimiser
            (:meth:`Optimizer.state_dict`) or an adapted one
            (:meth:`optimizers.adapters.Adapter.state_dict`, name ``"adapted"``).

    Raises:
        UnknownOptimizerError: if the name is not registered.
        OptimizerError: if the dict is malformed or from another format version.
    """
    if not isinstance(state, dict) or "name" not in state:
        raise OptimizerError("a state dict must be a dict with a 'name' key (from state_dict())")
    name = state["name"]
    if name in _STATE_LOADERS:
        return _STATE_LOADERS[name](state)
    if name not in _REGISTRY:
        raise UnknownOptimizerError(
            f"state dict names optimiser {name!r}, which is not registered; "
            f"registered: {', '.join(sorted(_REGISTRY))}, and the state dicts of adapted "
            f"optimisers: {', '.join(sorted(_STATE_LOADERS)) or 'none'}"
        )
    return _REGISTRY[name]._from_state(state)


# ----------------------------------------------------------------------------------------------
# validation helpers (shared by the subclasses)


def is_number(value: object) -> bool:
    """A finite real number that is not a bool (``True`` is an int to Python, not a setting)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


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


def _rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """The bit generator's state as plain data (PCG64's 128-bit ints are Python ints: JSON-safe)."""
    return _plain(rng.bit_generator.state)


def _plain(obj: Any) -> Any:
    """Recursively turn numpy containers and scalars into lists, ints and floats."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _set_rng_state(rng: np.random.Generator, state: dict[str, Any]) -> None:
    kind = type(rng.bit_generator).__name__
    if state.get("bit_generator") != kind:
        # The generator kind follows the state (e.g. a Generator(MT19937) passed as seed).
        raise OptimizerError(f"RNG state is for {state.get('bit_generator')!r}, expected {kind!r}")
    rng.bit_generator.state = state


def _new_rng_for(state: dict[str, Any]) -> np.random.Generator:
    kind = state.get("bit_generator")
    bit_generator_cls = getattr(np.random, str(kind), None)
    if not (
        isinstance(bit_generator_cls, type)
        and issubclass(bit_generator_cls, np.random.BitGenerator)
    ):
        raise OptimizerError(f"unknown bit generator {kind!r} in state dict")
    return np.random.Generator(bit_generator_cls())


def _bound_to_json(values: NDArray[np.float64]) -> list[float | None]:
    # Infinite bounds become None so that the state is strict JSON (no "Infinity").
    return [float(v) if math.isfinite(v) else None for v in values]


def _bound_from_json(values: list[float | None], fill: float) -> NDArray[np.float64]:
    return np.array([fill if v is None else float(v) for v in values], dtype=float)


# ----------------------------------------------------------------------------------------------


class Counters:
    """The counters every optimiser of the protocol exposes, read from ``_dim``, ``_popsize``,
    ``_n_updates`` and ``_n_evaluations`` (the :class:`Optimizer` base and the adapters share
    them)."""

    _dim: int
    _popsize: int
    _n_updates: int
    _n_evaluations: int

    @property
    def dim(self) -> int:
        """Number of parameters."""
        return self._dim

    @property
    def popsize(self) -> int:
        """Number of samples per ``ask``."""
        return self._popsize

    @property
    def n_updates(self) -> int:
        """Number of completed ``tell`` calls (those of a run it was restored from included)."""
        return self._n_updates

    @property
    def n_evaluations(self) -> int:
        """Number of samples told."""
        return self._n_evaluations


class Optimizer(Counters, ABC):
    """Base class: the public ask/tell protocol over a subclass's sampling and update.

    Args:
        mean: initial mean (the starting point)  # (dim,)
        sigma: initial standard deviation of the search distribution, one number or one per
            parameter  # () or (dim,); finite and > 0
        popsize: number of samples per :meth:`ask`; None for the subclass's default.
        seed: integer seed, an explicit :class:`numpy.random.Generator` (drawn from directly), or
            None for fresh OS entropy. The global ``numpy.random`` state is never used.
        bounds: optional ``(lower, upper)``, each a number or one per parameter (use +-inf for an
            unbounded side); lower <= mean <= upper is required. Samples are *clipped* into the
            bounds before :meth:`ask` returns them, so the evaluated sample is exactly the sample
            that is told and updated on (subclasses may handle bounds natively instead: see
            :class:`~optimizers.cmaes.CMAES`).
        repaired: what :meth:`tell` does with samples that differ from the asked ones (repaired
            by the caller, e.g. clipped into a box): ``"accept"`` (default) updates on them, as
            the subclass documents, and reports them (:attr:`last_repair`, a warning once per
            run); ``"strict"`` refuses them with :class:`~optimizers.errors.InvalidTellError`.

    Raises:
        OptimizerError: on any invalid argument, with the value and the expected shape or the
            valid choices.
    """

    name: ClassVar[str] = ""
    """Registry name, set by :func:`register`."""

    _clips_samples: ClassVar[bool] = True
    """Whether :meth:`ask` clips the subclass's samples into the bounds."""

    def __init__(
        self,
        mean: ArrayLike,
        sigma: ArrayLike,
        popsize: int | None,
        seed: Seed = None,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        repaired: RepairedMode = "accept",
    ) -> None:
        if not isinstance(repaired, str) or repaired not in REPAIRED_MODES:
            raise OptimizerError(
                f"repaired must be one of {', '.join(map(repr, REPAIRED_MODES))}; got {repaired!r}"
            )
        self._repaired_mode: RepairedMode = repaired
        try:
            mean_arr = np.array(mean, dtype=float)
        except (TypeError, ValueError) as exc:
            raise OptimizerError(f"mean must be a 1-D array of numbers, got {mean!r}") from exc
        if mean_arr.ndim != 1 or mean_arr.size == 0:
            raise OptimizerError(
                f"mean must be a non-empty 1-D array (dim,), got shape {mean_arr.shape}"
            )
        if not np.all(np.isfinite(mean_arr)):
            i = int(np.flatnonzero(~np.isfinite(mean_arr))[0])
            raise OptimizerError(f"mean must be finite; mean[{i}] = {float(mean_arr[i])!r}")
        self._dim = int(mean_arr.size)
        self._initial_mean = mean_arr
        self._initial_sigma = positive_vector("sigma", sigma, self._dim)

        if popsize is None:
            popsize = self._default_popsize(self._dim)
        if isinstance(popsize, bool) or not isinstance(popsize, int | np.integer):
            raise OptimizerError(f"popsize must be an integer, got {popsize!r}")
        if popsize < self._min_popsize():
            raise OptimizerError(
                f"popsize must be >= {self._min_popsize()} for {type(self).__name__}, got {popsize}"
            )
        self._popsize = int(popsize)

        self._lower: NDArray[np.float64] | None = None
        self._upper: NDArray[np.float64] | None = None
        if bounds is not None:
            self._lower, self._upper = check_bounds(bounds, mean_arr)

        if isinstance(seed, np.random.Generator):
            self._rng = seed
        elif seed is None or (isinstance(seed, int | np.integer) and not isinstance(seed, bool)):
            self._rng = np.random.default_rng(seed)
        else:
            raise OptimizerError(f"seed must be an int, a numpy Generator or None, got {seed!r}")

        self._n_updates = 0
        self._n_evaluations = 0
        self._best: Best | None = None
        self._pending: NDArray[np.float64] | None = None
        self._rng_before_ask: dict[str, Any] | None = None
        self._n_repaired = 0
        self._last_repair: RepairSummary | None = None

    # --- hooks for subclasses ----------------------------------------------------------------

    def _default_popsize(self, dim: int) -> int:
        """Population size used when ``popsize=None``."""
        return 10

    def _min_popsize(self) -> int:
        return 1

    @abstractmethod
    def _sample(self) -> NDArray[np.float64]:
        """Draw a new population from ``self._rng``.

        Returns:
            samples  # (popsize, dim)
        """

    @abstractmethod
    def _update(self, samples: NDArray[np.float64], costs: NDArray[np.float64]) -> None:
        """Update the search distribution from a checked population.

        Args:
            samples: the told population: the last asked one (after clipping) itself when the
                caller told it unchanged; with ``repaired="accept"`` possibly a copy in which
                some rows differ from the asked ones (the evaluated, repaired samples; finite and
                inside the bounds, if any)  # (popsize, dim)
            costs: finite costs  # (popsize,)
        """

    @abstractmethod
    def _current_mean(self) -> NDArray[np.float64]:
        """The current best estimate  # (dim,)."""

    @abstractmethod
    def _current_sigma(self) -> NDArray[np.float64]:
        """Current per-parameter standard deviation of the search distribution  # (dim,)."""

    def _stop(self) -> bool:
        return False

    def _options(self) -> dict[str, Any]:
        """Subclass-specific constructor options as plain data (for the state dict)."""
        return {}

    def _algorithm_state(self) -> dict[str, Any]:
        """Subclass-specific state as plain data (lists, floats, ints, str)."""
        return {}

    def _load_algorithm_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`_algorithm_state`, called with the RNG at the saved state."""

    # --- public protocol -----------------------------------------------------------------------

    @property
    def mean(self) -> NDArray[np.float64]:
        """Current best estimate of the optimum (a copy)  # (dim,)."""
        return np.array(self._current_mean(), dtype=float)

    @property
    def sigma(self) -> NDArray[np.float64]:
        """Current per-parameter standard deviation of the search distribution  # (dim,)."""
        return np.array(self._current_sigma(), dtype=float)

    @property
    def best(self) -> Best | None:
        """Best sample told so far and its cost, or None before the first :meth:`tell`."""
        if self._best is None:
            return None
        return Best(self._best.x.copy(), self._best.cost)

    @property
    def repaired(self) -> RepairedMode:
        """The ``repaired`` option: ``"accept"`` or ``"strict"``."""
        return self._repaired_mode

    @property
    def last_repair(self) -> RepairSummary | None:
        """What the last :meth:`tell` got (see :class:`RepairSummary`), None before the first."""
        return self._last_repair

    @property
    def n_repaired(self) -> int:
        """Number of samples told so far that differed from the asked ones (all updates)."""
        return self._n_repaired

    @property
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """``(lower, upper)``, each of shape (dim,), or None when unbounded."""
        if self._lower is None or self._upper is None:
            return None
        return self._lower.copy(), self._upper.copy()

    def ask(self) -> NDArray[np.float64]:
        """Return the population to evaluate next.

        Asking again before :meth:`tell` returns the same population without drawing new samples.

        Returns:
            samples, inside the bounds if any  # (popsize, dim)
        """
        if self._pending is None:
            self._rng_before_ask = _rng_state(self._rng)
            samples = np.array(self._sample(), dtype=float)
            expected = (self._popsize, self._dim)
            if samples.shape != expected:  # a bug in a subclass, not in the caller
                raise AssertionError(f"_sample() returned shape {samples.shape}, not {expected}")
            if self._clips_samples and self._lower is not None:
                np.clip(samples, self._lower, self._upper, out=samples)
            samples.flags.writeable = False
            self._pending = samples
        return self._pending.copy()

    def tell(self, samples: ArrayLike, costs: ArrayLike) -> RepairSummary:
        """Update the optimiser with the costs of the last asked population.

        The told samples are matched to the asked ones row by row. When they are equal (the usual
        case) the asked population is used as it is. When some differ (the caller repaired them,
        e.g. clipped them into a box, before evaluating them):

        - ``repaired="accept"``: the optimiser updates on the told samples, i.e. on what was
          evaluated (how is up to each optimiser: see its docstring); :attr:`best` is a told
          sample; the differing rows are reported in the returned :class:`RepairSummary`, in
          :attr:`last_repair` and :attr:`n_repaired`, and the first time in a run with a
          :class:`~optimizers.errors.RepairedSamplesWarning`.
        - ``repaired="strict"``: :class:`~optimizers.errors.InvalidTellError`.

        Args:
            samples: the evaluated population: the one returned by the last :meth:`ask`, in the
                same order, unchanged or (with ``repaired="accept"``) repaired  # (popsize, dim)
            costs: one finite cost per sample, lower is better  # (popsize,)

        Returns:
            Which told samples differ from the asked ones, and by how much (``rows == ()`` when
            none does).

        Raises:
            InvalidTellError: if there is no pending :meth:`ask`; if samples does not have shape
                (popsize, dim) or holds a non-finite value; if a told sample differs from the asked
                one and ``repaired="strict"``, or it lies outside the bounds; if costs does not
                have shape (popsize,). A refused call changes nothing: tell again.
            NonFiniteCostError: if a cost is NaN or infinite.
        """
        pending = self._pending
        if pending is None:
            raise InvalidTellError("tell() called without a pending ask(): call ask() first")
        try:
            samples_arr = np.asarray(samples, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidTellError(f"samples is not a numeric array: {exc}") from exc
        if samples_arr.shape != pending.shape:
            raise InvalidTellError(
                f"samples has shape {samples_arr.shape}, expected {pending.shape} "
                "(the population returned by the last ask())"
            )
        if np.array_equal(samples_arr, pending):
            told, summary = pending, _NO_REPAIR  # fast path: the asked population itself
        else:
            told, summary = self._check_repaired(samples_arr, pending)
        try:
            costs_arr = np.asarray(costs, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidTellError(f"costs is not a numeric array: {exc}") from exc
        if costs_arr.shape != (self._popsize,):
            raise InvalidTellError(
                f"costs has shape {costs_arr.shape}, expected ({self._popsize},) "
                "(one cost per asked sample)"
            )
        check_finite_costs(costs_arr)

        self._update(told, costs_arr.copy())

        first_repair = bool(summary.rows) and self._n_repaired == 0
        i_best = int(np.argmin(costs_arr))
        if self._best is None or costs_arr[i_best] < self._best.cost:
            self._best = Best(told[i_best].copy(), float(costs_arr[i_best]))
        self._n_updates += 1
        self._n_evaluations += self._popsize
        self._n_repaired += summary.n_repaired
        self._last_repair = summary
        self._pending = None
        self._rng_before_ask = None
        if first_repair:  # last, so that with warnings as errors the update is still complete
            warnings.warn(
                f"tell() got {summary.n_repaired} of {self._popsize} samples that differ from the "
                f"asked ones (rows {list(summary.rows)}, up to {summary.max_distance:.3g} away) "
                f"and updated {type(self).__name__} on them (repaired='accept'); see "
                "opt.last_repair and opt.n_repaired. Build the optimiser with repaired='strict' "
                "to refuse them. Warned once per run.",
                RepairedSamplesWarning,
                stacklevel=2,
            )
        return summary

    def _check_repaired(
        self, samples: NDArray[np.float64], pending: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], RepairSummary]:
        """Check told samples that differ from the asked ones; return a private copy and summary.

        Args:
            samples: the told samples, of the asked shape  # (popsize, dim)
            pending: the asked samples  # (popsize, dim)

        Raises:
            InvalidTellError: for a non-finite value, in strict mode, or outside the bounds.
        """
        finite = np.isfinite(samples)
        if not finite.all():
            i, j = (int(k) for k in np.argwhere(~finite)[0])
            raise InvalidTellError(
                f"samples[{i}, {j}] = {float(samples[i, j])!r} is not finite: tell() needs the "
                "samples that were evaluated"
            )
        rows = np.flatnonzero((samples != pending).any(axis=1))
        if self._repaired_mode == "strict":
            raise InvalidTellError(
                f"samples differ from the population returned by the last ask() (first at row "
                f"{int(rows[0])}, {len(rows)} row(s) in all); with repaired='strict' tell() must "
                "get the asked samples, unchanged and in the same order (repaired='accept', the "
                "default, updates on repaired samples)"
            )
        if self._lower is not None and self._upper is not None:
            changed = samples[rows]
            outside = (changed < self._lower) | (changed > self._upper)
            if outside.any():
                k, j = (int(v) for v in np.argwhere(outside)[0])
                i = int(rows[k])
                raise InvalidTellError(
                    f"repaired samples[{i}, {j}] = {float(samples[i, j])!r} lies outside the "
                    f"bounds [{float(self._lower[j])}, {float(self._upper[j])}]: a repaired sample "
                    "must stay inside the optimiser's bounds (e.g. np.clip(x, *opt.bounds))"
                )
        distances = np.linalg.norm(samples[rows] - pending[rows], axis=1)
        told = samples.copy()
        told.flags.writeable = False
        return told, RepairSummary(tuple(int(i) for i in rows), float(distances.max()))

    def stop(self) -> bool:
        """Whether the optimiser's own termination criteria are met (never a budget)."""
        return bool(self._stop())

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(dim={self._dim}, popsize={self._popsize}, "
            f"n_updates={self._n_updates})"
        )

    # --- checkpoints ---------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """The complete state as plain, strict-JSON data: dicts, lists, floats, ints, str, None.

        Contains the constructor options, counters, best sample, the repair record
        (:attr:`n_repaired`, :attr:`last_repair`), RNG state and the subclass's state; no pickle.
        Taken between ``ask()`` and ``tell()``, it records the state before that ask and re-asks on
        restore (so the restored optimiser has the same pending population).

        Returns:
            A dict for :func:`json.dumps`; restore with :meth:`from_state_dict`.
        """
        pending = self._pending
        rng_state = self._rng_before_ask if pending is not None else _rng_state(self._rng)
        bounds = None
        if self._lower is not None and self._upper is not None:
            bounds = [_bound_to_json(self._lower), _bound_to_json(self._upper)]
        best = None if self._best is None else {"x": self._best.x.tolist(), "cost": self._best.cost}
        last_repair = None
        if self._last_repair is not None:
            rows, max_distance = self._last_repair
            last_repair = {"rows": list(rows), "max_distance": max_distance}
        return {
            "name": self.name,
            "version": STATE_VERSION,
            "config": {
                "mean": self._initial_mean.tolist(),
                "sigma": self._initial_sigma.tolist(),
                "popsize": self._popsize,
                "bounds": bounds,
                "repaired": self._repaired_mode,
                **self._options(),
            },
            "n_updates": self._n_updates,
            "n_evaluations": self._n_evaluations,
            "best": best,
            "repairs": {
                "total": self._n_repaired,
                "last": last_repair,
            },
            "rng": rng_state,
            "pending": None if pending is None else pending.tolist(),
            "algorithm": _plain(self._algorithm_state()),
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> AskTell:
        """Rebuild an optimiser from :meth:`state_dict` output (after a JSON round trip too).

        On :class:`Optimizer` itself this dispatches on ``state["name"]`` (like the module-level
        :func:`from_state_dict`, adapted optimisers included); on a subclass the name must match
        it. The result continues bit-identically to the optimiser that was saved.
        """
        if cls is Optimizer:
            return from_state_dict(state)
        if state.get("name") != cls.name:
            raise OptimizerError(
                f"state dict is for optimiser {state.get('name')!r}, not {cls.name!r}"
            )
        return cls._from_state(state)

    @classmethod
    def _from_state(cls, state: dict[str, Any]) -> Optimizer:
        if state.get("version") != STATE_VERSION:
            raise OptimizerError(
                f"state dict version {state.get('version')!r} is not supported "
                f"(expected {STATE_VERSION})"
            )
        config = dict(state["config"])
        bounds = config.pop("bounds")
        if bounds is not None:
            bounds = (_bound_from_json(bounds[0], -np.inf), _bound_from_json(bounds[1], np.inf))
        rng = _new_rng_for(state["rng"])
        opt = cls(**config, bounds=bounds, seed=rng)
        _set_rng_state(opt._rng, state["rng"])
        opt._load_algorithm_state(state["algorithm"])
        _set_rng_state(opt._rng, state["rng"])
        opt._n_updates = int(state["n_updates"])
        opt._n_evaluations = int(state["n_evaluations"])
        best = state["best"]
        if best is not None:
            opt._best = Best(np.array(best["x"], dtype=float), float(best["cost"]))
        # Absent from states saved before repaired samples were accepted: none were told then.
        repairs = state.get("repairs") or {"total": 0, "last": None}
        opt._n_repaired = int(repairs["total"])
        last = repairs["last"]
        if last is not None:
            opt._last_repair = RepairSummary(
                tuple(int(i) for i in last["rows"]), float(last["max_distance"])
            )
        if state["pending"] is not None:
            asked = opt.ask()
            if not np.array_equal(asked, np.asarray(state["pending"], dtype=float)):
                raise OptimizerError(
                    "restored optimiser did not reproduce the pending population of the state dict"
                )
        return opt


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
