"""Are a scenario's tasks compatible? Each task alone, each pair, and the "auto" threshold.

Every evaluation here runs the scenario restricted to some of its optimised tasks (the standing
task is always there) with the fitted DMPs (action 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import combinations
from typing import Any

import pandas as pd

from mtof_gym.cost import auto_threshold
from mtof_gym.defaults import DEFAULT_MARGIN
from mtof_gym.errors import OptimizationError
from mtof_gym.registration import GENERIC_ID
from mtof_gym.run.evaluators import EnvSpec, Evaluator

__all__ = [
    "DEFAULT_MARGIN",
    "INTERFERENCE_RATIO",
    "compatibility_threshold",
    "interference_table",
    "pair_verdicts",
    "scenario_env",
]

INTERFERENCE_RATIO = 1.5
"""A pair whose cost exceeds this multiple of the sum of its tasks' costs alone interferes."""


def scenario_env(spec: EnvSpec, scenario) -> EnvSpec:
    """The env of ``scenario`` (a restriction of ``spec``'s scenario, its instance and overrides
    applied) through the generic id: a shipped id runs its own scenario, and the instance is
    already in ``scenario``'s goals (it is not applied twice)."""
    kwargs = {k: v for k, v in spec.kwargs.items() if k != "instance"}
    return EnvSpec(GENERIC_ID, {**kwargs, "scenario": scenario})


def _restricted(spec: EnvSpec, scenario, names: Sequence[str]) -> EnvSpec:
    """The env of ``scenario`` with only ``names`` optimised (see :func:`scenario_env`)."""
    return scenario_env(spec, scenario.with_tasks(list(names)))


def compatibility_threshold(
    evaluator: Evaluator, scenario, margin: float = DEFAULT_MARGIN
) -> tuple[float, dict[str, float]]:
    """The "auto" threshold: each optimised task alone with the standing task, fitted DMPs.

    The cost of a set of compatible tasks is close to the sum of their costs alone, so a run
    whose mean costs at most ``sum(costs alone) * (1 + margin)`` has removed the interference.

    Args:
        evaluator: evaluates the single-task envs (in parallel on a worker backend).
        scenario: the full scenario (``env.unwrapped.base_scenario``).
        margin: the threshold is ``sum(costs alone) * (1 + margin)``.

    Returns:
        (threshold, cost of each task alone)
    """
    if not (math.isfinite(margin) and margin >= 0):
        raise OptimizationError(f"threshold margin must be a finite number >= 0, got {margin!r}")
    singles = scenario.alone()
    records = evaluator.run([(scenario_env(evaluator.spec, s), None) for s in singles.values()])
    alone = {n: r["cost"] for n, r in zip(singles, records, strict=True)}
    return auto_threshold(alone, margin), alone


def interference_table(evaluator: Evaluator, scenario) -> pd.DataFrame:
    """Each optimised task alone and each pair, with the standing task, with the fitted DMPs.

    Returns:
        One row per combination (``tasks`` like "left_hand + right_hand"): ``cost``,
        ``trajectory_cost``, ``goal_cost``, ``fell``, ``termination_reason``, ``sum_alone`` (the
        sum of the costs of its tasks alone), and per task ``final_errors.<task>`` [m] and
        ``goals_reached.<task>`` (NaN where the task is not in the combination).
    """
    names = [t.name for t in scenario.optimised_tasks]
    combos = [(n,) for n in names] + list(combinations(names, 2))
    records = evaluator.run([(_restricted(evaluator.spec, scenario, c), None) for c in combos])
    alone = {c[0]: r["cost"] for c, r in zip(combos, records, strict=True) if len(c) == 1}
    rows = []
    for combo, rec in zip(combos, records, strict=True):
        row: dict[str, Any] = {"tasks": " + ".join(combo)}
        for key in ("cost", "trajectory_cost", "goal_cost", "fell", "termination_reason"):
            row[key] = rec[key]
        row["sum_alone"] = sum(alone[n] for n in combo)
        for n in names:
            row[f"final_errors.{n}"] = rec["final_errors"].get(n, math.nan)
            row[f"goals_reached.{n}"] = rec["goals_reached"].get(n, math.nan)
        rows.append(row)
    return pd.DataFrame(rows)


def pair_verdicts(table: pd.DataFrame) -> list[dict[str, Any]]:
    """What :func:`interference_table` says of each pair.

    A pair is judged only when both of its tasks succeed alone (complete episode, goal reached):
    the ratio of its cost to the sum of their costs alone says nothing about a task that fails on
    its own.

    Returns:
        One dict per pair: ``tasks``, ``verdict`` ("interfere", "compatible" or "not judged"),
        ``ratio`` (cost / sum alone, or None when not judged) and ``failing_alone``: one entry per
        task of the pair that fails alone, ``{"task", "error", "reason"}`` with the final error
        [m] and why it fails ("fell", "qp_failure", ... or "goal not reached").
    """
    singles = table[~table["tasks"].str.contains(" + ", regex=False)].set_index("tasks")
    verdicts = []
    for _, row in table[table["tasks"].str.contains(" + ", regex=False)].iterrows():
        failing = []
        for task in row["tasks"].split(" + "):
            alone = singles.loc[task]
            ended = (
                alone["termination_reason"]
                if isinstance(alone["termination_reason"], str)
                else None
            )
            if ended is None and bool(alone[f"goals_reached.{task}"]):
                continue
            reason = ended or "goal not reached"
            failing.append(
                {"task": task, "error": float(alone[f"final_errors.{task}"]), "reason": reason}
            )
        if failing:
            verdicts.append(
                {
                    "tasks": row["tasks"],
                    "verdict": "not judged",
                    "ratio": None,
                    "failing_alone": failing,
                }
            )
            continue
        ratio = row["cost"] / row["sum_alone"] if row["sum_alone"] > 0 else math.inf
        verdict = "interfere" if ratio > INTERFERENCE_RATIO else "compatible"
        verdicts.append(
            {"tasks": row["tasks"], "verdict": verdict, "ratio": ratio, "failing_alone": []}
        )
    return verdicts
