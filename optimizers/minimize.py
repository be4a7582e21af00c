"""An optimisation loop built from ``ask``, ``tell`` and ``stop`` alone, recording a history."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from optimizers.base import Optimizer, check_finite_costs
from optimizers.errors import OptimizerError

__all__ = ["HISTORY_COLUMNS", "Evaluate", "minimize"]

CostFunction = Callable[[NDArray[np.float64]], Any]
"""``f(x) -> cost`` or ``f(x) -> (cost, {part_name: part_value})`` with ``x`` of shape (dim,)."""

Evaluate = Callable[[CostFunction, Sequence[NDArray[np.float64]]], Iterable[Any]]
"""Map-like ``evaluate(f, xs)`` returning ``f(x)`` for every ``x`` in ``xs``, in order."""

HISTORY_COLUMNS = (
    "update",
    "evaluations",
    "cost_best_sample",
    "cost_mean_sample",
    "cost_best",
    "cost_at_mean",
    "sigma_mean",
    "sigma_min",
    "sigma_max",
)
"""The fixed columns of the history, in order (cost parts follow them)."""


def minimize(
    f: CostFunction,
    optimizer: Optimizer,
    updates: int = 100,
    *,
    evaluate: Evaluate = map,
    callback: Callable[[Optimizer, dict[str, Any]], bool | None] | None = None,
    eval_mean: bool = True,
) -> pd.DataFrame:
    """Minimise ``f`` with ``optimizer`` for at most ``updates`` updates.

    Each update: stop if ``optimizer.stop()``; ``ask()``; evaluate the population with
    ``evaluate(f, rows)``; ``tell()``; if ``eval_mean``, evaluate ``f`` at the updated
    ``optimizer.mean`` (one extra evaluation per update, made through ``evaluate`` as well, so on a
    worker pool it is one extra round trip: pass ``eval_mean=False`` to save it); record one history
    row; call ``callback``. The optimiser is updated in place, so calling ``minimize`` again (or on
    an optimiser restored from a checkpoint) continues the run.

    Args:
        f: cost function of one parameter vector (dim,), returning a finite float, or a tuple
            ``(cost, parts)`` with ``parts`` a dict of named float parts of the cost (DmpBbo-style
            labelled parts), which are recorded as extra columns.
        optimizer: any :class:`~optimizers.base.Optimizer`.
        updates: maximum number of updates (``tell`` calls) in this call.
        evaluate: map-like ``evaluate(f, xs) -> iterable of f(x)``, order preserved, where ``xs``
            is a list of (dim,) arrays (each a private copy). The builtin ``map`` (default,
            serial), ``multiprocessing.Pool(...).map`` and a ``concurrent.futures`` executor's
            ``.map`` fit as they are (``f`` must then be picklable, e.g. a module-level
            function); so does a Ray mapper such as
            ``lambda f, xs: ray.get([ray.remote(f).remote(x) for x in xs])`` or
            ``ray.util.multiprocessing.Pool().map``.
        callback: ``callback(optimizer, row)`` after each update, with ``row`` the history row as a
            dict; returning True stops the loop (after that row is recorded).
        eval_mean: evaluate ``f`` at the mean after every update (column ``cost_at_mean``, NaN
            when False). That evaluation is not counted in ``evaluations``.

    Returns:
        The history, one row per update, columns :data:`HISTORY_COLUMNS` then parts:

        - ``update``: ``optimizer.n_updates`` after this update (continues across calls).
        - ``evaluations``: ``optimizer.n_evaluations``, samples told so far.
        - ``cost_best_sample``, ``cost_mean_sample``: best and average cost of this population.
        - ``cost_best``: best cost told so far (``optimizer.best.cost``).
        - ``cost_at_mean``: ``f(optimizer.mean)`` after the update, or NaN.
        - ``sigma_mean``, ``sigma_min``, ``sigma_max``: summary of ``optimizer.sigma`` after the
          update.
        - ``cost_best_sample_<part>`` and ``cost_at_mean_<part>`` for every part ``f`` returns
          (NaN in rows where a part is missing).

    Raises:
        NonFiniteCostError: if ``f`` returns a non-finite cost (also at the mean).
        OptimizerError: if ``f`` returns something else than a float or ``(float, dict)``, or
            ``evaluate`` returns the wrong number of results.
    """
    if isinstance(updates, bool) or not isinstance(updates, int | np.integer) or updates < 0:
        raise OptimizerError(f"updates must be a non-negative integer, got {updates!r}")
    rows: list[dict[str, Any]] = []
    for _ in range(int(updates)):
        if optimizer.stop():
            break
        samples = optimizer.ask()
        costs, parts = _evaluate(f, evaluate, samples)
        optimizer.tell(samples, costs)

        i_best = int(np.argmin(costs))
        best = optimizer.best
        sigma = optimizer.sigma
        row: dict[str, Any] = {
            "update": optimizer.n_updates,
            "evaluations": optimizer.n_evaluations,
            "cost_best_sample": float(costs[i_best]),
            "cost_mean_sample": float(np.mean(costs)),
            "cost_best": math.nan if best is None else best.cost,
            "cost_at_mean": math.nan,
            "sigma_mean": float(np.mean(sigma)),
            "sigma_min": float(np.min(sigma)),
            "sigma_max": float(np.max(sigma)),
        }
        row.update({f"cost_best_sample_{k}": v for k, v in parts[i_best].items()})
        if eval_mean:
            mean_costs, mean_parts = _evaluate(f, evaluate, optimizer.mean[None, :])
            row["cost_at_mean"] = float(mean_costs[0])
            row.update({f"cost_at_mean_{k}": v for k, v in mean_parts[0].items()})
        rows.append(row)
        if callback is not None and callback(optimizer, dict(row)):
            break
    if not rows:
        return pd.DataFrame(columns=list(HISTORY_COLUMNS))
    history = pd.DataFrame(rows)
    extra = [c for c in history.columns if c not in HISTORY_COLUMNS]
    return history[[*HISTORY_COLUMNS, *extra]]


def _evaluate(
    f: CostFunction, evaluate: Evaluate, samples: NDArray[np.float64]
) -> tuple[NDArray[np.float64], list[dict[str, float]]]:
    """Evaluate every row; return the costs (n,) and each row's parts."""
    results = list(evaluate(f, [row.copy() for row in samples]))
    if len(results) != len(samples):
        raise OptimizerError(
            f"evaluate returned {len(results)} results for {len(samples)} samples "
            "(it must be map-like: one result per sample, in order)"
        )
    costs = np.empty(len(results))
    parts: list[dict[str, float]] = []
    for i, result in enumerate(results):
        costs[i], part = _split_result(result)
        parts.append(part)
    check_finite_costs(costs)
    return costs, parts


def _split_result(result: Any) -> tuple[float, dict[str, float]]:
    """``cost`` or ``(cost, parts)`` -> ``(cost, parts)``."""
    parts: Mapping[str, Any] = {}
    cost = result
    if isinstance(result, tuple):
        if len(result) != 2 or not isinstance(result[1], Mapping):
            raise OptimizerError(
                "f must return a float or a (float, dict of named parts) tuple, got a tuple "
                f"{result!r}"
            )
        cost, parts = result
    try:
        cost_value = float(cost)
        part_values = {str(k): float(v) for k, v in parts.items()}
    except (TypeError, ValueError) as exc:
        raise OptimizerError(
            f"f must return a float or a (float, dict of named float parts) tuple, got {result!r}"
        ) from exc
    return cost_value, part_values
