"""What a run shows and keeps per update beside the optimiser's own history: the mean's cost
parts and per-task outcome (history columns) and the progress bar."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from optimizers import Callback, Optimizer, Step

__all__ = ["ProgressBar", "mean_columns"]


def mean_columns(tasks: Sequence[str]) -> Callable[[Step], dict[str, Any]]:
    """History columns of a run beyond :data:`optimizers.HISTORY_COLUMNS`: the mean's cost
    parts (``trajectory_cost_of_mean``, ``goal_cost_of_mean``), its per-task
    ``goals_reached.<task>`` and ``final_errors.<task>``, and ``elapsed`` [s]."""

    def extra(step: Step) -> dict[str, Any]:
        mean = step.mean_result
        row = {
            "trajectory_cost_of_mean": mean["trajectory_cost"],
            "goal_cost_of_mean": mean["goal_cost"],
        }
        for name in tasks:
            row[f"goals_reached.{name}"] = mean["goals_reached"].get(name)
            row[f"final_errors.{name}"] = mean["final_errors"].get(name)
        row["elapsed"] = step.elapsed
        return row

    return extra


class ProgressBar(Callback):
    """tqdm bar of a run: update, the result so far (its cost, and whether it succeeds), cost of
    the mean, rollouts/s, ETA."""

    def __init__(
        self, total: int, opt: Optimizer, desc: str, enabled: bool, state: dict | None = None
    ) -> None:
        self.state = {} if state is None else state
        from tqdm import tqdm

        self.bar = tqdm(
            total=total,
            initial=min(opt.n_updates, total),
            unit="update",
            desc=desc,
            disable=not enabled,
            dynamic_ncols=True,
        )
        self.t0, self.rollouts = time.perf_counter(), 0

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.bar.close()

    def on_step(self, optimizer: Optimizer, step: Step) -> None:
        result = self.state.get("result")
        self.rollouts += len(step.results or ()) + (step.mean_result is not None)
        rate = self.rollouts / max(time.perf_counter() - self.t0, 1e-9)
        self.bar.set_postfix(
            {
                "best": "-" if result is None else f"{result['cost']:.4g}",
                "success": "-" if result is None else ("yes" if result["success"] else "no"),
                "mean": f"{step.mean_result['cost']:.4g}",
                "rollouts/s": f"{rate:.2f}",
            },
            refresh=False,
        )
        if step.update > 0:
            self.bar.update(1)
