"""Analysis of scenarios and goals: the criteria a scenario's goals must meet, and their checks.

The paper does not give its goals. A scenario's goals are right when, without any optimisation,
its tasks show the interference it is about:

- standing alone, the robot keeps its waist within :data:`STANDING_WAIST` of its height;
- each hand task alone with the standing task reaches its goal (a complete episode, final
  error < :data:`~mtof_gym.episode.REACHED`), ending with every torso joint at least
  :data:`END_MARGIN` from its stops and the torso still (:data:`HOLD_DRIFT`);
- both together do not: for *configuration* interference at least one hand ends more than
  :data:`NOT_REACHED` away although the two goals are jointly reachable
  (:func:`mtof_gym.sim.holding.static_ik`) and the controller can hold both palms on them
  (:mod:`mtof_gym.sim.holding`: started in a
  posture that reaches both, with the pelvis held as the standing task holds it, it keeps both
  within ``REACHED``); for *workspace* interference both do.

The criteria read episode records (:meth:`mtof_gym.episode.EpisodeResult.to_record`) and the
results of :func:`mtof_gym.sim.holding.static_ik`, so they apply to any run of the scenarios or
of candidate goals.
The benchmark scripts that search, rank and check goals share them.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Literal

import numpy as np

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.cost import compatibility_cost
from mtof_gym.episode import REACHED, EpisodeResult
from mtof_gym.robots.assets import assets
from mtof_gym.robots.spec import DEFAULT_ROBOT
from mtof_gym.sim.holding import holdable
from mtof_gym.sim.recording import Recording
from mtof_gym.sim.simulator import SimulationConfig, Simulator

__all__ = [
    "END_MARGIN",
    "HOLD_DRIFT",
    "IK_TOLERANCE",
    "NOT_REACHED",
    "STANDING_WAIST",
    "InterferenceKind",
    "goal_grid",
    "interference_kind",
    "interference_margin",
    "interferes",
    "jointly_reachable",
    "meets_single_task_criteria",
    "opposing_torso",
    "reached",
    "scenario_criteria",
    "standing_episode",
    "torso_at",
    "torso_drift",
    "torso_settled_off_stops",
]

#: A hand that ends farther than this from its goal has not reached it [m].
NOT_REACHED = 0.05
#: A single task must end with every torso joint at least this far from its stops [rad].
END_MARGIN = 0.05
#: ... and the torso's largest change over the last second below this [rad].
HOLD_DRIFT = 0.02
#: Standing alone, the waist height must stay within this of its start [m].
STANDING_WAIST = 0.01
#: Two goals are jointly reachable when the static IK puts both palms within this of them [m].
IK_TOLERANCE = 0.01
#: The interference a scenario is to show: "configuration" (test case 1: the goals are jointly
#: reachable, yet at least one is missed) or "workspace" (test case 2: both are missed).
InterferenceKind = Literal["configuration", "workspace"]


def interference_kind(name: str) -> InterferenceKind:
    """The interference a scenario is to show, from its id or a name containing its kind.

    Args:
        name: a scenario id (``"MTOF-Configuration-v0"``, ``"MTOF-WorkspaceDeactivation-v0"``)
            or a name containing one of the kinds (``"configuration_v2_fine"``).

    Raises:
        ValueError: the name contains neither "configuration" nor "workspace".
    """
    low = name.lower()
    if "configuration" in low:
        return "configuration"
    if "workspace" in low:
        return "workspace"
    raise ValueError(f"{name!r}: cannot tell the interference; expected configuration/workspace")


def goal_grid(
    xs: Iterable[float], ys: Iterable[float], zs: Iterable[float]
) -> list[tuple[float, float, float]]:
    """Every goal (x, y, z) [m] of a box grid, x slowest, z fastest."""
    return [(float(x), float(y), float(z)) for x, y, z in itertools.product(xs, ys, zs)]


def _complete(record: Mapping[str, Any]) -> bool:
    return record["termination_reason"] is None


def reached(record: Mapping[str, Any]) -> bool:
    """Whether an episode is complete with every task's final error under ``REACHED``.

    Args:
        record: an episode record (``final_errors``, ``termination_reason``).
    """
    return _complete(record) and all(e < REACHED for e in record["final_errors"].values())


def torso_settled_off_stops(record: Mapping[str, Any]) -> bool:
    """Whether an episode ends with the torso off its stops (every joint at least
    :data:`END_MARGIN` from them) and still (change over the last second < :data:`HOLD_DRIFT`).

    Args:
        record: an episode record (``torso_end_margin``, ``hold_drift``).
    """
    return record["torso_end_margin"] >= END_MARGIN and record["hold_drift"] < HOLD_DRIFT


def meets_single_task_criteria(record: Mapping[str, Any]) -> bool:
    """Whether a single hand task's episode meets every single-task criterion:
    :func:`reached` and :func:`torso_settled_off_stops`."""
    return reached(record) and torso_settled_off_stops(record)


def interferes(record: Mapping[str, Any], kind: InterferenceKind) -> bool:
    """Whether an episode of both hand tasks shows the interference of ``kind``.

    Interference is the end state of a complete episode (not a fall or a failed QP):
    configuration, at least one hand ends more than :data:`NOT_REACHED` from its goal;
    workspace, both do.

    Args:
        record: the episode record of both tasks together.
        kind: the interference the scenario is to show.
    """
    errors = list(record["final_errors"].values())
    worst = max(errors) if kind == "configuration" else min(errors)
    return bool(_complete(record) and worst > NOT_REACHED)


def jointly_reachable(ik: Mapping[str, Any]) -> bool:
    """Whether a :func:`static_ik` result puts both palms within :data:`IK_TOLERANCE`."""
    return max(ik["left"], ik["right"]) < IK_TOLERANCE


def interference_margin(
    alone: Sequence[float], together: Sequence[float], kind: InterferenceKind
) -> float:
    """How clearly a goal pair interferes [m]: the smaller of how far the single tasks end under
    ``REACHED`` and how far the pair ends over :data:`NOT_REACHED` (the worse hand for
    configuration, the better one for workspace). Positive when both hold; larger is clearer.

    Args:
        alone: each hand's final error alone [m].
        together: each hand's final error together [m].
        kind: the interference the pair is to show.
    """
    over = max(together) if kind == "configuration" else min(together)
    return float(min(REACHED - max(alone), over - NOT_REACHED))


def opposing_torso(left: Sequence[float], right: Sequence[float]) -> dict[str, bool]:
    """Whether two single-hand runs pull the torso roll and yaw in opposite directions.

    The paper's Fig. 4 shows such opposing demands in its configuration scenario.

    Args:
        left: torso (pitch, roll, yaw) [rad] of the left hand's run.
        right: torso (pitch, roll, yaw) [rad] of the right hand's run.

    Returns:
        ``{"roll": bool, "yaw": bool}``: True when the two angles have opposite signs.
    """
    return {
        joint: bool(np.sign(left[k]) != np.sign(right[k])) for k, joint in ((1, "roll"), (2, "yaw"))
    }


def scenario_criteria(
    kind: InterferenceKind,
    *,
    standing: Mapping[str, Any],
    left: Mapping[str, Any],
    right: Mapping[str, Any],
    both: Mapping[str, Any],
    ik: Mapping[str, Any] | None = None,
    ik_torso_margin: Mapping[str, Any] | None = None,
    hold: Mapping[str, Any] | None = None,
) -> dict[str, bool]:
    """Every criterion of a scenario's goals (see the module docstring), each by name.

    Args:
        kind: the interference the scenario is to show.
        standing: record of the standing task alone (``fell``, ``waist_height_error``).
        left: record of the left hand task alone with the standing task.
        right: record of the right hand task alone with the standing task.
        both: record of both hand tasks together.
        ik: configuration only: :func:`static_ik` of the two goals.
        ik_torso_margin: configuration only: :func:`static_ik` of the two goals with the torso
            kept :data:`END_MARGIN` from its stops.
        hold: configuration only: :func:`mtof_gym.sim.holding.hold_configuration` from the
            posture of :func:`mtof_gym.sim.holding.joint_ik` with the pelvis held, i.e.
            whether the controller itself keeps both palms on their goals.

    Returns:
        Criterion name -> whether it holds. Every kind has ``never_falls``,
        ``standing_waist_within_1cm``, ``left_alone_reaches``, ``right_alone_reaches``,
        ``singles_hold_drift_below_0.02`` and ``singles_torso_end_margin_at_least_0.05``;
        configuration adds ``both_at_least_one_not_reached``, ``jointly_reachable``,
        ``jointly_reachable_torso_off_stops`` and ``jointly_holdable``; workspace adds
        ``both_neither_reached``.

    Raises:
        ValueError: a configuration scenario without both IK results and the hold.
    """
    singles = (left, right)
    crit = {
        "never_falls": not any(r["fell"] for r in (standing, *singles, both)),
        "standing_waist_within_1cm": standing["waist_height_error"] < STANDING_WAIST,
        "left_alone_reaches": reached(left),
        "right_alone_reaches": reached(right),
        "singles_hold_drift_below_0.02": all(r["hold_drift"] < HOLD_DRIFT for r in singles),
        "singles_torso_end_margin_at_least_0.05": all(
            r["torso_end_margin"] >= END_MARGIN for r in singles
        ),
    }
    if kind == "configuration":
        if ik is None or ik_torso_margin is None or hold is None:
            raise ValueError(
                "configuration criteria need the static IK with and without margin and the hold"
            )
        crit["both_at_least_one_not_reached"] = interferes(both, kind)
        crit["jointly_reachable"] = jointly_reachable(ik)
        crit["jointly_reachable_torso_off_stops"] = jointly_reachable(ik_torso_margin)
        crit["jointly_holdable"] = holdable(hold)
    else:
        crit["both_neither_reached"] = interferes(both, kind)
    return crit


def torso_drift(rec: Recording) -> float:
    """The largest |torso joint(t) - torso joint(0)| over a recording [rad]."""
    return float(np.abs(rec.torso - rec.torso[0]).max()) if rec.n_ticks else 0.0


def torso_at(rec: Recording, t: float) -> list[float]:
    """Torso (pitch, roll, yaw) [rad] at motion time ``t`` [s] (the last tick if later)."""
    k = min(int(np.searchsorted(rec.t, t)), rec.n_ticks - 1)
    return rec.torso[k].tolist()


def standing_episode(
    duration: float,
    hands: Sequence[str] = (),
    *,
    controller: ControllerConfig | None = None,
    simulation: SimulationConfig | None = None,
    robot: str = DEFAULT_ROBOT,
) -> EpisodeResult:
    """The standing task for ``duration`` [s] of motion, with the given palms held where they
    start (none: the standing task alone), from the standing pose.

    Args:
        duration: motion time after the settle [s].
        hands: sides ("left", "right") whose palms are held at their start.
        controller: QP gains and weights (default: the shipped controller).
        simulation: timing and termination settings (default: the scenarios').
        robot: the robot (a robot file's name).

    Returns:
        The scored episode; its record (``to_record()``) has the posture figures (``fell``,
        ``waist_height_error``, ``foot_slip``, the torso's peaks and margins), and per held palm
        (``"<side>_hand"``) its final distance from its start (``final_errors``) and its mean
        tracking error.
    """
    keys = tuple(f"{side}_hand" for side in hands)
    sim = Simulator(assets(robot), keys, controller=controller, config=simulation)
    refs = np.zeros((len(keys), sim.n_ticks(duration), 3, 3))
    refs[:, :, 0, :] = sim.task_start[:, None, :]
    rec = sim.rollout(refs)
    final, tracking = {}, {}
    motion = rec.t >= 0
    for i, key in enumerate(keys):
        drift = np.linalg.norm(rec.position[i] - sim.task_start[i], axis=1)
        final[key] = float(drift[-1]) if rec.n_ticks else float("inf")
        err = np.linalg.norm(rec.position[i, motion] - rec.reference[i, motion], axis=1)
        tracking[key] = float(err.mean()) if err.size else 0.0
    cost = compatibility_cost(rec)
    complete = rec.termination_reason is None
    return EpisodeResult(
        cost=cost.total,
        cost_terms={"eq10": cost.trajectory + cost.goal},
        trajectory_cost=cost.trajectory,
        goal_cost=cost.goal,
        penalty=cost.penalty,
        success=complete and all(e < REACHED for e in final.values()),
        final_errors=final,
        errors_at_end_time=dict(final),
        time_to_reach=dict.fromkeys(final),
        rule_errors=dict(final),
        goals_reached={n: bool(complete and e < REACHED) for n, e in final.items()},
        mean_tracking_errors=tracking,
        deactivated=dict.fromkeys(final),
        recording=rec,
    )
