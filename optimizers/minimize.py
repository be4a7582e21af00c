"""``minimize(f, optimizer)``: the loop of :mod:`optimizers.driver` for a plain cost function."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from optimizers.driver import HISTORY_COLUMNS, Callback, History, Step, StopByCallback, drive
from optimizers.errors import OptimizerError
from optimizers.protocol import AskTell

__all__ = ["HISTORY_COLUMNS", "Evaluate", "minimize"]

CostFunction = Callable[[NDArray[np.float64]], Any]
"""``f(x) -> cost`` or ``f(x) -> (cost, {part_name: part_value})`` with ``x`` of shape (dim,)."""

Evaluate = Callable[[CostFunction, Sequence[NDArray[np.float64]]], Iterable[Any]]
"""Map-like ``evaluate(f, xs)`` returning ``f(x)`` for every ``x`` in ``xs``, in order."""


def minimize(
    f: CostFunction,
    optimizer: AskTell,
    updates: int = 100,
    *,
    evaluate: Evaluate = map,
    callback: Callable[[AskTell, dict[str, Any]], bool | None] | None = None,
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
        optimizer: any :class:`~optimizers.protocol.AskTell`: an
            :class:`~optimizers.base.Optimizer` or an adapted one (:func:`optimizers.adapt`).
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
        eval_mean: evaluate ``f`` at the mean after every update (column ``cost_of_mean``, NaN
            when False).

    Returns:
        The history, one row per update, columns :data:`HISTORY_COLUMNS` then parts:

        - ``update``: ``optimizer.n_updates`` after this update (continues across calls).
        - ``evaluations``: evaluations of ``f`` so far, samples and means (continues across
          calls, counting one mean per earlier update when ``eval_mean``).
        - ``cost_of_mean``: ``f(optimizer.mean)`` after the update, or NaN.
        - ``cost_best_sample``, ``cost_mean_sample``: best and average cost of this population.
        - ``cost_best``: best cost told so far (``optimizer.best.cost``).
        - ``sigma_mean``, ``sigma_min``, ``sigma_max``: summary of ``optimizer.sigma`` after the
          update.
        - ``<part>_best_sample`` and ``<part>_of_mean`` for every part ``f`` returns (NaN in
          rows where a part is missing).

    Raises:
        NonFiniteCostError: if ``f`` returns a non-finite cost (also at the mean).
        OptimizerError: if ``f`` returns something else than a float or ``(float, dict)``, or
            ``evaluate`` returns the wrong number of results.
    """
    if isinstance(updates, bool) or not isinstance(updates, int | np.integer) or updates < 0:
        raise OptimizerError(f"updates must be a non-negative integer, got {updates!r}")

    def batch(xs: Sequence[NDArray[np.float64]]) -> list[dict[str, Any]]:
        return [_split_result(r) for r in evaluate(f, list(xs))]

    history = History(extra=_parts_columns)
    callbacks: list[Callback] = [history]
    if callback is not None:
        callbacks.append(StopByCallback(callback, history))
    done = optimizer.n_updates
    start = None
    if done:
        evaluations = optimizer.n_evaluations + (done if eval_mean else 0)
        start = Step(done, evaluations, None, None, None, 0.0)
    drive(
        optimizer,
        batch,
        done + int(updates),
        callbacks=callbacks,
        eval_mean=eval_mean,
        start=start,
        cache=False,  # every action is an evaluation of f, as the history counts them
    )
    if not history.rows:
        return pd.DataFrame(columns=list(HISTORY_COLUMNS))
    frame = pd.DataFrame(history.rows).fillna(value=math.nan)
    extra = [c for c in frame.columns if c not in HISTORY_COLUMNS]
    return frame[[*HISTORY_COLUMNS, *extra]].astype({c: float for c in HISTORY_COLUMNS[2:]})


def _parts_columns(step: Step) -> dict[str, float]:
    """``<part>_best_sample`` and ``<part>_of_mean`` of a step."""
    row: dict[str, float] = {}
    if step.results:
        best = min(step.results, key=lambda r: r["cost"])
        row.update({f"{k}_best_sample": v for k, v in best["parts"].items()})
    if step.mean_result is not None:
        row.update({f"{k}_of_mean": v for k, v in step.mean_result["parts"].items()})
    return row


def _split_result(result: Any) -> dict[str, Any]:
    """``cost`` or ``(cost, parts)`` -> ``{"cost": cost, "parts": parts}``."""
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
    return {"cost": cost_value, "parts": part_values}
