"""Whether goals can be held at once: a whole-body IK and a hold under the shipped controller.

A reactive execution may miss goals that the tasks *could* reach together (configuration
interference); whether such a posture exists is decided in two steps:

1. :func:`joint_ik`: the best of :func:`static_ik` (a whole-body IK with the standing task's own
   constraints: feet fixed, CoM x-y over the feet, waist height and, with ``pelvis_weight``, the
   pelvis orientation the controller's standing task holds) from several starting postures.
2. :func:`hold_configuration`: the simulator starts at that posture, at rest, with each task's
   reference fixed on its goal; the goals are *holdable* (:func:`holdable`) when the controller
   keeps every one within :data:`~mtof_gym.scenarios.success.REACHED` of it to the end.

Only holdable goals can be met by reshaping the references: the hold at the end of an episode
settles into an equilibrium of the controller, and if none has every palm on its goal, no
reference leads there. An IK that lets the pelvis turn finds postures the controller does not
keep (it holds the pelvis orientation), hence ``pelvis_weight``.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.errors import InvalidArgument
from mtof_gym.robots.assets import assets, build_placo_robot, import_placo
from mtof_gym.robots.spec import DEFAULT_ROBOT
from mtof_gym.scenarios.success import REACHED
from mtof_gym.sim.simulator import SimulationConfig, Simulator

__all__ = [
    "IK_MAX_STEP",
    "hold_configuration",
    "holdable",
    "joint_ik",
    "pelvis_turn",
    "static_ik",
    "upper_body_joints",
]

#: The static IK's largest step per iteration, on any joint or base coordinate [rad or m].
#: placo's solve applies the full Gauss-Newton step of the tasks' linearisation; when the soft
#: tasks cannot all be met, that step overshoots (joints thrown stop to stop) and the
#: iterations never settle; scaled down to this, they converge.
IK_MAX_STEP = 0.05


def upper_body_joints(robot: str = DEFAULT_ROBOT) -> tuple[str, ...]:
    """The actuated joints that are not on a chain from the base to a foot (torso, arms, head).

    Args:
        robot: the robot (a robot file's name).
    """
    return _upper_body(robot)[0]


@functools.cache
def _upper_body(robot: str) -> tuple[tuple[str, ...], np.ndarray]:
    """:func:`upper_body_joints` and their ranges [rad], (n, 2), from one compiled model."""
    a = assets(robot)
    m = a.mujoco_model()
    legs: set[int] = set()
    for frame in a.contact_frames.values():
        body = m.site_bodyid[m.site(frame).id]
        while body > 0:
            legs.add(int(body))
            body = int(m.body_parentid[body])
    names = tuple(n for n in a.joint_names if int(m.jnt_bodyid[m.joint(n).id]) not in legs)
    ranges = np.array([m.jnt_range[m.joint(n).id] for n in names], dtype=float)
    ranges.setflags(write=False)
    return names, ranges


def pelvis_turn(q: Sequence[float], robot: str = DEFAULT_ROBOT) -> float:
    """The rotation angle of the base between the standing pose and ``q`` [rad].

    Args:
        q: a configuration, pinocchio order (base quaternion x, y, z, w at 3:7).
        robot: the robot (a robot file's name).
    """
    q0 = assets(robot).q0
    a, b = np.asarray(q0[3:7], float), np.asarray(q[3:7], float)
    dot = abs(float(np.dot(a / np.linalg.norm(a), b / np.linalg.norm(b))))
    return float(2.0 * np.arccos(min(dot, 1.0)))


def joint_ik(
    left: Sequence[float] | None,
    right: Sequence[float] | None,
    *,
    starts: int = 16,
    seed: int = 0,
    spread: float = 0.8,
    pelvis_weight: float = 1.0,
    torso_margin: float = 0.0,
    iterations: int = 300,
    robot: str = DEFAULT_ROBOT,
    others: Mapping[str, Sequence[float]] | None = None,
) -> dict[str, Any]:
    """The best of :func:`static_ik` from several starting postures.

    Start 0 is the standing pose; each other start moves the upper-body joints
    (:func:`upper_body_joints`) a fraction ``spread`` of the way to a uniformly drawn point of
    their range (seeded). The legs always start in the standing pose.

    Args:
        left: the left palm's goal (3,) [m], or None: no task on that palm.
        right: the right palm's goal (3,) [m], or None.
        starts: number of starting postures (>= 1).
        seed: seed of the drawn starts.
        spread: how far the drawn starts are from the standing pose, in (0, 1].
        pelvis_weight: weight of holding the pelvis orientation (0: free; see ``static_ik``).
        torso_margin: the torso ranges shrunk by this at both ends [rad].
        iterations: IK iterations per start.
        robot: the robot (a robot file's name).
        others: further goals for ``static_ik`` (e.g. {"head": goal}).

    Returns:
        The best start's ``static_ik`` result (smallest largest error, palms and others) with
        ``start`` (its index), ``pelvis_turn`` [rad] and ``per_start``: each start's
        ``[left, right, *others]`` errors [m].

    Raises:
        InvalidArgument: ``starts`` < 1 or ``spread`` outside (0, 1].
    """
    if int(starts) < 1:
        raise InvalidArgument(f"starts={starts!r} must be an integer >= 1")
    if not 0.0 < spread <= 1.0:
        raise InvalidArgument(f"spread={spread!r} must be in (0, 1]")
    a = assets(robot)
    rng = np.random.default_rng(seed)
    index = {n: 7 + i for i, n in enumerate(a.joint_names)}
    upper, ranges = _upper_body(robot)
    cols = np.array([index[n] for n in upper])
    left, right = _goal(left), _goal(right)
    best, per_start = None, []
    for k in range(int(starts)):
        q = a.q0.copy()
        if k:
            drawn = rng.uniform(ranges[:, 0], ranges[:, 1])
            q[cols] = q[cols] + spread * (drawn - q[cols])
        res = static_ik(
            left,
            right,
            iterations=iterations,
            torso_margin=torso_margin,
            robot=robot,
            pelvis_weight=pelvis_weight,
            start=q,
            others=others,
        )
        per_start.append([res["left"], res["right"], *res["others"].values()])
        if best is None or _worst(res) < _worst(best):
            best = dict(res, start=k)
    assert best is not None
    best["pelvis_turn"] = pelvis_turn(best["q"], robot)
    best["per_start"] = per_start
    return best


def _goal(goal: Sequence[float] | None) -> np.ndarray | None:
    return None if goal is None else np.asarray(goal, float)


def _worst(res: Mapping[str, Any]) -> float:
    return max(res["left"], res["right"], *res["others"].values())


def hold_configuration(
    q: Sequence[float],
    goals: Mapping[str, Sequence[float]],
    *,
    duration: float = 3.0,
    controller: ControllerConfig | None = None,
    simulation: SimulationConfig | None = None,
    robot: str = DEFAULT_ROBOT,
) -> dict[str, Any]:
    """Start the simulator at rest in ``q`` with each task's reference fixed on its goal.

    The standing task's targets are the standing pose's (as in every episode), so a posture
    whose pelvis is turned is pulled back.

    Args:
        q: the starting configuration, pinocchio order (nq,).
        goals: task key (e.g. "left_hand") -> its goal (3,) [m].
        duration: motion time after the settle [s].
        controller: QP gains and weights (default: the shipped controller).
        simulation: timing and termination settings (default: the scenarios').
        robot: the robot (a robot file's name).

    Returns:
        ``start_errors`` and ``final_errors`` (task key -> distance to its goal [m]),
        ``termination_reason`` (None for a complete run), ``torso_end`` [rad] and
        ``pelvis_turn_end`` [rad]. A posture that is already a fall gives infinite errors,
        its ``termination_reason`` and None angles.
    """
    keys = tuple(goals)
    sim = Simulator(assets(robot), keys, controller=controller, config=simulation)
    target = np.array([goals[k] for k in keys], dtype=float)
    refs = np.zeros((len(keys), sim.n_ticks(duration), 3, 3))
    refs[:, :, 0, :] = target[:, None, :]
    rec = sim.rollout(refs, start=np.asarray(q, float))
    if rec.t.size == 0:  # the posture itself is a fall (or not finite): a result, not an error
        inf = dict.fromkeys(keys, float("inf"))
        return {
            "start_errors": inf,
            "final_errors": dict(inf),
            "termination_reason": rec.termination_reason or "no_tick",
            "torso_end": None,
            "pelvis_turn_end": None,
        }
    err = np.linalg.norm(rec.position - target[:, None, :], axis=2)
    q_end, v_end = np.zeros(sim.model.nq), np.zeros(sim.model.nv)
    sim.smap.to_pinocchio(rec.qpos[-1], np.zeros(sim.model.nv), q_end, v_end)
    return {
        "start_errors": {k: float(err[i, 0]) for i, k in enumerate(keys)},
        "final_errors": {k: float(err[i, -1]) for i, k in enumerate(keys)},
        "termination_reason": rec.termination_reason,
        "torso_end": [float(x) for x in rec.torso[-1]],
        "pelvis_turn_end": pelvis_turn(q_end, robot),
    }


def static_ik(
    left: np.ndarray | None,
    right: np.ndarray | None,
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
    (``END_MARGIN`` of ``benchmarks/probes/analysis.py``), the IK tells whether the pair is
    jointly reachable without a saturated torso, which the controller's limit avoidance resists.

    Args:
        left: the left palm's goal (3,) [m], or None: no task on that palm (its error is 0).
        right: the right palm's goal (3,) [m], or None.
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
    feet, com = _standing_tasks(solver, robot, a, pelvis_weight)
    hands = {}
    palms = {
        s: np.asarray(g, float) for s, g in (("left", left), ("right", right)) if g is not None
    }
    for side, goal in palms.items():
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
    out: dict[str, Any] = {"left": 0.0, "right": 0.0}
    for side, g in palms.items():
        out[side] = float(np.linalg.norm(robot.get_T_world_frame(a.hand_frames[side])[:3, 3] - g))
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


def _standing_tasks(solver, robot, a, pelvis_weight: float) -> tuple[list[np.ndarray], np.ndarray]:
    """The standing task's constraints on a placo ``KinematicsSolver`` at the standing pose:
    feet fixed, CoM x-y over the feet, waist height and (``pelvis_weight`` > 0) the pelvis
    orientation. Returns the feet's positions and the CoM target."""
    feet = []
    for frame in a.contact_frames.values():
        task = solver.add_frame_task(frame, robot.get_T_world_frame(frame))
        # Soft but stiff: hard feet plus joint limits can make the IK's QP infeasible.
        task.configure(frame, "soft", 1e3, 1e3)
        feet.append(robot.get_T_world_frame(frame)[:3, 3])
    com = robot.com_world()
    com[:2] = np.mean(feet, axis=0)[:2]
    solver.add_com_task(com).configure("com", "soft", 1.0)
    waist = solver.add_position_task(a.base_frame, robot.get_T_world_frame(a.base_frame)[:3, 3])
    waist.mask.set_axises("z")
    waist.configure("waist", "soft", 1.0)
    if pelvis_weight > 0:
        pelvis = solver.add_orientation_task(
            a.base_frame, robot.get_T_world_frame(a.base_frame)[:3, :3]
        )
        pelvis.configure("pelvis", "soft", float(pelvis_weight))
    return feet, com


def holdable(hold: Mapping[str, Any]) -> bool:
    """Whether a :func:`hold_configuration` result kept every goal within ``REACHED`` to the end
    of a complete run."""
    return hold["termination_reason"] is None and all(
        e < REACHED for e in hold["final_errors"].values()
    )
