"""Compatibility cost, paper eq. 10 (docs/model.md, "Compatibility cost").

For each optimised task k over its active ticks t = 1..N_k (motion time >= 0):
``J_k = (1/N_k) sum_t ||x_rec(t) - x_ref(t)||^2 + w ||x_rec(t_end) - x_ref(t_end)||^2`` with t_end
its last active tick; ``J = sum_k J_k``. An episode that ended early (fall, failed QP, non-finite
state) costs what it accumulated so far plus a penalty that grows with the time lost, so it stays
finite and failing earlier costs more.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mtof_gym.errors import InvalidArgument

if TYPE_CHECKING:  # a type only: the scenario parser imports this module, and needs no MuJoCo
    from mtof_gym.sim.recording import Recording

__all__ = [
    "BALANCE_BAND",
    "COST_TERMS",
    "DEFAULT_COST",
    "FAILURE_PENALTY",
    "GOAL_WEIGHT",
    "JOINT_LIMIT_BAND",
    "LEGACY_DEFAULT_COST",
    "RULE_FREE",
    "RULE_WORST",
    "CostBreakdown",
    "auto_threshold",
    "balance",
    "check_cost",
    "compatibility_cost",
    "cost_terms",
    "energy",
    "joint_limits",
    "joint_margins",
    "punctuality",
    "rule_shortfall",
    "support_margins",
    "weighted_cost",
]

#: Base of the cost added to an episode that ended early [m^2], scaled by (1 + the fraction of
#: the episode lost) so that failing earlier always costs more (a flat penalty on top of the cost
#: accumulated so far would reward failing at once). A complete episode whose hands miss their
#: goals by 10 cm costs about 0.1; a failure costs 0.5 to 1.0 more than its cost so far.
FAILURE_PENALTY = 0.5

#: w of eq. 10: the weight of each task's squared error at its last active tick.
GOAL_WEIGHT = 10.0


@dataclass(frozen=True)
class CostBreakdown:
    """The cost and its labelled parts [m^2].

    Attributes:
        total: J, including the failure penalty if any.
        trajectory: sum over tasks of the mean squared tracking error.
        goal: sum over tasks of w times the squared error at the last active tick.
        penalty: the failure penalty (0 for a complete episode).
        per_task: task name -> (trajectory part, goal part).
        end_tracking_errors: task name -> distance from the task's point to the reference at its
            last active tick [m].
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
    goal_weight: float = GOAL_WEIGHT,
    penalty: float = FAILURE_PENALTY,
) -> CostBreakdown:
    """Eq. 10 from a recording.

    Args:
        rec: the rollout's recording.
        task_names: task key (``rec.tasks``) -> task name for the result's keys (default: the
            key itself, e.g. "left_hand").
        goal_weight: w, the weight of the goal part.
        penalty: base penalty of an episode that ended early, times (1 + fraction lost).

    Returns:
        The cost and its parts.
    """
    if not (np.isfinite(goal_weight) and goal_weight >= 0):
        raise InvalidArgument(f"goal_weight={goal_weight!r} must be finite and >= 0")
    names = task_names or {key: key for key in rec.tasks}
    per_task: dict[str, tuple[float, float]] = {}
    final: dict[str, float] = {}
    counted = rec.t >= 0.0
    for i, key in enumerate(rec.tasks):
        mask = rec.active[i] & counted
        name = names[key]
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


# ------------------------------------------------------------------------------------------------
# named cost terms: eq. 10 and the criteria beyond it (docs/model.md, "Cost terms")

COST_TERMS = ("eq10", "punctuality", "energy", "joint_limits", "balance", "rule")
"""The names a cost may weight (scenario ``[cost]`` table or the env's ``cost=`` kwarg)."""

DEFAULT_COST = {"eq10": 1.0, "rule": 0.1}
"""The cost of a scenario file without a ``[cost]`` table: eq. 10 plus 0.1 ``rule`` (the weight
chosen on the design set of issue 31, ``benchmarks/results/alignment/design.json``; every v2
scenario's cost is its v1 cost plus this ``rule``)."""

