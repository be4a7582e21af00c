"""The ask/tell protocol, written once.

:class:`Optimizer` owns everything the package's optimisers share: argument validation, the
seeded :class:`numpy.random.Generator`, bounds, ``ask``/``tell`` over the bookkeeping every
optimiser of the protocol shares (checks, counters, best sample, repair record:
:class:`~optimizers.core.TellCore`, the adapters' too) and the JSON-able checkpoint format. A
subclass implements only its sampling (:meth:`Optimizer._sample`), its update
(:meth:`Optimizer._update`) and a few small queries.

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

import warnings
from abc import ABC, abstractmethod
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.core import NO_REPAIR, RepairSummary, TellCore
from optimizers.errors import InvalidTellError, OptimizerError, RepairedSamplesWarning
from optimizers.protocol import AskTell
from optimizers.registration import from_state_dict
from optimizers.serialisation import (
    bound_from_json,
    bound_to_json,
    new_rng_for,
    plain,
    rng_state,
    set_rng_state,
)
from optimizers.validation import check_bounds, positive_vector

__all__ = ["REPAIRED_MODES", "STATE_VERSION", "Optimizer", "RepairedMode", "Seed"]

Seed = int | np.random.Generator | None
"""An integer seed, an explicit generator the optimiser draws from, or None (fresh OS entropy)."""

STATE_VERSION = 1
"""Version of the :meth:`Optimizer.state_dict` format."""

REPAIRED_MODES = ("accept", "strict")
"""Valid values of the ``repaired`` option of every optimiser."""

RepairedMode = Literal["accept", "strict"]


class Optimizer(TellCore, ABC):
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
        self._start_core(self._dim, int(popsize))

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

        self._rng_before_ask: dict[str, Any] | None = None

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
    def repaired(self) -> RepairedMode:
        """The ``repaired`` option: ``"accept"`` or ``"strict"``."""
        return self._repaired_mode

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
            self._rng_before_ask = rng_state(self._rng)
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
        pending, told, costs_arr = self._checked_tell(samples, costs)
        if np.array_equal(told, pending):
            told, summary = pending, NO_REPAIR  # fast path: the asked population itself
        else:
            told, summary = self._check_repaired(told, pending)

        self._update(told, costs_arr.copy())

        first_repair = bool(summary.rows) and self._n_repaired == 0
        self._record_tell(told, costs_arr, summary)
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
            samples: the told samples, of the asked shape, finite  # (popsize, dim)
            pending: the asked samples  # (popsize, dim)

        Raises:
            InvalidTellError: in strict mode, or outside the bounds.
        """
        summary = self._repair_summary(samples, pending)
        rows = np.asarray(summary.rows, dtype=int)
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
        told = samples.copy()
        told.flags.writeable = False
        return told, summary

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
        rng = self._rng_before_ask if pending is not None else rng_state(self._rng)
        bounds = None
        if self._lower is not None and self._upper is not None:
            bounds = [bound_to_json(self._lower), bound_to_json(self._upper)]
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
            **self._core_state(),
            "rng": rng,
            "pending": None if pending is None else pending.tolist(),
            "algorithm": plain(self._algorithm_state()),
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
            bounds = (bound_from_json(bounds[0], -np.inf), bound_from_json(bounds[1], np.inf))
        rng = new_rng_for(state["rng"])
        opt = cls(**config, bounds=bounds, seed=rng)
        set_rng_state(opt._rng, state["rng"])
        opt._load_algorithm_state(state["algorithm"])
        set_rng_state(opt._rng, state["rng"])
        opt._load_core_state(state)
        if state["pending"] is not None:
            asked = opt.ask()
            if not np.array_equal(asked, np.asarray(state["pending"], dtype=float)):
                raise OptimizerError(
                    "restored optimiser did not reproduce the pending population of the state dict"
                )
        return opt
