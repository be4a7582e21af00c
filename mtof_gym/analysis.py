"""Analyses shared by the benchmarks: joint reachability of goal pairs by static whole-body IK."""

from __future__ import annotations

import numpy as np

from .robot import CONTACT_FRAMES, HAND_FRAMES, assets, build_placo_robot, import_placo

__all__ = ["TORSO", "static_ik"]

#: Torso joints, whose stops the joint-reachability check keeps a margin from.
TORSO = ("torso_pitch", "torso_roll", "torso_yaw")


def static_ik(
    left: np.ndarray, right: np.ndarray, iterations: int = 400, torso_margin: float = 0.0
) -> dict:
    """Whole-body IK from the standing pose: feet fixed, CoM x-y over the feet, palms on goals.

    ``torso_margin`` [rad] shrinks the torso joints' ranges: with the margin a single task must
    keep from the stops (0.05 rad in the scenario criteria), the IK tells whether the pair is
    jointly reachable without a saturated torso, which the controller's limit avoidance resists.
    """
    placo = import_placo()

    a = assets()
    robot = build_placo_robot(a.urdf)
    if torso_margin > 0:
        for name in TORSO:
            lo, hi = robot.get_joint_limits(name)
            robot.set_joint_limits(name, lo + torso_margin, hi - torso_margin)
    robot.state.q = a.q0
    robot.update_kinematics()
    solver = placo.KinematicsSolver(robot)
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(False)
    feet = []
    for frame in CONTACT_FRAMES.values():
        task = solver.add_frame_task(frame, robot.get_T_world_frame(frame))
        # Soft but stiff: hard feet plus joint limits can make the IK's QP infeasible.
        task.configure(frame, "soft", 1e3, 1e3)
        feet.append(robot.get_T_world_frame(frame)[:3, 3])
    com = robot.com_world()
    com[:2] = np.mean(feet, axis=0)[:2]
    com_task = solver.add_com_task(com)
    com_task.configure("com", "soft", 1.0)
    waist = solver.add_position_task("root_link", robot.get_T_world_frame("root_link")[:3, 3])
    waist.mask.set_axises("z")
    waist.configure("waist", "soft", 1.0)
    hands = {}
    for side, goal in (("left", left), ("right", right)):
        hands[side] = solver.add_position_task(HAND_FRAMES[side], np.asarray(goal, float))
        hands[side].configure(side, "soft", 1.0)
    solver.add_regularization_task(1e-4)
    failed = None
    for i in range(iterations):
        try:
            solver.solve(True)
        except RuntimeError as exc:  # placo raises QPError as RuntimeError
            failed = f"iteration {i}: {exc}"
            break
        robot.update_kinematics()
    out = {
        side: float(np.linalg.norm(robot.get_T_world_frame(HAND_FRAMES[side])[:3, 3] - g))
        for side, g in (("left", left), ("right", right))
    }
    names = list(robot.joint_names())
    out["torso"] = [float(robot.get_joint(n)) for n in TORSO]
    out["torso_margin"] = float(torso_margin)
    out["com_error_xy"] = float(np.linalg.norm(robot.com_world()[:2] - com[:2]))
    out["n_joints"] = len(names)
    out["foot_drift"] = float(
        max(
            np.linalg.norm(robot.get_T_world_frame(f)[:3, 3] - p)
            for f, p in zip(CONTACT_FRAMES.values(), feet, strict=True)
        )
    )
    out["qp_error"] = failed
    return out