LEGACY_DEFAULT_COST = {"eq10": 1.0}
"""The default cost before v2 (the paper's cost alone): what ``MTOF-Scenario-v0`` gives a file
without a ``[cost]`` table."""

#: ``rule`` is 0 while every goal the success rule needs is at most this far where the rule
#: looks [m]: the witnesses' margin (``mtof_gym.scenarios.witness.MARGIN_ERROR``, the same
#: number, a test checks), half a centimetre inside the rule's 2 cm.
RULE_FREE = 0.015
#: ... and a needed goal counts fully (1) from this far [m]: "not reached" (docs/model.md).
RULE_WORST = 0.05
#: ``joint_limits`` is 0 while every joint stays this far from its stops [rad].
JOINT_LIMIT_BAND = 0.1
#: ``balance`` is 0 while the centre of pressure stays this far inside the support polygon [m].
BALANCE_BAND = 0.03
#: Contacts carrying less than this normal force do not support the robot [N].
_SUPPORT_FORCE = 1.0


def check_cost(weights: Any, where: str = "cost") -> dict[str, float]:
    """A cost's term weights, checked: known names, finite weights >= 0, one of them > 0.

    Args:
        weights: mapping term name -> weight.
        where: how the caller names the mapping in errors (e.g. "cost" or "[cost]").

    Raises:
        ValueError: the message names the bad key or value and the valid term names.
    """
    valid = ", ".join(COST_TERMS)
    if not isinstance(weights, Mapping) or not weights:
        raise InvalidArgument(f"{where} must be a non-empty mapping term -> weight; terms: {valid}")
    out: dict[str, float] = {}
    for name, w in weights.items():
        if name not in COST_TERMS:
            raise InvalidArgument(f"{where}: unknown term {name!r}; valid terms: {valid}")
        if isinstance(w, bool) or not isinstance(w, int | float | np.number):
            raise InvalidArgument(f"{where}.{name} must be a number >= 0, got {w!r}")
        if not (math.isfinite(w) and w >= 0):
            raise InvalidArgument(f"{where}.{name} must be a finite number >= 0, got {w!r}")
        out[str(name)] = float(w)
    if not any(out.values()):
        raise InvalidArgument(f"{where}: every weight is 0; give at least one term a weight > 0")
    return out


def punctuality(rec: Recording, goals: np.ndarray, durations: Sequence[float], w: float) -> float:
    """``sum_k w ||x_rec(T_k) - g_k||^2``: each palm's distance to its *goal* at its task's own
    end time ``T_k`` (the last tick run if the episode ended before), normalised as eq. 10's goal
    part.

    Args:
        rec: the recording (each task's point in ``rec.position``, one row per task).
        goals: the tasks' goals [m]  # (n_tasks, 3)
        durations: the tasks' durations T_k [s].
        w: eq. 10's goal weight.
    """
    if rec.n_ticks == 0:
        return 0.0
    total = 0.0
    for i, duration in enumerate(durations):
        k = min(int(np.searchsorted(rec.t, duration - 1e-9)), rec.n_ticks - 1)
        err = rec.position[i, k] - goals[i]
        total += w * float(err @ err)
    return total


def rule_shortfall(rule_errors: Sequence[float], complete: bool) -> float:
    """How far an episode misses its success rule: ``sum_k min(1, ((e_k - a) / (b - a))^2)``
    over the goals the rule needs, with ``e_k`` the largest distance the rule looks at (the
    settled window after the task's end time, its end time, or its deactivation:
    :attr:`~mtof_gym.scenarios.success.TaskOutcome.rule_error`), ``a`` = :data:`RULE_FREE`,
    ``b`` = :data:`RULE_WORST`; each goal counts fully when the episode did not complete (a
    fall, a failed QP: the worst). 0 for an episode that meets the rule with the witnesses'
    margin; it grows continuously, and smoothly in each ``e_k``, with how far the rule is
    missed; at most the number of needed goals.

    Args:
        rule_errors: each needed goal's rule error [m].
        complete: the episode ran to its end.
    """
    if not complete:
        return float(len(rule_errors))
    total = 0.0
    for e in rule_errors:
        if not math.isfinite(e):
            total += 1.0
            continue
        over = max(0.0, (float(e) - RULE_FREE) / (RULE_WORST - RULE_FREE))
        total += min(1.0, over * over)
    return total


