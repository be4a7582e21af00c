"""The one ask/evaluate/tell loop; what else happens at each update is a callback.

:func:`drive` runs an optimiser against a batch evaluator: per update it asks a population,
evaluates it, tells the costs, evaluates the new mean (optional) and hands a :class:`Step` to the
callbacks. Callbacks do the side jobs (history rows, CSV files, checkpoints, progress bars, stop
rules), in the manner of nevergrad's ``register_callback``. :func:`optimizers.minimize` and the
env package's ``run_optimization`` are both this loop with different callbacks.

An evaluation result is a mapping with at least a finite ``"cost"``; anything else in it (cost
parts, per-task errors) is carried to the callbacks untouched.

Example:
    >>> import numpy as np
    >>> from optimizers import make
    >>> opt = make("pibb", mean=np.ones(2), sigma=0.3, popsize=6, seed=0)
    >>> batch = lambda xs: [{"cost": float(np.sum(x**2))} for x in xs]
    >>> history = History()
    >>> drive(opt, batch, budget=20, callbacks=[history]).reason
    'budget'
    >>> history.rows[-1]["cost_of_mean"] < 0.1
    True
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optimizers.errors import OptimizerError
from optimizers.protocol import AskTell
from optimizers.validation import check_finite_costs

__all__ = [
    "HISTORY_COLUMNS",
    "BatchEvaluate",
    "Callback",
    "DriveResult",
    "History",
    "Step",
    "StopAtCost",
    "StopByCallback",
    "StopWhenAny",
    "drive",
    "history_row",
]

BatchEvaluate = Callable[[Sequence[NDArray[np.float64]]], Sequence[Mapping[str, Any]]]
"""``evaluate(xs) -> results``: one result mapping (with a ``"cost"``) per (dim,) row, in order."""

HISTORY_COLUMNS = (
    "update",
    "evaluations",
    "cost_of_mean",
    "cost_best_sample",
    "cost_mean_sample",
    "cost_best",
    "sigma_mean",
    "sigma_min",
    "sigma_max",
)
"""The columns every history row has, in order (see :func:`history_row`)."""


@dataclass
class Step:
    """What one update produced, as the callbacks see it.

    Attributes:
        update: ``optimizer.n_updates`` after it (0 for the evaluation of the initial mean).
        evaluations: evaluations made so far (samples and means, across resumed runs).
        samples: the population evaluated, or None at update 0  # (popsize, dim)
        results: its evaluation results, or None at update 0.
        mean_result: the evaluation of the mean after the update, or None (``eval_mean=False``).
        elapsed: wall time of the run so far [s] (across resumed runs).
        numbers: each evaluation's 1-based number among the run's evaluations, the samples'
            then the mean's; an action the run had already evaluated keeps the number of its
            first evaluation (answered from the run's cache, not counted). None: numbered in
            order, ending at ``evaluations``.
        repeated: which of them were answered from the cache (same order), or None: none.
    """

    update: int
    evaluations: int
    samples: NDArray[np.float64] | None
    results: list[Mapping[str, Any]] | None
    mean_result: Mapping[str, Any] | None
    elapsed: float
    numbers: tuple[int, ...] | None = None
    repeated: tuple[bool, ...] | None = None

    def evaluation_numbers(self) -> tuple[int, ...]:
        """:attr:`numbers`, or the step's evaluations numbered in order when it has none."""
        if self.numbers is not None:
            return self.numbers
        n = len(self.results or ()) + (self.mean_result is not None)
        return tuple(range(self.evaluations - n + 1, self.evaluations + 1))

    def repeated_flags(self) -> tuple[bool, ...]:
        """:attr:`repeated`, or all False when the step has none."""
        if self.repeated is not None:
            return self.repeated
        return (False,) * len(self.evaluation_numbers())


class Callback:
    """Base of the loop's callbacks; override what you need.

    ``on_step`` is called after every update (and after update 0 when the loop evaluates the
    initial mean) in the order the callbacks are given; then ``stop`` is asked, and the first
    reason returned (a short string) ends the loop after that update. ``stop`` is also asked
    once before the first update, with the step the loop starts from (if any), so that a resumed
    run that had already met its stop rule does not continue.
    """

    def on_step(self, optimizer: AskTell, step: Step) -> None:
        """Side job after an update (record, write, show)."""

    def stop(self, optimizer: AskTell, step: Step) -> str | None:
        """A reason to stop after this step, or None."""
        return None


@dataclass
class DriveResult:
    """Outcome of :func:`drive`.

    Attributes:
        reason: why the loop stopped: "budget", "optimizer" (its own ``stop()``) or the reason a
            callback gave.
        last: the last step (None if the loop made none and was given none).
        evaluations: evaluations made so far (across resumes).
        elapsed: wall time so far [s] (across resumes).
    """

    reason: str
    last: Step | None
    evaluations: int
    elapsed: float


def drive(
    optimizer: AskTell,
    evaluate: BatchEvaluate,
    budget: int,
    *,
    callbacks: Sequence[Callback] = (),
    eval_mean: bool = True,
    initial_mean: bool = False,
    start: Step | None = None,
    cache: bool = True,
) -> DriveResult:
    """Run ``optimizer`` until its ``n_updates`` reaches ``budget``, it stops, or a callback does.

    Args:
        optimizer: any :class:`~optimizers.protocol.AskTell`: an
            :class:`~optimizers.base.Optimizer` or an adapted one (:func:`optimizers.adapt`),
            updated in place.
        evaluate: the batch evaluator, see :data:`BatchEvaluate`.
        budget: total number of updates (``optimizer.n_updates`` counts updates of earlier calls).
        callbacks: side jobs and stop rules, see :class:`Callback`.
        eval_mean: evaluate the mean after every update (one extra evaluation, counted unless
            the run had evaluated that point already).
        initial_mean: before the first update, evaluate the initial mean as update 0.
        start: the step a resumed run continues from (its counters and its stop rules); None
            for a new run.
        cache: answer an action this call has already evaluated (the same floats) with its
            first result, without calling ``evaluate`` nor counting it (a deterministic
            objective: a random search's or a nevergrad recommendation's repeated mean costs no
            rollout); False evaluates every action. A resumed run starts a new cache.

    Returns:
        The :class:`DriveResult`.

    When it returns or raises, it calls the optimiser's ``close()`` if it has one (an adapted
    library's threads or pools are released; the optimiser stays usable).

    Raises:
        OptimizerError: a negative budget, or an evaluator that returns the wrong number of
            results or results without a ``"cost"``.
        NonFiniteCostError: a non-finite cost.
    """
    if isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < 0:
        raise OptimizerError(f"updates must be a non-negative integer, got {budget!r}")
    try:
        batch = _Batches(evaluate, 0 if start is None else start.evaluations, cache)
        return _drive(optimizer, batch, budget, callbacks, eval_mean, initial_mean, start)
    finally:
        # However the run ends (its budget, a stop rule, an error, Ctrl-C), nothing of the
        # optimiser is left running: an adapted library's threads or pools are released.
        close = getattr(optimizer, "close", None)
        if callable(close):
            close()


class _Batches:
    """Evaluates batches through ``evaluate``, numbering the evaluations and, with ``cache``,
    answering the actions already evaluated from their first results."""

    def __init__(self, evaluate: BatchEvaluate, done: int, cache: bool) -> None:
        self.evaluate, self.evaluations, self.cache = evaluate, done, cache
        self._seen: dict[bytes, tuple[int, Mapping[str, Any]]] = {}

    def __call__(
        self, xs: NDArray[np.float64]
    ) -> tuple[list[Mapping[str, Any]], NDArray[np.float64], tuple[int, ...], tuple[bool, ...]]:
        """The batch's results, costs, evaluation numbers and which were repeats."""
        xs = np.asarray(xs, dtype=float)
        if not self.cache:
            results, costs = _evaluate(self.evaluate, xs)
            first = self.evaluations + 1
            self.evaluations += len(results)
            return results, costs, tuple(range(first, first + len(xs))), (False,) * len(xs)
        keys = [np.ascontiguousarray(x).tobytes() for x in xs]
        fresh: dict[bytes, int] = {}  # key -> its row, for the first row of each new action
        for row, key in enumerate(keys):
            if key not in self._seen and key not in fresh:
                fresh[key] = row
        if fresh:
            results, _ = _evaluate(self.evaluate, xs[list(fresh.values())])
            for key, result in zip(fresh, results, strict=True):
                self.evaluations += 1
                self._seen[key] = (self.evaluations, result)
        rows = set(fresh.values())
        out = [self._seen[key][1] for key in keys]
        costs = np.array([float(r["cost"]) for r in out])
        numbers = tuple(self._seen[key][0] for key in keys)
        return out, costs, numbers, tuple(row not in rows for row in range(len(keys)))


def _drive(
    optimizer: AskTell,
    batch: _Batches,
    budget: int,
    callbacks: Sequence[Callback],
    eval_mean: bool,
    initial_mean: bool,
    start: Step | None,
) -> DriveResult:
    elapsed0 = 0.0 if start is None else start.elapsed
    t0 = time.perf_counter()
    last = start

    def finish(reason: str) -> DriveResult:
        return DriveResult(reason, last, batch.evaluations, elapsed0 + time.perf_counter() - t0)

    def publish(step: Step) -> str | None:
        for cb in callbacks:
            cb.on_step(optimizer, step)
        return _first_reason(callbacks, optimizer, step)

    if start is not None and (reason := _first_reason(callbacks, optimizer, start)):
        return finish(reason)
    if start is None and initial_mean:
        results, _, numbers, repeated = batch(optimizer.mean[None, :])
        elapsed = time.perf_counter() - t0
        last = Step(0, batch.evaluations, None, None, results[0], elapsed, numbers, repeated)
        if reason := publish(last):
            return finish(reason)
    while True:
        if optimizer.stop():
            return finish("optimizer")
        if optimizer.n_updates >= budget:
            return finish("budget")
        samples = optimizer.ask()
        results, costs, numbers, repeated = batch(samples)
        optimizer.tell(samples, costs)
        mean_result = None
        if eval_mean:
            means, _, mean_number, mean_repeated = batch(optimizer.mean[None, :])
            mean_result = means[0]
            numbers, repeated = numbers + mean_number, repeated + mean_repeated
        elapsed = elapsed0 + time.perf_counter() - t0
        last = Step(
            optimizer.n_updates, batch.evaluations, samples, results, mean_result, elapsed,
            numbers, repeated,
        )  # fmt: skip
        if reason := publish(last):
            return finish(reason)


def _first_reason(callbacks: Sequence[Callback], optimizer: AskTell, step: Step) -> str | None:
    for cb in callbacks:
        reason = cb.stop(optimizer, step)
        if reason:
            return str(reason)
    return None


def _evaluate(
    evaluate: BatchEvaluate, xs: NDArray[np.float64]
) -> tuple[list[Mapping[str, Any]], NDArray[np.float64]]:
    """The batch's results and their costs (n,), checked finite."""
    results = list(evaluate([row.copy() for row in xs]))
    if len(results) != len(xs):
        raise OptimizerError(
            f"evaluate returned {len(results)} results for {len(xs)} samples "
            "(it must be map-like: one result per sample, in order)"
        )
    for r in results:
        if not isinstance(r, Mapping) or "cost" not in r:
            raise OptimizerError(f"an evaluation result must be a mapping with a 'cost', got {r!r}")
    costs = np.array([float(r["cost"]) for r in results])
    check_finite_costs(costs)
    return results, costs


def history_row(optimizer: AskTell, step: Step) -> dict[str, Any]:
    """The :data:`HISTORY_COLUMNS` of a step (JSON data; None for what does not exist yet).

    ``cost_of_mean`` is the cost of the mean after the update, ``cost_best_sample`` and
    ``cost_mean_sample`` the best and average cost of its population, ``cost_best`` the best
    cost told so far, the sigma columns summarise ``optimizer.sigma`` after the update. (Wall
    time is not a column: rows are a pure function of the seed; ``step.elapsed`` has it.)
    """
    costs = None if step.results is None else np.array([r["cost"] for r in step.results])
    best = optimizer.best
    sigma = optimizer.sigma
    return {
        "update": step.update,
        "evaluations": step.evaluations,
        "cost_of_mean": None if step.mean_result is None else float(step.mean_result["cost"]),
        "cost_best_sample": None if costs is None else float(costs.min()),
        "cost_mean_sample": None if costs is None else float(costs.mean()),
        "cost_best": None if best is None or not math.isfinite(best.cost) else float(best.cost),
        "sigma_mean": float(np.mean(sigma)),
        "sigma_min": float(np.min(sigma)),
        "sigma_max": float(np.max(sigma)),
    }


@dataclass
class History(Callback):
    """Records one row per step: :func:`history_row` plus ``extra(step)``.

    Attributes:
        extra: further columns of a step (e.g. cost parts of the mean), or None.
        rows: the rows so far (JSON data).
    """

    extra: Callable[[Step], Mapping[str, Any]] | None = None
    rows: list[dict[str, Any]] = field(default_factory=list)

    def on_step(self, optimizer: AskTell, step: Step) -> None:
        row = history_row(optimizer, step)
        if self.extra is not None:
            row.update(self.extra(step))
        self.rows.append(row)


class StopByCallback(Callback):
    """``fn(optimizer, row)`` after each step with that step's history row (``history`` must come
    before it in the callbacks); a truthy return stops the loop (reason "callback")."""

    def __init__(self, fn: Callable[[AskTell, dict[str, Any]], bool | None], history: History):
        self.fn, self.history, self.stopped = fn, history, False

    def on_step(self, optimizer: AskTell, step: Step) -> None:
        self.stopped = bool(self.fn(optimizer, dict(self.history.rows[-1])))

    def stop(self, optimizer: AskTell, step: Step) -> str | None:
        return "callback" if self.stopped else None


@dataclass
class StopWhenAny(Callback):
    """Stops (reason ``key``) once any evaluation of a step (a sample or the mean) has a truthy
    ``key`` in its result, e.g. ``StopWhenAny("success")`` for a runtime-to-success benchmark."""

    key: str

    def stop(self, optimizer: AskTell, step: Step) -> str | None:
        results = [*(step.results or ()), *([step.mean_result] if step.mean_result else [])]
        return self.key if any(r.get(self.key) for r in results) else None


@dataclass
class StopAtCost(Callback):
    """Stops (reason "threshold") once the cost of the mean is at or below ``threshold``."""

    threshold: float

    def stop(self, optimizer: AskTell, step: Step) -> str | None:
        if step.mean_result is not None and step.mean_result["cost"] <= self.threshold:
            return "threshold"
        return None
