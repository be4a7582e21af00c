"""Analysis of scenarios and goals: the criteria a scenario's goals must meet, and their checks.

The paper does not give its goals. A scenario's goals are right when, without any optimisation,
its tasks show the interference it is about:

- standing alone, the robot keeps its waist within :data:`STANDING_WAIST` of its height;
- each hand task alone with the standing task reaches its goal (a complete episode, final
  error < :data:`~mtof_gym.episode.REACHED`), ending with every torso joint at least
  :data:`END_MARGIN` from its stops and the torso still (:data:`HOLD_DRIFT`);
- both together do not: for *configuration* interference at least one hand ends more than
  :data:`NOT_REACHED` away although the two goals are jointly reachable (:func:`static_ik`)
  and the controller can hold both palms on them (:mod:`joint_ik`: started in a
  posture that reaches both, with the pelvis held as the standing task holds it, it keeps both
  within ``REACHED``); for *workspace* interference both do.

The criteria read episode records (:meth:`mtof_gym.episode.EpisodeResult.to_record`) and the
results of :func:`static_ik`, so they apply to any run of the scenarios or of candidate goals.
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
from mtof_gym.robots.assets import assets, build_placo_robot, import_placo
from mtof_gym.robots.spec import DEFAULT_ROBOT
from mtof_gym.sim.recording import Recording
from mtof_gym.sim.simulator import SimulationConfig, Simulator

__all__ = [
    "END_MARGIN",
    "HOLD_DRIFT",
    "IK_MAX_STEP",
    "IK_TOLERANCE",
    "NOT_REACHED",
    "STANDING_WAIST",
    "InterferenceKind",
    "goal_grid",
    "interference_kind",
    "interference_margin",
    "interferes",
    "jointly_holdable",
    "jointly_reachable",
    "meets_single_task_criteria",
    "opposing_torso",
    "reached",
    "scenario_criteria",
    "standing_episode",
    "static_ik",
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
#: The static IK's largest step per iteration, on any joint or base coordinate [rad or m].
#: placo's solve applies the full Gauss-Newton step of the tasks' linearisation; when the soft
#: tasks cannot all be met (a residual of centimetres, as for the G1's low palm goals), that step
#: overshoots (rad-sized, joints thrown stop to stop) and the iterations never settle. Scaled down
#: to this, they converge (the G1 in 300 iterations; the iCub's results move < 0.3 mm).
IK_MAX_STEP = 0.05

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


def jointly_holdable(hold: Mapping[str, Any]) -> bool:
    """Whether a :func:`joint_ik.hold_configuration` result kept every palm within
    ``REACHED`` to the end of a complete run."""
    return hold["termination_reason"] is None and all(
        e < REACHED for e in hold["final_errors"].values()
    )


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
        hold: configuration only: :func:`joint_ik.hold_configuration` from the
            posture of :func:`joint_ik.joint_ik` with the pelvis held, i.e.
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
        crit["jointly_holdable"] = jointly_holdable(hold)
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


def static_ik(
    left: np.ndarray,
    right: np.ndarray,
    iterations: int = 400,
    torso_margin: float = 0.0,
    *,
    robot: str = DEFAULT_ROBOT,
    pelvis_weight: float = 0.0,
    start: np.ndarray | None = None,
    others: Mapping[str, Sequence[float]] | None = None,
) -> dict[str, Any]:
    """Whole-body IK from the standing pose: feet fixed, CoM x-y over the feet, palms on goals.

    With ``torso_margin`` set to the margin a single task must keep from the torso stops
    (:data:`END_MARGIN`), the IK tells whether the pair is jointly reachable without a saturated
    torso, which the controller's limit avoidance resists.

    Args:
        left: the left palm's goal (3,) [m].
        right: the right palm's goal (3,) [m].
        iterations: IK iterations (solves of placo's ``KinematicsSolver``, each step scaled
            down to at most :data:`IK_MAX_STEP`).
        torso_margin: shrinks the torso joints' ranges (the robot file's ``torso_joints``) by
            this at both ends [rad].
        robot: the robot (a robot file's name).
        pelvis_weight: weight of a soft task holding the pelvis orientation of the standing
            pose, as the controller's standing task does (0: the pelvis is free).
        start: the configuration the IK starts from (pinocchio order; default the standing
            pose). The feet, CoM and waist targets are always the standing pose's.
        others: further position goals, the robot file's extra frame key (e.g. "head") ->
            its goal (3,) [m], weighted as the palms.

    Returns:
        ``left`` / ``right``: each palm's distance to its goal at the end [m]; ``others``:
        each further goal's key -> its distance [m] (empty without ``others``); ``torso``: the
        torso joints [rad]; ``torso_margin``; ``com_error_xy`` [m]; ``n_joints``;
        ``foot_drift``: the feet's largest displacement [m]; ``q``: the whole configuration
        (pinocchio order, floating base first); ``qp_error``: None, or the
        iteration and message of a failed solve (the result is then that iteration's).
    """
    placo = import_placo()
    import pinocchio  # a dependency of placo's

    a = assets(robot)
    robot = build_placo_robot(a.urdf)
    if torso_margin > 0:
        for name in a.torso_joints:
            lo, hi = robot.get_joint_limits(name)
            robot.set_joint_limits(name, lo + torso_margin, hi - torso_margin)
    robot.state.q = a.q0
    robot.update_kinematics()
    solver = placo.KinematicsSolver(robot)
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(False)
    feet = []
    for frame in a.contact_frames.values():
        task = solver.add_frame_task(frame, robot.get_T_world_frame(frame))
        # Soft but stiff: hard feet plus joint limits can make the IK's QP infeasible.
        task.configure(frame, "soft", 1e3, 1e3)
        feet.append(robot.get_T_world_frame(frame)[:3, 3])
    com = robot.com_world()
    com[:2] = np.mean(feet, axis=0)[:2]
    com_task = solver.add_com_task(com)
    com_task.configure("com", "soft", 1.0)
    waist = solver.add_position_task(a.base_frame, robot.get_T_world_frame(a.base_frame)[:3, 3])
    waist.mask.set_axises("z")
    waist.configure("waist", "soft", 1.0)
    if pelvis_weight > 0:
        pelvis = solver.add_orientation_task(
            a.base_frame, robot.get_T_world_frame(a.base_frame)[:3, :3]
        )
        pelvis.configure("pelvis", "soft", float(pelvis_weight))
    hands = {}
    for side, goal in (("left", left), ("right", right)):
        hands[side] = solver.add_position_task(a.hand_frames[side], np.asarray(goal, float))
        hands[side].configure(side, "soft", 1.0)
    others = {k: np.asarray(g, float) for k, g in (others or {}).items()}
    for key, goal in others.items():
        solver.add_position_task(a.frames[key], goal).configure(key, "soft", 1.0)
    solver.add_regularization_task(1e-4)
    if start is not None:
        robot.state.q = np.asarray(start, dtype=float)
        robot.update_kinematics()
    failed = None
    for i in range(iterations):
        try:
            dq = solver.solve(False)
        except RuntimeError as exc:  # placo raises QPError as RuntimeError
            failed = f"iteration {i}: {exc}"
            break
        # A damped step (IK_MAX_STEP); scaling keeps q + dq within the joint limits.
        dq *= min(1.0, IK_MAX_STEP / max(float(np.max(np.abs(dq))), 1e-12))
        robot.state.q = pinocchio.integrate(robot.model, robot.state.q, dq)
        robot.update_kinematics()
    out: dict[str, Any] = {
        side: float(np.linalg.norm(robot.get_T_world_frame(a.hand_frames[side])[:3, 3] - g))
        for side, g in (("left", left), ("right", right))
    }
    out["others"] = {
        k: float(np.linalg.norm(robot.get_T_world_frame(a.frames[k])[:3, 3] - g))
        for k, g in others.items()
    }
    names = list(robot.joint_names())
    out["torso"] = [float(robot.get_joint(n)) for n in a.torso_joints]
    out["q"] = [float(x) for x in robot.state.q]
    out["torso_margin"] = float(torso_margin)
    out["com_error_xy"] = float(np.linalg.norm(robot.com_world()[:2] - com[:2]))
    out["n_joints"] = len(names)
    out["foot_drift"] = float(
        max(
            np.linalg.norm(robot.get_T_world_frame(f)[:3, 3] - p)
            for f, p in zip(a.contact_frames.values(), feet, strict=True)
        )
    )
    out["qp_error"] = failed
    return out