def energy(rec: Recording) -> float:
    """``(1/T) integral sum_j (tau_j / tau_max_j)^2 dt`` over the motion: the squared joint
    torques, each relative to its limit, averaged over the motion time (dimensionless; 1 = every
    joint at its limit throughout)."""
    motion = rec.t >= 0.0
    if not motion.any() or rec.tau.size == 0:
        return 0.0
    rel = rec.tau[motion] / rec.torque_limit
    return float(np.einsum("ij,ij->i", rel, rel).mean())


def _joint_distances(rec: Recording) -> np.ndarray:
    """Per tick and actuated joint, the distance to its nearer stop [rad], (n, nj)."""
    q = rec.qpos[:, rec.joint_qpos]
    lo, hi = rec.joint_range[:, 0], rec.joint_range[:, 1]
    return np.minimum(q - lo, hi - q)


def joint_margins(rec: Recording) -> np.ndarray:
    """Per tick, the smallest distance of an actuated joint to one of its stops [rad], (n,)."""
    return _joint_distances(rec).min(axis=1)


def joint_limits(rec: Recording, band: float = JOINT_LIMIT_BAND) -> float:
    """A barrier on every actuated joint's distance ``d`` to its nearer stop [rad]:
    ``(1/T) integral sum_j (max(0, 1 - d_j / band))^2 dt`` over the motion. 0 while every joint
    keeps ``band`` from its stops; each joint on a stop adds 1 for the time it stays there.

    (A barrier on the closest approach alone would be flat: in every shipped scenario some joints
    that no task holds, the straight knee, the neck, the wrists, touch a stop during the
    fitted reaches.)
    """
    motion = rec.t >= 0.0
    if not motion.any():
        return 0.0
    d = _joint_distances(rec)[motion]
    return float((np.clip(1.0 - d / band, 0.0, None) ** 2).sum(axis=1).mean())


def support_margins(rec: Recording) -> np.ndarray:
    """Per tick, the signed distance of the centre of pressure to the edge of the support polygon
    [m] (positive inside), (n,); -inf where fewer than 3 contacts support the robot.

    The polygon is the convex hull of the foot-floor contacts that carry weight; the centre of
    pressure is their force-weighted mean. Ticks whose loaded contacts sit at the same places (to
    the millimetre) share one hull, so the cost is a few hulls per episode.
    """
    n = rec.n_ticks
    out = np.full(n, -np.inf)
    if n == 0:
        return out
    force = np.where(rec.contacts[:, :, 2] > _SUPPORT_FORCE, rec.contacts[:, :, 2], 0.0)
    xy = rec.contacts[:, :, :2]
    total = force.sum(axis=1)
    ok = (force > 0).sum(axis=1) >= 3
    cop = np.einsum("nc,ncd->nd", force, xy) / np.maximum(total, 1e-12)[:, None]
    key = np.where(force[:, :, None] > 0, np.round(xy, 3), np.inf)
    key = np.take_along_axis(
        key, np.argsort(key[:, :, 0] * 1e3 + key[:, :, 1], axis=1)[..., None], 1
    )
    # Group the ticks by their key: consecutive ticks mostly share it, so compare each with
    # the one before and look up only the first tick of each run (np.unique over the rows
    # would sort them all).
    flat = key.reshape(n, -1) + 0.0  # -0.0 and 0.0 are one key, as they compare equal
    starts = np.flatnonzero(np.r_[True, np.any(flat[1:] != flat[:-1], axis=1)])
    ends = np.r_[starts[1:], n]
    groups: dict[bytes, list[np.ndarray]] = {}
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        groups.setdefault(flat[a].tobytes(), []).append(np.arange(a, b))
    for runs in groups.values():
        ticks = np.concatenate(runs)
        ticks = ticks[ok[ticks]]
        if ticks.size == 0:
            continue
        k = ticks[0]
        hull = _convex_hull(xy[k][force[k] > 0])
        out[ticks] = _polygon_margins(hull, cop[ticks])
    return out


