"""Success rules: when a task has reached its goal, and when an episode succeeds.

A scenario names its rule in its ``[success]`` table (``at``) and the tasks whose goals its
success needs (``goals``, default every optimised task). Every rule reads the distance of each
task's point (palm, other frame or CoM) to its goal at every recorded tick; "within reach" is
under :data:`REACHED` (2 cm). The v1 scenarios use the two rules written for them, fixed before
any of their results were measured (CHANGELOG.md, "Environments"):

- ``"settled"``: a task is reached when its error is under 2 cm from at most
  :data:`SETTLE_WINDOW` (0.5 s) after its end time until the end of the episode, or until its
  deactivation, and the episode completes (no fall, no failed QP), a deactivated task included;
- ``"attained"``: a task is reached when its error is under 2 cm at its own end time, and the
  episode completes (the paper's "attains its goal" for a task whose goal is lost afterwards:
  test case 2 without deactivation).

The v0 scenarios keep the rules they were given (``"end"``: within 2 cm at the end of the
episode, after the hold, or at the task's deactivation, a deactivated task counting even if the
episode fails later; ``"end_time"``: ``"end"``'s per-task verdicts, success judged at each
task's end time in a complete episode).

Every rule also reports each task's ``time_to_reach``: the motion time [s] after which its error
stays under 2 cm up to the end of the episode (or its deactivation), None if it ends over 2 cm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mtof_gym.errors import InvalidArgument

__all__ = ["REACHED", "RULES", "SETTLE_WINDOW", "TaskOutcome", "episode_success", "outcomes"]

#: A goal is within reach when the task's point is closer to it than this [m].
REACHED = 0.02
#: "settled": the error must be under :data:`REACHED` from this long after the task's end time [s].
SETTLE_WINDOW = 0.5
#: The success rules a scenario may name (``[success] at``).
RULES = ("settled", "attained", "end", "end_time")


@dataclass(frozen=True)
class TaskOutcome:
    """How one task ended.

    Attributes:
        final_error: distance to the goal at the end of the episode, or at the deactivation tick
            for a deactivated task [m].
        error_at_end_time: the distance at the task's end time (its duration), or at the last
            tick run if the episode ended before [m].
        time_to_reach: motion time after which the distance stays under :data:`REACHED` up to
            the end (or the deactivation) [s], None if it ends over it.
        reached: the scenario's rule says the goal is reached.
        deactivated: motion time of the deactivation [s], or None.
        rule_error: the largest error the rule looks at [m]: over its window from
            :data:`SETTLE_WINDOW` after the end time to the end (or the deactivation) for
            "settled" (the distance at the end of the window if the episode ended before it),
            at the end time for "attained" and "end_time", at the end for "end". A goal the rule
            reaches has ``rule_error < REACHED``; a witness needs a margin on it.
    """

    final_error: float
    error_at_end_time: float
    time_to_reach: float | None
    reached: bool
    deactivated: float | None
    rule_error: float = float("inf")


def outcomes(
    t: np.ndarray,
    distances: np.ndarray,
    durations: Sequence[float],
    deactivated_at: Sequence[int | None],
    complete: bool,
    rule: str,
) -> list[TaskOutcome]:
    """Each task's outcome under ``rule``.

    Args:
        t: motion time of each recorded tick [s]  # (n,)
        distances: each task's distance to its goal at each tick [m]  # (n_tasks, n)
        durations: each task's duration (its end time) [s].
        deactivated_at: each task's deactivation tick, or None.
        complete: the episode ran to its end (no fall, failed QP or non-finite state).
        rule: one of :data:`RULES`.

    Raises:
        ValueError: unknown rule (the message lists the valid ones).
    """
    if rule not in RULES:
        raise InvalidArgument(f"unknown success rule {rule!r}; valid rules: {', '.join(RULES)}")
    out = []
    n = len(t)
    for dist, duration, k_deact in zip(distances, durations, deactivated_at, strict=True):
        if n == 0:
            out.append(TaskOutcome(float("inf"), float("inf"), None, False, None, float("inf")))
            continue
        last = k_deact if k_deact is not None else n - 1
        k_end = min(int(np.searchsorted(t, duration - 1e-9)), n - 1)
        final, at_end = float(dist[last]), float(dist[k_end])
        over = np.flatnonzero(dist[: last + 1] >= REACHED)
        if final >= REACHED:
            ttr = None
        else:
            first = int(over[-1]) + 1 if over.size else 0
            ttr = max(float(t[first]), 0.0)
        if rule == "settled":
            reached = complete and ttr is not None and ttr <= duration + SETTLE_WINDOW + 1e-9
        elif rule == "attained":
            reached = complete and at_end < REACHED
        else:  # the v0 rules' verdict
            reached = (complete or k_deact is not None) and final < REACHED
        deact = float(t[k_deact]) if k_deact is not None else None
        if rule == "settled":
            window = dist[np.searchsorted(t, duration + SETTLE_WINDOW - 1e-9) : last + 1]
            rule_error = float(window.max()) if window.size else final
        elif rule in ("attained", "end_time"):
            rule_error = at_end
        else:
            rule_error = final
        out.append(TaskOutcome(final, at_end, ttr, bool(reached), deact, rule_error))
    return out


def episode_success(
    outcome: dict[str, TaskOutcome], needed: Sequence[str], complete: bool, rule: str
) -> bool:
    """The episode succeeds: every needed task reached by the rule (v0's ``"end_time"``: each
    within reach at its end time, in a complete episode)."""
    if rule == "end_time":
        return complete and all(outcome[n].error_at_end_time < REACHED for n in needed)
    return all(outcome[n].reached for n in needed)
