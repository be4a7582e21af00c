"""Compatibility cost, paper eq. 10 (docs/model.md, "Compatibility cost").

For each optimised task k over its active ticks t = 1..N_k (motion time >= 0):
``J_k = (1/N_k) sum_t ||x_rec(t) - x_ref(t)||^2 + w ||x_rec(t_end) - x_ref(t_end)||^2`` with t_end
its last active tick; ``J = sum_k J_k``. An episode that ended early (fall, failed QP, non-finite
state) costs what it accumulated so far plus a penalty that grows with the time lost, so it stays
finite and failing earlier costs more.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .simulation import Recording

__all__ = ["FAILURE_PENALTY", "CostBreakdown", "compatibility_cost"]

#: Base of the cost added to an episode that ended early [m^2], scaled by (1 + the fraction of
#: the episode lost) so that failing earlier always costs more (a flat penalty on top of the cost
#: accumulated so far would reward failing at once). A complete episode whose hands miss their
#: goals by 10 cm costs about 0.1; a failure costs 0.5 to 1.0 more than its cost so far.
FAILURE_PENALTY = 0.5


@dataclass(frozen=True)
class CostBreakdown:
    """The cost and its labelled parts [m^2].

    Attributes:
        total: J, including the failure penalty if any.
        trajectory: sum over tasks of the mean squared tracking error.
        goal: sum over tasks of w times the squared error at the last active tick.
        penalty: the failure penalty (0 for a complete episode).
        per_task: task name -> (trajectory part, goal part).
        end_tracking_errors: task name -> distance from the palm to the reference at its last active
            tick [m].
    """

    total: float
    trajectory: float
    goal: float
    penalty: float
    per_task: dict[str, tuple[float, float]]
    end_tracking_errors: dict[str, float]


def compatibility_cost(
    rec: Recording,
    task_names: dict[str, str] | None = None,
    *,
    goal_weight: float = 10.0,
    penalty: float = FAILURE_PENALTY,
) -> CostBreakdown:
    """Eq. 10 from a recording.

    Args:
        rec: the rollout's recording.
        task_names: hand side -> task name for the result's keys (default "<side>_hand").
        goal_weight: w, the weight of the goal part.
        penalty: base penalty of an episode that ended early, times (1 + fraction lost).

    Returns:
        The cost and its parts.
    """
    if not (np.isfinite(goal_weight) and goal_weight >= 0):
        raise ValueError(f"goal_weight={goal_weight!r} must be finite and >= 0")
    names = task_names or {s: f"{s}_hand" for s in rec.hands}
    per_task: dict[str, tuple[float, float]] = {}
    final: dict[str, float] = {}
    counted = rec.t >= 0.0
    for i, side in enumerate(rec.hands):
        mask = rec.active[i] & counted
        name = names[side]
        if not mask.any():
            per_task[name] = (0.0, 0.0)
            final[name] = float("nan") if rec.n_ticks == 0 else 0.0
            continue
        err = rec.position[i, mask] - rec.reference[i, mask]  # (N_k, 3)
        sq = np.einsum("ij,ij->i", err, err)
        per_task[name] = (float(sq.mean()), float(goal_weight * sq[-1]))
        final[name] = float(np.sqrt(sq[-1]))
    trajectory = float(sum(p[0] for p in per_task.values()))
    goal = float(sum(p[1] for p in per_task.values()))
    extra = 0.0
    if rec.termination_reason is not None:
        planned = max(rec.n_planned, rec.n_ticks, 1)
        extra = penalty * (1.0 + (planned - rec.n_ticks) / planned)
    return CostBreakdown(trajectory + goal + extra, trajectory, goal, extra, per_task, final)
