"""The tell bookkeeping every optimiser of the protocol shares, written once.

:class:`TellCore` holds what the package's own optimisers (:class:`~optimizers.base.Optimizer`)
and the adapters of outside ones (:class:`~optimizers.adapters.Adapter`) keep around ``ask`` and
``tell``: the pending population, the counters, the best told sample and the repair record (which
told samples differed from the asked ones). Each writes its own ``ask`` and the call into its
algorithm; the checks of a told population and the records kept after it are these.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.errors import InvalidTellError
from optimizers.protocol import Best
from optimizers.validation import check_finite_costs

__all__ = ["NO_REPAIR", "RepairSummary", "TellCore"]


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


NO_REPAIR = RepairSummary((), 0.0)
"""The summary of a population told as it was asked."""


class TellCore:
    """The counters, pending population, best sample and repair record of an ask/tell optimiser.

    A subclass calls :meth:`_start_core` when it is built, :meth:`_checked_tell` first in its
    ``tell`` (which refuses a bad call before anything changes) and :meth:`_record_tell` once its
    algorithm took the population; :meth:`_core_state` and :meth:`_load_core_state` carry the
    records through a checkpoint.
    """

    _dim: int
    _popsize: int
    _n_updates: int
    _n_evaluations: int
    _pending: NDArray[np.float64] | None
    _best: Best | None
    _n_repaired: int
    _last_repair: RepairSummary | None

    def _start_core(self, dim: int, popsize: int) -> None:
        self._dim, self._popsize = int(dim), int(popsize)
        self._n_updates = self._n_evaluations = self._n_repaired = 0
        self._pending = None
        self._best = None
        self._last_repair = None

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

    @property
    def best(self) -> Best | None:
        """Best sample told so far and its cost, or None before the first ``tell``."""
        if self._best is None:
            return None
        return Best(self._best.x.copy(), self._best.cost)

    @property
    def last_repair(self) -> RepairSummary | None:
        """What the last ``tell`` got (see :class:`RepairSummary`), None before the first."""
        return self._last_repair

    @property
    def n_repaired(self) -> int:
        """Number of samples told so far that differed from the asked ones (all updates)."""
        return self._n_repaired

    def _checked_tell(
        self, samples: ArrayLike, costs: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The pending population and the told samples and costs, checked.

        Returns:
            ``(pending (popsize, dim), samples (popsize, dim), costs (popsize,))``, the samples
            and costs as new float arrays.

        Raises:
            InvalidTellError: no pending ask; samples or costs not numeric, of the wrong shape,
                or a non-finite sample.
            NonFiniteCostError: a cost is NaN or infinite.
        """
        pending = self._pending
        if pending is None:
            raise InvalidTellError("tell() called without a pending ask(): call ask() first")
        try:
            told = np.array(samples, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidTellError(f"samples is not a numeric array: {exc}") from exc
        if told.shape != pending.shape:
            raise InvalidTellError(
                f"samples has shape {told.shape}, expected {pending.shape} "
                "(the population returned by the last ask())"
            )
        finite = np.isfinite(told)
        if not finite.all():
            i, j = (int(k) for k in np.argwhere(~finite)[0])
            raise InvalidTellError(
                f"samples[{i}, {j}] = {float(told[i, j])!r} is not finite: tell() needs the "
                "samples that were evaluated"
            )
        try:
            costs_arr = np.array(costs, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidTellError(f"costs is not a numeric array: {exc}") from exc
        if costs_arr.shape != (len(pending),):
            raise InvalidTellError(
                f"costs has shape {costs_arr.shape}, expected ({len(pending)},) "
                "(one cost per asked sample)"
            )
        check_finite_costs(costs_arr)
        return pending, told, costs_arr

    @staticmethod
    def _repair_summary(told: NDArray[np.float64], pending: NDArray[np.float64]) -> RepairSummary:
        """Which told rows differ from the asked ones, and the largest distance between them."""
        rows = np.flatnonzero((told != pending).any(axis=1))
        if rows.size == 0:
            return NO_REPAIR
        distance = float(np.linalg.norm(told[rows] - pending[rows], axis=1).max())
        return RepairSummary(tuple(int(i) for i in rows), distance)

    def _record_tell(
        self, told: NDArray[np.float64], costs: NDArray[np.float64], summary: RepairSummary
    ) -> None:
        """After the algorithm took a population: the best sample, counters, repair record, and
        no pending population."""
        i_best = int(np.argmin(costs))
        if self._best is None or costs[i_best] < self._best.cost:
            self._best = Best(np.array(told[i_best], dtype=float), float(costs[i_best]))
        self._n_updates += 1
        self._n_evaluations += len(told)
        self._n_repaired += summary.n_repaired
        self._last_repair = summary
        self._pending = None

    def _core_state(self) -> dict[str, Any]:
        """The counters, best sample and repair record as strict-JSON data."""
        best = None if self._best is None else {"x": self._best.x.tolist(), "cost": self._best.cost}
        last = None
        if self._last_repair is not None:
            last = {"rows": list(self._last_repair.rows), "max_distance": self._last_repair[1]}
        return {
            "n_updates": self._n_updates,
            "n_evaluations": self._n_evaluations,
            "best": best,
            "repairs": {"total": self._n_repaired, "last": last},
        }

    def _load_core_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`_core_state` (a state without a repair record had none)."""
        self._n_updates = int(state["n_updates"])
        self._n_evaluations = int(state["n_evaluations"])
        best = state["best"]
        if best is not None:
            self._best = Best(np.array(best["x"], dtype=float), float(best["cost"]))
        repairs = state.get("repairs") or {"total": 0, "last": None}
        self._n_repaired = int(repairs["total"])
        last = repairs["last"]
        if last is not None:
            self._last_repair = RepairSummary(
                tuple(int(i) for i in last["rows"]), float(last["max_distance"])
            )
