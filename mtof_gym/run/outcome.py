"""What ends a run and what it returns: its result is the best action it evaluated.

The simulation is deterministic, so an evaluated action that meets the scenario's success rule
is a verified solution. :class:`BestEvaluated` keeps, across every evaluation of a run (samples
and means, across resumes through the checkpoint), the best one: a success before a failure,
then the lower cost. The stop rules here end a run once it has one (:class:`StopAtSuccess`),
once an evaluated action costs at most a target (:class:`StopAtTarget`), or before an update
would exceed a budget of rollouts (:class:`StopAtRollouts`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from optimizers import Callback, Step

__all__ = ["RESULT_KEYS", "BestEvaluated", "StopAtRollouts", "StopAtSuccess", "StopAtTarget"]

#: What the run's result keeps of its evaluation's record.
RESULT_KEYS = (
    "cost", "success", "goals_reached", "time_to_reach", "final_errors", "rule_errors",
    "termination_reason", "compatible",
)  # fmt: skip


def _key(success: bool, cost: float) -> tuple[bool, float]:
    return (not success, cost if math.isfinite(cost) else math.inf)


class BestEvaluated(Callback):
    """Keeps ``state["result"]``: the best evaluated action of the run so far.

    ``state`` is the run's checkpointed state, so a resumed run goes on from the result it had.
    The result is a mapping: ``x`` (the action), ``cost``, ``success``, ``evaluation`` (its
    1-based number among the run's rollouts), ``update``, ``is_mean`` and ``record`` (the
    :data:`RESULT_KEYS` of its evaluation's record).
    """

    def __init__(self, state: dict[str, Any]) -> None:
        self.state = state

    def on_step(self, optimizer, step: Step) -> None:
        candidates: list[tuple[np.ndarray, Mapping[str, Any], bool]] = []
        if step.results is not None:
            candidates += [(x, r, False) for x, r in zip(step.samples, step.results, strict=True)]
        if step.mean_result is not None:
            candidates.append((np.asarray(optimizer.mean), step.mean_result, True))
        numbers = step.evaluation_numbers()
        for k, (x, record, is_mean) in enumerate(candidates):
            success, cost = bool(record.get("success")), float(record["cost"])
            current = self.state.get("result")
            if current is not None and _key(success, cost) >= _key(
                current["success"], current["cost"]
            ):
                continue
            self.state["result"] = {
                "x": [float(v) for v in np.asarray(x, dtype=float)],
                "cost": cost,
                "success": success,
                "evaluation": numbers[k],
                "update": step.update,
                "is_mean": is_mean,
                "record": {key: record.get(key) for key in RESULT_KEYS if key in record},
            }


@dataclass
class StopAtSuccess(Callback):
    """Stops (reason "success") once the run's result meets the scenario's success rule."""

    state: dict[str, Any]

    def stop(self, optimizer, step: Step) -> str | None:
        result = self.state.get("result")
        return "success" if result is not None and result["success"] else None


@dataclass
class StopAtTarget(Callback):
    """Stops (reason "target") once an evaluated action costs at most ``target``."""

    state: dict[str, Any]
    target: float

    def stop(self, optimizer, step: Step) -> str | None:
        result = self.state.get("result")
        if result is not None and result["cost"] <= self.target:
            return "target"
        return None


@dataclass
class StopAtRollouts(Callback):
    """Stops (reason "budget") before an update would take the run past ``budget`` rollouts
    (an update costs ``per_update``: its population and the evaluation of its mean)."""

    budget: int
    per_update: int

    def stop(self, optimizer, step: Step) -> str | None:
        return "budget" if step.evaluations + self.per_update > self.budget else None