def balance(rec: Recording, band: float = BALANCE_BAND) -> float:
    """``(max(0, 1 - m / band))^2`` with ``m`` the smallest margin of the centre of pressure to
    the support polygon's edge over the motion [m] (:func:`support_margins`): 0 while it keeps
    ``band`` inside, 1 on the edge, more outside (capped at 4, two bands outside)."""
    motion = rec.t >= 0.0
    if not motion.any():
        return 0.0
    m = float(support_margins(rec)[motion].min())
    return min(max(0.0, 1.0 - m / band), 2.0) ** 2


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull vertices of 2-D points (monotone chain), (h, 2)."""
    pts = np.unique(np.round(points, 9), axis=0)
    if len(pts) < 3:
        return pts

    def half(seq: np.ndarray) -> list:
        chain: list = []
        for p in seq:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _polygon_margins(hull: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Signed distances of points (m, 2) to the edge of a counter-clockwise convex polygon (+
    inside), (m,)."""
    if len(hull) < 3:
        return np.full(len(points), -np.inf)
    a, edge = hull, np.roll(hull, -1, axis=0) - hull
    length = np.linalg.norm(edge, axis=1)
    # Inward normal of a counter-clockwise edge: (-ey, ex) / |e|.
    rel = points[:, None, :] - a[None, :, :]  # (m, h, 2)
    inside = (edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]) / length
    return inside.min(axis=1)


def cost_terms(
    rec: Recording,
    eq10: CostBreakdown,
    names: Sequence[str],
    *,
    goals: np.ndarray,
    durations: Sequence[float],
    goal_weight: float,
    rule_errors: Sequence[float] | None = None,
) -> dict[str, float]:
    """The unweighted value of each named term (eq. 10's without its failure penalty).

    Args:
        rec: the recording.
        eq10: eq. 10 of the same recording.
        names: the terms to compute, among :data:`COST_TERMS`.
        goals: the tasks' goals  # (n_tasks, 3)
        durations: the tasks' durations [s].
        goal_weight: eq. 10's w (punctuality uses the same normalisation).
        rule_errors: the rule errors of the goals the success rule needs [m] (for ``rule``).

    Raises:
        ValueError: an unknown term, or ``rule`` without ``rule_errors``.
    """
    out: dict[str, float] = {}
    for name in names:
        if name == "eq10":
            out[name] = eq10.trajectory + eq10.goal
        elif name == "punctuality":
            out[name] = punctuality(rec, goals, durations, goal_weight)
        elif name == "energy":
            out[name] = energy(rec)
        elif name == "joint_limits":
            out[name] = joint_limits(rec)
        elif name == "balance":
            out[name] = balance(rec)
        elif name == "rule":
            if rule_errors is None:
                raise InvalidArgument("the 'rule' term needs the needed goals' rule errors")
            out[name] = rule_shortfall(rule_errors, rec.termination_reason is None)
        else:
            raise InvalidArgument(
                f"unknown cost term {name!r}; valid terms: {', '.join(COST_TERMS)}"
            )
    return out


def weighted_cost(terms: Mapping[str, float], weights: Mapping[str, float], penalty: float):
    """``sum_i weights_i * terms_i + penalty`` (the failure penalty is added once)."""
    total = 0.0
    for name, w in weights.items():
        total += w * terms[name]
    return total + penalty


def auto_threshold(alone: Mapping[str, float], margin: float) -> float:
    """The paper's "auto" compatibility threshold: the sum of the tasks' costs alone (each with
    the standing task, fitted reaches) times ``1 + margin``. The one definition: the env's
    ``info["compatible"]``, ``mtof optimize --threshold auto`` and the target ladders use it."""
    return float(sum(alone.values())) * (1.0 + float(margin))
